//! The three phases of a run, what each accepts and when each ends.
//!
//! Owns: [`Phase`] (its slack price, whether the cost is in the objective,
//! its acceptance rule), [`Filter`] (the optimality phase's second way to
//! accept a step) and [`Progress`] (the violations and costs seen, and the
//! stall, stagnation and settling tests built on them). It decides
//! nothing about trust or penalty weights and changes no iterate.

use super::merit::{SOFT_DIAGNOSE, SOFT_SOLVE};
use super::step::Step;

/// The largest violation (the model's units: metres, radians, m/s, rad/s)
/// from which a costed run enters the optimality phase before it is
/// feasible. Its steps have hard dynamics rows (forward Euler) and the
/// filter admits a lower violation, so they finish the feasibility
/// phase's work while the cost already shapes the path: the last
/// feasibility steps (from 1e-1 down to the tolerance, often four to six)
/// no longer run cost-free. An early phase that settles infeasible falls
/// back to the feasibility phase once. Chosen on the costed problems of
/// `examples/costed.rs`, seeds 20261212 and 7 (iterations in all, never
/// -> 1e-3, 1e-2, 1e-1, 3e-1, 1: 2873 -> 2763, 2644, 2578, 2548, 2380;
/// above 1e-1 more plans dearer than before than cheaper) and 99 and 2027
/// (2897 -> 2743 at 1e-2, 2679 at 1e-1), checked on 13 and 2031, which it
/// was not chosen on (2880 -> 2588, summed cost 1572.16 -> 1571.77);
/// docs/benchmarks.md.
pub(super) const OPTIMALITY_FROM: f64 = 0.1;

/// Where the solve stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Phase {
    /// Penalized trust region with fixed weights, every step taken (PTR):
    /// drives the violations to zero fast.
    Feasibility,
    /// From a feasible point (or within [`OPTIMALITY_FROM`] of one), steps
    /// accepted by the merit ratio or the filter with the Lagrangian's
    /// curvature: lowers the cost while staying (or becoming) feasible.
    Optimality,
    /// The feasibility phase stalled: find the minimum-violation point with
    /// the goal and clearances cheaper to violate than the dynamics.
    Diagnosis,
}

impl Phase {
    /// The price of goal and clearance slacks, as a fraction of the penalty.
    pub fn soft(self) -> f64 {
        if self == Phase::Diagnosis {
            SOFT_DIAGNOSE
        } else {
            SOFT_SOLVE
        }
    }

    /// Whether the scenario's cost is in the objective.
    pub fn with_cost(self) -> bool {
        self == Phase::Optimality
    }

    /// Whether `st` is taken. Feasibility and diagnosis take every step;
    /// optimality one that does not raise the merit (beyond `tiny`) and
    /// achieves a fraction of the predicted decrease, or where nothing was
    /// predicted.
    pub fn accepts(self, st: &Step, tiny: f64) -> bool {
        match self {
            // every step but one whose trajectory left the finite numbers
            // (a 15 m/s current at dt 0.5 s made forward Euler diverge,
            // and the minimum-violation plan returned had NaN states)
            Phase::Feasibility | Phase::Diagnosis => st.cand.finite(),
            Phase::Optimality => st.actual > -tiny && (st.ratio > 1e-4 || st.predicted <= tiny),
        }
    }

    /// The snake_case name, for the verbose log.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Feasibility => "feasibility",
            Phase::Optimality => "optimality",
            Phase::Diagnosis => "diagnosis",
        }
    }
}

/// How a step was judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    /// By the phase's merit rule.
    Merit,
    /// By the filter, against the merit: the step trades a little
    /// violation for cost (or the reverse) where the l1 merit, which sees
    /// the defects' curvature that the linear model misses, would refuse it.
    Filter,
    /// Refused.
    Rejected,
}

impl Verdict {
    /// Whether the step is taken.
    pub fn accepted(self) -> bool {
        self != Verdict::Rejected
    }
}

/// Largest violation (in the units of [`Ctx::violation`](super::context::Ctx))
/// the filter lets an iterate reach.
const FILTER_MAX_VIOLATION: f64 = 1.0;
/// The margin by which a step must improve on a filter entry.
const FILTER_MARGIN: f64 = 1e-5;
/// How near (relative violation, and cost relative to 1 + |cost|) a
/// reference must come to a filter entry to count as the same point
/// again. The circles of [`Filter`] came back to an entry within 0.35 %
/// and 4.8e-6 (seed 7's traffic_28 from the astern start) and 0.18 % and
/// 8.4e-6 (seed 20261212's harbour_20 from the obstacle-aware start,
/// which circled to the iteration limit as well).
const REVISIT: (f64, f64) = (1e-2, 1e-5);

/// A filter (Fletcher and Leyffer 2002; Wachter and Biegler 2006) of
/// `(violation, cost)` pairs: a step is acceptable when it improves on
/// the reference and on every entry in violation or in cost. Near a
/// solution it takes the full steps that the l1 merit rejects (the
/// Maratos effect), far from it it lets the cost fall while the defects of
/// large steps are cleaned up by the next ones.
///
/// The merit's own steps are not held to the entries, so merit steps that
/// lower the violation and filter steps that raise it again can circle:
/// seed 7's traffic_28 of `examples/benchmark.rs`, from the astern start,
/// went round five points (clearance violation 0.19, 0.10, 0.06, 0.19,
/// 0.09 m) from its 20th iteration to the limit of 500. A step that would
/// raise the violation from a reference the filter already holds (within
/// [`REVISIT`]) is refused: the trust region then shrinks, and the next
/// step leaves the circle. Holding every merit step to the entries, as
/// Wachter and Biegler do, cost plans on the harbour problems (seed 7's
/// harbour_21 5.49 -> 11.10); refusing every such step for the rest of the
/// phase once one was refused left seed 7's harbour_0 to a collapsed trust
/// region (8.16 -> 8.95); docs/benchmarks.md, session 18.
#[derive(Debug, Default)]
pub(super) struct Filter {
    entries: Vec<(f64, f64)>,
}

impl Filter {
    /// Forget every entry (a new optimality phase).
    pub fn clear(&mut self) {
        self.entries.clear();
    }

    /// Whether the candidate `(h, f)` is acceptable from the reference
    /// `(h0, f0)`; if so and it raises the violation, the reference
    /// becomes an entry (so that the iterates cannot cycle back), unless
    /// it is an entry already: then the iterates have come back to it, and
    /// the step is refused.
    pub fn admit(&mut self, (h, f): (f64, f64), (h0, f0): (f64, f64)) -> bool {
        let ok = !f.is_nan()
            && h <= FILTER_MAX_VIOLATION
            && improves((h, f), (h0, f0))
            && !self.refuses((h, f));
        if ok && h > h0 {
            if self.holds((h0, f0)) {
                return false;
            }
            self.entries.retain(|&(hj, fj)| !(hj >= h0 && fj >= f0));
            self.entries.push((h0, f0));
        }
        ok
    }

    /// Whether an entry refuses `p`: `p` improves on it neither in
    /// violation nor in cost.
    fn refuses(&self, p: (f64, f64)) -> bool {
        self.entries.iter().any(|e| !improves(p, *e))
    }

    /// Whether an entry is `(h, f)` again, within [`REVISIT`]. The
    /// violation's tolerance is relative: an exactly feasible entry
    /// (violation 0) holds only exactly feasible points, so a step that
    /// raises the violation from such a point again is refused, and the
    /// merit's steps (or a smaller region) go on from it.
    fn holds(&self, (h, f): (f64, f64)) -> bool {
        let (dh, df) = REVISIT;
        self.entries
            .iter()
            .any(|&(hj, fj)| (h - hj).abs() <= dh * hj && (f - fj).abs() <= df * (1.0 + fj.abs()))
    }
}

/// Whether `(h, f)` improves on `(hj, fj)` by the filter's margin in
/// violation or in cost.
fn improves((h, f): (f64, f64), (hj, fj): (f64, f64)) -> bool {
    h <= (1.0 - FILTER_MARGIN) * hj || f <= fj - FILTER_MARGIN * hj
}

/// What the run has seen, for its exit tests.
#[derive(Debug, Default)]
pub(super) struct Progress {
    /// Costs of the accepted iterates of the current optimality phase.
    costs: Vec<f64>,
    /// Largest violation after every iteration.
    violations: Vec<f64>,
    /// The lowest violation since the last reset.
    best_violation: f64,
    /// Iterations since the violation last fell by 1 %.
    since_best: usize,
}

impl Progress {
    /// Nothing seen yet.
    pub fn new() -> Progress {
        Progress {
            best_violation: f64::INFINITY,
            ..Progress::default()
        }
    }

    /// An accepted iterate's cost.
    pub fn accepted_cost(&mut self, cost: f64) {
        self.costs.push(cost);
    }

    /// A new optimality phase counts its costs from here.
    pub fn clear_costs(&mut self) {
        self.costs.clear();
    }

    /// The violation after an iteration.
    pub fn violation(&mut self, viol: f64) {
        self.violations.push(viol);
        if viol < 0.99 * self.best_violation {
            self.best_violation = viol;
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
    }

    /// The diagnosis phase looks for its own minimum of the violation.
    pub fn restart(&mut self) {
        self.since_best = 0;
        self.best_violation = f64::INFINITY;
    }

    /// Feasibility stalled after `iters` iterations of the phase: no 1 %
    /// progress in 10 iterations, or 80 iterations.
    pub fn stalled(&self, iters: usize) -> bool {
        self.since_best >= 10 || iters >= 80
    }

    /// Diagnosis found its minimum-violation point after `iters` iterations
    /// of the phase.
    pub fn diagnosed(&self, iters: usize) -> bool {
        iters >= 8 && (stagnant(&self.violations, 5, 1e-2) || self.since_best >= 10 || iters >= 60)
    }

    /// Whether the last three accepted costs agree to `tol`.
    pub fn settled(&self, tol: f64) -> bool {
        settled(&self.costs, 3, tol)
    }
}

/// Whether the last `k` violations fell by less than the fraction `tol`.
fn stagnant(v: &[f64], k: usize, tol: f64) -> bool {
    v.len() >= k && {
        let w = &v[v.len() - k..];
        let hi = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = w.iter().copied().fold(f64::INFINITY, f64::min);
        hi - lo <= tol * hi
    }
}

/// Whether the last `k` costs agree to the relative tolerance.
fn settled(costs: &[f64], k: usize, tol: f64) -> bool {
    costs.len() >= k && {
        let c = &costs[costs.len() - k..];
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        hi - lo <= tol * (1.0 + lo.abs())
    }
}

#[cfg(test)]
mod tests {
    use super::Filter;

    #[test]
    fn the_filter_trades_violation_for_cost_but_never_cycles_back() {
        let mut f = Filter::default();
        // cheaper at a little more violation: taken, and the reference is kept
        assert!(f.admit((1e-4, 9.0), (1e-6, 10.0)));
        // back to the old point's neighbourhood, neither less violated nor
        // cheaper than the kept entry: refused
        assert!(!f.admit((2e-6, 10.5), (1e-4, 9.0)));
        // less violated and cheaper than everything: taken
        assert!(f.admit((1e-7, 8.5), (1e-4, 9.0)));
        // beyond the largest violation the filter allows: refused, however cheap
        assert!(!f.admit((2.0, 0.0), (1e-7, 8.5)));
        // a NaN violation or cost is never acceptable (h <= 1 is false for NaN)
        assert!(!f.admit((f64::NAN, 1.0), (1e-7, 8.5)));
        assert!(!f.admit((1e-7, f64::NAN), (1e-6, 8.5)));
        f.clear();
        assert!(f.admit((1e-5, 9.9), (1e-6, 10.0)));
    }

    #[test]
    fn a_step_raising_the_violation_again_from_the_same_point_is_refused() {
        let mut f = Filter::default();
        // a filter step from (0.06, 4.04) to (0.19, 4.03) keeps the reference
        assert!(f.admit((0.19, 4.03), (0.06, 4.04)));
        // merit steps brought the iterates to (0.07, 4.045), which that
        // entry refuses but which is not the entry: taken
        assert!(f.admit((0.2, 4.02), (0.07, 4.045)));
        // merit steps brought them back to (0.06, 4.04): the same step
        // again is refused, a different one from elsewhere is not
        assert!(!f.admit((0.19, 4.03), (0.0600001, 4.04000001)));
        assert!(f.admit((0.3, 3.0), (0.01, 5.0)));
        // a step that lowers the violation from there is still taken
        assert!(f.admit((1e-3, 4.0), (0.0600001, 4.04000001)));
    }
}
