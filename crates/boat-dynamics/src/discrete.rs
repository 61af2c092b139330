//! Discrete transcriptions of the dynamics with their Jacobians.
//!
//! Forward Euler is the paper's transcription and the planner's default;
//! backward Euler is the implicit alternative the paper also tried; RK4 is
//! the accurate one-step map the simulator uses.

use nalgebra::SMatrix;

use crate::{
    current::CurrentField,
    model::{
        dynamics, dynamics_and_jacobians, dynamics_time_derivative, Control, InputJacobian, State,
        StateJacobian,
    },
    params::BoatParams,
};

/// Forward Euler `x+ = x + dt f(x, u, t)`.
pub fn euler_step(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> State {
    x + dynamics(p, cur, x, u, t) * dt
}

/// Forward Euler step and its Jacobians `(x+, dx+/dx, dx+/du)`.
pub fn euler_step_jacobians(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> (State, StateJacobian, InputJacobian) {
    let (f, a, b) = dynamics_and_jacobians(p, cur, x, u, t);
    (x + f * dt, StateJacobian::identity() + a * dt, b * dt)
}

/// `d/d(dt)` of the forward-Euler step `k` on the uniform grid `t = k dt`,
/// `x + dt f(x, u, k dt)`: `f + k dt df/dt`. A planner that chooses `dt`
/// (free final time) linearizes the step in it.
pub fn euler_step_dt_derivative(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    k: usize,
    dt: f64,
) -> State {
    let t = k as f64 * dt;
    dynamics(p, cur, x, u, t) + dynamics_time_derivative(p, cur, x, u, t) * (k as f64 * dt)
}

/// `d/d(dt)` of the backward-Euler residual of step `k` on the uniform grid,
/// `x1 - x0 - dt f(x1, u, (k + 1) dt)`: `-f - (k + 1) dt df/dt`.
pub fn backward_euler_residual_dt_derivative(
    p: &BoatParams,
    cur: &CurrentField,
    x1: &State,
    u: &Control,
    k: usize,
    dt: f64,
) -> State {
    let t = (k + 1) as f64 * dt;
    -dynamics(p, cur, x1, u, t) - dynamics_time_derivative(p, cur, x1, u, t) * t
}

/// Backward Euler residual `r = x1 - x0 - dt f(x1, u, t + dt)` (zero on a feasible step).
pub fn backward_euler_residual(
    p: &BoatParams,
    cur: &CurrentField,
    x0: &State,
    x1: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> State {
    x1 - x0 - dynamics(p, cur, x1, u, t + dt) * dt
}

/// Backward Euler residual with `(r, dr/dx0, dr/dx1, dr/du)`.
pub fn backward_euler_residual_jacobians(
    p: &BoatParams,
    cur: &CurrentField,
    x0: &State,
    x1: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> (State, StateJacobian, StateJacobian, InputJacobian) {
    let (f, a, b) = dynamics_and_jacobians(p, cur, x1, u, t + dt);
    (
        x1 - x0 - f * dt,
        -StateJacobian::identity(),
        StateJacobian::identity() - a * dt,
        -b * dt,
    )
}

/// Classic RK4 step with zero-order-hold input.
pub fn rk4_step(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> State {
    let h2 = 0.5 * dt;
    let k1 = dynamics(p, cur, x, u, t);
    let k2 = dynamics(p, cur, &(x + k1 * h2), u, t + h2);
    let k3 = dynamics(p, cur, &(x + k2 * h2), u, t + h2);
    let k4 = dynamics(p, cur, &(x + k3 * dt), u, t + dt);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// RK4 step and its Jacobians, by the chain rule through the four stages.
pub fn rk4_step_jacobians(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> (State, StateJacobian, InputJacobian) {
    let h2 = 0.5 * dt;
    let eye = StateJacobian::identity();
    let (k1, a1, b1) = dynamics_and_jacobians(p, cur, x, u, t);
    let (dk1x, dk1u) = (a1, b1);
    let (k2, a2, b2) = dynamics_and_jacobians(p, cur, &(x + k1 * h2), u, t + h2);
    let dk2x = a2 * (eye + dk1x * h2);
    let dk2u: SMatrix<f64, 6, 2> = a2 * dk1u * h2 + b2;
    let (k3, a3, b3) = dynamics_and_jacobians(p, cur, &(x + k2 * h2), u, t + h2);
    let dk3x = a3 * (eye + dk2x * h2);
    let dk3u = a3 * dk2u * h2 + b3;
    let (k4, a4, b4) = dynamics_and_jacobians(p, cur, &(x + k3 * dt), u, t + dt);
    let dk4x = a4 * (eye + dk3x * dt);
    let dk4u = a4 * dk3u * dt + b4;
    let s = dt / 6.0;
    (
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * s,
        eye + (dk1x + dk2x * 2.0 + dk3x * 2.0 + dk4x) * s,
        (dk1u + dk2u * 2.0 + dk3u * 2.0 + dk4u) * s,
    )
}
