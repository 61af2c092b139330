//! The optimality phase does not circle to the iteration limit: merit
//! steps that lower a violation and filter steps that raise it again can
//! come back to the same points, and the filter then refuses the step that
//! would go round once more (`scp/phases.rs`, `Filter`; docs/benchmarks.md,
//! session 18).

#[path = "check/mod.rs"]
mod check;

#[allow(dead_code)]
#[path = "../examples/shared/random.rs"]
mod random;

use boatsqp::sqp::{solve, InitialGuess, Scenario, SolveStatus};

/// Problems whose optimality phase circled from one start until the
/// iteration limit of 500, ending without a plan: seed 7's traffic_28 of
/// `examples/benchmark.rs` from the astern start (a vessel crosses the
/// route; period five from the 20th iteration, clearance violation 0.19,
/// 0.10, 0.06, 0.19, 0.09 m), and seed 20261212's harbour_20 from the
/// obstacle-aware start.
fn circled() -> Vec<(Scenario, InitialGuess)> {
    let traffic = random::traffic_problems(7, 29).remove(28);
    let harbour = random::harbour_problems(20261212, 21).remove(20);
    assert_eq!(
        (traffic.name.as_str(), harbour.name.as_str()),
        ("traffic_28", "harbour_20")
    );
    vec![
        (traffic, InitialGuess::Astern),
        (harbour, InitialGuess::ObstacleAware),
    ]
}

#[test]
fn the_optimality_phase_leaves_a_circle_and_converges() {
    for (mut sc, start) in circled() {
        sc.solver.time_limit = 600.0;
        sc.solver.initial_guess = start;
        let r = solve(&sc).expect("solve runs");
        assert_eq!(
            r.status,
            SolveStatus::Converged,
            "{}: {}",
            sc.name,
            r.message
        );
        assert!(
            r.iterations < sc.solver.max_iterations,
            "{}: {}",
            sc.name,
            r.message
        );
        check::assert_verified(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    }
}
