//! Problems infeasible by construction return `infeasible` with the right
//! diagnosis, and (issue 17) a plan the boat can sail: the checker verifies
//! its dynamics, limits and clearances, the diagnosis names only what a
//! user can change, and the scenario relaxed by the reported amounts solves.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::sqp::{solve, Scenario, SolveResult, SolveStatus, ViolationKind};
use common::{assert_claims, assert_verified, json_of, load, report};

/// `r` is an infeasible verdict whose plan can be sailed: everything but
/// the goal verifies independently, no diagnosis entry names the dynamics
/// or the limits, and `sc` relaxed by the reported amounts solves.
fn sailable_and_relaxable(sc: &Scenario, r: &SolveResult) {
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    let rep = report(&json_of(sc), r);
    let but_goal = check::Tol {
        goal: f64::INFINITY,
        ..check::Tol::default()
    };
    let verdict = rep.verdict(but_goal);
    assert!(
        verdict.ok(),
        "{}: not sailable: {verdict}\n{}",
        sc.name,
        rep.summary()
    );
    assert_claims(&rep, r);
    assert!(!r.diagnosis.is_empty(), "{}: no diagnosis", sc.name);
    for v in &r.diagnosis {
        assert!(
            matches!(v.kind, ViolationKind::Goal | ViolationKind::Obstacle),
            "{}: the diagnosis names what cannot be relaxed: {v:?}",
            sc.name
        );
    }
    let mut relaxed = r.relaxed_scenario(sc);
    relaxed.solver.time_limit = 600.0;
    assert_ne!(&relaxed, sc, "{}: nothing relaxed", sc.name);
    let again = solve(&relaxed).expect("solve runs");
    assert_eq!(
        again.status,
        SolveStatus::Converged,
        "{}: relaxed: {}",
        sc.name,
        again.message
    );
    assert_verified(&json_of(&relaxed), &again);
}

#[test]
fn infeasible_shipped_scenarios_return_sailable_plans() {
    for name in check::INFEASIBLE {
        let (mut sc, _) = load(name);
        sc.solver.time_limit = 600.0;
        let r = solve(&sc).expect("solve runs");
        sailable_and_relaxable(&sc, &r);
    }
}

fn base() -> Scenario {
    Scenario::from_json(
        r#"{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 40, 0, 0, 0, 0],
            "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1],
            "horizon": {"steps": 60, "dt": 0.5}}"#,
    )
    .expect("valid")
}

#[test]
fn goal_out_of_reach_in_the_horizon() {
    let mut sc = base();
    // 400 m in 30 s needs 13 m/s; the boat's top speed is about 4 m/s
    sc.goal[1] = Some(400.0);
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(!r.success);
    let goal_y = r
        .diagnosis
        .iter()
        .find(|v| v.kind == ViolationKind::Goal && v.index == 1)
        .unwrap_or_else(|| panic!("no goal-y entry in {:?}", r.diagnosis));
    // it falls short by hundreds of metres, not by a rounding error
    assert!(goal_y.size > 100.0, "{goal_y:?}");
    // reported in a time comparable to a solve: a bounded number of iterations
    assert!(r.iterations < 200, "{} iterations", r.iterations);
    sailable_and_relaxable(&sc, &r);
    // the checker agrees the goal is missed, and the result's own figures hold
    let rep = report(&json_of(&sc), &r);
    assert!(
        rep.goal_excess[1].is_some_and(|e| e > 100.0),
        "{}",
        rep.summary()
    );
    assert_claims(&rep, &r);
}

#[test]
fn goal_behind_a_closed_wall() {
    let mut sc = base();
    // a closed box of four walls around the goal (0, 40)
    let wall = |c: [f64; 2], he: [f64; 2]| boatsqp::sqp::scenario::Obstacle {
        shape: boatsqp::sqp::scenario::ObstacleShape::Rectangle,
        center: Some(c),
        radius: None,
        half_extents: Some(he),
        angle: Some(0.0),
        points: None,
        velocity: None,
        path: None,
    };
    sc.obstacles = vec![
        wall([0.0, 30.0], [12.0, 1.0]),
        wall([0.0, 50.0], [12.0, 1.0]),
        wall([-11.0, 40.0], [1.0, 10.0]),
        wall([11.0, 40.0], [1.0, 10.0]),
    ];
    sc.validate().expect("the goal itself is free");
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(
        r.diagnosis
            .iter()
            .any(|v| v.kind == ViolationKind::Goal || v.kind == ViolationKind::Obstacle),
        "{:?}",
        r.diagnosis
    );
    let rep = report(&json_of(&sc), &r);
    assert!(
        !rep.verdict(check::Tol::default()).ok(),
        "the checker verifies a plan into a closed box: {}",
        rep.summary()
    );
    assert_claims(&rep, &r);
}
