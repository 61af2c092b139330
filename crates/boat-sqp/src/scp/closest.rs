//! The closest plan of an infeasible problem: PTR steps on the problem with
//! the goal made cheap, each component priced by the settings' goal weights
//! in its own units, and the clearances priced as the dynamics. From a
//! start that keeps clear of the obstacles the plan then moves toward the
//! goal only as far as the boat can sail without entering one: a slack
//! priced above its multiplier stays at zero (the exact penalty of SCvx,
//! Mao, Szmuk and Acikmese 2018), and a goal slack costs at most
//! [`GOAL_PRICE`] of what a metre inside an obstacle does.
//!
//! Owns: [`closest`], the prices of its subproblems ([`goal_prices`]) and
//! its step count ([`CLOSEST_STEPS`]). It records its steps in the history
//! and counts them as used; the caller restores and judges its plan.

use boat_dynamics::NX;

use super::context::Ctx;
use super::merit::Weights;
use super::qp::QpSolver;
use super::rows::clearance_rows;
use super::step::{take_step, Iterate, Outcome};
use super::trust::TrustRegion;
use crate::budget::Budget;
use crate::result::IterationRecord;

/// Most steps of the closest phase from one start.
pub(super) const CLOSEST_STEPS: usize = 30;
/// The dearest goal slack (scaled), as a fraction of the dynamics penalty:
/// a twentieth of a clearance slack, so that giving up a metre of goal is
/// cheaper than a few centimetres inside an obstacle.
const GOAL_PRICE: f64 = 0.05;
/// Clearance slacks cost the dynamics penalty.
const CLEAR_PRICE: f64 = 1.0;
/// Relative merit change below which two steps in a row end the phase.
const SETTLED: f64 = 1e-6;

/// The goal slack prices of the closest phase: `goal_weights[i]` per unit
/// of component `i`, in the subproblem's scaled variables, the dearest
/// given component at [`GOAL_PRICE`].
pub(super) fn goal_prices(ctx: &Ctx) -> [f64; NX] {
    let (w, sx) = (ctx.set.goal_weights, ctx.sc.sx);
    let goal = &ctx.p.scenario.goal;
    let raw: Vec<f64> = (0..NX).map(|i| w[i] * sx[i]).collect();
    let top = (0..NX)
        .filter(|&i| goal[i].is_some())
        .map(|i| raw[i])
        .fold(0.0, f64::max);
    let mut prices = [0.0; NX];
    if top > 0.0 {
        for i in 0..NX {
            prices[i] = GOAL_PRICE * raw[i] / top;
        }
    }
    prices
}

/// The weighted goal shortfall of `e`: `sum goal_weights[i] * excess[i]`.
pub(super) fn weighted_miss(ctx: &Ctx, e: &crate::verify::Evaluation) -> f64 {
    let w = ctx.set.goal_weights;
    (0..NX)
        .filter(|&i| e.goal_excess[i].is_finite())
        .map(|i| w[i] * e.goal_excess[i])
        .sum()
}

/// The work of one closest phase: the run's solver, budget and history.
pub(super) struct Closest<'r, 'c> {
    pub solver: &'r mut QpSolver,
    pub budget: &'r Budget<'c>,
    pub used: &'r mut usize,
    pub history: &'r mut Vec<IterationRecord>,
}

/// Up to [`CLOSEST_STEPS`] PTR steps from `start` with the closest
/// phase's prices; the iterate of least merit seen (the start if no step
/// is better).
pub(super) fn closest(ctx: &Ctx, start: &Iterate, run: &mut Closest) -> Iterate {
    let set = ctx.set;
    let mut trust = TrustRegion::new(set.trust_weight);
    let weights = |trust: f64| Weights {
        trust,
        lambda: set.penalty,
        soft: CLEAR_PRICE,
        with_cost: false,
        duals: None,
        goal_prices: Some(goal_prices(ctx)),
        goal_pins: [None; NX],
    };
    let mut it = start.clone();
    let mut best = (weights(0.0).merit(ctx, &it.eval), it.clone());
    let mut calm = 0;
    for _ in 0..CLOSEST_STEPS {
        if run.budget.stop(*run.used).is_some() || calm >= 2 {
            break;
        }
        *run.used += 1;
        let w = weights(trust.weight);
        let rows = clearance_rows(ctx, &it);
        let time_left = run.budget.time_left();
        let st = match take_step(ctx, &it, &rows, &w, run.solver, time_left) {
            Ok(Outcome::Step(st)) => *st,
            _ => break,
        };
        record(ctx, run.history, &st, &w);
        trust.after_ptr_step(st.ratio);
        let m = w.merit(ctx, &st.cand.eval);
        let m_ref = w.merit(ctx, &it.eval);
        calm = if (m_ref - m).abs() <= SETTLED * (1.0 + m_ref.abs()) {
            calm + 1
        } else {
            0
        };
        it = st.cand;
        if m < best.0 {
            best = (m, it.clone());
        }
    }
    best.1
}

/// Add a closest-phase step to the history.
fn record(ctx: &Ctx, history: &mut Vec<IterationRecord>, st: &super::step::Step, w: &Weights) {
    let entry = st.record(
        ctx,
        history.len() + 1,
        (w.trust, w.lambda),
        true,
        Some("closest plan"),
    );
    history.push(entry);
}
