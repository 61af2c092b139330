//! Thrust coordinates: the subproblem's inputs as the thrust vector in the
//! hull's frame, `v = (a, b) = F (cos delta, sin delta)`, in place of the
//! polar input `(F, delta)`.
//!
//! The model is linear in `v` for a fixed state (the force is the heading's
//! rotation of `v`, the torque `-l b`), where in `(F, delta)` it is
//! bilinear: a step that changes thrust and angle together (bang-bang
//! plans do at every switch) leaves defects of the order of
//! `dF ddelta` in the turn rate that the linearized rows do not see, and
//! the convexified curvature, which mirrors the indefinite input block,
//! holds such steps short. In `v` the thrust limit is a second-order cone
//! and the angle limit `|delta| <= delta_max` the union of a wedge ahead
//! and one astern, each convex; a subproblem keeps the part its reference
//! step is in ([`Side`]): the wedge it thrusts in, or the hull's axis
//! (ahead and astern) where it coasts.
//!
//! The optimality phase switches to these coordinates once its KKT
//! residual is at most [`THRUST_FROM`] ([`usable`] says where). Far from
//! a solution the polar inputs are the better model: thrust changes sign
//! freely there, which a wedge does not allow in one step.
//!
//! Owns: the map between the two coordinates (and which one a run's
//! subproblems use, [`inputs`]), the part of the limits each
//! step keeps, the step Jacobian in `v` and the Lagrangian's curvature in
//! `(x, v)`. The rows and cones are assembled by the subproblem.

use boat_dynamics::{
    discrete::euler_step_jacobians, model::dynamics_and_jacobians, Control, State, NX,
};
use nalgebra::SMatrix;

use super::context::Ctx;
use super::curvature::weighted_second_differences;
use crate::scenario::{Limits, Problem};
use crate::settings::{SolverSettings, Transcription};

/// The KKT residual from which the optimality phase runs in thrust
/// coordinates. Chosen on the costed problems of `examples/costed.rs`,
/// seeds 20261212 and 7: on the 20 with a distance cost and no fuel cost,
/// iterations in all 1249 -> 1056, 949, 1024 at 3e-2, 1e-2, 3e-3 (888 at
/// 1e-1, which left two plans 0.4 % dearer); checked on seeds 99 and 2027
/// (1200 -> 870) and 13 and 2031 (820 -> 624), where it was not chosen,
/// with no plan dearer by more than 0.1 %; docs/benchmarks.md.
pub(super) const THRUST_FROM: f64 = 1e-2;

/// Below this fraction of the thrust limit a reference step coasts: its
/// subproblem may thrust ahead or astern, along the hull's axis.
pub(super) const COASTING: f64 = 1e-5;

/// The largest angle limit with thrust coordinates (rad): the wedges'
/// slope `tan(delta_max)` grows without bound towards a right angle, and
/// beyond it the wedges overlap (the limit is no longer their union).
const MAX_ANGLE: f64 = 1.5;

/// Whether a run of `p` under `set` may switch to thrust coordinates: the
/// setting is on, the step fixed (with free time the switch was measured
/// once, where the cost settled, before free-time runs had a KKT residual:
/// mintime_docking took 21 more iterations for a plan 0.18 % cheaper; at
/// a residual of 1e-2 it is not measured), the transcription forward
/// Euler, no rate limits and no
/// smoothness cost (both are stated in `(F, delta)`), no fuel cost, and
/// an angle limit below [`MAX_ANGLE`]. With a fuel cost most steps of a
/// plan coast, at the apex of the thrust cone, where the axis each keeps
/// makes the subproblem a restriction: measured on the same problems, the
/// plans ended both cheaper (up to 18 %) and dearer (up to 0.8 %), and the
/// iterations rose (1270 -> 1682 on seeds 20261212 and 7, 1416 -> 1491 on
/// 99 and 2027, 1709 -> 2236 on 13 and 2031).
pub(super) fn usable(p: &Problem, set: &SolverSettings) -> bool {
    let sc = &p.scenario;
    set.thrust_coordinates
        && p.free_time().is_none()
        && set.transcription == Transcription::ForwardEuler
        && !sc.limits.has_rates()
        && sc.costs.smoothness == 0.0
        && sc.costs.fuel == 0.0
        && sc.limits.thrust_angle < MAX_ANGLE
}

/// An input in the subproblem's coordinates under `ctx`: `(F, delta)`, or
/// the thrust vector.
pub(super) fn inputs(ctx: &Ctx, u: &Control) -> [f64; 2] {
    if ctx.thrust {
        cartesian(u)
    } else {
        [u[0], u[1]]
    }
}

/// `(F, delta)` as the thrust vector `(a, b)`.
pub(super) fn cartesian(u: &Control) -> [f64; 2] {
    [u[0] * u[1].cos(), u[0] * u[1].sin()]
}

/// The thrust vector `(a, b)` as `(F, delta)` within the limits: astern
/// where `a < 0`, the thrust clamped to its side's limit and the angle to
/// its own (the interior-point solver's last digits of excess).
pub(super) fn polar(v: [f64; 2], limits: &Limits) -> Control {
    let [a, b] = v;
    let r = a.hypot(b);
    let (f, delta) = if a >= 0.0 {
        (r.min(limits.thrust), b.atan2(a))
    } else {
        (-r.min(limits.astern()), (-b).atan2(-a))
    };
    let delta = if f == 0.0 { 0.0 } else { delta };
    Control::new(f, delta.clamp(-limits.thrust_angle, limits.thrust_angle))
}

/// The convex part of the input limits that a step's subproblem keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Side {
    /// The wedge ahead, `|b| <= a tan(delta_max)`.
    Ahead,
    /// The wedge astern, `|b| <= -a tan(delta_max)`.
    Astern,
    /// The hull's axis, `b = 0`, ahead and astern.
    Axis,
}

impl Side {
    /// The part the reference input `u` is in: the wedge it thrusts in,
    /// the axis where it coasts.
    pub fn of(u: &Control, limits: &Limits) -> Side {
        if u[0].abs() <= COASTING * limits.thrust {
            Side::Axis
        } else if u[0] > 0.0 {
            Side::Ahead
        } else {
            Side::Astern
        }
    }

    /// The four rows `r . v <= rhs` of this part, `v` in units of `su`:
    /// two for the angle, two for the thrust along the axis. The pattern
    /// is the same on every side (both entries in every row), so that the
    /// solver keeps its structure when a step changes side.
    pub fn rows(self, limits: &Limits, su: f64) -> [([f64; 2], f64); 4] {
        let (ahead, astern) = (limits.thrust / su, limits.astern() / su);
        let slope = match self {
            Side::Ahead => limits.thrust_angle.tan(),
            Side::Astern => -limits.thrust_angle.tan(),
            Side::Axis => 0.0,
        };
        [
            ([-slope, 1.0], 0.0),
            ([-slope, -1.0], 0.0),
            ([1.0, 0.0], ahead),
            ([-1.0, 0.0], astern),
        ]
    }

    /// The radius of the thrust cone on this side.
    pub fn radius(self, limits: &Limits) -> f64 {
        match self {
            Side::Ahead => limits.thrust,
            Side::Astern => limits.astern(),
            Side::Axis => limits.thrust.max(limits.astern()),
        }
    }
}

/// The forward-Euler step at `(x, u)` and time `t` with its Jacobians in
/// `x` and in `v`: `(x + dt f, I + dt df/dx, dt df/dv)`.
pub(super) fn euler_step(
    p: &Problem,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
) -> (State, SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
    let sc = &p.scenario;
    let (xn, ad, _) = euler_step_jacobians(&sc.boat, &sc.current, x, u, t, dt);
    (xn, ad, input_jacobian(p, x, t) * dt)
}

/// `df/dv` at `x`, which does not depend on the input (the model is linear
/// in `v`): the polar Jacobian at a unit thrust straight ahead, where
/// `dF = da` and `F ddelta = db`.
fn input_jacobian(p: &Problem, x: &State, t: f64) -> SMatrix<f64, 6, 2> {
    let sc = &p.scenario;
    let (_, _, b) = dynamics_and_jacobians(&sc.boat, &sc.current, x, &Control::new(1.0, 0.0), t);
    b
}

/// `(a, b)` as `(F, delta)` at any angle (no limits).
fn polar_unlimited(v: [f64; 2]) -> Control {
    let [a, b] = v;
    if a == 0.0 && b == 0.0 {
        Control::new(0.0, 0.0)
    } else {
        Control::new(a.hypot(b), b.atan2(a))
    }
}

/// `[df/dx df/dv]` at `(x, v)`.
fn jacobian(p: &Problem, x: &State, v: [f64; 2], t: f64) -> SMatrix<f64, 6, 8> {
    let sc = &p.scenario;
    let u = polar_unlimited(v);
    let (_, a, _) = dynamics_and_jacobians(&sc.boat, &sc.current, x, &u, t);
    let mut j = SMatrix::<f64, 6, 8>::zeros();
    j.fixed_view_mut::<6, 6>(0, 0).copy_from(&a);
    j.fixed_view_mut::<6, 2>(0, 6)
        .copy_from(&input_jacobian(p, x, t));
    j
}

/// `sum_i w_i d2 f_i` over `(x, v)` at `(x, u)`, by central differences of
/// the analytic Jacobians in `(x, v)`. Its states' block is the polar one
/// (at a fixed input the model is the same function of the state), its
/// inputs' block zero, its cross block the heading's rotation of `v`.
pub(super) fn weighted_hessian(
    p: &Problem,
    x: &State,
    u: &Control,
    t: f64,
    w: &[f64; NX],
) -> SMatrix<f64, 8, 8> {
    let v = cartesian(u);
    let steps = [1e-6 * v[0].abs().max(1e3), 1e-6 * v[1].abs().max(1e3)];
    weighted_second_differences(x, v, steps, w, |x, v| jacobian(p, x, v, t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use boat_dynamics::model::dynamics;
    use proptest::prelude::*;

    fn problem() -> Problem {
        let path = format!(
            "{}/../../scenarios/fig4_vortex.json",
            env!("CARGO_MANIFEST_DIR")
        );
        crate::scenario::Scenario::from_file(path)
            .expect("scenario loads")
            .resolve()
            .expect("resolves")
    }

    /// `sum_i w_i f_i(x, v)`.
    fn weighted(p: &Problem, x: &State, v: [f64; 2], t: f64, w: &[f64; NX]) -> f64 {
        let sc = &p.scenario;
        let f = dynamics(&sc.boat, &sc.current, x, &polar_unlimited(v), t);
        (0..NX).map(|i| w[i] * f[i]).sum()
    }

    fn state() -> impl Strategy<Value = State> {
        (
            -40.0..40.0f64,
            -40.0..40.0f64,
            -3.0..3.0f64,
            -2.0..2.0f64,
            -2.0..2.0f64,
            -0.3..0.3f64,
        )
            .prop_map(|(a, b, c, d, e, f)| State::new(a, b, c, d, e, f))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The forward-Euler step is exactly its linearization in `v`:
        /// the model is linear in the thrust vector.
        #[test]
        fn the_step_is_linear_in_the_thrust_vector(
            x in state(),
            f in -1e4..1e4f64, d in -1.2..1.2f64,
            a1 in -1e4..1e4f64, b1 in -1e4..1e4f64,
        ) {
            let p = problem();
            let sc = &p.scenario;
            let (dt, t) = (0.5, 3.0);
            let u0 = Control::new(f, d);
            let (xn, _, g) = euler_step(&p, &x, &u0, t, dt);
            let u1 = polar_unlimited([a1, b1]);
            let exact = x + dynamics(&sc.boat, &sc.current, &x, &u1, t) * dt;
            let v0 = cartesian(&u0);
            let lin = xn + g * nalgebra::Vector2::new(a1 - v0[0], b1 - v0[1]);
            prop_assert!((exact - lin).amax() < 1e-9 * (1.0 + exact.amax()));
        }

        /// The curvature in `(x, v)` against second differences of the
        /// weighted model itself (not of its Jacobians).
        #[test]
        fn the_curvature_matches_second_differences_of_the_model(
            x in state(),
            f in -1e4..1e4f64, d in -1.2..1.2f64,
            w in proptest::array::uniform6(-1.0..1.0f64),
            dir in proptest::array::uniform8(-1.0..1.0f64),
        ) {
            let p = problem();
            let t = 2.0;
            let u = Control::new(f, d);
            let h = weighted_hessian(&p, &x, &u, t, &w);
            // a direction of unit size in each variable's own scale
            let scale = [1.0, 1.0, 0.1, 0.1, 0.1, 0.01, 1e3, 1e3];
            let e: [f64; 8] = std::array::from_fn(|j| dir[j] * scale[j]);
            let at = |s: f64| {
                let mut xx = x;
                for j in 0..NX {
                    xx[j] += s * e[j];
                }
                let v0 = cartesian(&u);
                weighted(&p, &xx, [v0[0] + s * e[6], v0[1] + s * e[7]], t, &w)
            };
            let s = 1e-3;
            let second = (at(s) - 2.0 * at(0.0) + at(-s)) / (s * s);
            let ev = nalgebra::SVector::<f64, 8>::from(e);
            let model = (ev.transpose() * h * ev)[(0, 0)];
            prop_assert!(
                (second - model).abs() <= 1e-4 * (1.0 + model.abs()),
                "second differences {second}, curvature {model}"
            );
        }
    }

    #[test]
    fn polar_and_cartesian_invert_each_other_within_the_limits() {
        let limits = Limits::default();
        for u in [
            Control::new(3000.0, 0.9),
            Control::new(-2000.0, -1.1),
            Control::new(0.0, 0.0),
        ] {
            let back = polar(cartesian(&u), &limits);
            assert!((back - u).amax() < 1e-9, "{u:?} -> {back:?}");
        }
        // beyond the angle limit: clamped to it, the thrust kept
        let u = polar([1.0, 10.0], &limits);
        assert!((u[1] - limits.thrust_angle).abs() < 1e-12);
        assert!((u[0] - 101f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn each_side_holds_its_reference_and_shuts_out_the_other_wedge() {
        let limits = Limits::default();
        let su = limits.thrust;
        let inside = |side: Side, v: [f64; 2]| {
            side.rows(&limits, su)
                .iter()
                .all(|(r, rhs)| r[0] * v[0] / su + r[1] * v[1] / su <= rhs + 1e-12)
                && v[0].hypot(v[1]) <= side.radius(&limits) + 1e-9
        };
        let ahead = Control::new(5000.0, 1.0);
        let astern = Control::new(-5000.0, -0.7);
        assert_eq!(Side::of(&ahead, &limits), Side::Ahead);
        assert_eq!(Side::of(&astern, &limits), Side::Astern);
        assert_eq!(Side::of(&Control::new(0.01, 0.5), &limits), Side::Axis);
        assert!(inside(Side::Ahead, cartesian(&ahead)));
        assert!(inside(Side::Astern, cartesian(&astern)));
        assert!(!inside(Side::Ahead, cartesian(&astern)));
        assert!(!inside(Side::Astern, cartesian(&ahead)));
        // the axis: full thrust ahead and astern, nothing sideways
        assert!(inside(Side::Axis, [limits.thrust, 0.0]));
        assert!(inside(Side::Axis, [-limits.astern(), 0.0]));
        assert!(!inside(Side::Axis, [100.0, 50.0]));
        // every wedge point is within the angle limit
        let edge = limits.thrust_angle;
        let v = cartesian(&Control::new(8000.0, edge));
        assert!(inside(Side::Ahead, v));
        let beyond = cartesian(&Control::new(8000.0, edge + 0.01));
        assert!(!inside(Side::Ahead, beyond));
    }
}
