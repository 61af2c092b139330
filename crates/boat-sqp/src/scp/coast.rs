//! Coasting steps re-aimed. Where a step's thrust is zero its angle does
//! not change the plan, and the polar inputs' linearization there can
//! thrust only along it: the derivative in the angle vanishes with the
//! thrust. A fuel-costed plan coasts at most steps, and the optimality
//! phase could stop where their angles point the wrong way: stationary in
//! `(F, delta)`, not in the thrust vector. IPOPT started from such plans
//! found plans up to 25 % cheaper next to them (seed20261212/random_0:
//! 4.2442 against 3.3842; docs/benchmarks.md, session 23), and our own
//! planner, restarted with IPOPT's angles at its coasting steps and the
//! plan otherwise the same, reached 3.389.
//!
//! At the optimality phase's stopping test, in polar inputs, a coasting
//! step's angle is set to the one, within the angle limit, along which thrust
//! (ahead or astern) moves the multiplier-weighted dynamics fastest, from
//! the last subproblem's duals of the dynamics rows: the steepest
//! direction in the thrust vector, which the next subproblem's thrust then
//! follows if it pays for its fuel. The states are untouched.
//!
//! Owns: [`applies`], [`reaim`], [`REAIM_BELOW`], [`REAIM_GAIN`].

use boat_dynamics::{model::dynamics_and_jacobians, Control, NX};

use super::context::Ctx;
use super::step::Iterate;
use crate::settings::Transcription;

/// Below this fraction of the thrust limit a step's thrust is zero for the
/// re-aiming: its angle can change with the plan's defects moving by at
/// most this fraction of the thrust's effect. The interior-point solver
/// leaves coasting thrusts at 1e-14 to 5e-12 of the limit; a feasibility
/// restoration's cost-free steps leave them near 1e-6, which this does not
/// re-aim (the checker's `Kkt::coasting` counts up to 1e-3).
pub(super) const REAIM_BELOW: f64 = 1e-9;

/// How far above the fuel it saves thrust along a coasting step's best
/// angle must pay (as a fraction of the fuel price) for the step to be
/// re-aimed. At 0.1 instead, seeds 20261212 and 7 of `examples/costed.rs`
/// took 2179 iterations instead of 2466 but kept 1662.49 of summed cost
/// instead of 1661.17 (random_7 4.7 % costlier; both before `RESUME_ABOVE`
/// became 1e-2; docs/benchmarks.md, session 23).
pub(super) const REAIM_GAIN: f64 = 1e-2;

/// Whether the runs of `ctx` re-aim their coasting steps: a fuel cost
/// (only its kink holds a step at zero thrust), polar inputs,
/// forward Euler, no rate limits (an angle rate binds the angle even where
/// the thrust is zero) and no smoothness cost (it prices the angle's
/// changes).
pub(super) fn applies(ctx: &Ctx) -> bool {
    let sc = &ctx.p.scenario;
    !ctx.thrust
        && ctx.set.transcription == Transcription::ForwardEuler
        && !sc.limits.has_rates()
        && sc.costs.smoothness == 0.0
        && sc.costs.fuel > 0.0
}

/// Re-aim the coasting steps of `it` by the dynamics duals `z` (the
/// subproblem's equality rows: the start, then the defects); re-evaluates
/// `it` where an angle changed. Returns how many changed.
pub(super) fn reaim(ctx: &Ctx, it: &mut Iterate, z: &[f64]) -> usize {
    let lim = &ctx.p.scenario.limits;
    let fuel = ctx.p.scenario.costs.fuel;
    let mut changed = 0;
    for k in 0..ctx.p.steps() {
        let u = it.us[k];
        if u[0].abs() > REAIM_BELOW * lim.thrust || z.len() < NX * (k + 2) {
            continue;
        }
        let (a, b) = weighted_thrust(ctx, it, k, z);
        let best = steepest(a, b, lim.thrust_angle);
        let gain = along(a, b, best);
        if gain > fuel * (1.0 + REAIM_GAIN) && gain > along(a, b, u[1]) {
            it.us[k] = Control::new(u[0], best);
            changed += 1;
        }
    }
    if changed > 0 {
        it.eval = ctx.eval(&it.xs, &it.us, it.dt);
    }
    changed
}

/// `(a, b)` with `a cos(delta) + b sin(delta)` the derivative, in the
/// thrust at zero thrust and angle `delta`, of step `k`'s dynamics weighted
/// by its duals: the model is linear in `F (cos delta, sin delta)`, so two
/// angles give it all.
fn weighted_thrust(ctx: &Ctx, it: &Iterate, k: usize, z: &[f64]) -> (f64, f64) {
    let sc = &ctx.p.scenario;
    let t = k as f64 * it.dt;
    let column = |delta: f64| {
        let u = Control::new(0.0, delta);
        let (_, _, b) = dynamics_and_jacobians(&sc.boat, &sc.current, &it.xs[k], &u, t);
        (0..NX)
            .map(|i| z[NX + k * NX + i] / ctx.sc.sx[i] * b[(i, 0)])
            .sum::<f64>()
    };
    (column(0.0), column(std::f64::consts::FRAC_PI_2))
}

/// The angle within `[-limit, limit]` (`limit` below a right angle)
/// maximizing `|a cos(delta) + b sin(delta)|`: that function is
/// `pi`-periodic with its maximum at `atan(b / a)`, so the best angle is
/// that one clamped, or an end of the range.
fn steepest(a: f64, b: f64, limit: f64) -> f64 {
    let phi = (b / a).atan();
    let phi = if phi.is_nan() { 0.0 } else { phi };
    [phi.clamp(-limit, limit), -limit, limit]
        .into_iter()
        .fold(0.0, |best, d| {
            if along(a, b, d) > along(a, b, best) {
                d
            } else {
                best
            }
        })
}

/// `|a cos(delta) + b sin(delta)|`: how fast thrust along `delta` moves
/// the weighted dynamics ([`weighted_thrust`]).
fn along(a: f64, b: f64, delta: f64) -> f64 {
    (a * delta.cos() + b * delta.sin()).abs()
}

#[cfg(test)]
mod tests {
    use super::{along, steepest};

    /// The best angle maximizes `|a cos + b sin|` over the range, found by
    /// a fine grid, for directions on every side, inside and outside it.
    #[test]
    fn the_steepest_angle_is_the_best_on_a_grid() {
        let limit = 1.2566;
        for i in 0..72 {
            let phi = i as f64 * std::f64::consts::PI / 36.0;
            let (a, b) = (2.0 * phi.cos(), 2.0 * phi.sin());
            let d = steepest(a, b, limit);
            assert!(d.abs() <= limit);
            let grid = (0..=2000)
                .map(|j| -limit + 2.0 * limit * j as f64 / 2000.0)
                .fold(0.0_f64, |m, d| m.max(along(a, b, d)));
            let got = along(a, b, d);
            assert!(got >= grid - 1e-9, "phi {phi}: {got} < {grid}");
        }
        assert!(
            steepest(0.0, 0.0, limit).abs() < 1e-15,
            "no direction: the hull axis"
        );
    }
}
