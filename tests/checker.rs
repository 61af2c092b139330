//! The independent checker (`tests/check`) on cases with known answers, and
//! on tampered results: each kind of violation it must catch, it catches.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::sqp::{solve, SolveResult};
use check::{Report, Tol, Verdict};
use common::{assert_verified, load};
use serde_json::{json, Value};

#[test]
fn closed_form_cases() {
    check::self_test();
}

/// A verified solve of a shipped scenario, the scenario's JSON and the report.
fn solved(name: &str) -> (Value, SolveResult, Report) {
    let (mut sc, v) = load(name);
    sc.solver.time_limit = 600.0;
    let r = solve(&sc).expect("solve runs");
    let rep = assert_verified(&v, &r);
    (v, r, rep)
}

fn recheck(v: &Value, r: &SolveResult) -> Report {
    check::check(v, &r.states, &r.inputs, r.dt)
}

fn fails_with(rep: &Report, words: &str) {
    match rep.verdict(Tol::default()) {
        Verdict::Failed(w) => assert!(
            w.iter().any(|m| m.contains(words)),
            "expected a failure about {words:?}, got {w:?}"
        ),
        other => panic!("expected a failure about {words:?}, got {other}"),
    }
}

#[test]
fn tampered_dynamics_start_goal_and_nan_fail() {
    let (v, r, _) = solved("fig6_upstream_slalom");
    let mut t = r.clone();
    t.inputs[40][0] += 50.0;
    fails_with(&recheck(&v, &t), "forward_euler defect");
    let mut t = r.clone();
    t.states[0][1] += 1e-3;
    fails_with(&recheck(&v, &t), "off the start");
    let mut t = r.clone();
    let n = t.states.len() - 1;
    // shift the whole last knot: the last step's defect and the goal both fail
    t.states[n][0] += 0.01;
    let rep = recheck(&v, &t);
    fails_with(&rep, "goal component 0");
    // NaN anywhere fails, even where max() would skip it
    for (k, i) in [(0usize, 3usize), (75, 2), (n, 5)] {
        let mut t = r.clone();
        t.states[k][i] = f64::NAN;
        fails_with(&recheck(&v, &t), "non-finite");
    }
    let mut t = r.clone();
    t.inputs[10][1] = f64::NAN;
    let rep = recheck(&v, &t);
    fails_with(&rep, "non-finite");
    assert!(rep.max_defect.is_infinite(), "{}", rep.max_defect);
    // wrong lengths
    let mut t = r.clone();
    t.inputs.pop();
    fails_with(&recheck(&v, &t), "states and");
    // a different dt
    let mut t = r.clone();
    t.dt *= 1.01;
    fails_with(&recheck(&v, &t), "dt");
}

#[test]
fn tampered_scenarios_fail() {
    // bounds: a thrust-angle or thrust limit below what the plan uses
    let (v, r, _) = solved("fig6_upstream_slalom");
    let dmax = r.inputs.iter().map(|u| u[1].abs()).fold(0.0, f64::max);
    let fmax = r.inputs.iter().map(|u| u[0].abs()).fold(0.0, f64::max);
    let mut w = v.clone();
    w["limits"]["thrust_angle"] = json!(dmax * 0.99);
    fails_with(&recheck(&w, &r), "thrust angle bound");
    let mut w = v.clone();
    w["limits"]["thrust"] = json!(fmax * 0.99);
    fails_with(&recheck(&w, &r), "thrust bound");
    // the current: a different field breaks the dynamics
    let mut w = v.clone();
    w["current"]["vy"] = json!(-1.01);
    fails_with(&recheck(&w, &r), "defect");
    // an obstacle moved onto knot 60
    let mut w = v.clone();
    w["obstacles"][0]["center"] = json!([r.states[60][0], r.states[60][1]]);
    fails_with(&recheck(&w, &r), "obstacles[0] at knot");
    // an unknown current kind is unsupported, never a pass
    let mut w = v.clone();
    w["current"] = json!({"kind": "hurricane"});
    assert!(matches!(
        recheck(&w, &r).verdict(Tol::default()),
        Verdict::Unsupported(_)
    ));
}

#[test]
fn tampered_hull_and_moving_obstacle_fail() {
    // a larger rectangle hull does not fit the slip the plan docks in
    let (v, r, rep) = solved("fig7_slip_docking_hull");
    let mut w = v.clone();
    w["hull"]["half_extents"] = json!([2.5 + 1.0, 8.0]);
    fails_with(&recheck(&w, &r), "obstacles[");
    // the default rectangle is 2 half_length by width: the same as [2.5, 8]
    let mut w = v.clone();
    w["hull"]["half_extents"] = json!([2.5, 8.0]);
    let same = recheck(&w, &r);
    assert_eq!(same.min_distance(), rep.min_distance());
    // a moving obstacle whose velocity brings it onto the boat at knot 80
    let (v, r, _) = solved("moving_crossing");
    let t = 80.0 * r.dt;
    let c = [-60.0, 0.0];
    let mut w = v.clone();
    w["obstacles"][0]["velocity"] =
        json!([(r.states[80][0] - c[0]) / t, (r.states[80][1] - c[1]) / t]);
    fails_with(&recheck(&w, &r), "obstacles[0]");
    // the same obstacle on a path that meets the boat at knot 80 and holds there
    let mut w = v.clone();
    w["obstacles"][0]
        .as_object_mut()
        .expect("object")
        .remove("velocity");
    w["obstacles"][0]["path"] = json!([[0.0, -60.0, 0.0], [t, r.states[80][0], r.states[80][1]]]);
    let rep = recheck(&w, &r);
    fails_with(&rep, "obstacles[0]");
    assert!(rep.min_knot.is_some_and(|c| c.knot >= 80), "{rep:?}");
}

#[test]
fn tampered_cost_weights_disagree_with_the_claim() {
    let (v, r, rep) = solved("distance_obstacles");
    assert!(rep.cost > 0.0);
    let mut w = v.clone();
    w["costs"]["distance"] = json!(1.1);
    let other = recheck(&w, &r);
    assert!((other.cost - 1.1 * rep.cost).abs() < 1e-9 * rep.cost);
    assert!(other
        .compare_claims(r.max_defect, r.min_clearance, r.cost)
        .is_err());
    // fuel on a fuel-weighted scenario
    let (v, r, rep) = solved("fig7_slip_docking_hull");
    let fuel: f64 = r.inputs.iter().map(|u| r.dt * u[0].abs()).sum();
    assert!((rep.cost - 1e-4 * fuel).abs() < 1e-9 * rep.cost);
    let mut w = v.clone();
    w["costs"]["distance"] = json!(0.5);
    assert!(recheck(&w, &r)
        .compare_claims(r.max_defect, r.min_clearance, r.cost)
        .is_err());
}
