//! Free final time (issue 14): the solver chooses one `dt` within
//! `horizon.free_time`, and the independent checker (`tests/check`) judges
//! every result at the returned `dt` (forward-Euler defect with `t_k = k dt`
//! for the moving obstacles, clearance, goal, limits, `dt` within its
//! bounds). Minimality is checked the way a user without free time would:
//! a sweep of fixed durations shorter than the planner's.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::sqp::{solve, FreeTime, PlanError, Scenario, SolveResult, SolveStatus};
use common::{assert_converged, assert_verified, json_of, load};
use rayon::prelude::*;

/// `name` with `free_time` {0.2 dt, 2 dt} and `costs.time` = 1 added (the
/// issue's acceptance variant).
fn timed_variant(name: &str) -> Scenario {
    let (mut sc, _) = load(name);
    let dt = sc.horizon.dt;
    sc.horizon.free_time = Some(FreeTime {
        min_dt: 0.2 * dt,
        max_dt: 2.0 * dt,
    });
    sc.costs.time = 1.0;
    sc.solver.time_limit = 600.0;
    sc
}

/// A shipped free-time scenario (`check::FREE_TIME`), with room to solve.
fn free_time_scenario(name: &str) -> Scenario {
    assert!(
        check::FREE_TIME.contains(&name),
        "{name} is not a free-time scenario"
    );
    let (mut sc, _) = load(name);
    sc.solver.time_limit = 600.0;
    sc
}

/// Solve `sc`, expect a verified solution with `dt` within its bounds.
fn solves_free(sc: &Scenario) -> SolveResult {
    let r = solve(sc).expect("solve runs");
    assert_converged(&json_of(sc), &r);
    let ft = sc.horizon.free_time.as_ref().expect("free time");
    assert!(
        r.dt >= ft.min_dt && r.dt <= ft.max_dt,
        "{}: dt {} outside [{}, {}]",
        sc.name,
        r.dt,
        ft.min_dt,
        ft.max_dt
    );
    let n = r.inputs.len();
    assert_eq!(r.times.len(), n + 1);
    assert!((r.times[n] - n as f64 * r.dt).abs() <= 1e-9 * r.times[n]);
    r
}

macro_rules! timed_variant_solves {
    ($($name:ident),* $(,)?) => {
        /// The scenarios this module tests.
        const LISTED: &[&str] = &[$(stringify!($name)),*];
        $(
            #[test]
            fn $name() {
                let sc = timed_variant(stringify!($name));
                solves_free(&sc);
            }
        )*
    };
}

mod every_feasible_shipped_scenario_with_a_time_cost {
    use super::*;
    timed_variant_solves!(
        distance_obstacles,
        fig4_uniform,
        fig4_vortex,
        fig4_whirlpool,
        fig6_upstream_slalom,
        fig7_slip_docking,
        fig7_slip_docking_hull,
        harbor_polygons,
        moving_crossing,
        reference_default,
    );

    #[test]
    fn the_list_is_every_feasible_fixed_time_scenario() {
        assert_eq!(LISTED, &check::FEASIBLE[..]);
    }
}

/// The fixed-time problem at step `dt`: free time and the time cost removed.
fn fixed_at(sc: &Scenario, dt: f64) -> Scenario {
    let mut f = sc.clone();
    f.horizon.free_time = None;
    f.costs.time = 0.0;
    f.horizon.dt = dt;
    f
}

/// The duration sweep of the issue: fixed durations `fractions` of the
/// planner's total time `t_star`, all shorter than it by more than 1 %; none
/// may be feasible.
fn no_shorter_duration_is_feasible(sc: &Scenario, t_star: f64) {
    let n = sc.horizon.steps as f64;
    let fractions = [0.7, 0.8, 0.9, 0.95, 0.97, 0.985];
    let found: Vec<(f64, SolveStatus, bool)> = fractions
        .par_iter()
        .map(|f| {
            let fixed = fixed_at(sc, f * t_star / n);
            let r = solve(&fixed).expect("solve runs");
            (f * t_star, r.status, r.success)
        })
        .collect();
    for (t, status, success) in &found {
        assert!(
            !success,
            "{}: a fixed duration of {t:.3} s (< 0.99 x {t_star:.3} s) is feasible ({status:?}): \
             the free-time plan is not minimal; sweep {found:?}",
            sc.name
        );
    }
}

#[test]
fn minimum_time_docking_is_minimal() {
    let sc = free_time_scenario("mintime_docking");
    let r = solves_free(&sc);
    let t_star = r.dt * r.inputs.len() as f64;
    // the cost is the total time alone
    assert!(
        (r.cost - t_star).abs() <= 1e-9 * t_star,
        "{} vs {t_star}",
        r.cost
    );
    no_shorter_duration_is_feasible(&sc, t_star);
}

#[test]
fn minimum_time_reference_default_is_minimal() {
    let mut sc = timed_variant("reference_default");
    sc.name = "reference_default_mintime".into();
    let r = solves_free(&sc);
    let t_star = r.dt * r.inputs.len() as f64;
    no_shorter_duration_is_feasible(&sc, t_star);
}

#[test]
fn minimum_time_slalom_solves() {
    let sc = free_time_scenario("mintime_slalom");
    solves_free(&sc);
}

#[test]
fn too_short_a_horizon_is_solved_with_free_time() {
    // fig4_uniform at a third of its duration cannot be sailed ...
    let (base, _) = load("fig4_uniform");
    let short = base.horizon.dt / 3.0;
    let mut fixed = fixed_at(&base, short);
    fixed.solver.time_limit = 600.0;
    let r = solve(&fixed).expect("solve runs");
    assert!(
        !r.success,
        "the short horizon was meant to be infeasible: {}",
        r.message
    );
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    // ... and with free time from that same starting dt, and no cost at all,
    // the solver lengthens it to one that can
    let mut free = fixed.clone();
    free.horizon.free_time = Some(FreeTime {
        min_dt: short,
        max_dt: 2.0 * base.horizon.dt,
    });
    let r = solves_free(&free);
    assert!(r.dt > short, "dt {} not lengthened from {short}", r.dt);
}

#[test]
fn a_warm_start_keeps_its_duration() {
    let sc = free_time_scenario("mintime_docking");
    let first = solves_free(&sc);
    let guess = boatsqp::sqp::Guess {
        states: first.states.iter().map(|s| (*s).into()).collect(),
        inputs: first.inputs.iter().map(|u| (*u).into()).collect(),
        dt: Some(first.dt),
    };
    let again = boatsqp::sqp::solve_with_guess(&sc, Some(guess)).expect("solve runs");
    assert_eq!(again.status, SolveStatus::Converged, "{}", again.message);
    assert_verified(&json_of(&sc), &again);
    assert!(
        again.cost <= first.cost * (1.0 + 1e-3),
        "warm start {} vs {}",
        again.cost,
        first.cost
    );
    assert!(
        again.iterations < first.iterations,
        "{} vs {}",
        again.iterations,
        first.iterations
    );
}

/// Bad free-time input names the field and the value.
#[test]
fn bad_free_time_bounds_are_named() {
    let (base, _) = load("fig4_uniform");
    let with = |min_dt: f64, max_dt: f64, dt: f64| {
        let mut sc = base.clone();
        sc.horizon.dt = dt;
        sc.horizon.free_time = Some(FreeTime { min_dt, max_dt });
        sc.validate()
    };
    let named = |r: Result<(), PlanError>, field: &str, value: &str| {
        let e = r.expect_err("rejected").to_string();
        assert!(e.contains(field) && e.contains(value), "{e}");
    };
    named(with(0.0, 1.0, 0.5), "horizon.free_time.min_dt", "0");
    named(with(-1.0, 1.0, 0.5), "horizon.free_time.min_dt", "-1");
    named(with(0.5, 0.25, 0.5), "horizon.free_time.max_dt", "0.25");
    named(with(0.1, f64::NAN, 0.5), "horizon.free_time.max_dt", "NaN");
    named(with(0.1, 1.0, 2.0), "horizon.dt", "2");
    named(
        with(0.1, 1e9, 0.5),
        "horizon.free_time.max_dt",
        "1000000000",
    );
    // a time cost without free time
    let mut sc = base.clone();
    sc.costs.time = 1.0;
    named(sc.validate(), "costs.time", "1");
}
