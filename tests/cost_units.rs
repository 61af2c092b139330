//! The plan does not depend on the units the cost weights are stated in
//! (`crates/boat-sqp/src/scp/units.rs`): the same scenario with every
//! weight multiplied by a large or a small factor converges to the same
//! plan, at that factor times the cost, verified by the independent
//! checker; and the messages state costs in the user's units.

#[path = "check/mod.rs"]
mod check;

use boatsqp::sqp::{solve, Scenario, SolveResult, SolveStatus};
use serde_json::Value;

/// Shipped scenario `name` with every cost weight multiplied by `factor`:
/// the checker's JSON and the planner's scenario.
fn scaled(name: &str, factor: f64) -> (Value, Scenario) {
    let mut v = check::json(&check::scenario_text(name));
    for w in v["costs"].as_object_mut().expect("costed").values_mut() {
        *w = Value::from(w.as_f64().expect("a weight") * factor);
    }
    let sc = Scenario::from_json(&v.to_string()).expect("loads");
    (v, sc)
}

/// Solve `name` at `factor`, assert convergence and the checker's verdict,
/// and return the result with the checker's cost.
fn converged(name: &str, factor: f64) -> (SolveResult, f64) {
    let (v, sc) = scaled(name, factor);
    let r = solve(&sc).expect("solve runs");
    assert_eq!(
        r.status,
        SolveStatus::Converged,
        "{name} x{factor}: {}",
        r.message
    );
    let rep = check::assert_verified(&v, &r.states, &r.inputs, r.dt);
    (r, rep.cost)
}

#[test]
fn every_weight_a_hundred_times_larger_gives_the_same_plan() {
    // before the weights were brought into the planner's units, this ended
    // "infeasible" after 27 iterations and then at a plan 82 % costlier
    let (_, base) = converged("harbor_polygons", 1.0);
    let (big, cost) = converged("harbor_polygons", 100.0);
    assert!(
        (cost / 100.0 - base).abs() <= 1e-3 * base,
        "x100: {cost} against 100 x {base}"
    );
    assert!(
        (big.cost - cost).abs() <= 1e-6 * cost,
        "claimed {}",
        big.cost
    );
}

#[test]
fn weights_a_thousand_times_smaller_are_not_stopped_early() {
    // before: settled at 0.1588, 13 % above the plan of the shipped weights
    let (_, base) = converged("estuary", 1.0);
    let (_, cost) = converged("estuary", 1e-3);
    assert!(
        cost * 1e3 <= base * 1.001,
        "x1e-3: {cost} against {base} / 1000"
    );
}

#[test]
fn weights_a_power_of_two_apart_give_the_same_plan_bit_for_bit() {
    // both far above the band: the planner solves the same weights
    let (a, _) = converged("harbor_polygons", 1024.0);
    let (b, _) = converged("harbor_polygons", 4096.0);
    assert_eq!(a.states, b.states);
    assert_eq!(a.inputs, b.inputs);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(b.cost.to_bits(), (4.0 * a.cost).to_bits());
    // and the race's messages state the user's costs: "the best 7.2e4"
    let best = best_in_message(&b.message).expect("a dropped start's note");
    assert!(
        (0.5 * b.cost..=2.0 * b.cost).contains(&best),
        "the message's best {best} against the plan's {}: {}",
        b.cost,
        b.message
    );
}

#[test]
fn the_horizon_search_reports_its_own_cost_in_seconds() {
    // a fixed horizon too short (fig4_uniform at dt 0.08 s) with a
    // distance cost: the search for the horizon that solves has its own
    // time cost, the same whatever the scenario's weights
    let searched = |weight: f64| {
        let mut v = check::json(&check::scenario_text("fig4_uniform"));
        v["horizon"]["dt"] = Value::from(0.08);
        v["costs"] = serde_json::json!({"distance": weight});
        let r = solve(&Scenario::from_json(&v.to_string()).expect("loads")).expect("runs");
        let costs: Vec<u64> = r
            .history
            .iter()
            .filter(|h| h.subproblem_status.ends_with("(horizon search)"))
            .map(|h| h.cost.to_bits())
            .collect();
        assert!(!costs.is_empty(), "no horizon search: {}", r.message);
        costs
    };
    // before, the records came back multiplied by the unit (8192 at 1e4)
    assert_eq!(searched(1.0), searched(1e4));
}

/// The first "the best X" or "the finished plan X" in a message.
fn best_in_message(m: &str) -> Option<f64> {
    let at = ["the best ", "the finished plan "]
        .iter()
        .filter_map(|k| m.find(k).map(|i| i + k.len()))
        .min()?;
    let num: String = m[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    num.parse().ok()
}
