//! The solver's result in the format of `SCENARIO.md`, with its history and diagnosis.

use serde::{Deserialize, Serialize};

/// A number a result file may hold as `null`: serde_json writes NaN and
/// the infinities so (a step's ratio is NaN where nothing was predicted),
/// and reads it back as NaN, so that every result round-trips.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Why a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// Feasible to tolerance and stationary: a solution.
    Converged,
    /// The penalty found a minimum-violation point that still violates
    /// constraints: see the diagnosis.
    Infeasible,
    /// The iteration limit ended the solve.
    MaxIterations,
    /// The time limit ended the solve.
    TimeLimit,
    /// A subproblem failed numerically and no progress was possible.
    NumericalError,
    /// A [`CancelToken`](crate::CancelToken) stopped the solve.
    Cancelled,
}

impl SolveStatus {
    /// The snake_case name used in result files.
    pub fn as_str(&self) -> &'static str {
        match self {
            SolveStatus::Converged => "converged",
            SolveStatus::Infeasible => "infeasible",
            SolveStatus::MaxIterations => "max_iterations",
            SolveStatus::TimeLimit => "time_limit",
            SolveStatus::NumericalError => "numerical_error",
            SolveStatus::Cancelled => "cancelled",
        }
    }
}

/// Which kind of constraint a [`Violation`] concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViolationKind {
    /// A goal component (index = state component).
    Goal,
    /// An obstacle (index = obstacle index).
    Obstacle,
    /// The dynamics (index = state component).
    Dynamics,
    /// An input bound (index 0 thrust, 1 thrust angle).
    Limit,
    /// A rate limit (index 0 `thrust_rate`, 1 `thrust_angle_rate`): exceeded
    /// by a plan, or, on an infeasible verdict, the limit that binds (a
    /// plan exists without it; `size` is how far that plan exceeds it).
    Rate,
    /// A fixed horizon too short: `size` is the seconds missing, found by a
    /// free-time solve (index 0, knots `[N, N]`).
    Horizon,
}

/// One constraint that the trajectory does not meet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Violation {
    /// Kind of constraint.
    pub kind: ViolationKind,
    /// Goal or state component, obstacle index, or input index.
    pub index: usize,
    /// First and last knot involved.
    pub knots: [usize; 2],
    /// Largest violation, in the constraint's units (m, rad, m/s, rad/s, N).
    #[serde(deserialize_with = "nan_if_null")]
    pub size: f64,
    /// A sentence a user can act on.
    pub message: String,
}

/// One SCP iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IterationRecord {
    /// Iteration number, from 1.
    pub iteration: usize,
    /// Cost of the candidate.
    #[serde(deserialize_with = "nan_if_null")]
    pub cost: f64,
    /// Largest dynamics defect of the candidate.
    #[serde(deserialize_with = "nan_if_null")]
    pub defect: f64,
    /// Largest goal or clearance violation of the candidate.
    #[serde(deserialize_with = "nan_if_null")]
    pub violation: f64,
    /// Trust-region weight used.
    #[serde(deserialize_with = "nan_if_null")]
    pub trust_weight: f64,
    /// Penalty weight used.
    #[serde(deserialize_with = "nan_if_null")]
    pub penalty: f64,
    /// Ratio of actual to predicted merit decrease.
    #[serde(deserialize_with = "nan_if_null")]
    pub ratio: f64,
    /// Whether the candidate became the new reference.
    pub accepted: bool,
    /// Clarabel's status for the subproblem, with what solved it in
    /// parentheses where that was not the main loop's polar subproblem (a
    /// restoration, the horizon search, the closest plan, or the loop in
    /// thrust coordinates).
    pub subproblem_status: String,
    /// Subproblem solve time, seconds.
    #[serde(deserialize_with = "nan_if_null")]
    pub subproblem_time: f64,
    /// Optimality phase: the candidate's relative KKT residual of the
    /// original problem (the projected reduced gradient of the Lagrangian
    /// over the inputs with least-squares multipliers, in cost per full
    /// input range, over the reduced cost gradient's size, at least 1);
    /// with free final time the step length is one more variable; `None`
    /// in the other phases and where it could not be measured (a
    /// backward-Euler step whose Jacobian in its new state is singular).
    #[serde(default)]
    pub kkt: Option<f64>,
}

/// What a solve returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolveResult {
    /// Scenario name.
    pub name: String,
    /// Why the solve ended.
    pub status: SolveStatus,
    /// True only when the trajectory satisfies every constraint to tolerance.
    pub success: bool,
    /// One line for a person.
    pub message: String,
    /// Step length.
    pub dt: f64,
    /// Knot times.
    pub times: Vec<f64>,
    /// `N + 1` states.
    pub states: Vec<[f64; 6]>,
    /// `N` inputs `[F, delta]`.
    pub inputs: Vec<[f64; 2]>,
    /// SCP iterations used.
    pub iterations: usize,
    /// Wall-clock time of the solve, seconds.
    #[serde(deserialize_with = "nan_if_null")]
    pub solve_time: f64,
    /// Cost of the returned trajectory (0 without cost terms).
    #[serde(deserialize_with = "nan_if_null")]
    pub cost: f64,
    /// Largest absolute transcription residual over all knots and components.
    #[serde(deserialize_with = "nan_if_null")]
    pub max_defect: f64,
    /// Smallest hull-to-obstacle distance over all knots (`None` without obstacles).
    pub min_clearance: Option<f64>,
    /// Smallest distance over the motion between knots, when checked.
    #[serde(default)]
    pub min_swept_clearance: Option<f64>,
    /// The returned plan's relative KKT residual (see
    /// [`IterationRecord::kkt`]): costed problems with a verified plan
    /// (either transcription); else `None`.
    #[serde(default)]
    pub kkt: Option<f64>,
    /// Constraints that could not be met (empty on success).
    pub diagnosis: Vec<Violation>,
    /// Per-iteration record.
    pub history: Vec<IterationRecord>,
}

/// A table of `got` rows where one more than the `n` inputs belong.
fn one_more_than_inputs(field: &str, got: usize, n: usize) -> Result<(), crate::PlanError> {
    if got == n + 1 {
        return Ok(());
    }
    Err(crate::PlanError::invalid(
        field,
        format!("{got} rows"),
        &format!("expected {}: one more than the {n} inputs", n + 1),
    ))
}

/// The relative margin a relaxed tolerance adds to a reported shortfall ...
pub const RELAX_MARGIN: f64 = 1e-3;
/// ... and the absolute one, in the component's units.
pub const RELAX_FLOOR: f64 = 1e-6;

/// A goal tolerance `tol` widened by a shortfall `miss` and the margin.
pub fn widened(tol: f64, miss: f64) -> f64 {
    tol + miss * (1.0 + RELAX_MARGIN) + RELAX_FLOOR
}

impl SolveResult {
    /// The scenario this result was solved from (`scenario`), with every
    /// goal tolerance the diagnosis names widened by the reported amount
    /// plus a small margin (`RELAX_MARGIN` of it and `RELAX_FLOOR`): what
    /// the closest plan gave up, as a scenario that it solves. A successful
    /// result, or one whose diagnosis names no goal component, gives the
    /// scenario back unchanged. Only goal components are relaxed: the
    /// dynamics and the limits are the boat's, an obstacle is where it
    /// is (the diagnosis names it, with the knots and the depth), and a
    /// longer horizon is a suggestion of its own ([`Self::feasible_horizon`]).
    /// A scenario of another name or number of steps is an error: this
    /// result's diagnosis says nothing about it; so is a result whose plan
    /// breaks the dynamics or the thrust limits (a solve cut short before
    /// a plan the boat can sail).
    pub fn relaxed_scenario(
        &self,
        scenario: &crate::Scenario,
    ) -> Result<crate::Scenario, crate::PlanError> {
        self.solved_from(scenario)?;
        if let Some(v) = self
            .diagnosis
            .iter()
            .find(|v| matches!(v.kind, ViolationKind::Dynamics | ViolationKind::Limit))
        {
            // a solve cut short (time or iteration limit) before a plan
            // the boat can sail: no goal tolerance makes a scenario it solves
            return Err(crate::PlanError::invalid(
                "result",
                self.status.as_str(),
                &format!(
                    "its plan breaks the {} ({}): relaxing the goal does not make a \
                     scenario it solves{}",
                    if v.kind == ViolationKind::Dynamics {
                        "dynamics"
                    } else {
                        "thrust limits"
                    },
                    v.message,
                    match self.status {
                        SolveStatus::TimeLimit | SolveStatus::MaxIterations =>
                            " (solve again with a larger time_limit or max_iterations)",
                        _ => "",
                    }
                ),
            ));
        }
        let mut relaxed = scenario.clone();
        for v in &self.diagnosis {
            if v.kind == ViolationKind::Goal && v.index < 6 && v.size.is_finite() {
                let tol = &mut relaxed.goal_tolerance[v.index];
                *tol = widened(*tol, v.size);
            }
        }
        if relaxed != *scenario {
            relaxed.name = format!("{}_relaxed", scenario.name);
        }
        Ok(relaxed)
    }

    /// The shapes a result file must have: `N >= 1` inputs, `N + 1` states
    /// and knot times, a positive finite `dt`, finite states and inputs;
    /// an error names the field.
    pub fn check_shape(&self) -> Result<(), crate::PlanError> {
        self.check_trajectory()?;
        one_more_than_inputs("times", self.times.len(), self.inputs.len())?;
        self.check_status()
    }

    /// What a plan sailed must be: `N >= 1` inputs, `N + 1` states, a
    /// positive finite `dt`, finite rows (the knot times are not read).
    pub fn check_trajectory(&self) -> Result<(), crate::PlanError> {
        let n = self.inputs.len();
        if n == 0 {
            return Err(crate::PlanError::invalid(
                "inputs",
                "0 rows",
                "must have at least one",
            ));
        }
        one_more_than_inputs("states", self.states.len(), n)?;
        boat_dynamics::check_positive("dt", self.dt)?;
        boat_dynamics::check_finite_rows("states", &self.states)?;
        boat_dynamics::check_finite_rows("inputs", &self.inputs)?;
        Ok(())
    }

    /// A converged result is a success and an infeasible one is not (the
    /// limits' statuses may carry a feasible plan either way).
    fn check_status(&self) -> Result<(), crate::PlanError> {
        let consistent = match self.status {
            SolveStatus::Converged => self.success,
            SolveStatus::Infeasible => !self.success,
            _ => true,
        };
        if consistent {
            return Ok(());
        }
        let status = serde_json::to_string(&self.status).unwrap_or_default();
        Err(crate::PlanError::invalid(
            "success",
            self.success,
            &format!("contradicts status {status}"),
        ))
    }

    /// Whether `scenario` can be the one this result was solved from: the
    /// same name and number of steps, else an error naming the field.
    fn solved_from(&self, scenario: &crate::Scenario) -> Result<(), crate::PlanError> {
        if scenario.name != self.name {
            return Err(crate::PlanError::invalid(
                "scenario.name",
                format!("{:?}", scenario.name),
                &format!("this result was solved from {:?}", self.name),
            ));
        }
        if scenario.horizon.steps != self.inputs.len() {
            return Err(crate::PlanError::invalid(
                "scenario.horizon.steps",
                scenario.horizon.steps,
                &format!("this result has {} steps", self.inputs.len()),
            ));
        }
        Ok(())
    }

    /// The duration (seconds) at which a fixed-horizon problem without a
    /// solution solves, when the diagnosis found one: this result's
    /// horizon plus what its `horizon` entry says is missing.
    pub fn feasible_horizon(&self) -> Option<f64> {
        let have = self.dt * self.inputs.len() as f64;
        self.diagnosis
            .iter()
            .find(|v| v.kind == ViolationKind::Horizon)
            .map(|v| have + v.size)
    }

    /// JSON text in the result format.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
