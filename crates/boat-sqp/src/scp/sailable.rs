//! The closest plan the boat can sail, after an infeasible verdict
//! (SCENARIO.md): the minimum-violation point of the diagnosis phase still
//! breaks the dynamics a little (its l1 penalty trades defects against the
//! goal), so no boat could follow it. From it, the problem with every
//! missed goal component's tolerance widened by the amount it was missed
//! (plus a margin) is restored to feasibility: dynamics, limits and
//! clearances then hold, and the goal is given up by about what the
//! minimum-violation point gave up. When that point is too far from the
//! dynamics for the restoration, its inputs sailed from the start are the
//! plan (if they keep clear of the obstacles).
//!
//! Owns: [`sailable`], the relaxed problem it restores ([`relaxed_problem`])
//! and its step count ([`SAIL_STEPS`]). It reads the run's reference and
//! records its steps in the history; the run decides what to do with it.

use boat_dynamics::{discrete::euler_step, NX};

use super::context::Ctx;
use super::qp::QpSolver;
use super::restore::{restore_in, Steps};
use super::step::Iterate;
use crate::budget::Budget;
use crate::result::{widened, IterationRecord};
use crate::scenario::Problem;
use crate::settings::Transcription;
use crate::verify::Evaluation;

/// Most iterations the sailable plan may take.
pub(super) const SAIL_STEPS: usize = 20;

/// The run's problem with each goal component that `e` misses beyond the
/// feasibility tolerance allowed that much more (plus the margin of
/// [`SolveResult::relaxed_scenario`](crate::SolveResult::relaxed_scenario)).
pub(super) fn relaxed_problem(ctx: &Ctx, e: &Evaluation) -> Problem {
    let mut p = ctx.p.clone();
    let tol = ctx.set.feasibility_tolerance;
    for i in 0..NX {
        let miss = e.goal_excess[i];
        if miss > tol && miss.is_finite() {
            let tol = &mut p.scenario.goal_tolerance[i];
            *tol = widened(*tol, miss);
        }
    }
    p
}

/// A plan next to `cur` that the boat can sail (feasible for the relaxed
/// problem), evaluated against the run's own problem; `None` when the
/// restoration does not get there within [`SAIL_STEPS`] or the budget.
pub(super) fn sailable(
    ctx: &Ctx,
    cur: &Iterate,
    solver: &mut QpSolver,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Iterate> {
    let relaxed = relaxed_problem(ctx, &cur.eval);
    let rctx = Ctx::new(&relaxed, ctx.set);
    let start = Iterate::new(&rctx, cur.xs.clone(), cur.us.clone(), cur.dt);
    let steps = Steps {
        most: SAIL_STEPS,
        label: "sailable plan",
    };
    let plan = if rctx.feasible(&start.eval) {
        Some(start)
    } else {
        restore_in(&rctx, &start, steps, solver, budget, used, history)
    };
    match plan {
        Some(plan) => Some(Iterate::new(ctx, plan.xs, plan.us, plan.dt)),
        None => rollout(ctx, cur),
    }
}

/// The fallback when the minimum-violation point is too far from the
/// dynamics to be restored: its inputs sailed from the start (forward
/// Euler, the transcription itself, so the defects vanish), if that keeps
/// clear of the obstacles. It gives up more of the goal than a restored
/// plan would, and says by how much.
fn rollout(ctx: &Ctx, cur: &Iterate) -> Option<Iterate> {
    if ctx.set.transcription != Transcription::ForwardEuler {
        return None;
    }
    let sc = &ctx.p.scenario;
    let mut xs = Vec::with_capacity(cur.xs.len());
    xs.push(ctx.p.start);
    for (k, u) in cur.us.iter().enumerate() {
        let x = euler_step(&sc.boat, &sc.current, &xs[k], u, k as f64 * cur.dt, cur.dt);
        xs.push(x);
    }
    let sailed = Iterate::new(ctx, xs, cur.us.clone(), cur.dt);
    let relaxed = relaxed_problem(ctx, &sailed.eval);
    let rctx = Ctx::new(&relaxed, ctx.set);
    rctx.feasible(&rctx.eval(&sailed.xs, &sailed.us, sailed.dt))
        .then_some(sailed)
}
