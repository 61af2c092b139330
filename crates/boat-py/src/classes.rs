//! `Scenario` and `Result`: immutable wrappers of the crates' serde types.
//!
//! Attributes are read-only views converted on access (structured values as
//! dicts in the file format, trajectories as numpy arrays). Both pickle as
//! their JSON text, through `from_json`.

use boat_sqp::{PlanError, Scenario, SolveResult};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyTuple, PyType};

use crate::convert::{
    parse, rows_to_numpy, scenario_from_dict, scenario_from_file, scenario_from_json, to_py,
};
use crate::errors::ScenarioError;

/// One planning problem in the scenario format of SCENARIO.md.
///
/// Build it with ``Scenario.from_file(path)``, ``Scenario.from_dict(d)`` or
/// ``Scenario.from_json(text)``; every field is checked on the way in and an
/// invalid one raises ``ScenarioError`` naming the field and the value. A
/// Scenario is immutable: to change it, edit ``to_dict()`` and build anew.
#[pyclass(module = "boatsqp._boatsqp", name = "Scenario", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Read and validate a scenario file (str or os.PathLike).
    #[classmethod]
    fn from_file(cls: &Bound<'_, PyType>, path: std::path::PathBuf) -> PyResult<Self> {
        let py = cls.py();
        Ok(PyScenario {
            inner: scenario_from_file(py, &path)?,
        })
    }

    /// Validate a dict in the scenario file format (numpy arrays allowed as lists).
    #[classmethod]
    fn from_dict(_cls: &Bound<'_, PyType>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(PyScenario {
            inner: scenario_from_dict(data)?,
        })
    }

    /// Parse and validate JSON text in the scenario file format.
    #[classmethod]
    fn from_json(cls: &Bound<'_, PyType>, text: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: scenario_from_json(cls.py(), text, false)?,
        })
    }

    /// The scenario as a dict in the file format (``from_dict`` round-trips it).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    /// The scenario as JSON text in the file format.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Free-text name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// Boat parameters (MODEL.md) as a dict, every key present.
    #[getter]
    fn boat<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.boat)
    }

    /// The hull as given (``{"shape": ...}``), or None for the default disc of radius width/2.
    #[getter]
    fn hull<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.hull)
    }

    /// The current field as a dict (``{"kind": ...}``).
    #[getter]
    fn current<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.current)
    }

    /// Start state ``[x, y, theta, vx, vy, omega]``, shape (6,).
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.start.to_vec().into_pyarray(py)
    }

    /// Goal state as a list of 6 entries; None leaves a component free.
    #[getter]
    fn goal(&self) -> Vec<Option<f64>> {
        self.inner.goal.to_vec()
    }

    /// Per-component goal tolerance, shape (6,).
    #[getter]
    fn goal_tolerance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.goal_tolerance.to_vec().into_pyarray(py)
    }

    /// The horizon as a dict: ``{"steps": N, "dt": ...}``.
    #[getter]
    fn horizon<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.horizon)
    }

    /// Number of steps N (N + 1 knots).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.horizon.steps
    }

    /// Step length in seconds (with ``horizon["free_time"]``: the one the
    /// solve starts from).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.horizon.dt
    }

    /// Input bounds as a dict: ``{"thrust": ..., "thrust_angle": ...}``,
    /// with ``reverse_thrust``, ``thrust_rate`` and ``thrust_angle_rate``
    /// when they are set.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.limits)
    }

    /// ``[F, delta]`` the actuators hold at the start (for the rate limits
    /// of the first step), or ``None`` when the first input is free.
    #[getter]
    fn start_inputs(&self) -> Option<[f64; 2]> {
        self.inner.start_inputs
    }

    /// Obstacles as a list of dicts in the file format.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.obstacles)
    }

    /// Extra margin in metres between hull and obstacles.
    #[getter]
    fn clearance(&self) -> f64 {
        self.inner.clearance
    }

    /// Cost weights as a dict.
    #[getter]
    fn costs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.costs)
    }

    /// Solver settings as a dict, every setting present.
    #[getter]
    fn solver<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.solver)
    }

    fn __repr__(&self) -> String {
        let kind = serde_json::to_value(&self.inner.current)
            .ok()
            .and_then(|v| v.get("kind").and_then(|k| k.as_str().map(str::to_string)))
            .unwrap_or_default();
        format!(
            "Scenario(name={:?}, steps={}, dt={}, current={:?}, obstacles={})",
            self.inner.name,
            self.inner.horizon.steps,
            self.inner.horizon.dt,
            kind,
            self.inner.obstacles.len()
        )
    }

    /// Pickle as JSON text, rebuilt by ``Scenario.from_json``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let rebuild = slf.get_type().getattr("from_json")?;
        Ok((rebuild, PyTuple::new(py, [slf.get().inner.to_json()])?))
    }
}

/// What ``solve`` returns: the trajectory, its residuals, the history and,
/// when no solution was found, the diagnosis.
///
/// ``success`` is true only when the trajectory meets every constraint to the
/// solver's tolerance; otherwise ``status`` says why the solve ended and
/// ``diagnosis`` lists the constraints that stay violated.
#[pyclass(module = "boatsqp._boatsqp", name = "Result", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PyPlan {
    pub(crate) inner: SolveResult,
}

#[pymethods]
impl PyPlan {
    /// Parse JSON text in the result format (a result file).
    #[classmethod]
    fn from_json(_cls: &Bound<'_, PyType>, text: &str) -> PyResult<Self> {
        let inner = parse::<SolveResult>(text)
            .map_err(|msg| ScenarioError::new_err(format!("cannot parse result: {msg}")))?;
        inner.check_shape().map_err(|e| {
            // a result's field, not a scenario's: without "invalid scenario"
            let what = match e {
                PlanError::Scenario(m) => m.to_string(),
                other => other.to_string(),
            };
            ScenarioError::new_err(format!("cannot parse result: {what}"))
        })?;
        Ok(PyPlan { inner })
    }

    /// Build from a dict in the result format (what ``to_dict`` gives).
    #[classmethod]
    fn from_dict(cls: &Bound<'_, PyType>, data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = crate::convert::json_text(data, "result")?;
        PyPlan::from_json(cls, &text)
    }

    /// The result as a dict in the result format.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    /// The scenario this result was solved from (a Scenario, a dict or a
    /// path), with every goal tolerance its diagnosis names widened by the
    /// reported amount plus a small margin: what the closest plan gave up,
    /// as a Scenario that it solves. Unchanged for a successful result; a
    /// scenario of another name or number of steps raises ScenarioError.
    fn relaxed_scenario(&self, scenario: &Bound<'_, PyAny>) -> PyResult<PyScenario> {
        let sc = crate::scenario_arg(scenario)?;
        let inner = self
            .inner
            .relaxed_scenario(&sc)
            .map_err(|e| crate::errors::plan_error(scenario.py(), e))?;
        Ok(PyScenario { inner })
    }

    /// The result as JSON text in the result format.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// True only when the trajectory satisfies every constraint to tolerance.
    #[getter]
    fn success(&self) -> bool {
        self.inner.success
    }

    /// Why the solve ended: ``converged``, ``infeasible``, ``max_iterations``,
    /// ``time_limit``, ``numerical_error`` or ``cancelled`` (an interrupted
    /// solve; Python raises KeyboardInterrupt instead of returning it).
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }

    /// One line for a person.
    #[getter]
    fn message(&self) -> &str {
        &self.inner.message
    }

    /// Step length in seconds (with ``free_time``: the one the solver chose).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }

    /// Total time of the plan, ``N * dt`` seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.inputs.len() as f64 * self.inner.dt
    }

    /// Knot times, shape (N + 1,).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.times.clone().into_pyarray(py)
    }

    /// States ``[x, y, theta, vx, vy, omega]`` at the knots, shape (N + 1, 6).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.states)
    }

    /// Inputs ``[F, delta]`` over the steps, shape (N, 2).
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.inputs)
    }

    /// SCP iterations used.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Wall-clock time of the solve, seconds.
    #[getter]
    fn solve_time(&self) -> f64 {
        self.inner.solve_time
    }

    /// Cost of the returned trajectory (0 without cost terms).
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }

    /// Largest absolute transcription residual over all knots and components.
    #[getter]
    fn max_defect(&self) -> f64 {
        self.inner.max_defect
    }

    /// Smallest hull-to-obstacle distance over the knots (None without obstacles).
    #[getter]
    fn min_clearance(&self) -> Option<f64> {
        self.inner.min_clearance
    }

    /// With no solution and a fixed horizon too short: the duration in
    /// seconds at which the problem solves, found by a free-time solve
    /// (the diagnosis' ``horizon`` entry); else None.
    #[getter]
    fn feasible_horizon(&self) -> Option<f64> {
        self.inner.feasible_horizon()
    }

    /// Smallest distance over the motion between knots, when checked.
    #[getter]
    fn min_swept_clearance(&self) -> Option<f64> {
        self.inner.min_swept_clearance
    }

    /// The returned plan's relative first-order optimality (KKT) residual:
    /// costed problems with a verified plan (either transcription); else None.
    #[getter]
    fn kkt(&self) -> Option<f64> {
        self.inner.kkt
    }

    /// One dict per SCP iteration (cost, defect, violation, trust weight, ...).
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.history)
    }

    /// One dict per violated constraint: kind, index, knots, size, message.
    #[getter]
    fn diagnosis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.diagnosis)
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Result(name={:?}, status={:?}, success={}, iterations={}, cost={}, max_defect={:e})",
            r.name,
            r.status.as_str(),
            if r.success { "True" } else { "False" },
            r.iterations,
            r.cost,
            r.max_defect
        )
    }

    /// Pickle as JSON text, rebuilt by ``Result.from_json``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let rebuild = slf.get_type().getattr("from_json")?;
        Ok((rebuild, PyTuple::new(py, [slf.get().inner.to_json()])?))
    }
}
