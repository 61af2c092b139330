//! Rolling an input sequence forward: fixed-step RK4 and adaptive Dormand-Prince 5(4).
//!
//! Inputs are held constant over each interval of length `dt` (zero-order
//! hold). Both integrators restart at every interval boundary, where the
//! input jumps, and report the state at each boundary.

use crate::{
    check_positive, current::CurrentField, discrete::rk4_step, model::dynamics, params::BoatParams,
    Control, ModelError, State,
};

/// A simulated trajectory: `states[k]` at `times[k] = k dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Times of the states, seconds.
    pub times: Vec<f64>,
    /// States at those times.
    pub states: Vec<State>,
}

/// The integrator of a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Fixed-step classic RK4 with `substeps` steps per input interval (>= 1).
    Rk4 {
        /// Steps per input interval.
        substeps: usize,
    },
    /// Adaptive Dormand-Prince 5(4) with error control.
    Dopri5 {
        /// Relative tolerance, > 0.
        rtol: f64,
        /// Absolute tolerance, > 0.
        atol: f64,
    },
}

impl Default for Integrator {
    fn default() -> Self {
        Integrator::Rk4 { substeps: 10 }
    }
}

/// The longest input step `simulate` takes, seconds (a day, as a
/// scenario's `horizon.dt`).
pub const MAX_DT: f64 = 86_400.0;

/// The most fixed RK4 steps one `simulate` call takes (input steps times
/// substeps): a few seconds of work; more is refused rather than left to
/// run for minutes.
pub const MAX_RK4_STEPS: usize = 10_000_000;

/// The most adaptive Dormand-Prince steps one `simulate` call takes over
/// all its input intervals (each of seven evaluations of the model): a
/// few seconds of work, as [`MAX_RK4_STEPS`]; more is an error, not a call
/// that runs for hours (10^5 intervals of up to 10^5 steps each).
pub const MAX_DOPRI5_STEPS: usize = 5_000_000;

/// Roll `inputs` forward from `start` with steps of `dt`; returns
/// `inputs.len() + 1` states. A motion that leaves the finite numbers (a
/// step or thrust far beyond the model's range) is an error naming `dt`
/// and the step, never NaN states.
pub fn simulate(
    p: &BoatParams,
    current: &CurrentField,
    start: &State,
    inputs: &[Control],
    dt: f64,
    integrator: Integrator,
) -> Result<Trajectory, ModelError> {
    check_arguments(p, current, start, inputs, dt)?;
    check_integrator(integrator, inputs.len())?;
    let mut times = Vec::with_capacity(inputs.len() + 1);
    let mut states = Vec::with_capacity(inputs.len() + 1);
    let mut x = *start;
    times.push(0.0);
    states.push(x);
    let mut left = MAX_DOPRI5_STEPS;
    for (k, u) in inputs.iter().enumerate() {
        let t0 = k as f64 * dt;
        x = match integrator {
            Integrator::Rk4 { substeps } => {
                let h = dt / substeps as f64;
                let mut y = x;
                for i in 0..substeps {
                    y = rk4_step(p, current, &y, u, t0 + i as f64 * h, h);
                }
                y
            }
            Integrator::Dopri5 { rtol, atol } => {
                let tol = (rtol, atol);
                dopri5_interval(p, current, &x, u, t0, dt, tol, &mut left)
                    .map_err(|e| e.unwrap_or_else(|| out_of_steps(inputs.len(), k, tol)))?
            }
        };
        if !x.iter().all(|v| v.is_finite()) {
            return Err(ModelError::invalid(
                "dt",
                crate::number(dt),
                &format!("the motion is not finite after step {k}: the step or the inputs are beyond the model's range"),
            ));
        }
        times.push((k + 1) as f64 * dt);
        states.push(x);
    }
    Ok(Trajectory { times, states })
}

/// The boat, the current, `dt` and every number of `start` and `inputs`.
fn check_arguments(
    p: &BoatParams,
    current: &CurrentField,
    start: &State,
    inputs: &[Control],
    dt: f64,
) -> Result<(), ModelError> {
    p.validate().map_err(|e| e.within("boat"))?;
    current.validate()?;
    check_positive("dt", dt)?;
    if dt > MAX_DT {
        let most = format!("must be at most {} s", crate::number(MAX_DT));
        return Err(ModelError::invalid("dt", crate::number(dt), &most));
    }
    for (i, v) in start.iter().enumerate() {
        crate::check_finite(&format!("start[{i}]"), *v)?;
    }
    crate::check_finite_rows("inputs", inputs)
}

/// RK4's substeps (at least one, at most [`MAX_RK4_STEPS`] over `n` input
/// steps) or Dormand-Prince's tolerances (positive).
fn check_integrator(integrator: Integrator, n: usize) -> Result<(), ModelError> {
    match integrator {
        Integrator::Rk4 { substeps } if substeps == 0 => {
            Err(ModelError::invalid("substeps", substeps, "must be >= 1"))
        }
        Integrator::Rk4 { substeps } if substeps.saturating_mul(n.max(1)) > MAX_RK4_STEPS => {
            Err(ModelError::invalid(
                "substeps",
                substeps,
                &format!("{n} input steps of {substeps} substeps exceed {MAX_RK4_STEPS} RK4 steps"),
            ))
        }
        Integrator::Dopri5 { rtol, atol } => {
            check_positive("rtol", rtol)?;
            check_positive("atol", atol)
        }
        Integrator::Rk4 { .. } => Ok(()),
    }
}

/// The error of a call whose Dormand-Prince steps ran out over the first
/// `k + 1` of `n` input intervals at tolerances `(rtol, atol)`.
fn out_of_steps(n: usize, k: usize, (rtol, atol): (f64, f64)) -> ModelError {
    ModelError::invalid(
        "inputs",
        format!("{n} rows"),
        &format!(
            "Dormand-Prince took more than {MAX_DOPRI5_STEPS} steps in all over the first {} \
             input intervals (rtol = {}, atol = {}): fewer or shorter intervals, or looser \
             tolerances",
            k + 1,
            crate::number(rtol),
            crate::number(atol)
        ),
    )
}

// Dormand & Prince (1980) coefficients, as in Hairer, Norsett & Wanner, Table 5.2.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// Integrate one input interval `[t0, t0 + dt]` adaptively with
/// tolerances `(rtol, atol)`, taking at most `left` steps (counted down):
/// `Err(None)` when they run out, `Err(Some(_))` past the interval's own
/// cap.
#[allow(clippy::too_many_arguments)]
fn dopri5_interval(
    p: &BoatParams,
    cur: &CurrentField,
    x0: &State,
    u: &Control,
    t0: f64,
    dt: f64,
    (rtol, atol): (f64, f64),
    left: &mut usize,
) -> Result<State, Option<ModelError>> {
    const MAX_STEPS: usize = 100_000;
    let t_end = t0 + dt;
    let mut t = t0;
    let mut y = *x0;
    let mut h = dt.min(0.1);
    let mut steps = 0;
    while t < t_end {
        steps += 1;
        if *left == 0 {
            return Err(None);
        }
        *left -= 1;
        if steps > MAX_STEPS {
            // the cap is per interval: a long one (a day) is as much the
            // cause as tight tolerances, and the message names both
            return Err(Some(ModelError::invalid(
                "dt",
                crate::number(dt),
                &format!(
                    "Dormand-Prince needed more than {MAX_STEPS} steps over one input interval \
                     (reached t = {} s of [{}, {}] at rtol = {}, atol = {}): use shorter \
                     intervals or looser tolerances",
                    crate::number(t),
                    crate::number(t0),
                    crate::number(t_end),
                    crate::number(rtol),
                    crate::number(atol)
                ),
            )));
        }
        let h_step = h.min(t_end - t);
        let mut k = [State::zeros(); 7];
        for i in 0..7 {
            let mut yi = y;
            for (j, kj) in k.iter().enumerate().take(i) {
                yi += kj * (A[i][j] * h_step);
            }
            k[i] = dynamics(p, cur, &yi, u, t + C[i] * h_step);
        }
        let mut y5 = y;
        let mut y4 = y;
        for i in 0..7 {
            y5 += k[i] * (B5[i] * h_step);
            y4 += k[i] * (B4[i] * h_step);
        }
        let mut err: f64 = 0.0;
        for i in 0..6 {
            let sc = atol + rtol * y[i].abs().max(y5[i].abs());
            let e = ((y5[i] - y4[i]) / sc).abs();
            // f64::max would drop a NaN: a non-finite estimate rejects the step
            err = if e.is_finite() {
                err.max(e)
            } else {
                f64::INFINITY
            };
        }
        if !err.is_finite() {
            h = h_step * 0.1;
            continue;
        }
        if err <= 1.0 {
            t += h_step;
            y = y5;
        }
        let factor = if err > 0.0 { 0.9 * err.powf(-0.2) } else { 5.0 };
        h = h_step * factor.clamp(0.2, 5.0);
    }
    Ok(y)
}
