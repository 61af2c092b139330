//! The seed paper's motor-boat model in a water-current field.
//!
//! Everything here follows `spec/MODEL.md`: the state is
//! `[x, y, theta, vx, vy, omega]` (world-frame velocities, heading measured
//! from +y toward +x), the input is `[F, delta]` (thrust at the stern and its
//! angle from the heading). The one idea this crate rests on: the planner
//! evaluates the model and its Jacobians `N` times per iteration, so
//! [`model::dynamics_and_jacobians`] computes `f`, `df/dx` and `df/du` in one
//! allocation-free pass from hand-derived formulas, which the property tests
//! check against central differences.
//!
//! The crate knows physics and nothing of optimization: [`params`] holds the
//! boat, [`current`] the water, [`model`] the continuous dynamics,
//! [`discrete`] the transcriptions (forward and backward Euler, RK4) and
//! [`simulate`] the fixed-step and adaptive integrators.
#![warn(missing_docs)]

pub mod current;
pub mod discrete;
pub mod error;
pub mod model;
pub mod params;
pub mod simulate;

pub use current::{Constituent, CurrentField, GridField, Interpolation, Samples};
pub use error::ModelError;
pub use model::{dynamics, dynamics_and_jacobians, Control, InputJacobian, State, StateJacobian};
pub use params::BoatParams;

/// Number of state components `[x, y, theta, vx, vy, omega]`.
pub const NX: usize = 6;
/// Number of input components `[F, delta]`.
pub const NU: usize = 2;

/// A number as an error message shows it: as written for ordinary
/// magnitudes, in exponent form for tiny and huge ones (`1e-300`, not three
/// hundred zeros).
pub fn number(value: f64) -> String {
    let a = value.abs();
    if value.is_finite() && (a == 0.0 || (1e-4..1e15).contains(&a)) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// Check that a value is finite, naming the field when it is not.
pub fn check_finite(field: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::invalid(field, number(value), "must be finite"))
    }
}

/// Check that every number of a table of rows is finite, naming the first
/// that is not as `name[k][i]` (row `k`, component `i`).
pub fn check_finite_rows<'a, R>(
    name: &str,
    rows: impl IntoIterator<Item = R>,
) -> Result<(), ModelError>
where
    R: IntoIterator<Item = &'a f64>,
{
    for (k, row) in rows.into_iter().enumerate() {
        for (i, v) in row.into_iter().enumerate() {
            // the name is formatted for the one that fails, not for each
            if !v.is_finite() {
                check_finite(&format!("{name}[{k}][{i}]"), *v)?;
            }
        }
    }
    Ok(())
}

/// Check that a value is finite and strictly positive, naming the field when it is not.
pub fn check_positive(field: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::invalid(
            field,
            number(value),
            "must be finite and > 0",
        ))
    }
}

/// Check that a value is finite and within `lo ..= hi`, naming the field,
/// the value and the range when it is not; `unit` follows the bounds in the
/// message.
pub fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), ModelError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(ModelError::invalid(
            field,
            number(value),
            &format!("must be within [{}, {}]{unit}", number(lo), number(hi)),
        ))
    }
}

/// Check that a value is finite and not negative, naming the field when it is not.
pub fn check_nonnegative(field: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ModelError::invalid(
            field,
            number(value),
            "must be finite and >= 0",
        ))
    }
}
