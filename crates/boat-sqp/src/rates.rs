//! Actuator rate limits and the smoothness cost (`SCENARIO.md`'s
//! `limits.thrust_rate`, `limits.thrust_angle_rate`, `start_inputs` and
//! `costs.smoothness`).
//!
//! Owns the arithmetic of consecutive inputs: how far a plan exceeds the
//! rates ([`excess`]), the nearest plan that keeps them ([`project`]), and
//! the smoothness cost ([`smoothness`]). The subproblem's rows live with the
//! other rows in `scp::subproblem`.

use boat_dynamics::{Control, NU};

use crate::scenario::Scenario;

/// The largest excess over a rate limit: by how much, at which step, in
/// which input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RateExcess {
    /// `|u[k][input] - u[k-1][input]| - rate * dt`, in the input's units
    /// (newtons or radians); 0 when every rate holds.
    pub size: f64,
    /// The step `k` whose change from the previous input (or from
    /// `start_inputs` at `k = 0`) exceeds the rate most.
    pub knot: usize,
    /// 0: thrust, 1: thrust angle.
    pub input: usize,
}

/// The input before step `k`: `inputs[k - 1]`, or the start's actuator
/// state at `k = 0` (`None` when the scenario leaves it free).
pub fn before(sc: &Scenario, inputs: &[Control], k: usize, m: usize) -> Option<f64> {
    if k == 0 {
        sc.start_inputs.map(|s| s[m])
    } else {
        Some(inputs[k - 1][m])
    }
}

/// How far `inputs` at step length `dt` exceed the scenario's rate limits
/// (infinite for NaN); zero without rate limits.
pub fn excess(sc: &Scenario, inputs: &[Control], dt: f64) -> RateExcess {
    let mut worst = RateExcess::default();
    for (m, rate) in sc.limits.rates().iter().enumerate() {
        let Some(rate) = rate else { continue };
        for k in 0..inputs.len() {
            let Some(prev) = before(sc, inputs, k, m) else {
                continue;
            };
            let e = (inputs[k][m] - prev).abs() - rate * dt;
            let e = if e.is_nan() { f64::INFINITY } else { e };
            if e > worst.size {
                worst = RateExcess {
                    size: e,
                    knot: k,
                    input: m,
                };
            }
        }
    }
    worst
}

/// Make `inputs` keep the rate limits at step length `dt`: each input is
/// clamped, in order from the first step, to within `rate * dt` of the one
/// before (and of `start_inputs`). Inputs that keep the rates are left bit
/// for bit; inputs within their bounds stay within them (the bounds are
/// an interval and so is each step's rate window, and both contain the
/// previous input).
pub fn project(sc: &Scenario, inputs: &mut [Control], dt: f64) {
    for (m, rate) in sc.limits.rates().iter().enumerate() {
        let Some(rate) = rate else { continue };
        let step = rate * dt;
        for k in 0..inputs.len() {
            if let Some(prev) = before(sc, inputs, k, m) {
                inputs[k][m] = inputs[k][m].clamp(prev - step, prev + step);
            }
        }
    }
}

/// The scale of input `m` in the smoothness cost: thrust by its limit,
/// the angle in radians.
pub fn smoothness_scale(sc: &Scenario, m: usize) -> f64 {
    if m == 0 {
        sc.limits.thrust
    } else {
        1.0
    }
}

/// `sum_k ((u[k+1] - u[k]) / scale)^2` over consecutive inputs and both
/// components: the smoothness cost is `smoothness * this / dt`.
pub fn squared_changes(sc: &Scenario, inputs: &[Control]) -> f64 {
    let mut s = 0.0;
    for pair in inputs.windows(2) {
        for m in 0..NU {
            let d = (pair[1][m] - pair[0][m]) / smoothness_scale(sc, m);
            s += d * d;
        }
    }
    s
}

/// The smoothness cost `smoothness * sum dt ((du/dt) / scale)^2` at step
/// length `dt`.
pub fn smoothness(sc: &Scenario, inputs: &[Control], dt: f64) -> f64 {
    sc.costs.smoothness * squared_changes(sc, inputs) / dt
}
