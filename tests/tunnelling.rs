//! A thin wall and a coarse dt: a knot-only clearance check lets the hull jump
//! the wall between two knots; the planner's between-knot check must not.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::sqp::{solve, Scenario};
use common::{assert_verified, json_of, report};

fn wall_scenario(check_between_knots: bool, guess: &str) -> Scenario {
    let text = format!(
        r#"{{"name": "thin_wall",
            "start": [0, -20, 0, 0, 0, 0], "goal": [0, 20, 0, 0, 0, 0],
            "goal_tolerance": [0, 0, 0.1, 0.3, 0.3, 0.1],
            "horizon": {{"steps": 40, "dt": 2.0}},
            "obstacles": [
              {{"shape": "rectangle", "center": [-5, 0], "half_extents": [25, 0.1], "angle": 0}}
            ],
            "solver": {{"check_between_knots": {check_between_knots}, "initial_guess": "{guess}", "time_limit": 600}}}}"#
    );
    Scenario::from_json(&text).expect("valid")
}

#[test]
fn between_knot_check_prevents_tunnelling() {
    let sc = wall_scenario(true, "auto");
    let r = solve(&sc).expect("solve runs");
    let c = assert_verified(&json_of(&sc), &r);
    // the verdict requires it (check_between_knots is on); said again here
    let between = c.min_between.expect("an obstacle").margin;
    assert!(between >= -1e-3, "passes through the wall: {between}");
}

#[test]
fn knot_only_check_would_tunnel() {
    // the same problem without the sweep, from the paper's straight line
    // through the wall: its plan jumps the wall between two knots, which is
    // why the sweep exists (if this ever stops tunnelling, the test above
    // no longer proves anything and needs a thinner wall)
    let sc = wall_scenario(false, "straight_line");
    let r = solve(&sc).expect("solve runs");
    let c = report(&json_of(&sc), &r);
    let knots = c.min_knot.expect("an obstacle").margin;
    let between = c.min_between.expect("an obstacle").margin;
    assert!(knots >= -1e-6, "knots clear");
    assert!(between < 0.0, "expected tunnelling, got {between}");
    // with the sweep off, the verdict does not hold the planner to it
    assert!(!c.between_required);
}

#[test]
fn sweep_never_reports_a_tunnelling_success() {
    // from the straight line through the wall with the sweep on, the SCP is
    // stuck at the wall (a local method cannot hop it); it must say so
    // rather than return the jump as a solution
    let sc = wall_scenario(true, "straight_line");
    let r = solve(&sc).expect("solve runs");
    if r.success {
        assert_verified(&json_of(&sc), &r);
    } else {
        assert!(
            r.diagnosis
                .iter()
                .any(|v| v.kind == boatsqp::sqp::ViolationKind::Obstacle),
            "{:?}",
            r.diagnosis
        );
    }
}

/// An obstacle whose path turns between two knots: at the knots (t = 4 and
/// 6 s) it is 1.5 m off the resting hull, but at t = 5 s its corner is 0.5
/// m into it. The sweep cut the corner and the plan (staying put) was a
/// success with a swept clearance of 1 m; the sweep now follows the path
/// piece by piece, and the plan returned verifies between knots.
#[test]
fn a_path_that_turns_between_knots_is_swept_along_its_corner() {
    let text = r#"{"name": "corner", "start": [0, 0, 0, 0, 0, 0],
        "goal": [0, 0, null, null, null, null], "goal_tolerance": [1, 1, 0, 0, 0, 0],
        "horizon": {"steps": 10, "dt": 2.0},
        "obstacles": [{"shape": "circle", "center": [10, 0], "radius": 0.5,
                       "path": [[0, 10, 0], [5, 2.5, 0], [10, 10, 0]]}],
        "solver": {"time_limit": 600}}"#;
    let sc = Scenario::from_json(text).expect("valid");
    let r = solve(&sc).expect("solve runs");
    let c = assert_verified(&json_of(&sc), &r);
    let between = c.min_between.expect("an obstacle");
    assert!(between.margin >= -1e-3, "{between:?}");
    let swept = r.min_swept_clearance.expect("checked between knots");
    assert!(
        (swept - between.distance).abs() < 2e-2,
        "the planner's swept clearance {swept} against the checker's {}",
        between.distance
    );
}
