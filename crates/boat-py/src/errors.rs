//! The Python exceptions and the one place where Rust errors become them.
//!
//! Each error kind of the crates has its own exception: a bad input
//! (`PlanError::Scenario`, `Parse`, `Io`, any `ModelError`) is a
//! [`ScenarioError`], a `ValueError`; a failure no input should cause
//! (`PlanError::Internal`, or a Rust panic caught at the boundary) is a
//! [`SolverError`], a `RuntimeError`. A file that cannot be read is a
//! `ScenarioError` too, not an `OSError`, so that one `except
//! boatsqp.ScenarioError` covers every bad input.

use std::panic::{catch_unwind, AssertUnwindSafe};

use boat_dynamics::ModelError;
use boat_sqp::PlanError;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    boatsqp,
    ScenarioError,
    PyValueError,
    "A scenario, boat, current, setting or argument is invalid.\n\n\
     The message names the field and the value (``invalid boat.mass = -1: ...``,\n\
     ``unknown field `max_iter` ...``). Where the error concerns one field,\n\
     ``field`` holds its dotted path and ``value`` the offending value as text;\n\
     both are ``None`` otherwise."
);
create_exception!(
    boatsqp,
    SolverError,
    PyRuntimeError,
    "A failure inside the planner that no input should cause, including a Rust\n\
     panic caught at the boundary. Please report it with the scenario."
);

/// A [`ScenarioError`] for one field, with `field` and `value` set on the exception.
pub(crate) fn model_error(py: Python<'_>, e: &ModelError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    if let ModelError::InvalidParameter { field, value, .. } = e {
        let exc = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail in practice;
        // if it did, the message still names the field.
        let _ = exc.setattr("field", field);
        let _ = exc.setattr("value", value);
    }
    err
}

/// The exception for a planner error.
pub(crate) fn plan_error(py: Python<'_>, e: PlanError) -> PyErr {
    match e {
        PlanError::Scenario(m) => model_error(py, &m),
        PlanError::Parse(_) | PlanError::Io { .. } => ScenarioError::new_err(e.to_string()),
        PlanError::Internal(_) => SolverError::new_err(e.to_string()),
        // `PlanError` is non-exhaustive: an unknown kind is the planner's own failure.
        _ => SolverError::new_err(e.to_string()),
    }
}

/// The panic payload as text (`panic!` gives `&str` or `String`).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".to_string())
}

/// Run `f` with the GIL released and a Rust panic turned into a [`SolverError`]
/// (pyo3 would raise its `PanicException`, a `BaseException` that escapes
/// ordinary `except Exception` handlers).
pub(crate) fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|payload| {
            SolverError::new_err(format!(
                "the planner panicked: {}",
                panic_message(&*payload)
            ))
        })
}
