//! The trust-region and penalty policy: how the quadratic trust weight and
//! the l1 penalty on the defects move after each subproblem, per phase.
//!
//! Owns: [`TrustRegion`], [`Penalty`] and their bounds. Each method takes
//! the facts of one step (ratio, acceptance, the largest dual) and changes
//! only its own weight.

use boat_dynamics::NX;

use super::phases::Verdict;

/// Smallest trust weight of the optimality phase.
const TRUST_MIN: f64 = 1e-6;
/// Largest trust weight: reaching it means the trust region collapsed.
const TRUST_MAX: f64 = 1e9;
/// Where the optimality phase starts, as a fraction of the settings'
/// weight. The first feasible point ends steps that had become small, and
/// the costed descent from it is long (the cost falls from two or three
/// times its final value): a wider region at the start lets it take its
/// first steps whole, and the ratio test narrows it where they fail.
/// Chosen on the costed problems of `examples/costed.rs`, seeds 20261212
/// and 7, 99 and 2027, 11 and 2029 (iterations in all, 1 -> 0.2: 3926 ->
/// 3530, 3826 -> 3448, 3194 -> 3001; 0.1 saved more on two of them but
/// left one problem of `result_hash` at the iteration limit), and checked
/// on seeds 5 and 2030, on which nothing was chosen (3669 -> 3489);
/// docs/benchmarks.md.
const OPTIMALITY_START: f64 = 0.2;

/// The weight of the soft quadratic trust term.
#[derive(Debug, Clone, Copy)]
pub(super) struct TrustRegion {
    /// The weight of the next subproblem.
    pub weight: f64,
    /// The settings' weight, where each phase starts.
    base: f64,
}

impl TrustRegion {
    /// Start at the settings' weight.
    pub fn new(base: f64) -> TrustRegion {
        TrustRegion { weight: base, base }
    }

    /// The optimality phase's first weight: [`OPTIMALITY_START`] of the
    /// settings'.
    pub fn enter_optimality(&mut self) {
        self.weight = self.base * OPTIMALITY_START;
    }

    /// Feasibility and diagnosis (PTR takes every step): a step that raised
    /// the merit damps the next one (the fixed-weight loop can otherwise
    /// oscillate), and good steps return the weight to its base value.
    pub fn after_ptr_step(&mut self, ratio: f64) {
        if ratio.is_nan() || ratio < 0.0 {
            self.weight = (self.weight * 2.0).min(self.base * 1e3);
        } else if ratio > 0.5 {
            self.weight = (self.weight / 2.0).max(self.base);
        }
    }

    /// Optimality: shrink the region after a rejected or poor step, widen it
    /// after a good one; keep it after a step that only the filter took.
    pub fn after_optimality_step(&mut self, verdict: Verdict, ratio: f64) {
        if verdict == Verdict::Filter {
            return;
        }
        if verdict == Verdict::Rejected || ratio < 0.1 {
            self.weight = (self.weight * 4.0).min(TRUST_MAX);
        } else if ratio > 0.5 {
            self.weight = (self.weight / 2.0).max(TRUST_MIN);
        }
    }

    /// A subproblem that Clarabel could not solve: a much smaller region.
    pub fn after_failure(&mut self) {
        self.weight = (self.weight * 10.0).min(TRUST_MAX);
    }

    /// The weight of the next subproblem as a fraction of the settings'.
    pub fn fraction(&self) -> f64 {
        self.weight / self.base
    }

    /// Whether the region has shrunk as far as it goes.
    pub fn collapsed(&self) -> bool {
        self.weight >= TRUST_MAX
    }
}

/// The l1 penalty `lambda` on the defects.
#[derive(Debug, Clone, Copy)]
pub(super) struct Penalty {
    /// The penalty of the next subproblem.
    pub lambda: f64,
    /// The settings' penalty, also its upper bound.
    base: f64,
}

impl Penalty {
    /// Start at the settings' penalty.
    pub fn new(base: f64) -> Penalty {
        Penalty { lambda: base, base }
    }

    /// Back to the settings' penalty.
    pub fn reset(&mut self) {
        self.lambda = self.base;
    }

    /// Exact penalty: a few times the largest multiplier `zmax` suffices; a
    /// penalty far above it pins the trust region (the merit then sees the
    /// constraints' curvature but the model does not). On the phase's first
    /// step the penalty is set from the duals, later it only rises.
    pub fn tie_to_duals(&mut self, first: bool, zmax: f64) {
        if first {
            self.lambda = (3.0 * zmax).clamp(self.base * 1e-4, self.base);
        } else if 2.0 * zmax > self.lambda {
            self.lambda = (3.0 * zmax).min(self.base);
        }
    }

    /// Three times the penalty, up to the settings'; whether it rose.
    pub fn raise(&mut self) -> bool {
        let before = self.lambda;
        self.lambda = (3.0 * self.lambda).min(self.base);
        self.lambda > before
    }
}

/// Largest dual of the dynamics rows of a subproblem with `n` steps.
pub(super) fn max_dynamics_dual(z: &[f64], n: usize) -> f64 {
    z[NX..NX + NX * n].iter().fold(0.0, |m, v| m.max(v.abs()))
}
