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

use boat_dynamics::discrete::{euler_step_jacobians, rk4_step, rk4_step_jacobians};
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

/// The sailed model of one plan step: `substeps` RK4 steps in `cur`.
fn sail_step(
    p: &BoatParams,
    cur: &CurrentField,
    x: &State,
    u: &Control,
    t: f64,
    dt: f64,
    substeps: usize,
) -> State {
    let h = dt / substeps as f64;
    let mut y = *x;
    for i in 0..substeps {
        y = rk4_step(p, cur, &y, u, t + i as f64 * h, h);
    }
    y
}

/// The sailed step and its Jacobians (chain rule through the substeps).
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
    plan_x: Vec<State>,
    plan_u: Vec<Control>,
    /// Where the end is pulled: the goal, the plan's end where it is free.
    goal: State,
    q: SMatrix<f64, 6, 6>,
    qn: SMatrix<f64, 6, 6>,
    r: SMatrix<f64, 2, 2>,
    bounds: [(f64, f64); 2],
    dt: f64,
    substeps: usize,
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
        let e = deviation(&xs[n], &self.goal);
        j + (e.transpose() * self.qn * e)[0]
    }

    /// Gains and feedforward of `u_k = us_k - kf_k - K_k (x_k - xs_k)`,
    /// with the input components that the step would push past a bound
    /// held (no feedback on them at that step).
    fn backward(&self, xs: &[State], us: &[Control]) -> (Vec<Gain>, Vec<Control>) {
        let n = us.len();
        let sc = self.sc;
        let mut gains = vec![Gain::zeros(); n];
        let mut ff = vec![Control::zeros(); n];
        let mut p = self.qn;
        let mut pv = self.qn * deviation(&xs[n], &self.goal);
        for k in (0..n).rev() {
            let t = k as f64 * self.dt;
            let (next, a, b) = sail_step_jacobians(
                &sc.boat,
                &sc.current,
                &xs[k],
                &us[k],
                t,
                self.dt,
                self.substeps,
            );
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
            pv = hx - kk.transpose() * hu - hux.transpose() * kf + kk.transpose() * huu * kf;
            p = hxx - hux.transpose() * kk - kk.transpose() * hux + kk.transpose() * huu * kk;
            p = 0.5 * (p + p.transpose());
            gains[k] = kk;
            ff[k] = kf;
        }
        (gains, ff)
    }

    /// The policy sailed from the start in the nominal water, saturated.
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
        let mut nu = Vec::with_capacity(n);
        nx.push(State::from(sc.start));
        for k in 0..n {
            let mut u = us[k] - ff[k] * alpha - gains[k] * deviation(&nx[k], &xs[k]);
            for c in 0..2 {
                u[c] = u[c].clamp(self.bounds[c].0, self.bounds[c].1);
            }
            let t = k as f64 * self.dt;
            nx.push(sail_step(
                &sc.boat,
                &sc.current,
                &nx[k],
                &u,
                t,
                self.dt,
                self.substeps,
            ));
            nu.push(u);
        }
        (nx, nu)
    }
}

impl Tracker {
    /// The tracker of plan `r` of `sc` for a boat sailed with `substeps`
    /// RK4 steps per plan step (>= 1) in `sc`'s water and judged against
    /// the arrival tolerance `tol`.
    pub fn new(
        sc: &Scenario,
        r: &SolveResult,
        tol: &[f64; 6],
        substeps: usize,
        w: &TrackerWeights,
    ) -> Tracker {
        let n = r.inputs.len();
        let plan_x: Vec<State> = r.states.iter().map(|s| State::from(*s)).collect();
        let plan_u: Vec<Control> = r.inputs.iter().map(|u| Control::from(*u)).collect();
        let inv2 = |v: f64| 1.0 / v.max(MIN_TOLERANCE).powi(2);
        let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(tol.map(|t| w.stage * inv2(t))));
        let mut qn = q;
        let mut goal = plan_x[n];
        for i in 0..6 {
            if let Some(g) = sc.goal[i] {
                qn[(i, i)] = w.end * inv2(tol[i]);
                goal[i] = g;
            }
        }
        let lim = &sc.limits;
        let lq = Lq {
            sc,
            plan_x: plan_x.clone(),
            plan_u: plan_u.clone(),
            goal,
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
            dt: r.dt,
            substeps,
        };
        let (mut xs, mut us) = (plan_x, plan_u);
        // the plan itself is not a sailed motion: any sailed one is better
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
            // no sailed reference: the plan with the feedforward that
            // makes up for its defects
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

    /// The sailed step's Jacobians against central differences.
    #[test]
    fn sailed_jacobians_match_differences() {
        let p = BoatParams::default();
        let cur = CurrentField::Uniform { vx: 0.6, vy: -0.2 };
        let x = State::from([1.0, -2.0, 0.7, 0.8, -0.3, 0.1]);
        let u = Control::new(4000.0, 0.3);
        let (y, a, b) = sail_step_jacobians(&p, &cur, &x, &u, 1.5, 0.5, 4);
        assert_eq!(y, sail_step(&p, &cur, &x, &u, 1.5, 0.5, 4));
        for j in 0..6 {
            let h = 1e-6;
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            let d = (sail_step(&p, &cur, &xp, &u, 1.5, 0.5, 4)
                - sail_step(&p, &cur, &xm, &u, 1.5, 0.5, 4))
                / (2.0 * h);
            assert!(
                (d - a.column(j)).norm() < 1e-6,
                "A column {j}: {d} against {}",
                a.column(j)
            );
        }
        for j in 0..2 {
            let h = if j == 0 { 1e-2 } else { 1e-6 };
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            let d = (sail_step(&p, &cur, &x, &up, 1.5, 0.5, 4)
                - sail_step(&p, &cur, &x, &um, 1.5, 0.5, 4))
                / (2.0 * h);
            assert!(
                (d - b.column(j)).norm() < 1e-6 * (1.0 + b.column(j).norm()),
                "B column {j}"
            );
        }
    }
}
