//! Every shipped scenario solves or fails as its issue says, verified by the
//! independent checker (`tests/check`), which also recomputes the result's
//! own max_defect, min_clearance and cost.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::sqp::{solve, SolveStatus, ViolationKind};
use common::{assert_claims, assert_converged, assert_verified, json_of, load, report};

fn solves(name: &str) -> check::Report {
    let (mut sc, v) = load(name);
    // tests check correctness, not speed: keep the wall clock out of the verdict
    sc.solver.time_limit = 600.0;
    let r = solve(&sc).expect("solve runs");
    assert_converged(&v, &r)
}

#[test]
fn the_lists_cover_every_shipped_scenario() {
    let mut names: Vec<String> = std::fs::read_dir(check::scenario_dir())
        .expect("scenario dir")
        .filter_map(|e| {
            let p = e.ok()?.path();
            if p.extension()? != "json" {
                return None;
            }
            Some(p.file_stem()?.to_string_lossy().into_owned())
        })
        .collect();
    names.sort();
    let mut listed: Vec<String> = check::FEASIBLE
        .iter()
        .chain(check::INFEASIBLE.iter())
        .chain(check::FREE_TIME.iter())
        .chain(check::RATES.iter())
        .chain(check::TIDAL.iter())
        .map(|s| s.to_string())
        .collect();
    listed.sort();
    assert_eq!(names, listed);
}

#[test]
fn reference_default() {
    solves("reference_default");
}

#[test]
fn fig4_uniform() {
    solves("fig4_uniform");
}

#[test]
fn fig4_vortex() {
    solves("fig4_vortex");
}

#[test]
fn fig4_whirlpool() {
    solves("fig4_whirlpool");
}

#[test]
fn fig6_upstream_slalom() {
    solves("fig6_upstream_slalom");
}

#[test]
fn fig7_slip_docking() {
    solves("fig7_slip_docking");
}

#[test]
fn moving_crossing() {
    solves("moving_crossing");
}

#[test]
fn fig7_slip_docking_hull() {
    solves("fig7_slip_docking_hull");
}

#[test]
fn harbor_polygons() {
    let rep = solves("harbor_polygons");
    // no costlier than the plan we reach (recomputed 71.95 at fa5710a): a
    // planner that minimizes a wrongly weighted distance term lands at 74.0
    // (mutation check of issue 12); a better planner passes
    assert!(rep.cost <= 72.5, "recomputed cost {}", rep.cost);
}

#[test]
fn distance_obstacles_is_no_costlier_than_acados() {
    let rep = solves("distance_obstacles");
    // our CasADi + IPOPT run (exact Hessians) reached a distance cost of
    // 69.65 on this scenario, turning the bow toward the goal first;
    // acados (issue 13) reached 39.97 by sailing astern the whole way,
    // which the astern start of `auto` finds (39.84 at 87cef6d): the
    // recomputed cost of our plan is no worse than either
    assert!(rep.cost <= 39.97, "recomputed cost {}", rep.cost);
}

/// Arrival broadside to a 1 m/s current at almost zero speed: the goal's
/// velocity cannot be met; the result says infeasible with a goal entry at
/// the last knot, and its own figures are honest.
fn infeasible_at_goal(name: &str) {
    let (sc, v) = load(name);
    let r = solve(&sc).expect("solve runs");
    assert!(!r.success, "{name} claimed success");
    assert_eq!(r.status, SolveStatus::Infeasible, "{name}: {}", r.message);
    assert!(
        r.diagnosis
            .iter()
            .any(|d| d.kind == ViolationKind::Goal && d.knots == [sc.horizon.steps; 2]),
        "{name}: diagnosis {:?}",
        r.diagnosis
    );
    let rep = report(&v, &r);
    assert!(
        rep.goal_max() > 0.0,
        "{name}: the checker finds the goal met: {}",
        rep.summary()
    );
    assert_claims(&rep, &r);
    eprintln!("{name}: {}", rep.summary());
}

#[test]
fn crossing_uniform_is_infeasible() {
    infeasible_at_goal("crossing_uniform");
}

#[test]
fn fuel_whirlpool_is_infeasible() {
    infeasible_at_goal("fuel_whirlpool");
}

#[test]
fn crossing_whirlpool_is_infeasible() {
    infeasible_at_goal("crossing_whirlpool");
}

#[test]
fn every_shipped_scenario_loads_and_round_trips() {
    let dir = check::scenario_dir();
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).expect("scenario dir") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "json") {
            let sc = boatsqp::sqp::Scenario::from_file(&path).expect("loads");
            let back = boatsqp::sqp::Scenario::from_json(&sc.to_json()).expect("round trip");
            assert_eq!(sc, back, "{}", path.display());
            count += 1;
        }
    }
    assert!(count >= 13, "found {count} scenarios");
}

#[test]
fn same_input_same_output() {
    let (sc, _) = load("fig6_upstream_slalom");
    let a = solve(&sc).expect("solve");
    let b = solve(&sc).expect("solve");
    let strip = |r: &boatsqp::sqp::SolveResult| {
        serde_json::to_string(&(&r.states, &r.inputs, r.iterations)).unwrap_or_default()
    };
    assert_eq!(strip(&a), strip(&b));
}

/// `limits.reverse_thrust` (issue 13): a boat that backs up at a fifth of
/// its forward thrust still reaches distance_obstacles' goal, and the
/// checker finds no step beyond the astern bound.
#[test]
fn a_weak_reverse_thrust_is_respected() {
    let (mut sc, _) = load("distance_obstacles");
    sc.limits.reverse_thrust = Some(2000.0);
    sc.solver.time_limit = 600.0;
    let v = json_of(&sc);
    assert_eq!(v["limits"]["reverse_thrust"], 2000.0);
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Converged, "{}", r.message);
    assert_verified(&v, &r);
    let hardest = r.inputs.iter().map(|u| u[0]).fold(f64::INFINITY, f64::min);
    assert!(hardest >= -2000.0, "astern thrust {hardest}");
}
