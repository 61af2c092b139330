//! The status a result reports agrees with its plan: a run whose trust
//! region collapses a hair infeasible, and whose plan the restoration
//! after the loop makes feasible, is converged like one that had a
//! feasible point before, not a numerical error with a verified plan.

#[path = "check/mod.rs"]
mod check;

#[path = "../examples/shared/random.rs"]
mod random;

use boatsqp::sqp::{solve, SolveStatus};

#[test]
fn a_collapsed_trust_region_at_a_restorable_plan_is_converged() {
    // seed 7's harbour_0: after session 23's re-aim its run never had a
    // feasible point; it ended numerical_error with success true
    let sc = random::harbour_problems(7, 1).remove(0);
    let r = solve(&sc).expect("solve runs");
    assert!(r.success, "{}", r.message);
    assert_eq!(r.status, SolveStatus::Converged, "{}", r.message);
    let v = check::json(&sc.to_json());
    check::assert_verified(&v, &r.states, &r.inputs, r.dt);
}
