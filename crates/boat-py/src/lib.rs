//! The Python module `boatsqp._boatsqp`: a thin skin over `boat-dynamics`
//! and `boat-sqp`.
//!
//! The one idea: Python never re-types a Rust struct. Scenarios, boats,
//! currents and settings cross as dicts in the file format through the
//! crates' own strict serde parsing (`convert`); trajectories cross as
//! numpy arrays. Every solve and simulation runs with the GIL released and
//! behind `catch_unwind`, so a Rust panic reaches Python as a `SolverError`
//! (`errors`); solves run on a thread of their own so that Ctrl-C interrupts
//! the wait, and `solve_many` spreads a list over a rayon pool. The pure-Python package beside it (`python/boatsqp`) adds
//! the plots and the command line.

mod classes;
mod convert;
mod errors;
mod montecarlo;

use boat_dynamics::simulate::{simulate as rollout, Integrator, MAX_RK4_STEPS};
use boat_dynamics::{
    dynamics as model_dynamics, dynamics_and_jacobians, BoatParams, Control, CurrentField, State,
};
use boat_sqp::{Guess, Scenario};
use numpy::ndarray::{Array2, ArrayD, Zip};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::classes::{PyPlan, PyScenario};
use crate::convert::{
    apply_settings, boat_arg, current_arg, matrix, rows_to_numpy, scenario_from_dict,
    scenario_from_file, vector, ArrayArg,
};
use crate::errors::{
    detached, interruptible, model_error, plan_error, run_batch, ScenarioError, SolverError,
};

/// Default Dormand-Prince tolerances of `simulate(method="dopri5")`: well
/// below the forward-Euler defects the planner works with (1e-7), still
/// only tens of steps per 0.5 s interval for the boat's time scales.
const DOPRI5_RTOL: f64 = 1e-9;
const DOPRI5_ATOL: f64 = 1e-9;

/// The scenario argument of `solve`: a Scenario, a dict, or a path.
pub(crate) fn scenario_arg(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = obj.cast::<PyScenario>() {
        return Ok(s.get().inner.clone());
    }
    if obj.is_instance_of::<PyDict>() {
        return scenario_from_dict(obj);
    }
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        let path: std::path::PathBuf = obj.extract()?;
        return scenario_from_file(obj.py(), &path);
    }
    Err(PyTypeError::new_err(format!(
        "scenario must be a Scenario, a dict or a path, not {}",
        obj.get_type().name()?
    )))
}

/// A warm start: an earlier Result or a `(states, inputs)` pair.
fn guess_arg(obj: &Bound<'_, PyAny>, steps: usize) -> PyResult<Guess> {
    let (states, inputs, dt) = if let Ok(r) = obj.cast::<PyPlan>() {
        let r = &r.get().inner;
        let py = obj.py();
        (
            rows_to_numpy(py, &r.states).into_any(),
            rows_to_numpy(py, &r.inputs).into_any(),
            Some(r.dt),
        )
    } else if let Ok((s, u)) = obj.extract::<(Bound<'_, PyAny>, Bound<'_, PyAny>)>() {
        (s, u, None)
    } else {
        return Err(PyTypeError::new_err(format!(
            "initial_guess must be a guess kind (str), a (states, inputs) pair or a Result, not {}",
            obj.get_type().name()?
        )));
    };
    let states: ArrayArg<'_> = states.extract()?;
    let inputs: ArrayArg<'_> = inputs.extract()?;
    Ok(Guess {
        states: matrix::<6>(&states, "initial_guess states", Some(steps + 1))?
            .into_iter()
            .map(State::from)
            .collect(),
        inputs: matrix::<2>(&inputs, "initial_guess inputs", Some(steps))?
            .into_iter()
            .map(Control::from)
            .collect(),
        dt,
    })
}

/// Plan a trajectory.
///
/// ``scenario`` is a Scenario, a dict in the scenario format, or a path to a
/// scenario file. Keyword ``settings`` override the scenario's solver settings
/// (``max_iterations=50``, ``verbose=True``, ...); an unknown one raises
/// ScenarioError naming it. ``initial_guess`` is a guess kind
/// (``"straight_line"``, ``"two_phase"``, ``"obstacle_aware"``, ``"astern"``,
/// ``"let_by"``), a
/// ``(states, inputs)`` pair of arrays of shapes (N + 1, 6) and (N, 2), or an
/// earlier Result, for a warm start. The GIL is released while solving, and
/// Ctrl-C raises KeyboardInterrupt at once (the interrupted solve is
/// cancelled and stops in the background within one subproblem).
///
/// Returns a Result whether or not a solution was found: check ``success``.
#[pyfunction]
#[pyo3(signature = (scenario, *, initial_guess=None, **settings))]
fn solve(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    initial_guess: Option<&Bound<'_, PyAny>>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyPlan> {
    let mut sc = scenario_arg(scenario)?;
    let mut overrides = Vec::new();
    if let Some(d) = settings {
        for (k, v) in d.iter() {
            overrides.push((k.extract::<String>()?, v));
        }
    }
    let mut guess = None;
    match initial_guess {
        Some(g) if g.is_instance_of::<PyString>() => {
            overrides.push(("initial_guess".to_string(), g.clone()));
        }
        Some(g) if !g.is_none() => guess = Some(guess_arg(g, sc.horizon.steps)?),
        _ => {}
    }
    apply_settings(py, &mut sc.solver, &overrides)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let token = boat_sqp::CancelToken::from_flag(Arc::clone(&cancel));
    let result = interruptible(py, Some(cancel), move || {
        boat_sqp::solve_cancellable(&sc, guess, &token)
    })?;
    result
        .map(|inner| PyPlan { inner })
        .map_err(|e| plan_error(py, e))
}

/// The same exception as `err` (a ScenarioError keeps its ``field`` and
/// ``value``), its message prefixed with ``scenarios[i]: ``, ``index`` set
/// to `i`, and `err` as its cause.
fn at_index(py: Python<'_>, i: usize, err: PyErr) -> PyErr {
    let old = err.value(py);
    let text = format!("scenarios[{i}]: {old}");
    let Ok(new) = err.get_type(py).call1((text,)) else {
        return err;
    };
    for attr in ["field", "value"] {
        if let Ok(v) = old.getattr(attr) {
            // setting attributes on a fresh exception instance cannot fail in practice
            let _ = new.setattr(attr, v);
        }
    }
    let _ = new.setattr("index", i);
    let new = PyErr::from_value(new);
    new.set_cause(py, Some(err));
    new
}

/// Plan many scenarios in parallel; results in the order given.
///
/// ``scenarios`` is a sequence of Scenarios, dicts or paths (as for
/// ``solve``); keyword ``settings`` apply to every one (an initial guess
/// only as a kind, e.g. ``initial_guess="straight_line"``). ``threads`` is
/// the number of solve threads: None uses every core, 1 solves one after
/// another; never more than the cores are started.
/// Each result is the one ``solve`` gives for that scenario (the
/// same trajectory, bit for bit, unless a time limit cuts a solve short).
///
/// A scenario that is invalid raises ScenarioError naming its index
/// (``scenarios[3]: invalid boat.mass = -1: ...``, attribute ``index``)
/// before anything is solved; a failure inside the planner, a Rust panic
/// included, raises SolverError naming the index. The GIL is released while
/// solving, and Ctrl-C raises KeyboardInterrupt at once: no further scenario
/// is started, and the solves under way end by themselves in the background,
/// each within its ``time_limit``.
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None, **settings))]
fn solve_many(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    threads: Option<convert::Int>,
    settings: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<PyPlan>> {
    if scenarios.is_instance_of::<PyDict>()
        || scenarios.is_instance_of::<PyString>()
        || scenarios.cast::<PyScenario>().is_ok()
        || scenarios.hasattr("__fspath__")?
    {
        return Err(PyTypeError::new_err(format!(
            "scenarios must be a sequence of scenarios (Scenario, dict or path), not one {}; \
             use solve() for a single scenario",
            scenarios.get_type().name()?
        )));
    }
    let threads = threads
        .map(|t| t.within(py, "threads", 1, usize::MAX))
        .transpose()?;
    let mut overrides = Vec::new();
    if let Some(d) = settings {
        for (k, v) in d.iter() {
            overrides.push((k.extract::<String>()?, v));
        }
    }
    let mut batch = Vec::new();
    for (i, item) in scenarios.try_iter()?.enumerate() {
        let item = item?;
        let mut sc = scenario_arg(&item).map_err(|e| at_index(py, i, e))?;
        // the settings are the same for all: an error there is not the scenario's
        apply_settings(py, &mut sc.solver, &overrides)?;
        batch.push(sc);
    }
    // after Ctrl-C, running solves are cancelled and scenarios not yet
    // started are skipped (`None`)
    let cancel = Arc::new(AtomicBool::new(false));
    let token = boat_sqp::CancelToken::from_flag(Arc::clone(&cancel));
    let results = interruptible(py, Some(cancel), move || {
        run_batch(batch, threads, move |sc: Scenario| {
            (!token.is_cancelled()).then(|| boat_sqp::solve_cancellable(&sc, None, &token))
        })
    })?
    .map_err(SolverError::new_err)?;
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| match r {
            Ok(Some(Ok(inner))) => Ok(PyPlan { inner }),
            Ok(Some(Err(e))) => Err(at_index(py, i, plan_error(py, e))),
            Ok(None) => Err(at_index(
                py,
                i,
                SolverError::new_err("cancelled (the batch was interrupted)"),
            )),
            Err(panic) => Err(at_index(
                py,
                i,
                SolverError::new_err(format!("the planner panicked: {panic}")),
            )),
        })
        .collect()
}

/// The arguments `dynamics` and `jacobians` share, checked and converted.
fn model_point<'py>(
    py: Python<'py>,
    state: &ArrayArg<'py>,
    control: &ArrayArg<'py>,
    boat: Option<&Bound<'py, PyAny>>,
    current: Option<&Bound<'py, PyAny>>,
    t: f64,
) -> PyResult<(State, Control, BoatParams, CurrentField)> {
    let x = vector::<6>(state, "state")?;
    let u = vector::<2>(control, "control")?;
    finite(py, "state", &x)?;
    finite(py, "control", &u)?;
    finite(py, "t", &[t])?;
    Ok((
        State::from(x),
        Control::from(u),
        boat_arg(py, boat)?,
        current_arg(py, current)?,
    ))
}

/// A ScenarioError naming `name` (`name[i]` for more than one value) and
/// the value where one of `values` is NaN or infinite: the model would
/// answer NaN.
fn finite(py: Python<'_>, name: &str, values: &[f64]) -> PyResult<()> {
    for (i, &v) in values.iter().enumerate() {
        let field = if values.len() == 1 {
            name.to_string()
        } else {
            format!("{name}[{i}]")
        };
        boat_dynamics::check_finite(&field, v).map_err(|e| model_error(py, &e))?;
    }
    Ok(())
}

/// A ScenarioError naming the state where the model's answer at `(x, u)`
/// is not finite: finite states far beyond any boat's (1e300 m/s) gave
/// inf and NaN derivatives.
fn finite_answer<'a>(
    py: Python<'_>,
    what: &str,
    mut out: impl Iterator<Item = &'a f64>,
    x: &State,
    u: &Control,
) -> PyResult<()> {
    if out.all(|v| v.is_finite()) {
        return Ok(());
    }
    let e = boat_dynamics::ModelError::invalid(
        "state",
        format!("{:?}", x.as_slice()),
        &format!(
            "the model's {what} at this state and control {:?} are not finite numbers: beyond the model's range",
            u.as_slice()
        ),
    );
    Err(model_error(py, &e))
}

/// ``dx/dt = f(x, u, t)`` of MODEL.md, shape (6,).
///
/// ``state`` is ``[x, y, theta, vx, vy, omega]``, ``control`` ``[F, delta]``;
/// ``boat`` and ``current`` are dicts in the scenario format (default:
/// Table I and still water).
#[pyfunction]
#[pyo3(signature = (state, control, boat=None, current=None, t=0.0))]
fn dynamics<'py>(
    py: Python<'py>,
    state: ArrayArg<'py>,
    control: ArrayArg<'py>,
    boat: Option<&Bound<'py, PyAny>>,
    current: Option<&Bound<'py, PyAny>>,
    t: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (x, u, p, cf) = model_point(py, &state, &control, boat, current, t)?;
    let f = model_dynamics(&p, &cf, &x, &u, t);
    finite_answer(py, "dynamics", f.iter(), &x, &u)?;
    Ok(f.iter().copied().collect::<Vec<f64>>().into_pyarray(py))
}

/// The Jacobians ``A = df/dx`` (6, 6) and ``B = df/du`` (6, 2) of ``dynamics``.
#[pyfunction]
#[pyo3(signature = (state, control, boat=None, current=None, t=0.0))]
#[allow(clippy::type_complexity)]
fn jacobians<'py>(
    py: Python<'py>,
    state: ArrayArg<'py>,
    control: ArrayArg<'py>,
    boat: Option<&Bound<'py, PyAny>>,
    current: Option<&Bound<'py, PyAny>>,
    t: f64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let (x, u, p, cf) = model_point(py, &state, &control, boat, current, t)?;
    let (_, a, b) = dynamics_and_jacobians(&p, &cf, &x, &u, t);
    finite_answer(py, "jacobians", a.iter().chain(b.iter()), &x, &u)?;
    let a = Array2::from_shape_fn((6, 6), |(i, j)| a[(i, j)]);
    let b = Array2::from_shape_fn((6, 2), |(i, j)| b[(i, j)]);
    Ok((a.into_pyarray(py), b.into_pyarray(py)))
}

/// Roll ``inputs`` (N, 2) forward from ``start`` (6,) with steps of ``dt``,
/// inputs held over each step. Returns ``(times, states)`` of shapes (N + 1,)
/// and (N + 1, 6).
///
/// ``method`` is ``"rk4"`` (fixed step, ``substeps`` per input step, default
/// 10) or ``"dopri5"`` (adaptive Dormand-Prince 5(4), ``rtol`` and ``atol``,
/// default 1e-9 each). The GIL is released while integrating.
#[pyfunction]
#[pyo3(signature = (start, inputs, dt, boat=None, current=None, method="rk4", *, substeps=None, rtol=None, atol=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn simulate<'py>(
    py: Python<'py>,
    start: ArrayArg<'py>,
    inputs: ArrayArg<'py>,
    dt: f64,
    boat: Option<&Bound<'py, PyAny>>,
    current: Option<&Bound<'py, PyAny>>,
    method: &str,
    substeps: Option<convert::Int>,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)> {
    let integrator = match method {
        "rk4" => {
            if rtol.is_some() || atol.is_some() {
                return Err(ScenarioError::new_err(
                    "rtol and atol apply to method=\"dopri5\", not \"rk4\"",
                ));
            }
            let Integrator::Rk4 { substeps: default } = Integrator::default() else {
                unreachable!("the default integrator is RK4")
            };
            Integrator::Rk4 {
                substeps: match substeps {
                    Some(n) => n.within(py, "substeps", 1, MAX_RK4_STEPS)?,
                    None => default,
                },
            }
        }
        "dopri5" => {
            if substeps.is_some() {
                return Err(ScenarioError::new_err(
                    "substeps applies to method=\"rk4\", not \"dopri5\"",
                ));
            }
            Integrator::Dopri5 {
                rtol: rtol.unwrap_or(DOPRI5_RTOL),
                atol: atol.unwrap_or(DOPRI5_ATOL),
            }
        }
        other => {
            return Err(ScenarioError::new_err(format!(
                "method must be \"rk4\" or \"dopri5\", not {other:?}"
            )))
        }
    };
    let x0 = State::from(vector::<6>(&start, "start")?);
    let us: Vec<Control> = matrix::<2>(&inputs, "inputs", None)?
        .into_iter()
        .map(Control::from)
        .collect();
    let p = boat_arg(py, boat)?;
    let cf = current_arg(py, current)?;
    let traj = detached(py, move || rollout(&p, &cf, &x0, &us, dt, integrator))?
        .map_err(|e| model_error(py, &e))?;
    let states: Vec<[f64; 6]> = traj.states.iter().map(|s| (*s).into()).collect();
    Ok((traj.times.into_pyarray(py), rows_to_numpy(py, &states)))
}

/// The water's velocity ``(cx, cy)`` at points ``(x, y)`` and time ``t``.
///
/// ``current`` is a dict in the scenario format (None: still water); ``x``
/// and ``y`` are numbers or arrays, broadcast against each other. Returns two
/// arrays of the broadcast shape (0-d for scalar input).
#[pyfunction]
#[pyo3(signature = (current, x, y, t=0.0))]
#[allow(clippy::type_complexity)]
fn current_at<'py>(
    py: Python<'py>,
    current: Option<&Bound<'py, PyAny>>,
    x: ArrayArg<'py>,
    y: ArrayArg<'py>,
    t: f64,
) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
    let cf = current_arg(py, current)?;
    finite(py, "t", &[t])?;
    let both = py
        .import("numpy")?
        .call_method1("broadcast_arrays", (&**x, &**y))
        .map_err(|e| {
            ScenarioError::new_err(format!(
                "x and y do not broadcast: shapes {} and {} ({})",
                convert::shape_text(x.as_array().shape()),
                convert::shape_text(y.as_array().shape()),
                e.value(py)
            ))
        })?;
    let xb: PyReadonlyArrayDyn<'py, f64> = both.get_item(0)?.extract()?;
    let yb: PyReadonlyArrayDyn<'py, f64> = both.get_item(1)?.extract()?;
    for (name, a) in [("x", &xb), ("y", &yb)] {
        if let Some(&v) = a.as_array().iter().find(|v| !v.is_finite()) {
            finite(py, name, &[v])?;
        }
    }
    let v: ArrayD<(f64, f64)> =
        Zip::from(&xb.as_array())
            .and(&yb.as_array())
            .map_collect(|&px, &py_| {
                let c = cf.velocity(px, py_, t);
                (c.x, c.y)
            });
    if v.iter().any(|c| !(c.0.is_finite() && c.1.is_finite())) {
        // a tidal phase far beyond the period's precision (t = 1e308 for
        // a period of 1 s): as dynamics() would, name it
        return Err(model_error(
            py,
            &boat_dynamics::ModelError::invalid(
                "t",
                boat_dynamics::number(t),
                "the current is not finite at this time",
            ),
        ));
    }
    Ok((
        v.mapv(|c| c.0).into_pyarray(py),
        v.mapv(|c| c.1).into_pyarray(py),
    ))
}

/// Raise a Rust panic behind the guard of ``solve`` (``guard="solve"``),
/// ``simulate`` (``"simulate"``) or ``solve_many`` (``"solve_many"``: the
/// third of four tasks panics). For the tests: it must arrive as SolverError.
#[pyfunction]
#[pyo3(signature = (message, guard="solve", threads=None))]
fn _panic(py: Python<'_>, message: String, guard: &str, threads: Option<usize>) -> PyResult<()> {
    match guard {
        "solve" => interruptible(py, None, move || -> () { panic!("{message}") }),
        "simulate" => detached(py, move || -> () { panic!("{message}") }),
        "solve_many" => {
            let results = interruptible(py, None, move || {
                run_batch((0..4).collect(), threads, |i: usize| {
                    if i == 2 {
                        panic!("{message}")
                    }
                    i
                })
            })?
            .map_err(SolverError::new_err)?;
            for (i, r) in results.into_iter().enumerate() {
                if let Err(panic) = r {
                    return Err(at_index(
                        py,
                        i,
                        SolverError::new_err(format!("the planner panicked: {panic}")),
                    ));
                }
            }
            Ok(())
        }
        other => Err(PyValueError::new_err(format!(
            "guard must be \"solve\", \"simulate\" or \"solve_many\", not {other:?}"
        ))),
    }
}

#[pymodule]
fn _boatsqp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    let scenario_error = py.get_type::<ScenarioError>();
    scenario_error.setattr("field", py.None())?;
    scenario_error.setattr("value", py.None())?;
    m.add("ScenarioError", scenario_error)?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PyPlan>()?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(solve_many, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(jacobians, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(current_at, m)?)?;
    montecarlo::register(m)?;
    // a test hook, kept out of `__all__`
    m.setattr("_panic", wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}
