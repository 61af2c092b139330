//! Sequential convex programming planner for the boat model.
//!
//! [`Scenario`] reads the scenario format of `SCENARIO.md`; [`solve`] plans
//! a trajectory with a penalized-trust-region SCP whose convex subproblems
//! Clarabel solves, with hull-to-obstacle clearance from parry
//! ([`geometry`]); the [`SolveResult`] carries the trajectory, residuals
//! recomputed from it ([`verify`]), a per-iteration history and, when no
//! solution is found, a diagnosis of what stays violated.
#![warn(missing_docs)]

pub mod budget;
pub mod error;
pub mod geometry;
pub mod guess;
pub mod json;
pub mod montecarlo;
pub mod noise;
pub mod rates;
pub mod result;
pub mod rollout;
pub mod scenario;
pub mod scp;
pub mod settings;
pub mod sparse;
mod timing;
pub mod tracking;
pub mod verify;

pub use budget::CancelToken;
pub use error::PlanError;
pub use guess::Guess;
pub use result::{IterationRecord, SolveResult, SolveStatus, Violation, ViolationKind};
pub use scenario::{FreeTime, Problem, Scenario};
pub use scp::{first_subproblem, solve, solve_cancellable, solve_with_guess};
pub use settings::{InitialGuess, SolverSettings, Transcription};
