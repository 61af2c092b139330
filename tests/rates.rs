//! Actuator rate limits and the smoothness cost (issue 18): plans whose
//! consecutive inputs change no faster than `limits.thrust_rate` and
//! `limits.thrust_angle_rate` allow (from `start_inputs` at the first
//! step), judged by the independent checker (`tests/check`, which reads
//! the rates and the smoothness cost from the scenario's JSON itself).

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::dynamics::Control;
use boatsqp::sqp::rates::{excess, project, squared_changes};
use boatsqp::sqp::{solve, Scenario, SolveStatus, ViolationKind};
use common::{assert_converged, assert_verified, json_of, load, report, with_outboard_rates};
use proptest::prelude::*;

/// An outboard's rates: thrust 4000 N/s, steering 0.5 rad/s (the issue's).
/// `name` with the outboard's rates, the actuators at rest at the start.
fn with_rates(name: &str) -> Scenario {
    let (mut sc, _) = load(name);
    with_outboard_rates(&mut sc);
    sc.solver.time_limit = 600.0;
    sc
}

/// Solve `name` with rates: a verified plan, rates included, recomputed
/// by the checker.
fn solves_with_rates(name: &str) {
    let sc = with_rates(name);
    let r = solve(&sc).expect("solve runs");
    let rep = report(&json_of(&sc), &r);
    assert!(
        rep.rate_excess <= 1e-9,
        "{name}: rate exceeded by {}",
        rep.rate_excess
    );
    assert_converged(&json_of(&sc), &r);
}

/// fig4_whirlpool with the outboard's rates: every start of the first
/// round ends at a local minimum of the violation (goal vx missed by
/// 0.037 m/s), and the starts run again with a wider trust region find a
/// plan (IPOPT, from the rate-free plan, finds one too). Before the wider
/// round the verdict was infeasible.
#[test]
fn a_wider_trust_region_finds_what_the_first_round_missed() {
    let sc = with_rates("fig4_whirlpool");
    let r = solve(&sc).expect("solve runs");
    assert_converged(&json_of(&sc), &r);
    assert!(
        r.message.contains("trust weight at 1/100 of the setting's after each of the first 3 starts ended infeasible"),
        "{}",
        r.message
    );
    // with too few iterations for the wider round, the first round's
    // verdict stands, says so, and still returns a plan the boat can sail
    let mut short = sc.clone();
    short.solver.max_iterations = 250;
    let r = solve(&short).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(
        r.message.contains("were cut short by the limits"),
        "{}",
        r.message
    );
    let rep = report(&json_of(&short), &r);
    assert!(rep.rate_excess <= 1e-9, "{}", rep.rate_excess);
    assert!(rep.max_defect <= 1e-6, "{}", rep.max_defect);
}

macro_rules! rate_variant_solves {
    ($($name:ident),* $(,)?) => {
        /// The scenarios this module tests.
        const LISTED: &[&str] = &[$(stringify!($name)),*];
        $(
            #[test]
            fn $name() {
                solves_with_rates(stringify!($name));
            }
        )*
    };
}

rate_variant_solves!(
    reference_default,
    fig4_uniform,
    fig4_vortex,
    fig4_whirlpool,
    fig6_upstream_slalom,
    fig7_slip_docking,
    fig7_slip_docking_hull,
    moving_crossing,
    distance_obstacles,
    harbor_polygons,
    mintime_docking,
    mintime_slalom,
    estuary,
);

/// Every feasible shipped scenario (fixed and free time, tidal) is in the list.
#[test]
fn every_feasible_scenario_is_listed() {
    let all = check::FEASIBLE.iter().chain(check::FREE_TIME.iter());
    for name in all.chain(check::TIDAL.iter()) {
        assert!(LISTED.contains(name), "{name} is not tested with rates");
    }
}

/// The shipped scenarios with rate limits solve and verify (rates and, for
/// harbor_polygons_rates, the smoothness cost included).
#[test]
fn shipped_rate_scenarios_solve() {
    for name in check::RATES {
        let (sc, v) = load(name);
        assert!(sc.limits.has_rates(), "{name} has no rate limits");
        let r = solve(&sc).expect("solve runs");
        let rep = assert_converged(&v, &r);
        assert!(rep.rate_excess <= 1e-9, "{name}: {}", rep.rate_excess);
    }
}

/// A rate the goal cannot be reached under (steering at 1e-4 rad/s from
/// rest: the boat cannot turn toward the goal) gives an infeasible verdict
/// that names the thrust-angle rate, with the rate a plan needs.
#[test]
fn a_binding_rate_is_named() {
    let (mut sc, _) = load("fig4_uniform");
    sc.limits.thrust_angle_rate = Some(1e-4);
    sc.start_inputs = Some([0.0, 0.0]);
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    let v = r
        .diagnosis
        .iter()
        .find(|v| v.kind == ViolationKind::Rate)
        .unwrap_or_else(|| panic!("no rate named: {:?}", r.diagnosis));
    assert_eq!(v.index, 1);
    assert!(
        v.message.contains("limits.thrust_angle_rate"),
        "{}",
        v.message
    );
    assert!(v.size > 1e-4, "{}", v.message);
    assert!(
        !r.diagnosis
            .iter()
            .any(|v| v.kind == ViolationKind::Dynamics),
        "{:?}",
        r.diagnosis
    );
    let rep = report(&json_of(&sc), &r);
    assert!(rep.rate_excess <= 1e-9, "{}", rep.rate_excess);
}

/// The smoothness cost makes the inputs change less, and the cost the
/// planner reports (smoothness included) is the checker's.
#[test]
fn smoothness_smooths() {
    let (plain, _) = load("fig7_slip_docking");
    let mut smooth = plain.clone();
    smooth.costs.smoothness = 10.0;
    smooth.solver.time_limit = 600.0;
    let r0 = solve(&plain).expect("solve runs");
    let r1 = solve(&smooth).expect("solve runs");
    assert_verified(&json_of(&plain), &r0);
    let rep = assert_verified(&json_of(&smooth), &r1);
    assert!(r1.cost > 0.0 && (rep.cost - r1.cost).abs() <= 1e-9 * r1.cost.max(1.0));
    let changes = |u: &[[f64; 2]]| {
        let us: Vec<Control> = u.iter().map(|v| Control::from(*v)).collect();
        squared_changes(&smooth, &us)
    };
    let (c0, c1) = (changes(&r0.inputs), changes(&r1.inputs));
    assert!(c1 < 0.5 * c0, "smoothness did not smooth: {c0} -> {c1}");
}

/// Rates and smoothness together with free final time: the rate bound
/// moves with the chosen dt, and the checker judges it at that dt.
#[test]
fn rates_with_free_time_and_smoothness() {
    let mut sc = with_rates("mintime_docking");
    sc.costs.smoothness = 1.0;
    let r = solve(&sc).expect("solve runs");
    let rep = assert_converged(&json_of(&sc), &r);
    assert!(rep.rate_excess <= 1e-9);
}

/// A warm start that swings its inputs at every step is brought within
/// the rates before the first step, and the plan keeps them.
#[test]
fn a_wild_guess_is_made_to_keep_the_rates() {
    let sc = with_rates("reference_default");
    let p = sc.resolve().expect("resolves");
    let mut g = boatsqp::sqp::guess::straight_line(&p);
    for (k, u) in g.inputs.iter_mut().enumerate() {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        *u = Control::new(s * 9000.0, s * 1.0);
    }
    let r = boatsqp::sqp::solve_with_guess(&sc, Some(g)).expect("solve runs");
    assert_converged(&json_of(&sc), &r);
}

/// A change to a scenario.
type Change = Box<dyn Fn(&mut Scenario)>;

/// Each bad rate field is refused with its name and value.
#[test]
fn bad_rates_are_named() {
    let (base, _) = load("reference_default");
    let cases: Vec<(Change, &str, &str)> = vec![
        (
            Box::new(|s| s.limits.thrust_rate = Some(-1.0)),
            "limits.thrust_rate",
            "-1",
        ),
        (
            Box::new(|s| s.limits.thrust_angle_rate = Some(0.0)),
            "limits.thrust_angle_rate",
            "0",
        ),
        (
            Box::new(|s| s.limits.thrust_angle_rate = Some(f64::NAN)),
            "limits.thrust_angle_rate",
            "NaN",
        ),
        (
            Box::new(|s| s.start_inputs = Some([20000.0, 0.0])),
            "start_inputs[0]",
            "20000",
        ),
        (
            Box::new(|s| s.start_inputs = Some([0.0, 2.0])),
            "start_inputs[1]",
            "2",
        ),
        (
            Box::new(|s| s.start_inputs = Some([0.0, f64::INFINITY])),
            "start_inputs[1]",
            "inf",
        ),
        (
            Box::new(|s| s.costs.smoothness = -0.5),
            "costs.smoothness",
            "-0.5",
        ),
    ];
    for (change, field, value) in cases {
        let mut sc = base.clone();
        change(&mut sc);
        let e = sc.validate().expect_err(field).to_string();
        assert!(
            e.contains(field) && e.to_lowercase().contains(&value.to_lowercase()),
            "{field} = {value}: {e}"
        );
    }
    let text = check::scenario_text("reference_default")
        .replace("\"limits\": {", "\"limits\": {\"thrust_rates\": 5, ");
    let e = Scenario::from_json(&text)
        .expect_err("unknown key")
        .to_string();
    assert!(e.contains("thrust_rates"), "{e}");
}

/// A scenario with random rate limits (and a start's actuator state or not).
fn rated(thrust_rate: Option<f64>, angle_rate: Option<f64>, start: Option<[f64; 2]>) -> Scenario {
    let (mut sc, _) = load("reference_default");
    sc.limits.thrust_rate = thrust_rate;
    sc.limits.thrust_angle_rate = angle_rate;
    sc.start_inputs = start;
    sc
}

proptest! {
    /// The projection keeps the rates and the bounds, changes nothing that
    /// keeps them already, and is idempotent.
    #[test]
    fn projection_keeps_rates_and_bounds(
        tr in prop::option::of(1.0f64..50000.0),
        ar in prop::option::of(1e-3f64..5.0),
        start in prop::option::of((-10000.0f64..10000.0, -1.2f64..1.2)),
        dt in 0.01f64..3.0,
        raw in prop::collection::vec((-10000.0f64..10000.0, -1.25f64..1.25), 1..60),
    ) {
        let sc = rated(tr, ar, start.map(|(f, d)| [f, d]));
        let mut us: Vec<Control> = raw.iter().map(|&(f, d)| Control::new(f, d)).collect();
        project(&sc, &mut us, dt);
        let e = excess(&sc, &us, dt);
        prop_assert!(e.size <= 1e-9 * 10000.0, "excess {:?}", e);
        for u in &us {
            prop_assert!(u[0].abs() <= 10000.0 && u[1].abs() <= sc.limits.thrust_angle);
        }
        let once = us.clone();
        project(&sc, &mut us, dt);
        prop_assert_eq!(once, us);
    }
}
