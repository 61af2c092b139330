//! Continuous dynamics `dx/dt = f(x, u, t)` of `MODEL.md` and its hand-derived Jacobians.

use nalgebra::{SMatrix, SVector};

use crate::{
    current::{CurrentField, CurrentSample},
    params::BoatParams,
    NU, NX,
};

/// State `[x, y, theta, vx, vy, omega]`.
pub type State = SVector<f64, NX>;
/// Input `[F, delta]`.
pub type Control = SVector<f64, NU>;
/// `df/dx`, 6 x 6.
pub type StateJacobian = SMatrix<f64, NX, NX>;
/// `df/du`, 6 x 2.
pub type InputJacobian = SMatrix<f64, NX, NU>;

/// Smooth signed square `g(r) = r sqrt(r^2 + eps)` and `g'(r) = (2 r^2 + eps) / sqrt(r^2 + eps)`.
#[inline]
fn signed_square(r: f64, eps: f64) -> (f64, f64) {
    let a = (r * r + eps).sqrt();
    (r * a, (2.0 * r * r + eps) / a)
}

/// `f(x, u, t)`.
pub fn dynamics(p: &BoatParams, current: &CurrentField, x: &State, u: &Control, t: f64) -> State {
    dynamics_and_jacobians(p, current, x, u, t).0
}

/// `f(x, u, t)`, `A = df/dx` and `B = df/du` in one pass, without allocation.
pub fn dynamics_and_jacobians(
    p: &BoatParams,
    current: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
) -> (State, StateJacobian, InputJacobian) {
    dynamics_in_water(p, &current.velocity_and_jacobian(x[0], x[1], t), x, u)
}

/// `f`, `A = df/dx` and `B = df/du` in water whose velocity and Jacobian
/// `d(cx, cy)/d(x, y)` at the boat's position are `water` (any field, for
/// instance a noisy realization sampled by the caller).
pub fn dynamics_in_water(
    p: &BoatParams,
    water: &CurrentSample,
    x: &State,
    u: &Control,
) -> (State, StateJacobian, InputJacobian) {
    let (theta, vx, vy, omega) = (x[2], x[3], x[4], x[5]);
    let (force, delta) = (u[0], u[1]);
    let (cv, cj) = (&water.0, &water.1);

    let (s, c) = theta.sin_cos();
    let (s2, c2, sc) = (s * s, c * c, s * c);
    let (l, w, h) = (p.half_length, p.width, p.draft);
    let (cf, cs) = (p.c_front, p.c_side);
    let half_rho = 0.5 * p.water_density;

    // Heading-dependent areas and coefficients (MODEL.md) and their theta-derivatives.
    let area_y = w * h * c2 + 2.0 * l * h * s2;
    let area_x = w * h * s2 + 2.0 * l * h * c2;
    let d_area_y = 2.0 * sc * h * (2.0 * l - w);
    let d_area_x = -d_area_y;
    let coef_y = cf * c2 + cs * s2;
    let coef_x = cf * s2 + cs * c2;
    let d_coef_y = 2.0 * sc * (cs - cf);
    let d_coef_x = -d_coef_y;
    let kx = half_rho * coef_x * area_x;
    let ky = half_rho * coef_y * area_y;
    let dkx = half_rho * (d_coef_x * area_x + coef_x * d_area_x);
    let dky = half_rho * (d_coef_y * area_y + coef_y * d_area_y);

    let eps = p.abs_smoothing;
    let (rx, ry) = (vx - cv.x, vy - cv.y);
    let (gx, dgx) = signed_square(rx, eps);
    let (gy, dgy) = signed_square(ry, eps);
    let (go, dgo) = signed_square(omega, eps);

    let fdx = -kx * gx;
    let fdy = -ky * gy;
    let kw = 0.25 * p.water_density * cs * h * l.powi(4);
    let tau_w = -kw * go;

    let m = p.mass;
    let inertia = p.inertia();
    let arm = p.drag_arm;
    let (sd, cd) = delta.sin_cos();
    let (std, ctd) = (theta + delta).sin_cos();

    let f = State::from([
        vx,
        vy,
        omega,
        (force * std + fdx) / m,
        (force * ctd + fdy) / m,
        (-force * l * sd + arm * (fdx * c - fdy * s) + tau_w) / inertia,
    ]);

    // Partial derivatives of the drag forces.
    let dfdx_dtheta = -dkx * gx;
    let dfdy_dtheta = -dky * gy;
    let dfdx_dvx = -kx * dgx;
    let dfdy_dvy = -ky * dgy;
    // r = v - c(x, y): d r / d(x, y) = -J, so d F / d(x, y) = -k g' (-J)
    let dfdx_dpos = [kx * dgx * cj[(0, 0)], kx * dgx * cj[(0, 1)]];
    let dfdy_dpos = [ky * dgy * cj[(1, 0)], ky * dgy * cj[(1, 1)]];

    let mut a = StateJacobian::zeros();
    a[(0, 3)] = 1.0;
    a[(1, 4)] = 1.0;
    a[(2, 5)] = 1.0;
    // vx row
    a[(3, 0)] = dfdx_dpos[0] / m;
    a[(3, 1)] = dfdx_dpos[1] / m;
    a[(3, 2)] = (force * ctd + dfdx_dtheta) / m;
    a[(3, 3)] = dfdx_dvx / m;
    // vy row
    a[(4, 0)] = dfdy_dpos[0] / m;
    a[(4, 1)] = dfdy_dpos[1] / m;
    a[(4, 2)] = (-force * std + dfdy_dtheta) / m;
    a[(4, 4)] = dfdy_dvy / m;
    // omega row
    a[(5, 0)] = arm * (c * dfdx_dpos[0] - s * dfdy_dpos[0]) / inertia;
    a[(5, 1)] = arm * (c * dfdx_dpos[1] - s * dfdy_dpos[1]) / inertia;
    a[(5, 2)] = arm * (dfdx_dtheta * c - fdx * s - dfdy_dtheta * s - fdy * c) / inertia;
    a[(5, 3)] = arm * c * dfdx_dvx / inertia;
    a[(5, 4)] = -arm * s * dfdy_dvy / inertia;
    a[(5, 5)] = -kw * dgo / inertia;

    let mut b = InputJacobian::zeros();
    b[(3, 0)] = std / m;
    b[(3, 1)] = force * ctd / m;
    b[(4, 0)] = ctd / m;
    b[(4, 1)] = -force * std / m;
    b[(5, 0)] = -l * sd / inertia;
    b[(5, 1)] = -force * l * cd / inertia;

    (f, a, b)
}

/// `df/dt` at `(x, u, t)`: the state moves nothing in time, so only the
/// current does, through the relative velocity `r = v - c`: the accelerations
/// change by `-(df/dv) dc/dt`. Zero in a steady field.
pub fn dynamics_time_derivative(
    p: &BoatParams,
    current: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
) -> State {
    if current.is_steady() {
        return State::zeros();
    }
    let (_, a, _) = dynamics_and_jacobians(p, current, x, u, t);
    let cdot = current.velocity_time_derivative(x[0], x[1], t);
    let mut d = State::zeros();
    for i in 3..NX {
        d[i] = -(a[(i, 3)] * cdot.x + a[(i, 4)] * cdot.y);
    }
    d
}
