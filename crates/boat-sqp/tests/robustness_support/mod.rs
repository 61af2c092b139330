//! Shared by the robustness tests: an independent check of a returned
//! trajectory (residuals recomputed with `boat_dynamics::dynamics`, never the
//! solver's own `verify` figures) and a watchdog that turns a hang or a panic
//! of the solver into a test failure that names the scenario.

#![allow(dead_code)]

use std::sync::mpsc;
use std::time::{Duration, Instant};

use boat_dynamics::{dynamics, Control, State};
use boat_sqp::geometry::signed_distance;
use boat_sqp::verify::pose_of;
use boat_sqp::{PlanError, Scenario, SolveResult, Transcription};

/// Tolerance of the independent check on defects, goal and clearances.
pub const CHECK_TOL: f64 = 1e-6;

/// Floating-point slack of a recomputed residual `a - b - c`: a few ulps of
/// the terms, so that a trajectory far from the origin is not failed for
/// rounding that the solver's own (differently ordered) sum did not make.
fn rounding(terms: &[f64]) -> f64 {
    8.0 * f64::EPSILON * terms.iter().map(|v| v.abs()).sum::<f64>()
}

/// `a <= b`, false when either is NaN: a residual that cannot be computed fails.
fn at_most(a: f64, b: f64) -> bool {
    a <= b
}

/// Recompute every constraint of `sc` from the trajectory in `r`; `Err`
/// says which one fails and by how much.
pub fn independent_check(sc: &Scenario, r: &SolveResult) -> Result<(), String> {
    let n = sc.horizon.steps;
    let dt = sc.horizon.dt;
    if r.states.len() != n + 1 || r.inputs.len() != n {
        return Err(format!(
            "{} states and {} inputs for N = {n}",
            r.states.len(),
            r.inputs.len()
        ));
    }
    let finite = r.states.iter().flatten().all(|v| v.is_finite())
        && r.inputs.iter().flatten().all(|v| v.is_finite());
    if !finite {
        return Err("the trajectory holds a non-finite number".into());
    }
    let xs: Vec<State> = r.states.iter().map(|s| State::from(*s)).collect();
    let us: Vec<Control> = r.inputs.iter().map(|u| Control::from(*u)).collect();
    for i in 0..6 {
        let d = (xs[0][i] - sc.start[i]).abs();
        if d > CHECK_TOL + rounding(&[sc.start[i]]) {
            return Err(format!("states[0][{i}] is {d:e} off the start"));
        }
    }
    for k in 0..n {
        let t = k as f64 * dt;
        // the transcription the scenario asks for, written out here
        let (f, at) = match sc.solver.transcription {
            Transcription::ForwardEuler => (dynamics(&sc.boat, &sc.current, &xs[k], &us[k], t), k),
            Transcription::BackwardEuler => (
                dynamics(&sc.boat, &sc.current, &xs[k + 1], &us[k], t + dt),
                k + 1,
            ),
        };
        for i in 0..6 {
            let step = f[i] * dt;
            let d = xs[k + 1][i] - xs[k][i] - step;
            let slack = rounding(&[xs[k + 1][i], xs[k][i], step]);
            if !at_most(d.abs(), CHECK_TOL + slack) {
                return Err(format!(
                    "defect {d:e} of component {i} at step {k} (f taken at knot {at})"
                ));
            }
        }
    }
    for i in 0..6 {
        if let Some(g) = sc.goal[i] {
            let miss = (xs[n][i] - g).abs() - sc.goal_tolerance[i];
            if !at_most(miss, CHECK_TOL + rounding(&[g, xs[n][i]])) {
                return Err(format!(
                    "goal component {i}: {} vs {g} (tolerance {})",
                    xs[n][i], sc.goal_tolerance[i]
                ));
            }
        }
    }
    for (k, u) in us.iter().enumerate() {
        let over_f = u[0].abs() - sc.limits.thrust;
        let over_d = u[1].abs() - sc.limits.thrust_angle;
        if !(at_most(over_f, 1e-9 * sc.limits.thrust.max(1.0)) && at_most(over_d, 1e-9)) {
            return Err(format!("input {k} = {u:?} exceeds the limits"));
        }
    }
    let problem = sc
        .resolve()
        .map_err(|e| format!("scenario no longer valid: {e}"))?;
    for (j, o) in problem.obstacles.iter().enumerate() {
        for (k, x) in xs.iter().enumerate() {
            let q = o.pose_at(k as f64 * dt);
            let d = signed_distance(&problem.hull, pose_of(x), &o.collider, q).distance;
            if !at_most(sc.clearance - CHECK_TOL, d) {
                return Err(format!(
                    "obstacles[{j}] at knot {k}: distance {d} < clearance {}",
                    sc.clearance
                ));
            }
            if sc.solver.check_between_knots && k < n {
                // plain samples between knots; the solver's sweep is exact to 1 mm
                for m in 1..10 {
                    let s = m as f64 / 10.0;
                    let xm = x + (xs[k + 1] - x) * s;
                    let qm = o.pose_at((k as f64 + s) * dt);
                    let d = signed_distance(&problem.hull, pose_of(&xm), &o.collider, qm).distance;
                    if !at_most(sc.clearance - 1.1e-3, d) {
                        return Err(format!(
                            "obstacles[{j}] between knots {k} and {}: distance {d} at s = {s}",
                            k + 1
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// What the watchdog saw of one solve.
pub enum Outcome {
    /// `solve` returned (a result or an error) after this many seconds.
    Returned(Box<Result<SolveResult, PlanError>>, f64),
    /// `solve` panicked with this message.
    Panicked(String),
    /// `solve` had not returned when the watchdog gave up.
    Hung,
}

/// Run `boat_sqp::solve` on a thread of its own and wait at most `wait`.
/// A hung solve leaves its thread behind (the test fails anyway).
pub fn watched_solve(sc: &Scenario, wait: Duration) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let sc = sc.clone();
    let handle = std::thread::spawn(move || {
        let t0 = Instant::now();
        let r = boat_sqp::solve(&sc);
        let _ = tx.send((r, t0.elapsed().as_secs_f64()));
    });
    match rx.recv_timeout(wait) {
        Ok((r, secs)) => {
            let _ = handle.join();
            Outcome::Returned(Box::new(r), secs)
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => match handle.join() {
            Err(payload) => Outcome::Panicked(
                payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(no message)".into()),
            ),
            Ok(()) => Outcome::Panicked("the solve thread ended without a result".into()),
        },
        Err(mpsc::RecvTimeoutError::Timeout) => Outcome::Hung,
    }
}

/// The repository's copy of a shipped scenario.
pub fn shipped(name: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.json"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Whether a result is clean: a verified success, or a failure that says why.
pub fn verdict(sc: &Scenario, r: &SolveResult) -> Result<(), String> {
    if r.success {
        independent_check(sc, r).map_err(|why| {
            format!(
                "success == true but the independent check fails: {why}\nstatus {:?}: {}",
                r.status, r.message
            )
        })?;
        if !r.diagnosis.is_empty() {
            return Err(format!("success with a diagnosis: {:?}", r.diagnosis));
        }
    } else if r.diagnosis.is_empty() {
        return Err(format!(
            "a failure ({:?}: {}) without a diagnosis",
            r.status, r.message
        ));
    }
    Ok(())
}

/// Panic unless the result is clean (see [`verdict`]).
pub fn assert_clean(sc: &Scenario, r: &SolveResult) {
    if let Err(why) = verdict(sc, r) {
        panic!("{why}\nscenario: {}", sc.to_json());
    }
}
