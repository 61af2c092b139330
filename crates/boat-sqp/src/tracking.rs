//! Time-varying LQR tracking of a plan.
//!
//! Two trackers, `u_k = u_ref,k - K_k (x_k - x_ref,k)` with the heading
//! error wrapped to `(-pi, pi]`; saturation at the limits and the
//! actuator's rates are the caller's (`rollout`):
//!
//! - [`Tracker`], the rollouts' LQR: the reference is the plan re-sailed in
//!   the sailed model (RK4 with the rollout's substeps in the nominal
//!   water, inputs saturated) by a few iterative-LQR passes that pull the
//!   end onto the goal, and the gains come from the Riccati recursion on
//!   that model's Jacobians along it, with weights scaled by the arrival
//!   tolerance and a heavy terminal weight. The forward-Euler plan itself
//!   is not a motion of the sailed model (on fig7_slip_docking its knots
//!   are 0.02-0.08 m and up to 0.02 rad, 0.03 m/s off the sailed step
//!   from the knot before, and the plan ends at the edge of its aimed
//!   tolerance), so tracking it as it is ends outside the arrival
//!   tolerance (docs/robustness.md).
//! - [`lqr_gains`], the plain gains on the plan's forward-Euler Jacobians
//!   with fixed weights (`examples/rates.rs`).

use boat_dynamics::discrete::{euler_step, euler_step_jacobians, rk4_step, rk4_step_jacobians};
use boat_dynamics::{BoatParams, Control, CurrentField, State};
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

/// Weights of the [`Tracker`], relative to the arrival tolerance `tol` (a
/// component's tolerance below [`MIN_TOLERANCE`] counts as that) and the
/// input limits: at each knot `stage * sum (dx_i / tol_i)^2` on the
/// deviation from the plan plus `input * ((dF / thrust)^2 + (d delta /
/// thrust_angle)^2)` on the input's departure from the plan's; at the end
/// `end * sum (e_i / tol_i)^2` on the distance from the goal (components
/// the goal leaves free: the stage weight on the deviation from the plan's
/// end).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerWeights {
    /// On the deviation from the plan at each knot.
    pub stage: f64,
    /// On the distance from the goal at the end.
    pub end: f64,
    /// On the input's departure from the plan's.
    pub input: f64,
    /// Most iterative-LQR passes that re-sail the policy in the nominal
    /// water; they stop when one lowers the cost by less than
    /// [`SETTLED`] of it. 0: one affine pass along the plan itself (its
    /// feedforward makes up for the plan's defects in the sailed model).
    pub passes: usize,
}

/// The smallest tolerance a weight is scaled by (m, rad, m/s, rad/s).
pub const MIN_TOLERANCE: f64 = 1e-3;

/// Relative cost decrease below which the passes stop.
pub const SETTLED: f64 = 1e-4;

/// Step lengths the passes try on the feedforward.
const ALPHAS: [f64; 4] = [1.0, 0.5, 0.25, 0.125];

impl Default for TrackerWeights {
    /// One arrival tolerance off the plan at a knot weighs as much as a
    /// full-range input change; the end weighs as a hundred knots; ten
    /// passes at most.
    fn default() -> Self {
        TrackerWeights {
            stage: 1.0,
            end: 100.0,
            input: 1.0,
            passes: 10,
        }
    }
}

/// The rollouts' LQR policy `u_k = u_ref,k - K_k (x_k - x_ref,k)`
/// (unsaturated; the actuator saturates it).
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    /// Reference states `x_ref,k`, `k = 0 ..= N`.
    pub states: Vec<State>,
    /// Reference inputs `u_ref,k` (feedforward included).
    pub inputs: Vec<Control>,
    /// Gains `K_k`.
    pub gains: Vec<Gain>,
}

/// The discrete model a [`Tracker`] linearizes and re-sails its plan in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// `substeps` classic RK4 steps per plan step (>= 1): the rollouts'
    /// sailed model, `boat_dynamics::simulate` with `Integrator::Rk4`.
    Sailed {
        /// RK4 steps per plan step.
        substeps: usize,
    },
    /// The planner's forward-Euler transcription, one step per plan step.
    ForwardEuler,
}

impl Model {
    /// One plan step from `x` at time `t`.
    fn step(&self, sc: &Scenario, x: &State, u: &Control, t: f64, dt: f64) -> State {
        match *self {
            Model::Sailed { substeps } => {
                let h = dt / substeps as f64;
                let mut y = *x;
                for i in 0..substeps {
                    y = rk4_step(&sc.boat, &sc.current, &y, u, t + i as f64 * h, h);
                }
                y
            }
            Model::ForwardEuler => euler_step(&sc.boat, &sc.current, x, u, t, dt),
        }
    }

    /// One plan step and its Jacobians (by the chain rule through the
    /// substeps).
    fn step_jacobians(
        &self,
        sc: &Scenario,
        x: &State,
        u: &Control,
        t: f64,
        dt: f64,
    ) -> (State, SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
        match *self {
            Model::Sailed { substeps } => {
                sail_step_jacobians(&sc.boat, &sc.current, x, u, t, dt, substeps)
            }
            Model::ForwardEuler => euler_step_jacobians(&sc.boat, &sc.current, x, u, t, dt),
        }
    }
}

/// The sailed step and its Jacobians.
fn sail_step_jacobians(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
    substeps: usize,
) -> (State, SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
    let h = dt / substeps as f64;
    let (mut y, mut a, mut b) = (
        *x,
        SMatrix::<f64, 6, 6>::identity(),
        SMatrix::<f64, 6, 2>::zeros(),
    );
    for i in 0..substeps {
        let (y1, ai, bi) = rk4_step_jacobians(p, cur, &y, u, t + i as f64 * h, h);
        a = ai * a;
        b = ai * b + bi;
        y = y1;
    }
    (y, a, b)
}

/// The affine LQ problem of the tracker along a nominal `(xs, us)`.
struct Lq<'a> {
    sc: &'a Scenario,
    model: Model,
    plan_x: &'a [State],
    plan_u: &'a [Control],
    /// Where the end is pulled.
    end: State,
    q: SMatrix<f64, 6, 6>,
    qn: SMatrix<f64, 6, 6>,
    r: SMatrix<f64, 2, 2>,
    bounds: [(f64, f64); 2],
    /// Largest change of each input per step (`None`: free).
    rates: [Option<f64>; 2],
    dt: f64,
}

impl Lq<'_> {
    /// The tracking cost of a motion.
    fn cost(&self, xs: &[State], us: &[Control]) -> f64 {
        let n = us.len();
        let mut j = 0.0;
        for k in 0..n {
            let dx = deviation(&xs[k], &self.plan_x[k]);
            let du = us[k] - self.plan_u[k];
            j += (dx.transpose() * self.q * dx)[0] + (du.transpose() * self.r * du)[0];
        }
        let e = deviation(&xs[n], &self.end);
        j + (e.transpose() * self.qn * e)[0]
    }

    /// Gains and feedforward of `u_k = us_k - kf_k - K_k (x_k - xs_k)`,
    /// with the input components that the step would push past a bound
    /// held (no feedback on them at that step).
    fn backward(&self, xs: &[State], us: &[Control]) -> (Vec<Gain>, Vec<Control>) {
        let n = us.len();
        let mut gains = vec![Gain::zeros(); n];
        let mut ff = vec![Control::zeros(); n];
        let mut p = self.qn;
        let mut pv = self.qn * deviation(&xs[n], &self.end);
        for k in (0..n).rev() {
            let t = k as f64 * self.dt;
            let (next, a, b) = self
                .model
                .step_jacobians(self.sc, &xs[k], &us[k], t, self.dt);
            let d = deviation(&next, &xs[k + 1]);
            let qx = self.q * deviation(&xs[k], &self.plan_x[k]);
            let qu = self.r * (us[k] - self.plan_u[k]);
            let pd = p * d + pv;
            let hxx = self.q + a.transpose() * p * a;
            let huu = self.r + b.transpose() * p * b;
            let hux = b.transpose() * p * a;
            let hx = qx + a.transpose() * pd;
            let hu = qu + b.transpose() * pd;
            let Some(hi) = huu.try_inverse() else {
                break;
            };
            let mut kk = hi * hux;
            let mut kf = hi * hu;
            // a component at its bound that the step pushes further out is held
            let held: Vec<usize> = (0..2)
                .filter(|&c| {
                    let v = us[k][c] - kf[c];
                    v < self.bounds[c].0 || v > self.bounds[c].1
                })
                .collect();
            if !held.is_empty() {
                kk = Gain::zeros();
                kf = Control::zeros();
                if held.len() == 1 {
                    let c = 1 - held[0];
                    let h = huu[(c, c)];
                    if h > 0.0 {
                        for j in 0..6 {
                            kk[(c, j)] = hux[(c, j)] / h;
                        }
                        kf[c] = hu[c] / h;
                    }
                }
            }
            // the value function for these (possibly held) gains
            pv = hx - kk.transpose() * hu - hux.transpose() * kf + kk.transpose() * huu * kf;
            p = hxx - hux.transpose() * kk - kk.transpose() * hux + kk.transpose() * huu * kk;
            p = 0.5 * (p + p.transpose());
            gains[k] = kk;
            ff[k] = kf;
        }
        (gains, ff)
    }

    /// The policy sailed in the model from the start, saturated at the
    /// bounds and held to the rates (from `start_inputs`).
    fn forward(
        &self,
        xs: &[State],
        us: &[Control],
        gains: &[Gain],
        ff: &[Control],
        alpha: f64,
    ) -> (Vec<State>, Vec<Control>) {
        let sc = self.sc;
        let n = us.len();
        let mut nx = Vec::with_capacity(n + 1);
        let mut nu: Vec<Control> = Vec::with_capacity(n);
        nx.push(State::from(sc.start));
        for k in 0..n {
            let mut u = us[k] - ff[k] * alpha - gains[k] * deviation(&nx[k], &xs[k]);
            for c in 0..2 {
                u[c] = u[c].clamp(self.bounds[c].0, self.bounds[c].1);
                let prev = if k == 0 {
                    sc.start_inputs.map(|s| s[c])
                } else {
                    Some(nu[k - 1][c])
                };
                if let (Some(prev), Some(r)) = (prev, self.rates[c]) {
                    u[c] = u[c].clamp(prev - r, prev + r);
                }
            }
            let t = k as f64 * self.dt;
            nx.push(self.model.step(sc, &nx[k], &u, t, self.dt));
            nu.push(u);
        }
        (nx, nu)
    }
}

impl Tracker {
    /// The rollouts' tracker of plan `r` of `sc` for a boat sailed with
    /// `substeps` RK4 steps per plan step (>= 1) in `sc`'s water and
    /// judged against the arrival tolerance `tol`: the end is pulled onto
    /// the goal.
    pub fn new(
        sc: &Scenario,
        r: &SolveResult,
        tol: &[f64; 6],
        substeps: usize,
        w: &TrackerWeights,
    ) -> Tracker {
        let xs: Vec<State> = r.states.iter().map(|s| State::from(*s)).collect();
        let us: Vec<Control> = r.inputs.iter().map(|u| Control::from(*u)).collect();
        let mut end = xs[us.len()];
        for i in 0..6 {
            if let Some(g) = sc.goal[i] {
                end[i] = g;
            }
        }
        Tracker::along(sc, &xs, &us, r.dt, Model::Sailed { substeps }, tol, &end, w)
    }

    /// The tracker of the motion `(xs, us)` (`N + 1` states, `N >= 1`
    /// inputs, step `dt`) in `model`, from `sc.start`, with weights scaled
    /// by `tol` and the end pulled onto `end` in the goal's components (in
    /// the others onto the motion's end, at the stage weight).
    #[allow(clippy::too_many_arguments)]
    pub fn along(
        sc: &Scenario,
        xs: &[State],
        us: &[Control],
        dt: f64,
        model: Model,
        tol: &[f64; 6],
        end: &State,
        w: &TrackerWeights,
    ) -> Tracker {
        let n = us.len();
        let inv2 = |v: f64| 1.0 / v.max(MIN_TOLERANCE).powi(2);
        let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(tol.map(|t| w.stage * inv2(t))));
        let mut qn = q;
        let mut target = xs[n];
        for i in 0..6 {
            if sc.goal[i].is_some() {
                qn[(i, i)] = w.end * inv2(tol[i]);
                target[i] = end[i];
            }
        }
        let lim = &sc.limits;
        let lq = Lq {
            sc,
            model,
            plan_x: xs,
            plan_u: us,
            end: target,
            q,
            qn,
            r: SMatrix::<f64, 2, 2>::from_diagonal(&SVector::from([
                w.input * inv2(lim.thrust),
                w.input * inv2(lim.thrust_angle),
            ])),
            bounds: [
                (-lim.astern(), lim.thrust),
                (-lim.thrust_angle, lim.thrust_angle),
            ],
            rates: lim.rates().map(|r| r.map(|r| r * dt)),
            dt,
        };
        let (mut xs, mut us) = (xs.to_vec(), us.to_vec());
        // the motion given need not be one of the model: any sailed one is better
        let mut best = f64::INFINITY;
        for _ in 0..w.passes {
            let (gains, ff) = lq.backward(&xs, &us);
            let Some((j, nx, nu)) = ALPHAS
                .iter()
                .map(|&alpha| {
                    let (nx, nu) = lq.forward(&xs, &us, &gains, &ff, alpha);
                    (lq.cost(&nx, &nu), nx, nu)
                })
                .filter(|(j, _, _)| j.is_finite())
                .min_by(|a, b| a.0.total_cmp(&b.0))
            else {
                break;
            };
            if j >= best {
                break;
            }
            let settled = best - j <= SETTLED * j;
            (best, xs, us) = (j, nx, nu);
            if settled {
                break;
            }
        }
        let (gains, ff) = lq.backward(&xs, &us);
        if best.is_infinite() {
            // no sailed reference: the motion given with the feedforward
            // that makes up for its defects
            for k in 0..n {
                us[k] -= ff[k];
            }
        }
        Tracker {
            states: xs,
            inputs: us,
            gains,
        }
    }

    /// The command at knot `k` (`< N`) from the measured state.
    pub fn command(&self, k: usize, measured: &State) -> Control {
        self.inputs[k] - self.gains[k] * deviation(measured, &self.states[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        let mut sc = Scenario::from_json(
            r#"{"start": [0, 0, 0, 0, 0, 0], "goal": [0, 0, null, null, null, null],
                "horizon": {"steps": 1, "dt": 0.5}}"#,
        )
        .expect("valid");
        sc.current = CurrentField::Uniform { vx: 0.6, vy: -0.2 };
        sc
    }

    /// Each model's step Jacobians against central differences.
    #[test]
    fn step_jacobians_match_differences() {
        let sc = scenario();
        let x = State::from([1.0, -2.0, 0.7, 0.8, -0.3, 0.1]);
        let u = Control::new(4000.0, 0.3);
        for model in [Model::Sailed { substeps: 4 }, Model::ForwardEuler] {
            let step = |x: &State, u: &Control| model.step(&sc, x, u, 1.5, 0.5);
            let (y, a, b) = model.step_jacobians(&sc, &x, &u, 1.5, 0.5);
            assert_eq!(y, step(&x, &u));
            for j in 0..6 {
                let h = 1e-6;
                let (mut xp, mut xm) = (x, x);
                xp[j] += h;
                xm[j] -= h;
                let d = (step(&xp, &u) - step(&xm, &u)) / (2.0 * h);
                assert!((d - a.column(j)).norm() < 1e-6, "{model:?} A column {j}");
            }
            for j in 0..2 {
                let h = if j == 0 { 1e-2 } else { 1e-6 };
                let (mut up, mut um) = (u, u);
                up[j] += h;
                um[j] -= h;
                let d = (step(&x, &up) - step(&x, &um)) / (2.0 * h);
                let scale = 1.0 + b.column(j).norm();
                assert!(
                    (d - b.column(j)).norm() < 1e-6 * scale,
                    "{model:?} B column {j}"
                );
            }
        }
    }
}
