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
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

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
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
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

/// How often a waiting call lets Python run its signal handlers.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Stack of the threads that solve: as large as a main thread's, so that a
/// solve behaves the same wherever it runs.
pub(crate) const SOLVE_STACK: usize = 8 << 20;

/// Run `f` on a thread of its own while this one waits with the GIL released,
/// waking every 50 ms to run Python's signal handlers: Ctrl-C raises
/// `KeyboardInterrupt` at once instead of after the solve. A Rust panic in
/// `f` becomes a [`SolverError`].
///
/// `cancel` is set when the wait is interrupted: the solves hold it as a
/// [`boat_sqp::CancelToken`] and stop within one subproblem (`solve_many`
/// also starts no further scenario); their results are dropped.
pub(crate) fn interruptible<T, F>(
    py: Python<'_>,
    cancel: Option<Arc<AtomicBool>>,
    f: F,
) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> T + Send + 'static,
{
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("boatsqp-solve".into())
        .stack_size(SOLVE_STACK)
        .spawn(move || {
            // the receiver is gone only after an interrupt: nobody wants the result
            let _ = tx.send(catch_unwind(AssertUnwindSafe(f)));
        })
        .map_err(|e| SolverError::new_err(format!("cannot start a solve thread: {e}")))?;
    let mut rx = rx;
    loop {
        // the receiver is not Sync: move it into the detached wait and back
        let (got, back) = py.detach(move || (rx.recv_timeout(SIGNAL_POLL), rx));
        rx = back;
        match got {
            Ok(Ok(value)) => return Ok(value),
            Ok(Err(payload)) => {
                return Err(SolverError::new_err(format!(
                    "the planner panicked: {}",
                    panic_message(&*payload)
                )))
            }
            Err(RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    if let Some(flag) = &cancel {
                        flag.store(true, Ordering::Relaxed);
                    }
                    return Err(interrupt);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(SolverError::new_err(
                    "the solve thread ended without a result",
                ))
            }
        }
    }
}

/// Apply `f` to every item on a pool of `threads` threads (all cores when
/// `None`; never more than the cores, [`boat_sqp::budget::pool_threads`]),
/// results in the order of the items; a panic in one item becomes
/// `Err` with its message for that item only. With one thread everything
/// runs in turn on that thread (nested `rayon::join`s included).
pub(crate) fn run_batch<T, R, F>(
    items: Vec<T>,
    threads: Option<usize>,
    f: F,
) -> Result<Vec<Result<R, String>>, String>
where
    T: Send,
    R: Send,
    F: Fn(T) -> R + Sync + Send,
{
    use rayon::prelude::*;
    let n = boat_sqp::budget::pool_threads(threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .stack_size(SOLVE_STACK)
        .thread_name(|i| format!("boatsqp-{i}"))
        .build()
        .map_err(|e| format!("cannot start {n} solve threads: {e}"))?;
    Ok(pool.install(|| {
        items
            .into_par_iter()
            .map(|item| {
                catch_unwind(AssertUnwindSafe(|| f(item)))
                    .map_err(|payload| panic_message(&*payload))
            })
            .collect()
    }))
}
