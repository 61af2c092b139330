//! Feasibility restoration: from a nearly feasible costed iterate (the
//! optimality phase's steps leave defects of 1e-6 .. 1e-3 along the
//! constraints' curvature), a few cost-free PTR steps with a firm trust
//! weight land on a feasible point next to it.
//!
//! Owns: [`restore`] (and [`restore_in`], the same with its own step
//! count, which the sailable plan of an infeasible verdict uses), when it
//! is tried ([`RESTORE_FROM`]) and how many iterations it may take
//! ([`RESTORE_STEPS`]). It records its steps in the
//! history and counts them as used, and changes nothing else of the run.

use crate::budget::Budget;
use crate::result::IterationRecord;

use boat_dynamics::NX;

use super::context::Ctx;
use super::merit::Weights;
use super::qp::QpSolver;
use super::rows::clearance_rows;
use super::step::{take_step, Iterate, Outcome};

/// Largest violation from which [`restore`] is tried.
const RESTORE_FROM: f64 = 1e-2;
/// Distance to a goal bound (metres, radians, m/s, rad/s) within which a
/// restoration holds the end component on it: the subproblem's states are
/// its variables, so a bound its solution met is met to the solver's
/// accuracy, and one it left is left by far more.
const PIN_WITHIN: f64 = 1e-6;
/// Most iterations of one feasibility restoration.
pub(super) const RESTORE_STEPS: usize = 8;

/// Whether `cur` is close enough to feasible to be restored.
pub(super) fn restorable(ctx: &Ctx, cur: &Iterate) -> bool {
    !ctx.feasible(&cur.eval) && ctx.violation(&cur.eval) <= RESTORE_FROM
}

/// Restore from `cur` within `budget` (after `used` subproblems): the
/// feasible point found, if any.
pub(super) fn restore(
    ctx: &Ctx,
    cur: &Iterate,
    solver: &mut QpSolver,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Iterate> {
    let steps = Steps {
        most: RESTORE_STEPS,
        label: "restoration",
        pins: active_goal_bounds(ctx, cur),
    };
    restore_in(ctx, cur, steps, solver, budget, used, history)
}

/// The goal bounds that `cur` meets or passes (within [`PIN_WITHIN`]),
/// each as the value its component is held at. A cost-free step would
/// otherwise move an end component that the cost presses against its
/// bound inside the box wherever the defects' correction leads: the plan
/// then pays for it, and the bound's multiplier no longer counts in the
/// returned plan's KKT residual.
fn active_goal_bounds(ctx: &Ctx, cur: &Iterate) -> [Option<f64>; NX] {
    let (sc, n) = (&ctx.p.scenario, ctx.p.steps());
    std::array::from_fn(|i| {
        let (goal, tol) = (sc.goal[i]?, sc.goal_tolerance[i]);
        let e = cur.xs[n][i] - goal;
        if e >= tol - PIN_WITHIN {
            Some(goal + tol)
        } else if e <= -tol + PIN_WITHIN {
            Some(goal - tol)
        } else {
            None
        }
    })
}

/// How many restoration steps, the word the history gives them, and the
/// goal components they hold ([`Weights::goal_pins`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Steps {
    pub most: usize,
    pub label: &'static str,
    pub pins: [Option<f64>; NX],
}

/// [`restore`] with at most `steps.most` steps, recorded as `steps.label`.
pub(super) fn restore_in(
    ctx: &Ctx,
    cur: &Iterate,
    steps: Steps,
    solver: &mut QpSolver,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Iterate> {
    let set = ctx.set;
    let w = Weights {
        goal_pins: steps.pins,
        ..Weights::feasibility(set.trust_weight * 10.0, set.penalty)
    };
    let mut it = cur.clone();
    for _ in 0..steps.most {
        if budget.stop(*used).is_some() {
            return None;
        }
        *used += 1;
        let rows = clearance_rows(ctx, &it);
        let st = match take_step(ctx, &it, &rows, &w, solver, budget.time_left()) {
            Ok(Outcome::Step(st)) => *st,
            _ => return None,
        };
        let entry = st.record(
            ctx,
            history.len() + 1,
            (w.trust, w.lambda),
            true,
            Some(steps.label),
        );
        history.push(entry);
        it = st.cand;
        if ctx.feasible(&it.eval) {
            return Some(it);
        }
    }
    None
}
