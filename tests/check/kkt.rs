//! First-order optimality of a returned plan, recomputed independently.
//!
//! The checker's own model (no item of the planner), the returned states and
//! inputs, and multipliers found here: the dynamics' multipliers by the
//! adjoint recursion of the scenario's transcription (forward Euler, or
//! backward Euler's implicit steps solved here by Newton's method; states
//! eliminated,
//! the inputs the only variables), those of the active goal, clearance and
//! input-bound constraints by a sign-constrained least-squares fit (a small
//! convex QP solved by Clarabel). The residual is what no admissible choice
//! of multipliers can cancel: the projected reduced gradient of the
//! Lagrangian, per input and knot, in units of cost per full range of the
//! input (thrust limit, thrust-angle limit). At a KKT point it is zero; the
//! fit is its least-squares version, so the residual is an upper bound on
//! the best one.
//!
//! Jacobians are central differences of the checker's `f`. The fuel cost's
//! kink (`|F|` at `F = 0`) is a subgradient interval; an active rate
//! limit's gradient is over the inputs directly. With free final time the
//! step length is one more variable (a last row, `worst` = `(N, 0)`), its
//! derivatives by differences too. Not supported (an explicit
//! `unsupported` entry): a transcription other than these two.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
use serde_json::Value;

use super::{
    field, goal_spec, hull, num, obstacle, obstacle_values, place, point, signed_distance, Boat,
    Field, Obstacle, Shape,
};

/// Distance to a goal bound (metres, radians, m/s, rad/s) within which the bound counts as active.
const GOAL_ACTIVE: f64 = 1e-3;
/// Clearance margin, metres, within which an obstacle counts as touching.
const CLEARANCE_ACTIVE: f64 = 1e-2;
/// Fraction of an input's limit within which it counts as at the limit.
const BOUND_ACTIVE: f64 = 1e-3;

/// The recomputed first-order optimality of a plan.
#[derive(Debug, Clone, Default)]
pub struct Kkt {
    /// Largest component of the residual over the reduced gradient's own
    /// scale (`max(1, |reduced cost gradient|)` in the same units).
    pub relative: f64,
    /// Largest component of the projected reduced gradient of the
    /// Lagrangian, cost per full input range.
    pub absolute: f64,
    /// Largest component of the reduced cost gradient alone (no multipliers).
    pub gradient: f64,
    /// Knot and input (0 thrust, 1 angle) of the largest residual; `(N, 0)`
    /// is the step length with free time.
    pub worst: (usize, usize),
    /// With a fuel cost: the largest excess, over the fuel kink's
    /// interval, of the Lagrangian's derivative in the thrust at a
    /// coasting step along the best angle within the limit (the fitted
    /// multipliers; relative, as `relative`). Zero where every coasting
    /// step is stationary in the thrust vector, not only in `(F, delta)`;
    /// not part of `relative`. Not measured with rate limits or a
    /// smoothness cost (both bind the angle at zero thrust too).
    pub coasting: f64,
    /// Active goal components and clearance contacts given multipliers.
    pub active: usize,
    /// Features this recomputation does not handle: no verdict then.
    pub unsupported: Vec<String>,
    /// Malformed input.
    pub errors: Vec<String>,
}

/// Everything the recomputation reads from the scenario.
struct Setup {
    /// Backward Euler (`x[k+1] = x[k] + dt f(x[k+1], u[k], (k+1) dt)`)
    /// rather than forward.
    backward: bool,
    boat: Boat,
    field: Field,
    n: usize,
    dt: f64,
    goal: Vec<Option<(f64, f64)>>,
    thrust: f64,
    reverse: f64,
    angle: f64,
    w_fuel: f64,
    w_dist: f64,
    w_smooth: f64,
    /// `horizon.free_time` (`min_dt`, `max_dt`): the step length is then
    /// one more variable.
    free: Option<(f64, f64)>,
    w_time: f64,
    /// `limits.thrust_rate`, `limits.thrust_angle_rate` (per second).
    rates: [Option<f64>; 2],
    /// The actuator state before the first step, if the scenario fixes it.
    start_inputs: Option<[f64; 2]>,
    hull: Shape,
    clearance: f64,
    between: bool,
    obstacles: Vec<Obstacle>,
}

/// The scenario's optimality data, or what is unsupported or malformed.
fn setup(sc: &Value, dt: f64, out: &mut Kkt) -> Result<Option<Setup>, String> {
    let mut errors = Vec::new();
    let boat = Boat::from_json(sc.get("boat"), &mut errors);
    out.errors.extend(errors);
    let field = match field(sc.get("current"))? {
        Ok(f) => f,
        Err(kind) => {
            out.unsupported.push(kind);
            return Ok(None);
        }
    };
    let horizon = sc.get("horizon").ok_or("horizon is missing")?;
    let n = horizon
        .get("steps")
        .and_then(Value::as_u64)
        .ok_or("horizon.steps is missing")? as usize;
    let free = match horizon.get("free_time") {
        Some(f) if !f.is_null() => Some((
            num(f, "min_dt", None, "horizon.free_time")?,
            num(f, "max_dt", None, "horizon.free_time")?,
        )),
        _ => None,
    };
    let solver = sc.get("solver");
    let tr = solver
        .and_then(|s| s.get("transcription"))
        .and_then(Value::as_str)
        .unwrap_or("forward_euler");
    if tr != "forward_euler" && tr != "backward_euler" {
        out.unsupported.push(format!("transcription {tr:?}"));
    }
    let empty = Value::Object(Default::default());
    let limits = sc.get("limits").unwrap_or(&empty);
    if !out.unsupported.is_empty() {
        return Ok(None);
    }
    let goal = goal_spec(sc)?;
    let costs = sc.get("costs").unwrap_or(&empty);
    let obstacles = obstacle_values(sc)
        .iter()
        .enumerate()
        .map(|(i, o)| obstacle(o, i))
        .collect::<Result<Vec<_>, _>>()?;
    let thrust = num(limits, "thrust", Some(10000.0), "limits")?;
    let rate = |key: &str| limits.get(key).and_then(Value::as_f64);
    let start_inputs = sc.get("start_inputs").and_then(point);
    Ok(Some(Setup {
        backward: tr == "backward_euler",
        free,
        w_time: num(costs, "time", Some(0.0), "costs")?,
        rates: [rate("thrust_rate"), rate("thrust_angle_rate")],
        start_inputs,
        hull: hull(sc.get("hull"), &boat)?,
        boat,
        field,
        n,
        dt,
        goal,
        thrust,
        reverse: num(limits, "reverse_thrust", Some(thrust), "limits")?,
        angle: num(
            limits,
            "thrust_angle",
            Some(2.0 * std::f64::consts::PI / 5.0),
            "limits",
        )?,
        w_fuel: num(costs, "fuel", Some(0.0), "costs")?,
        w_dist: num(costs, "distance", Some(0.0), "costs")?,
        w_smooth: num(costs, "smoothness", Some(0.0), "costs")?,
        clearance: num(sc, "clearance", Some(0.0), "scenario")?,
        between: solver
            .and_then(|s| s.get("check_between_knots"))
            .and_then(Value::as_bool)
            .unwrap_or(true),
        obstacles,
    }))
}

type Mat6 = [[f64; 6]; 6];
type Mat62 = [[f64; 2]; 6];

/// `m^-1 r` by Gaussian elimination with partial pivoting (a zero pivot
/// leaves its component 0: the Newton step then simply does not move it).
fn solve6(mut m: Mat6, mut r: [f64; 6]) -> [f64; 6] {
    for c in 0..6 {
        let p = (c..6)
            .max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))
            .unwrap_or(c);
        m.swap(c, p);
        r.swap(c, p);
        if m[c][c] == 0.0 {
            continue;
        }
        for i in c + 1..6 {
            let q = m[i][c] / m[c][c];
            for j in c..6 {
                m[i][j] -= q * m[c][j];
            }
            r[i] -= q * r[c];
        }
    }
    let mut x = [0.0; 6];
    for c in (0..6).rev() {
        let s: f64 = (c + 1..6).map(|j| m[c][j] * x[j]).sum();
        x[c] = if m[c][c] == 0.0 {
            0.0
        } else {
            (r[c] - s) / m[c][c]
        };
    }
    x
}
/// An active constraint: its gradient over the states as (knot, gradient)
/// terms, whether its multiplier is sign-constrained (an inequality), and
/// its explicit derivative in the step length (free time: a moving
/// obstacle is met at `(k + s) dt`).
type Active = (Vec<(usize, [f64; 6])>, bool, f64);

impl Setup {
    /// The step from `x` at time `t` (the current at the boat).
    fn step(&self, x: &[f64; 6], u: &[f64; 2], t: f64) -> [f64; 6] {
        self.step_with(x, u, t, self.dt)
    }

    /// The step of length `dt` from `x` at time `t`: forward Euler's
    /// `x + dt f(x, u, t)`, or the `x1` of backward Euler's `x1 = x + dt
    /// f(x1, u, t + dt)`, found by Newton's method from the forward step.
    fn step_with(&self, x: &[f64; 6], u: &[f64; 2], t: f64, dt: f64) -> [f64; 6] {
        let f = |y: &[f64; 6], t: f64| self.boat.f(y, u, self.field.velocity(y[0], y[1], t));
        let fx = f(x, t);
        let forward = std::array::from_fn(|i| x[i] + dt * fx[i]);
        if !self.backward {
            return forward;
        }
        let residual = |y: &[f64; 6]| -> [f64; 6] {
            let fy = f(y, t + dt);
            std::array::from_fn(|i| y[i] - x[i] - dt * fy[i])
        };
        let mut y = forward;
        for _ in 0..50 {
            let r = residual(&y);
            let mut jac = [[0.0; 6]; 6];
            for j in 0..6 {
                let h = 1e-7 * y[j].abs().max(1.0);
                let (mut yp, mut ym) = (y, y);
                yp[j] += h;
                ym[j] -= h;
                let (rp, rm) = (residual(&yp), residual(&ym));
                for i in 0..6 {
                    jac[i][j] = (rp[i] - rm[i]) / (2.0 * h);
                }
            }
            let d = solve6(jac, r);
            let size = (0..6).fold(0.0, |m: f64, i| m.max(d[i].abs() / y[i].abs().max(1.0)));
            y = std::array::from_fn(|i| y[i] - d[i]);
            if size < 1e-14 {
                break;
            }
        }
        y
    }

    /// `d x[k+1] / d dt` of step `k` (its time moving with it), by
    /// central differences.
    fn step_dt(&self, x: &[f64; 6], u: &[f64; 2], k: usize) -> [f64; 6] {
        let h = 1e-6 * self.dt;
        let at = |dt: f64| self.step_with(x, u, k as f64 * dt, dt);
        let (p, m) = (at(self.dt + h), at(self.dt - h));
        std::array::from_fn(|i| (p[i] - m[i]) / (2.0 * h))
    }

    /// The step's Jacobians `(A, B)` by central differences.
    fn jacobians(&self, x: &[f64; 6], u: &[f64; 2], t: f64) -> (Mat6, Mat62) {
        let mut a = [[0.0; 6]; 6];
        let mut b = [[0.0; 2]; 6];
        for j in 0..8 {
            let h = if j < 6 {
                1e-6 * x[j].abs().max(1.0)
            } else if j == 6 {
                1e-6 * u[0].abs().max(self.thrust)
            } else {
                1e-7
            };
            let (mut xp, mut xm, mut up, mut um) = (*x, *x, *u, *u);
            if j < 6 {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - 6] += h;
                um[j - 6] -= h;
            }
            let (fp, fm) = (self.step(&xp, &up, t), self.step(&xm, &um, t));
            for i in 0..6 {
                let d = (fp[i] - fm[i]) / (2.0 * h);
                if j < 6 {
                    a[i][j] = d;
                } else {
                    b[i][j - 6] = d;
                }
            }
        }
        (a, b)
    }

    /// The reduced gradient over the inputs of a function of the states
    /// (`gx[k]`, `k = 0..=n`) and inputs (`gu[k]`), the start held fixed:
    /// the adjoint recursion of the linearized steps.
    fn reduce(&self, jac: &[(Mat6, Mat62)], gx: &[[f64; 6]], gu: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.reduce_with_time(jac, &[], gx, gu).0
    }

    /// [`Setup::reduce`], and with the steps' `d x[k+1] / d dt` in `hs`
    /// the part over the step length through the states (0 without).
    fn reduce_with_time(
        &self,
        jac: &[(Mat6, Mat62)],
        hs: &[[f64; 6]],
        gx: &[[f64; 6]],
        gu: &[[f64; 2]],
    ) -> (Vec<[f64; 2]>, f64) {
        let mut lam = gx[self.n];
        let mut r = vec![[0.0; 2]; self.n];
        let mut dt = 0.0;
        for k in (0..self.n).rev() {
            let (a, b) = &jac[k];
            for m in 0..2 {
                r[k][m] = gu[k][m] + (0..6).map(|i| b[i][m] * lam[i]).sum::<f64>();
            }
            if let Some(h) = hs.get(k) {
                dt += (0..6).map(|i| h[i] * lam[i]).sum::<f64>();
            }
            let next: [f64; 6] =
                std::array::from_fn(|j| gx[k][j] + (0..6).map(|i| a[i][j] * lam[i]).sum::<f64>());
            lam = next;
        }
        (r, dt)
    }

    /// The cost's explicit derivative in the step length, the states and
    /// inputs held (free time).
    fn cost_dt(&self, xs: &[[f64; 6]], us: &[[f64; 2]]) -> f64 {
        let n = self.n;
        let mut g = self.w_time * n as f64;
        g += self.w_fuel * us.iter().map(|u| u[0].abs()).sum::<f64>();
        g += self.w_dist
            * xs[..n]
                .iter()
                .map(|x| x[3] * x[3] + x[4] * x[4])
                .sum::<f64>();
        for k in 0..n.saturating_sub(1) {
            let df = (us[k + 1][0] - us[k][0]) / self.thrust;
            let dd = us[k + 1][1] - us[k][1];
            g -= self.w_smooth * (df * df + dd * dd) / (self.dt * self.dt);
        }
        g
    }

    /// The smooth part of the cost's gradient: distance and smoothness
    /// (the fuel term is the kink's, in [`Setup::fuel_sets`]).
    fn cost_gradient(&self, xs: &[[f64; 6]], us: &[[f64; 2]]) -> (Vec<[f64; 6]>, Vec<[f64; 2]>) {
        let (n, dt) = (self.n, self.dt);
        let mut gx = vec![[0.0; 6]; n + 1];
        let mut gu = vec![[0.0; 2]; n];
        for k in 0..n {
            gx[k][3] += 2.0 * self.w_dist * dt * xs[k][3];
            gx[k][4] += 2.0 * self.w_dist * dt * xs[k][4];
        }
        if self.w_smooth != 0.0 {
            for k in 0..n.saturating_sub(1) {
                let df = (us[k + 1][0] - us[k][0]) / dt / self.thrust;
                let dd = (us[k + 1][1] - us[k][1]) / dt;
                let gf = 2.0 * self.w_smooth * df / self.thrust;
                let gd = 2.0 * self.w_smooth * dd;
                gu[k + 1][0] += gf;
                gu[k][0] -= gf;
                gu[k + 1][1] += gd;
                gu[k][1] -= gd;
            }
        }
        (gx, gu)
    }

    /// The fuel term's gradient where `|F|` is smooth, and the half-width
    /// of its subgradient interval where `F` is at the kink.
    fn fuel(&self, us: &[[f64; 2]], gu: &mut [[f64; 2]]) -> Vec<f64> {
        let c = self.w_fuel * self.dt;
        us.iter()
            .zip(gu.iter_mut())
            .map(|(u, g)| {
                if c == 0.0 {
                    0.0
                } else if u[0].abs() <= BOUND_ACTIVE * self.thrust {
                    c
                } else {
                    g[0] += c * u[0].signum();
                    0.0
                }
            })
            .collect()
    }

    /// The active goal bounds and clearance contacts: each as its state
    /// gradient (knot, gradient) terms and whether its multiplier is
    /// sign-constrained (an inequality) or free (a zero tolerance).
    fn active(&self, xs: &[[f64; 6]]) -> Vec<Active> {
        let n = self.n;
        let mut out = Vec::new();
        for (i, g) in self.goal.iter().enumerate() {
            let Some((g, tol)) = *g else { continue };
            let e = xs[n][i] - g;
            let mut unit = [0.0; 6];
            if tol == 0.0 {
                unit[i] = 1.0;
                out.push((vec![(n, unit)], false, 0.0));
            } else if e >= tol - GOAL_ACTIVE {
                unit[i] = 1.0;
                out.push((vec![(n, unit)], true, 0.0));
            } else if e <= -tol + GOAL_ACTIVE {
                unit[i] = -1.0;
                out.push((vec![(n, unit)], true, 0.0));
            }
        }
        for o in &self.obstacles {
            for k in 0..=n {
                if let Some(g) = self.contact(o, xs, k, 0.0) {
                    out.push((vec![(k, g)], true, self.contact_dt(o, xs, k, 0.0)));
                }
                if self.between && k < n {
                    if let Some(s) = self.closest_between(o, xs, k) {
                        if let Some(g) = self.contact(o, xs, k, s) {
                            let a: [f64; 6] = std::array::from_fn(|i| (1.0 - s) * g[i]);
                            let b: [f64; 6] = std::array::from_fn(|i| s * g[i]);
                            let dt = self.contact_dt(o, xs, k, s);
                            out.push((vec![(k, a), (k + 1, b)], true, dt));
                        }
                    }
                }
            }
        }
        out
    }

    /// The active rate limits `|u[k] - u[k-1]| <= rate dt` (from the
    /// start's actuator state at `k = 0`, where fixed), within
    /// [`BOUND_ACTIVE`] of the allowance: each as its gradient over the
    /// inputs, `s (e[k] - e[k-1])` with `s` the sign of the change.
    fn active_rates(&self, us: &[[f64; 2]]) -> Vec<(Vec<[f64; 2]>, f64)> {
        let mut out = Vec::new();
        for (m, rate) in self.rates.iter().enumerate() {
            let Some(rate) = *rate else { continue };
            let allowed = rate * self.dt;
            for k in 0..self.n {
                let prev = if k == 0 {
                    match self.start_inputs {
                        Some(p) => p[m],
                        None => continue,
                    }
                } else {
                    us[k - 1][m]
                };
                let change = us[k][m] - prev;
                if change.abs() < allowed * (1.0 - BOUND_ACTIVE) {
                    continue;
                }
                let mut g = vec![[0.0; 2]; self.n];
                g[k][m] = change.signum();
                if k > 0 {
                    g[k - 1][m] = -change.signum();
                }
                // the allowance `rate dt` grows with a free step length
                out.push((g, -rate));
            }
        }
        out
    }

    /// The pose `s` of the way from knot `k` to `k + 1`, and its time.
    fn pose(&self, xs: &[[f64; 6]], k: usize, s: f64) -> ([f64; 3], f64) {
        let b = &xs[(k + 1).min(self.n)];
        let a = &xs[k];
        (
            std::array::from_fn(|i| a[i] + s * (b[i] - a[i])),
            (k as f64 + s) * self.dt,
        )
    }

    /// Clearance margin of the hull at `pose` against `o` at time `t`.
    fn margin(&self, o: &Obstacle, pose: [f64; 3], t: f64) -> f64 {
        let h = place(&self.hull, pose[0], pose[1], pose[2]);
        signed_distance(&h, &o.placed(t)) - self.clearance
    }

    /// The gradient over the pose of `clearance - distance` where the hull
    /// touches `o` (margin within [`CLEARANCE_ACTIVE`]), else `None`.
    fn contact(&self, o: &Obstacle, xs: &[[f64; 6]], k: usize, s: f64) -> Option<[f64; 6]> {
        let (pose, t) = self.pose(xs, k, s);
        if self.margin(o, pose, t) > CLEARANCE_ACTIVE {
            return None;
        }
        let mut g = [0.0; 6];
        for i in 0..3 {
            let h = 1e-6;
            let (mut p, mut m) = (pose, pose);
            p[i] += h;
            m[i] -= h;
            g[i] = -(self.margin(o, p, t) - self.margin(o, m, t)) / (2.0 * h);
        }
        Some(g)
    }

    /// With free time, the derivative of `clearance - distance` in the step
    /// length at the pose `s` of the way from knot `k` (the obstacle is met
    /// at `(k + s) dt`); 0 with a fixed step.
    fn contact_dt(&self, o: &Obstacle, xs: &[[f64; 6]], k: usize, s: f64) -> f64 {
        if self.free.is_none() {
            return 0.0;
        }
        let (pose, _) = self.pose(xs, k, s);
        let h = 1e-6 * self.dt;
        let at = |dt: f64| self.margin(o, pose, (k as f64 + s) * dt);
        -(at(self.dt + h) - at(self.dt - h)) / (2.0 * h)
    }

    /// The interior point of segment `k` nearest `o`, if it is nearer than
    /// both ends: the best of 33 samples (ends included), refined by
    /// golden-section search between its neighbours, so that a minimum
    /// within a sample's width of an end is found too.
    fn closest_between(&self, o: &Obstacle, xs: &[[f64; 6]], k: usize) -> Option<f64> {
        let at = |s: f64| {
            let (p, t) = self.pose(xs, k, s);
            self.margin(o, p, t)
        };
        let m = 32;
        let samples: Vec<f64> = (0..=m).map(|i| at(i as f64 / m as f64)).collect();
        let i = (0..=m).min_by(|&a, &b| samples[a].total_cmp(&samples[b]))?;
        let (mut lo, mut hi) = (
            i.saturating_sub(1) as f64 / m as f64,
            (i + 1).min(m) as f64 / m as f64,
        );
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..60 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if at(a) < at(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let s = 0.5 * (lo + hi);
        let ends = samples[0].min(samples[m]);
        (s > 1e-9 && s < 1.0 - 1e-9 && at(s) < ends).then_some(s)
    }
}

/// The sign set of an input's bound multiplier: `(lo, hi)` bounds on what
/// may be added to its reduced gradient.
fn bound_set(u: f64, lo: f64, hi: f64, kink: f64) -> (f64, f64) {
    let range = hi - lo;
    let (mut a, mut b) = (-kink, kink);
    if u >= hi - BOUND_ACTIVE * range {
        // F <= hi, multiplier >= 0 added with sign +: the gradient may be negative
        b = f64::INFINITY;
    }
    if u <= lo + BOUND_ACTIVE * range {
        a = f64::NEG_INFINITY;
    }
    (a, b)
}

/// Recompute the first-order optimality of `states`, `inputs` for the
/// scenario `sc` (fixed `dt`, forward Euler).
pub fn kkt(sc: &Value, states: &[[f64; 6]], inputs: &[[f64; 2]], dt: f64) -> Kkt {
    let mut out = Kkt::default();
    match setup(sc, dt, &mut out) {
        Err(e) => out.errors.push(e),
        Ok(None) => {}
        Ok(Some(s)) => {
            if states.len() != s.n + 1 || inputs.len() != s.n {
                out.errors
                    .push(format!("{} states, {} inputs", states.len(), inputs.len()));
            } else if let Err(e) = fit(&s, states, inputs, &mut out) {
                out.errors.push(e);
            }
        }
    }
    out
}

/// The least-squares multipliers and the residual they leave.
fn fit(s: &Setup, xs: &[[f64; 6]], us: &[[f64; 2]], out: &mut Kkt) -> Result<(), String> {
    let n = s.n;
    let jac: Vec<(Mat6, Mat62)> = (0..n)
        .map(|k| s.jacobians(&xs[k], &us[k], k as f64 * s.dt))
        .collect();
    let (gx, mut gu) = s.cost_gradient(xs, us);
    let kinks = s.fuel(us, &mut gu);
    // with free time the step length is one more variable: its entry is a
    // last row `(knot n, thrust)`, in cost per its range
    let hs: Vec<[f64; 6]> = match s.free {
        Some(_) => (0..n).map(|k| s.step_dt(&xs[k], &us[k], k)).collect(),
        None => Vec::new(),
    };
    let scale = [s.thrust.max(s.reverse), s.angle];
    let time_row = |r: (Vec<[f64; 2]>, f64), explicit: f64| -> Vec<[f64; 2]> {
        let mut r0 = r.0;
        if let Some((lo, hi)) = s.free {
            r0.push([(r.1 + explicit) * (hi - lo) / scale[0], 0.0]);
        }
        r0
    };
    let r0 = time_row(s.reduce_with_time(&jac, &hs, &gx, &gu), s.cost_dt(xs, us));
    let active = s.active(xs);
    out.active = active.len();
    let rates = s.active_rates(us);
    let columns = |jac: &[(Mat6, Mat62)]| -> Vec<Vec<[f64; 2]>> {
        active
            .iter()
            .map(|(terms, _, explicit)| {
                let mut g = vec![[0.0; 6]; n + 1];
                for (k, v) in terms {
                    for i in 0..6 {
                        g[*k][i] += v[i];
                    }
                }
                time_row(
                    s.reduce_with_time(jac, &hs, &g, &vec![[0.0; 2]; n]),
                    *explicit,
                )
            })
            .collect()
    };
    let mut cols = columns(&jac);
    let mut sets: Vec<[(f64, f64); 2]> = (0..n)
        .map(|k| {
            [
                bound_set(us[k][0], -s.reverse, s.thrust, kinks[k] * scale[0]),
                bound_set(us[k][1], -s.angle, s.angle, 0.0),
            ]
        })
        .collect();
    if let Some((lo, hi)) = s.free {
        sets.push([bound_set(s.dt, lo, hi, 0.0), (0.0, 0.0)]);
    }
    let mut signed: Vec<bool> = active.iter().map(|(_, ineq, _)| *ineq).collect();
    signed.extend(rates.iter().map(|_| true));
    cols.extend(rates.into_iter().map(|(g, dt)| time_row((g, 0.0), dt)));
    let (e, theta) = solve_fit(&r0, &cols, &signed, &sets, scale)?;
    let mut worst = (0.0, (0, 0));
    let mut grad: f64 = 0.0;
    for k in 0..r0.len() {
        for m in 0..2 {
            grad = grad.max((r0[k][m] * scale[m]).abs());
            if e[2 * k + m].abs() > worst.0 {
                worst = (e[2 * k + m].abs(), (k, m));
            }
        }
    }
    out.absolute = worst.0;
    out.worst = worst.1;
    out.gradient = grad;
    out.relative = worst.0 / grad.max(1.0);
    // the Lagrangian's reduced gradient with the fitted multipliers, for
    // the steps' Jacobians `jac` (theta: the active columns' multipliers,
    // then the rates', which the coasting measure never has)
    debug_assert_eq!(theta.len(), cols.len());
    let lagrangian = |jac: &[(Mat6, Mat62)]| -> Vec<[f64; 2]> {
        let mut g = s.reduce_with_time(jac, &hs, &gx, &gu).0;
        for (col, th) in columns(jac).iter().zip(&theta[..active.len()]) {
            for (gk, ck) in g.iter_mut().zip(col) {
                gk[0] += th * ck[0];
            }
        }
        g
    };
    let rated = s.rates.iter().any(Option::is_some) || s.w_smooth > 0.0;
    if s.w_fuel > 0.0 && !s.backward && !rated && us.iter().any(|u| coasting(s, u)) {
        let excess = coasting_excess(s, xs, us, &jac, lagrangian, &kinks);
        out.coasting = excess * scale[0] / grad.max(1.0);
    }
    Ok(())
}

/// At a coasting step the angle moves nothing, so thrust may start along
/// any angle: the largest excess, over the fuel kink's interval `kinks`,
/// of the Lagrangian's derivative in the thrust along the best angle (a
/// grid of 721 within the limit), the derivative at angle `d` being
/// `a cos d + b sin d` from the Jacobians at 0 and a right angle
/// (`lagrangian` of the steps' Jacobians gives the reduced gradient).
fn coasting_excess(
    s: &Setup,
    xs: &[[f64; 6]],
    us: &[[f64; 2]],
    jac: &[(Mat6, Mat62)],
    lagrangian: impl Fn(&[(Mat6, Mat62)]) -> Vec<[f64; 2]>,
    kinks: &[f64],
) -> f64 {
    let at = |angle: f64| {
        let jac: Vec<(Mat6, Mat62)> = (0..s.n)
            .map(|k| match coasting(s, &us[k]) {
                true => s.jacobians(&xs[k], &[0.0, angle], k as f64 * s.dt),
                false => jac[k],
            })
            .collect();
        lagrangian(&jac)
    };
    let (g0, g90) = (at(0.0), at(std::f64::consts::FRAC_PI_2));
    let mut excess: f64 = 0.0;
    for k in (0..s.n).filter(|&k| coasting(s, &us[k])) {
        let (a, b) = (g0[k][0], g90[k][0]);
        let best = (0..=720)
            .map(|j| -s.angle + 2.0 * s.angle * j as f64 / 720.0)
            .fold(0.0_f64, |m, d| m.max((a * d.cos() + b * d.sin()).abs()));
        excess = excess.max(best - kinks[k]);
    }
    excess
}

/// Whether a step coasts: its thrust on the fuel kink, as [`Setup::fuel`]
/// counts it (within [`BOUND_ACTIVE`] of the limit; the planner's sit
/// below 5e-12 of it, or near 1e-6 after a feasibility restoration).
fn coasting(s: &Setup, u: &[f64; 2]) -> bool {
    u[0].abs() <= BOUND_ACTIVE * s.thrust
}

/// `min |e|^2` with `e = S (r0 + R theta) + beta`, `theta_j >= 0` where
/// signed, `beta` in each input's set (already in scaled units): the
/// residual `e` per input, scaled by `scale`, and the multipliers `theta`.
fn solve_fit(
    r0: &[[f64; 2]],
    cols: &[Vec<[f64; 2]>],
    signed: &[bool],
    sets: &[[(f64, f64); 2]],
    scale: [f64; 2],
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let nr = 2 * r0.len();
    let m = cols.len();
    // the inputs whose bound or kink lets a multiplier absorb residual
    let free: Vec<(usize, f64, f64)> = sets
        .iter()
        .enumerate()
        .flat_map(|(k, set)| {
            set.iter()
                .enumerate()
                .map(move |(c, &(lo, hi))| (2 * k + c, lo, hi))
        })
        .filter(|&(_, lo, hi)| lo < hi)
        .collect();
    // variables: e (nr), theta (m), beta (free.len())
    let nv = nr + m + free.len();
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    // e - S R theta - beta = S r0
    for k in 0..r0.len() {
        for c in 0..2 {
            let row = 2 * k + c;
            ai.push(row);
            aj.push(row);
            av.push(1.0);
            for (j, col) in cols.iter().enumerate() {
                let v = col[k][c] * scale[c];
                if v != 0.0 {
                    ai.push(row);
                    aj.push(nr + j);
                    av.push(-v);
                }
            }
            b.push(r0[k][c] * scale[c]);
        }
    }
    for (i, &(row, _, _)) in free.iter().enumerate() {
        ai.push(row);
        aj.push(nr + m + i);
        av.push(-1.0);
    }
    let nzero = b.len();
    let mut row = nzero;
    let mut ineq = |var: usize, sign: f64, rhs: f64| {
        // sign * var <= rhs
        if rhs.is_finite() {
            ai.push(row);
            aj.push(var);
            av.push(sign);
            b.push(rhs);
            row += 1;
        }
    };
    for (j, &sg) in signed.iter().enumerate() {
        if sg {
            ineq(nr + j, -1.0, 0.0);
        }
    }
    for (i, &(_, lo, hi)) in free.iter().enumerate() {
        ineq(nr + m + i, 1.0, hi);
        ineq(nr + m + i, -1.0, -lo);
    }
    let x = least_squares(nr, nv, (nzero, row), (ai, aj, av), &b)?;
    Ok((x[..nr].to_vec(), x[nr..nr + m].to_vec()))
}

/// Clarabel on `min |x[..nr]|^2` over `A x + s = b`, the first `nzero` of
/// the `rows` rows equalities and the rest inequalities: `x`.
fn least_squares(
    nr: usize,
    nv: usize,
    (nzero, rows): (usize, usize),
    (ai, aj, av): (Vec<usize>, Vec<usize>, Vec<f64>),
    b: &[f64],
) -> Result<Vec<f64>, String> {
    let a = CscMatrix::new_from_triplets(rows, nv, ai, aj, av);
    let p =
        CscMatrix::new_from_triplets(nv, nv, (0..nr).collect(), (0..nr).collect(), vec![1.0; nr]);
    let q = vec![0.0; nv];
    let cones = [
        SupportedConeT::ZeroConeT(nzero),
        SupportedConeT::NonnegativeConeT(rows - nzero),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(500)
        .build()
        .map_err(|e| format!("clarabel settings: {e:?}"))?;
    let mut solver = DefaultSolver::new(&p, &q, &a, b, &cones, settings)
        .map_err(|e| format!("clarabel setup: {e:?}"))?;
    solver.solve();
    Ok(solver.solution.x.clone())
}

/// The scenario's motion (its transcription) from its start under `inputs`
/// (fixed `dt`), in the checker's model: plans moved off a solution for
/// the tests.
pub fn rollout(sc: &Value, inputs: &[[f64; 2]]) -> Result<Vec<[f64; 6]>, String> {
    let dt = sc
        .get("horizon")
        .and_then(|h| h.get("dt"))
        .and_then(Value::as_f64)
        .ok_or("horizon.dt is missing")?;
    let mut out = Kkt::default();
    let s = setup(sc, dt, &mut out)?.ok_or_else(|| format!("{:?}", out.unsupported))?;
    let start = sc
        .get("start")
        .and_then(Value::as_array)
        .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
        .filter(|a| a.len() == 6)
        .ok_or("start is not 6 numbers")?;
    let mut xs = vec![std::array::from_fn(|i| start[i])];
    for (k, u) in inputs.iter().enumerate() {
        let next = s.step(&xs[k], u, k as f64 * dt);
        xs.push(next);
    }
    Ok(xs)
}

/// The reduced gradient of the cost alone over the inputs (per knot,
/// thrust and angle; the fuel term by its sign, so away from `F = 0`), the
/// start held fixed: what [`kkt`] starts from, for the tests.
pub fn reduced_cost_gradient(
    sc: &Value,
    states: &[[f64; 6]],
    inputs: &[[f64; 2]],
    dt: f64,
) -> Result<Vec<[f64; 2]>, String> {
    let mut out = Kkt::default();
    let s = setup(sc, dt, &mut out)?.ok_or_else(|| format!("{:?}", out.unsupported))?;
    let jac: Vec<(Mat6, Mat62)> = (0..s.n)
        .map(|k| s.jacobians(&states[k], &inputs[k], k as f64 * dt))
        .collect();
    let (gx, mut gu) = s.cost_gradient(states, inputs);
    for (u, g) in inputs.iter().zip(gu.iter_mut()) {
        g[0] += s.w_fuel * dt * u[0].signum();
    }
    Ok(s.reduce(&jac, &gx, &gu))
}
