//! Every shipped scenario solves or fails as its issue says, verified
//! independently of the solver's own figures (`tests/common`).

mod common;

use boatsqp::sqp::{solve, SolveStatus, ViolationKind};
use common::{assert_verified, load};

fn solves(name: &str) {
    let mut sc = load(name);
    // tests check correctness, not speed: keep the wall clock out of the verdict
    sc.solver.time_limit = 600.0;
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Converged, "{name}: {}", r.message);
    assert_verified(&sc, &r);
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
    solves("harbor_polygons");
}

#[test]
fn distance_obstacles_is_no_costlier_than_ipopt() {
    let mut sc = load("distance_obstacles");
    sc.solver.time_limit = 600.0;
    let r = solve(&sc).expect("solve runs");
    assert_verified(&sc, &r);
    // CasADi + IPOPT with exact Hessians reaches 67.40 (issue 3): no worse
    assert!(r.cost <= 67.40, "cost {}", r.cost);
}

/// Arrival broadside to a 1 m/s current at almost zero speed: the goal's
/// velocity cannot be met, and the diagnosis says so.
fn infeasible_at_goal(name: &str) {
    let sc = load(name);
    let r = solve(&sc).expect("solve runs");
    assert!(!r.success, "{name} claimed success");
    assert_eq!(r.status, SolveStatus::Infeasible, "{name}: {}", r.message);
    // the claim is as strong as the evidence: every start of `auto` was tried
    assert!(
        r.message.contains("each of 3 starts ended infeasible"),
        "{name}: {}",
        r.message
    );
    assert!(
        r.diagnosis
            .iter()
            .any(|v| v.kind == ViolationKind::Goal && v.knots == [sc.horizon.steps; 2]),
        "{name}: diagnosis {:?}",
        r.diagnosis
    );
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
fn crossing_whirlpool_is_solved_or_diagnosed() {
    // No solver has been shown to solve it; we report a diagnosis until one does.
    let sc = load("crossing_whirlpool");
    let r = solve(&sc).expect("solve runs");
    if r.success {
        assert_verified(&sc, &r);
    } else {
        assert!(!r.diagnosis.is_empty(), "no diagnosis: {}", r.message);
    }
}

#[test]
fn every_shipped_scenario_loads_and_round_trips() {
    let dir = common::scenario_dir();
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
    let sc = load("fig6_upstream_slalom");
    let a = solve(&sc).expect("solve");
    let b = solve(&sc).expect("solve");
    let strip = |r: &boatsqp::sqp::SolveResult| {
        serde_json::to_string(&(&r.states, &r.inputs, r.iterations)).unwrap_or_default()
    };
    assert_eq!(strip(&a), strip(&b));
}
