//! Whether the rate limits are what makes a problem infeasible.
//!
//! Owns: [`name_binding_rates`], run on an infeasible verdict of a
//! scenario with rate limits: the same scenario without them is solved
//! within what is left of the budget, and if that plan exists the
//! diagnosis says so, naming each rate the rate-free plan exceeds and the
//! rate it needs. It measures; it does not guess from multipliers.

use std::time::Instant;

use boat_dynamics::Control;

use super::solve_within;
use crate::budget::Budget;
use crate::rates;
use crate::result::{SolveResult, SolveStatus, Violation, ViolationKind};
use crate::scenario::Scenario;

/// Field names and units of the two rate limits.
const RATES: [(&str, &str); 2] = [
    ("limits.thrust_rate", "N/s"),
    ("limits.thrust_angle_rate", "rad/s"),
];

/// On an infeasible verdict `r` of a scenario with rate limits, solve it
/// without them (the rest of the budget, the same settings); if that
/// converges, add to `r`'s diagnosis, for each rate the rate-free plan
/// exceeds, a [`ViolationKind::Rate`] entry with the rate it uses.
pub(super) fn name_binding_rates(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
    r: &mut SolveResult,
) {
    if r.status != SolveStatus::Infeasible || !scenario.limits.has_rates() {
        return;
    }
    let mut free = scenario.clone();
    free.limits.thrust_rate = None;
    free.limits.thrust_angle_rate = None;
    free.start_inputs = None;
    let left = budget.with_iterations(budget.iterations.saturating_sub(r.iterations));
    let Ok(rf) = solve_within(&free, None, started, left) else {
        return;
    };
    r.iterations += rf.iterations;
    if !rf.success {
        return;
    }
    let inputs: Vec<Control> = rf.inputs.iter().map(|u| Control::from(*u)).collect();
    let found = binding(scenario, &inputs, rf.dt);
    if !found.is_empty() {
        r.message = format!(
            "{}; without the rate limits it solves (verified, {} iterations)",
            r.message, rf.iterations
        );
    }
    r.diagnosis.extend(found);
}

/// The rates the plan `inputs` (step length `dt`) exceeds, each with the
/// largest rate it uses and the steps where it exceeds the limit.
fn binding(sc: &Scenario, inputs: &[Control], dt: f64) -> Vec<Violation> {
    let mut out = Vec::new();
    for (m, rate) in sc.limits.rates().iter().enumerate() {
        let Some(rate) = *rate else { continue };
        let mut used: f64 = 0.0;
        let mut knots: Option<[usize; 2]> = None;
        for k in 0..inputs.len() {
            let Some(prev) = rates::before(sc, inputs, k, m) else {
                continue;
            };
            let r = (inputs[k][m] - prev).abs() / dt;
            used = used.max(r);
            if r > rate {
                knots = Some(knots.map_or([k, k], |[a, _]| [a, k]));
            }
        }
        let Some(knots) = knots else { continue };
        let (field, unit) = RATES[m];
        out.push(Violation {
            kind: ViolationKind::Rate,
            index: m,
            knots,
            size: used - rate,
            message: format!(
                "{field} = {rate} {unit} may bind: without the rate limits a plan exists, changing at up to {used:.4} {unit} (steps {}..{})",
                knots[0], knots[1]
            ),
        });
    }
    out
}
