//! The planner's error type.

use boat_dynamics::ModelError;
use thiserror::Error;

/// What can stop the planner before it returns a result.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// A scenario field holds an invalid value (names the field and the value).
    #[error("invalid scenario: {0}")]
    Scenario(#[from] ModelError),
    /// The scenario text could not be parsed (names the key or the position).
    #[error("cannot parse scenario: {0}")]
    Parse(String),
    /// A scenario file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path that was asked for.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A failure inside the solver that no input should cause.
    #[error("internal solver error: {0}")]
    Internal(String),
}

impl PlanError {
    /// Shorthand for an invalid field.
    pub fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        PlanError::Scenario(ModelError::invalid(field, value, reason))
    }
}
