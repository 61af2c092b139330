//! The Monte Carlo functions behind `boatsqp.monte_carlo` (python/boatsqp/montecarlo.py).
//!
//! The one idea: a campaign crosses the boundary as JSON text (validated
//! here once, by the crate's own types), so that the pure-Python driver can
//! hand it, with the scenario's JSON and the plan, to rayon threads or to a
//! Dask cluster's workers alike; the outcomes come back as JSON text in run
//! order and are summed up by the crate's [`summarize`], wherever they ran.

use boat_sqp::montecarlo::{
    nominal_plan, run_many, summarize, Campaign, RunOutcome, MAX_RUNS, MAX_SUBSTEPS,
};
use boat_sqp::noise::NoiseSpec;
use boat_sqp::rollout::Controller;
use pyo3::prelude::*;

use crate::classes::PyPlan;
use crate::convert::{json_text, parse, parse_within, Int};
use crate::errors::{interruptible, plan_error, ScenarioError, SolverError};
use crate::scenario_arg;

/// A campaign's JSON text, every field checked: the controller by name
/// (``open_loop``, ``lqr``, ``mpc``), ``noise`` a dict of ``NoiseSpec``
/// fields (missing ones take their defaults), ``arrival`` six tolerances
/// or None, ``aim`` six fractions or None (the default).
#[pyfunction]
#[pyo3(signature = (controller, runs, noise, seed, replan_every, arrival, substeps, margin, aim, keep_paths))]
#[allow(clippy::too_many_arguments)]
fn _campaign(
    py: Python<'_>,
    controller: &str,
    runs: Int,
    noise: Option<&Bound<'_, PyAny>>,
    seed: Int,
    replan_every: f64,
    arrival: Option<[f64; 6]>,
    substeps: Int,
    margin: f64,
    aim: Option<[f64; 6]>,
    keep_paths: bool,
) -> PyResult<String> {
    let controller = Controller::parse(controller, replan_every).map_err(|e| plan_error(py, e))?;
    let noise: NoiseSpec = match noise {
        Some(n) if !n.is_none() => {
            parse_within(&json_text(n, "noise")?, "noise").map_err(ScenarioError::new_err)?
        }
        _ => NoiseSpec::default(),
    };
    let seed = seed.within(py, "seed", 0, u64::MAX)?;
    let c = Campaign {
        controller,
        runs: runs.within(py, "runs", 1, MAX_RUNS)?,
        noise,
        seed,
        arrival,
        substeps: substeps.within(py, "substeps", 1, MAX_SUBSTEPS)?,
        margin,
        aim: aim.unwrap_or(boat_sqp::montecarlo::AIM),
        keep_paths,
    };
    c.validate().map_err(|e| plan_error(py, e))?;
    serde_json::to_string(&c).map_err(|e| SolverError::new_err(e.to_string()))
}

fn campaign_of(text: &str) -> PyResult<Campaign> {
    parse(text).map_err(|m| ScenarioError::new_err(format!("campaign: {m}")))
}

/// The campaign's nominal plan of ``scenario`` (its planning scenario solved).
#[pyfunction]
fn _monte_carlo_plan(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    campaign: &str,
) -> PyResult<PyPlan> {
    let sc = scenario_arg(scenario)?;
    let c = campaign_of(campaign)?;
    interruptible(py, None, move || nominal_plan(&sc, &c))?
        .map(|inner| PyPlan { inner })
        .map_err(|e| plan_error(py, e))
}

/// The outcomes of runs ``runs`` of the campaign on ``plan``, as JSON text
/// (a list in the order of ``runs``), on ``threads`` rayon threads.
#[pyfunction]
#[pyo3(signature = (scenario, plan, campaign, runs, threads=None))]
fn _monte_carlo_runs(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    plan: &PyPlan,
    campaign: &str,
    runs: Vec<u64>,
    threads: Option<Int>,
) -> PyResult<String> {
    let sc = scenario_arg(scenario)?;
    let c = campaign_of(campaign)?;
    let threads = threads
        .map(|t| t.within(py, "threads", 1, usize::MAX))
        .transpose()?;
    let plan = plan.inner.clone();
    let outcomes = interruptible(py, None, move || {
        let problem = sc.resolve()?;
        run_many(&problem, &plan, &c, &runs, threads, &|_| {})
    })?
    .map_err(|e| plan_error(py, e))?;
    serde_json::to_string(&outcomes).map_err(|e| SolverError::new_err(e.to_string()))
}

/// The summary (JSON text) of outcomes given as JSON text.
#[pyfunction]
fn _monte_carlo_summary(outcomes: &str) -> PyResult<String> {
    let o: Vec<RunOutcome> =
        parse(outcomes).map_err(|m| ScenarioError::new_err(format!("outcomes: {m}")))?;
    serde_json::to_string(&summarize(&o)).map_err(|e| SolverError::new_err(e.to_string()))
}

/// Register the functions on the module (as attributes: private, out of `__all__`).
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.setattr("_campaign", wrap_pyfunction!(_campaign, m)?)?;
    m.setattr("_monte_carlo_plan", wrap_pyfunction!(_monte_carlo_plan, m)?)?;
    m.setattr("_monte_carlo_runs", wrap_pyfunction!(_monte_carlo_runs, m)?)?;
    m.setattr(
        "_monte_carlo_summary",
        wrap_pyfunction!(_monte_carlo_summary, m)?,
    )?;
    Ok(())
}
