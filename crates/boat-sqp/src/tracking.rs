//! Time-varying LQR tracking of a plan.
//!
//! The gains come from the discrete Riccati recursion on the forward-Euler
//! Jacobians of the nominal dynamics along the plan (the transcription the
//! planner uses): `u_k = u_plan,k - K_k (x_k - x_plan,k)`, with the heading
//! error wrapped to `(-pi, pi]`. Saturation at the limits and the
//! actuator's rates are the caller's (`rollout`).

use boat_dynamics::discrete::euler_step_jacobians;
use boat_dynamics::{Control, State};
use nalgebra::{SMatrix, SVector};

use crate::{Scenario, SolveResult};

/// One gain `K_k`, 2 x 6.
pub type Gain = SMatrix<f64, 2, 6>;

/// Time-varying LQR gains along the plan `r` of `sc`: state weights
/// `diag(1, 1, 10, 1, 1, 10)` (ten times that at the end), input weights
/// `diag(100 / thrust^2, 10)`. A singular step (which no positive `R`
/// gives) leaves the earlier gains zero.
pub fn lqr_gains(sc: &Scenario, r: &SolveResult) -> Vec<Gain> {
    let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from([1.0, 1.0, 10.0, 1.0, 1.0, 10.0]));
    let thrust = sc.limits.thrust;
    let rm = SMatrix::<f64, 2, 2>::from_diagonal(&SVector::from([100.0 / (thrust * thrust), 10.0]));
    let n = r.inputs.len();
    let mut p = q * 10.0;
    let mut gains = vec![Gain::zeros(); n];
    for k in (0..n).rev() {
        let x = State::from(r.states[k]);
        let u = Control::from(r.inputs[k]);
        let (_, a, b) = euler_step_jacobians(&sc.boat, &sc.current, &x, &u, k as f64 * r.dt, r.dt);
        let s = rm + b.transpose() * p * b;
        let Some(si) = s.try_inverse() else {
            return gains;
        };
        let kk = si * b.transpose() * p * a;
        p = q + a.transpose() * p * (a - b * kk);
        p = 0.5 * (p + p.transpose());
        gains[k] = kk;
    }
    gains
}

/// `x - reference` with the heading difference wrapped to `[-pi, pi)`.
pub fn deviation(x: &State, reference: &State) -> State {
    use std::f64::consts::PI;
    let mut dx = x - reference;
    dx[2] = (dx[2] + PI).rem_euclid(2.0 * PI) - PI;
    dx
}
