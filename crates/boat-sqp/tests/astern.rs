//! The astern start (issue 13): a goal behind the bow is reached stern
//! first, without the turn that can cost more than the trip.

use boat_sqp::guess::{astern_until, goal_behind};
use boat_sqp::{solve, InitialGuess, Scenario};

fn scenario(name: &str) -> Scenario {
    let path = format!("{}/../../scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(path).expect("scenario loads")
}

#[test]
fn behind_the_bow_is_told_from_ahead() {
    // distance_obstacles starts heading north-east with the goal south-west
    let sc = scenario("distance_obstacles");
    assert!(goal_behind(&sc.resolve().expect("resolves")));
    // the same trip with the bow toward the goal
    let mut ahead = sc.clone();
    ahead.start[2] = -2.356;
    assert!(!goal_behind(&ahead.resolve().expect("resolves")));
}

#[test]
fn the_astern_guess_keeps_the_bow_away_from_the_motion() {
    let p = scenario("distance_obstacles").resolve().expect("resolves");
    let g = astern_until(&p, &|| false);
    assert_eq!(g.states.len(), p.steps() + 1);
    assert_eq!(g.inputs.len(), p.steps());
    let mut moving = 0;
    for x in &g.states[1..p.steps()] {
        let speed = x[3].hypot(x[4]);
        if speed > 0.2 {
            moving += 1;
            // the bow points along (sin theta, cos theta) (heading from +y toward +x)
            let along = x[2].sin() * x[3] + x[2].cos() * x[4];
            assert!(along < 0.0, "bow toward the motion at {x:?}");
        }
    }
    assert!(moving > p.steps() / 2, "the guess hardly moves");
    // astern means reverse thrust on the way
    assert!(g.inputs.iter().any(|u| u[0] < 0.0));
}

#[test]
fn from_the_astern_start_distance_obstacles_sails_stern_first_and_cheaply() {
    let mut sc = scenario("distance_obstacles");
    sc.solver.initial_guess = InitialGuess::Astern;
    let r = solve(&sc).expect("solve runs");
    assert!(r.success, "{}", r.message);
    // turning around first costs 67 and more; acados found 39.97 astern
    assert!(r.cost <= 39.97, "cost {}", r.cost);
    let astern = r.inputs.iter().filter(|u| u[0] < 0.0).count();
    assert!(
        astern > r.inputs.len() / 2,
        "{astern} of {} steps astern",
        r.inputs.len()
    );
}

#[test]
fn reverse_thrust_is_checked_and_named() {
    let text = std::fs::read_to_string(format!(
        "{}/../../scenarios/distance_obstacles.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("reads");
    let with = |limits: &str| text.replace(r#""limits": {"thrust": 10000.0,"#, limits);
    let bad = with(r#""limits": {"reverse_thrust": 12000, "thrust": 10000.0,"#);
    let e = Scenario::from_json(&bad).expect_err("astern above ahead");
    let msg = e.to_string();
    assert!(
        msg.contains("limits.reverse_thrust") && msg.contains("12000"),
        "{msg}"
    );
    let bad = with(r#""limits": {"reverse_thrust": -1, "thrust": 10000.0,"#);
    let e = Scenario::from_json(&bad).expect_err("negative");
    assert!(e.to_string().contains("limits.reverse_thrust"), "{e}");
    let ok = with(r#""limits": {"reverse_thrust": 5000, "thrust": 10000.0,"#);
    let sc = Scenario::from_json(&ok).expect("valid");
    assert_eq!(sc.limits.reverse_thrust, Some(5000.0));
    assert!((sc.limits.astern() - 5000.0).abs() < 1e-12);
}
