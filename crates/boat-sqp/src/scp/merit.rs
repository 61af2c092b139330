//! How a trajectory is judged: the weights of one subproblem, the exact l1
//! merit that accepts or rejects its step, the largest violation and the
//! feasibility test.
//!
//! Owns: [`Weights`], the slack prices [`SOFT_SOLVE`] and [`SOFT_DIAGNOSE`],
//! [`Weights::merit`], [`Ctx::violation`] and [`Ctx::feasible`]. Reads
//! evaluations; never changes an iterate or a weight.

use boat_dynamics::NX;

use super::context::Ctx;
use crate::verify::Evaluation;

/// Goal and clearance slacks cost this fraction of the dynamics penalty
/// while looking for a solution ...
pub(super) const SOFT_SOLVE: f64 = 0.5;
/// ... and this one when diagnosing an infeasible problem, so that the
/// minimum-violation point blames the goal or an obstacle, which a user can
/// relax, before the physics.
pub(super) const SOFT_DIAGNOSE: f64 = 0.1;

/// The weights of one subproblem and of the merit that judges its step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Weights<'d> {
    /// Quadratic trust-region weight.
    pub trust: f64,
    /// l1 penalty on the dynamics defects.
    pub lambda: f64,
    /// Goal and clearance slacks cost `soft * lambda`.
    pub soft: f64,
    /// Whether the scenario's cost terms are in the objective.
    pub with_cost: bool,
    /// Dynamics multipliers for the Lagrangian's curvature, if used.
    pub duals: Option<&'d [f64]>,
    /// The closest plan of an infeasible problem: goal slack `i` costs
    /// `goal_prices[i] * lambda` instead of `soft * lambda` (clearance
    /// slacks keep `soft * lambda`).
    pub goal_prices: Option<[f64; NX]>,
    /// Goal components held at one value instead of their box (a
    /// restoration keeps the bounds that were active where they are).
    pub goal_pins: [Option<f64>; NX],
}

impl Weights<'_> {
    /// The cost-free weights of a feasibility step.
    pub fn feasibility(trust: f64, lambda: f64) -> Weights<'static> {
        Weights {
            trust,
            lambda,
            soft: SOFT_SOLVE,
            with_cost: false,
            duals: None,
            goal_prices: None,
            goal_pins: [None; NX],
        }
    }

    /// The price of goal slack `i` (scaled), as a fraction of `lambda`.
    pub fn goal_price(&self, i: usize) -> f64 {
        self.goal_prices.map_or(self.soft, |g| g[i])
    }

    /// The l1 merit of `e`: the cost (when in the objective), the scaled
    /// defects at `lambda` and the goal and clearance excess at `soft * lambda`.
    pub fn merit(&self, ctx: &Ctx, e: &Evaluation) -> f64 {
        let (lambda, soft) = (self.lambda, self.soft);
        let sx = ctx.sc.sx;
        let mut dyn_pen = 0.0;
        for d in &e.defects {
            for i in 0..NX {
                dyn_pen += d[i].abs() / sx[i];
            }
        }
        let mut goal_pen = 0.0;
        for i in 0..NX {
            goal_pen += e.goal_excess[i] / sx[i];
        }
        let obs_pen: f64 = e
            .clearances
            .iter()
            .map(|c| (ctx.target - c.distance).max(0.0))
            .sum::<f64>()
            / sx[0];
        let cost = if self.with_cost { e.cost } else { 0.0 };
        if let Some(g) = self.goal_prices {
            let goal_pen: f64 = (0..NX).map(|i| g[i] * e.goal_excess[i] / sx[i]).sum();
            return cost + lambda * dyn_pen + lambda * (goal_pen + soft * obs_pen);
        }
        cost + lambda * dyn_pen + soft * lambda * (goal_pen + obs_pen)
    }
}

impl Ctx<'_> {
    /// Whether every constraint holds to the feasibility tolerance.
    pub fn feasible(&self, e: &Evaluation) -> bool {
        let tol = self.set.feasibility_tolerance;
        e.max_defect <= tol
            && e.goal_violation() <= tol
            && e.clearance_violation(self.p.scenario.clearance) <= tol
            && e.limit_excess <= tol
            && e.rate_excess.size <= tol
    }

    /// Largest violation of any constraint.
    pub fn violation(&self, e: &Evaluation) -> f64 {
        e.max_defect
            .max(e.goal_violation())
            .max(e.clearance_violation(self.p.scenario.clearance))
            .max(e.limit_excess)
            .max(e.rate_excess.size)
    }
}
