//! Solver settings: a plain struct with documented fields, defaults and `validate()`.

use boat_dynamics::{check_positive, check_range, ModelError};
use serde::{Deserialize, Serialize};

use crate::error::PlanError;

/// How the discrete dynamics are transcribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Transcription {
    /// `x[k+1] = x[k] + dt f(x[k], u[k], t_k)`: the paper's choice.
    #[default]
    ForwardEuler,
    /// `x[k+1] = x[k] + dt f(x[k+1], u[k], t_{k+1})`.
    BackwardEuler,
}

/// Which initial trajectory the SCP starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialGuess {
    /// The paper's straight line with its thrust-angle heuristic.
    StraightLine,
    /// The paper's two-phase solve: first without current, then with it.
    TwoPhase,
    /// A shortest path around the inflated static obstacles, timed along the horizon.
    ObstacleAware,
    /// The obstacle-aware path sailed astern: the bow kept away from the
    /// direction of travel (reverse thrust); cheapest for most goals
    /// behind the bow, and for some ahead of it.
    Astern,
    /// The obstacle-aware path retimed so that the moving obstacles go by
    /// (the boat waits, or hurries, along the same route) where the
    /// obstacle-aware timing meets one; otherwise the obstacle-aware guess.
    LetBy,
    /// Start from the obstacle-aware guess; if that solve fails, from the
    /// let-by guess (where a moving obstacle meets the obstacle-aware
    /// timing), the straight line, then two-phase. On costed problems the
    /// [`SolverSettings::costed_starts`] (by default the obstacle-aware,
    /// straight-line and astern starts) are solved side by side, those
    /// that fall far behind the best are stopped, and the cheapest verified
    /// plan is kept (costed plans land in different local minima).
    #[default]
    Auto,
}

/// Settings of the SCP solver. Every field has a default; unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    /// Largest number of SCP iterations over the whole solve, >= 1 (an
    /// iteration solves one convex subproblem, or two with the second-order
    /// correction):
    /// every start of the `auto` guess (the [`costed_starts`] run side by
    /// side get an equal share of what is left each, and what a start
    /// stopped early leaves goes to those still running), the still-water
    /// phase of `two_phase` (half) and feasibility-restoration steps all
    /// count.
    ///
    /// [`costed_starts`]: SolverSettings::costed_starts
    pub max_iterations: usize,
    /// Wall-clock limit of the whole solve in seconds, > 0, guess
    /// construction included.
    pub time_limit: f64,
    /// The initial trajectory.
    pub initial_guess: InitialGuess,
    /// The starts that `auto` solves side by side on a costed problem,
    /// keeping the cheapest verified plan (default [`COSTED_STARTS`]):
    /// non-empty, each of `obstacle_aware`, `straight_line`, `astern` and
    /// `two_phase` at most once. The others of those four follow one at a
    /// time, only where none of these finds a plan. Fewer starts take
    /// fewer iterations but can miss the cheapest basin: on the costed
    /// example's 41 problems of seeds 20261212 and 7, `obstacle_aware`
    /// and `astern` alone took 1395 iterations in all (median 27) against
    /// 2043 (median 42), and 4 plans came out 0.18-9 % costlier
    /// (docs/benchmarks.md, session 13). Cost-free problems take their
    /// fixed order of starts and ignore this.
    pub costed_starts: Vec<InitialGuess>,
    /// The discrete dynamics.
    pub transcription: Transcription,
    /// Largest accepted absolute defect, goal and clearance violation, > 0.
    pub feasibility_tolerance: f64,
    /// A feasible costed iterate is optimal when its relative KKT residual
    /// (the history's `kkt`) is at most this and the step to it predicted
    /// a decrease of the merit of at most this relative to the merit, or
    /// when the last three accepted costs agree to this relative change
    /// (the cost settled), > 0.
    pub optimality_tolerance: f64,
    /// Initial weight of the quadratic trust-region term (scaled variables), > 0.
    pub trust_weight: f64,
    /// Weight of the l1 penalty on dynamics defects (scaled), > 0.
    pub penalty: f64,
    /// Use the Hessian of the Lagrangian of the dynamics in the subproblem
    /// (only for costed problems, where it speeds convergence).
    pub second_order: bool,
    /// Let the optimality phase continue with the thrust vector in the
    /// hull's frame as the subproblems' inputs once its KKT residual is at
    /// most 1e-2, where the model is linear in the inputs (forward Euler,
    /// no rate limits, no smoothness or fuel cost; see `scp/thrust.rs`).
    pub thrust_coordinates: bool,
    /// Check the motion between knots for collisions, not only the knots.
    pub check_between_knots: bool,
    /// Print each iteration to standard error.
    pub verbose: bool,
    /// When the problem has no solution: the price of missing each goal
    /// component (`x, y, theta, vx, vy, omega`) by one unit of its own
    /// (per m, rad, m/s, rad/s), each finite and > 0. The plan returned
    /// gives up the least weighted sum of the misses; the default puts
    /// position before heading before velocities.
    pub goal_weights: [f64; 6],
}

/// The default [`SolverSettings::costed_starts`]: the obstacle-aware
/// route, the paper's straight line and the route sailed astern.
pub const COSTED_STARTS: [InitialGuess; 3] = [
    InitialGuess::ObstacleAware,
    InitialGuess::StraightLine,
    InitialGuess::Astern,
];

/// The default [`SolverSettings::goal_weights`]: a metre of position
/// weighs as ten radians of heading or a hundred m/s (rad/s) of velocity.
pub const GOAL_WEIGHTS: [f64; 6] = [100.0, 100.0, 10.0, 1.0, 1.0, 1.0];

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            max_iterations: 500,
            time_limit: 30.0,
            initial_guess: InitialGuess::default(),
            costed_starts: COSTED_STARTS.to_vec(),
            transcription: Transcription::default(),
            feasibility_tolerance: 1e-7,
            optimality_tolerance: 1e-4,
            trust_weight: 1.0,
            penalty: 1e3,
            second_order: true,
            thrust_coordinates: true,
            check_between_knots: true,
            verbose: false,
            goal_weights: GOAL_WEIGHTS,
        }
    }
}

impl SolverSettings {
    /// Check ranges, naming the field (`solver.*`) and the value.
    pub fn validate(&self) -> Result<(), PlanError> {
        let r = (|| {
            if self.max_iterations == 0 {
                return Err(ModelError::invalid("max_iterations", 0, "must be >= 1"));
            }
            check_positive("time_limit", self.time_limit)?;
            // beyond these ranges reference_default, which converges in 7
            // iterations at the defaults, ended "infeasible" (tolerance
            // 1e-16, trust weight 1e3, penalty 1) or numerically failed
            // (penalty 1e15), or a success claimed a defect of 0.99 m
            // (tolerance 1); at each end of them it and harbor_polygons
            // converge (docs/benchmarks.md, session 24)
            let (f, o) = (self.feasibility_tolerance, self.optimality_tolerance);
            check_range("feasibility_tolerance", f, 1e-10, 1e-2, "")?;
            check_range("optimality_tolerance", o, 1e-12, 1e-1, "")?;
            check_range("trust_weight", self.trust_weight, 1e-3, 1e2, "")?;
            check_range("penalty", self.penalty, 10.0, 1e8, "")?;
            for (i, w) in self.goal_weights.iter().enumerate() {
                check_positive(&format!("goal_weights[{i}]"), *w)?;
            }
            self.check_costed_starts()
        })();
        r.map_err(|e| PlanError::Scenario(e.within("solver")))
    }

    /// [`SolverSettings::costed_starts`] is non-empty, without `auto` and
    /// without repeats.
    fn check_costed_starts(&self) -> Result<(), ModelError> {
        let starts = &self.costed_starts;
        if starts.is_empty() {
            return Err(ModelError::invalid(
                "costed_starts",
                json(starts),
                "must name at least one start",
            ));
        }
        for (i, k) in starts.iter().enumerate() {
            let reason = if *k == InitialGuess::Auto {
                "must be obstacle_aware, straight_line, astern, let_by or two_phase".to_string()
            } else if let Some(j) = starts[..i].iter().position(|s| s == k) {
                format!("repeats costed_starts[{j}]")
            } else {
                continue;
            };
            return Err(ModelError::invalid(
                &format!("costed_starts[{i}]"),
                json(k),
                &reason,
            ));
        }
        Ok(())
    }
}

/// `v` as the JSON a scenario file would hold (its debug form should that fail).
fn json<T: serde::Serialize + std::fmt::Debug + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| format!("{v:?}"))
}
