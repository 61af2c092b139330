//! Glue between the planner's types and the independent checker
//! (`tests/check`): the checker itself sees only the scenario's JSON and the
//! result's states, inputs and dt. Every test that includes this module
//! includes `check` too (`#[path = "check/mod.rs"] mod check;`).

#![allow(dead_code)]

use boatsqp::sqp::{Scenario, SolveResult};
use serde_json::Value;

use crate::check::{self, Report, Tol};

/// A shipped scenario: the planner's copy and the file's JSON for the checker.
pub fn load(name: &str) -> (Scenario, Value) {
    let text = check::scenario_text(name);
    let sc = Scenario::from_json(&text).expect("scenario loads");
    (sc, check::json(&text))
}

/// `sc` with an outboard's rate limits (4000 N/s of thrust, 0.5 rad/s of
/// thrust angle), the actuators at rest at the start.
pub fn with_outboard_rates(sc: &mut Scenario) {
    sc.limits.thrust_rate = Some(4000.0);
    sc.limits.thrust_angle_rate = Some(0.5);
    sc.start_inputs = Some([0.0, 0.0]);
}

/// The JSON of a scenario built or changed in code (its serde form, the file format).
pub fn json_of(sc: &Scenario) -> Value {
    check::json(&sc.to_json())
}

/// Recompute everything about `r` against the scenario `v`.
pub fn report(v: &Value, r: &SolveResult) -> Report {
    check::check(v, &r.states, &r.inputs, r.dt)
}

/// The planner's claimed max_defect, min_clearance and cost agree with the recomputed ones.
pub fn assert_claims(rep: &Report, r: &SolveResult) {
    if let Err(e) = rep.compare_claims(r.max_defect, r.min_clearance, r.cost) {
        panic!("{}: the result's own figures are wrong: {e}", rep.name);
    }
}

/// `r` claims success, the checker verifies it, and the claimed figures agree.
pub fn assert_verified(v: &Value, r: &SolveResult) -> Report {
    let rep = report(v, r);
    assert!(r.success, "{}: {:?} {}", rep.name, r.status, r.message);
    let verdict = rep.verdict(Tol::default());
    assert!(verdict.ok(), "{}: {verdict}\n{}", rep.name, rep.summary());
    assert_claims(&rep, r);
    rep
}

/// `r` converged, the checker verifies it against `v`, and its claimed
/// figures agree: the plain "this solves" of a test.
pub fn assert_converged(v: &Value, r: &SolveResult) -> Report {
    assert_eq!(
        r.status,
        boatsqp::sqp::SolveStatus::Converged,
        "{}: {}",
        r.name,
        r.message
    );
    assert_verified(v, r)
}
