//! The error type of the physics crate.

use thiserror::Error;

/// Everything that can go wrong when building or evaluating the model.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter or field holds a value outside its allowed range.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidParameter {
        /// Dotted path of the offending field, e.g. `boat.mass` or `current.shape`.
        field: String,
        /// The offending value as written.
        value: String,
        /// What the field must satisfy.
        reason: String,
    },
}

impl ModelError {
    /// Build an [`ModelError::InvalidParameter`] from any displayable value.
    pub fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        ModelError::InvalidParameter {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }

    /// Prefix the field path (`mass` becomes `boat.mass`).
    pub fn within(self, prefix: &str) -> Self {
        match self {
            ModelError::InvalidParameter {
                field,
                value,
                reason,
            } => ModelError::InvalidParameter {
                field: format!("{prefix}.{field}"),
                value,
                reason,
            },
        }
    }

    /// The dotted field path this error names.
    pub fn field(&self) -> &str {
        match self {
            ModelError::InvalidParameter { field, .. } => field,
        }
    }
}
