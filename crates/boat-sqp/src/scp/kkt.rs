//! The first-order optimality (KKT) residual of an iterate in the original
//! problem, for the optimality phase's stopping test and the history.
//!
//! The states follow the inputs through the steps from the fixed start
//! (forward Euler's explicit steps, or backward Euler's implicit ones:
//! `x[k+1]` solves `x[k+1] = x[k] + dt f(x[k+1], u[k], (k+1) dt)`), so the
//! inputs are the variables: the cost's gradient over them is reduced by
//! the adjoint recursion of the steps' Jacobians (the dynamics'
//! multipliers, exactly), and so is the gradient of each active
//! goal bound and clearance; an active rate limit's gradient is over the
//! inputs already. With free final time the step length is one more
//! variable: its reduced gradient adds the cost's explicit derivative to
//! the adjoint's `sum lambda_{k+1}' d x[k+1] / d dt`, and a moving
//! obstacle's clearance its own. Their multipliers are fitted ([`Fit`]): per
//! iteration by nonnegative least squares (Lawson and Hanson) over the
//! free inputs, the inputs at a bound (or a thrust at the fuel term's kink
//! at zero) taking what their multiplier's sign allows and joining the
//! fit where that is not all; for the returned plan by one
//! sign-constrained least-squares QP (Clarabel). What is left is
//! the residual, per input and step, in cost per full range of the input,
//! over the reduced cost gradient's own size (at least 1): zero at a KKT
//! point. The subproblem's own multipliers would not do: those of the
//! convexified QP are shifted by its cost-to-go terms times the step.
//!
//! Owns: [`kkt_residual`]. The independent recomputation the tests judge it
//! by is `tests/check/kkt.rs` (its own model, a QP for the fit).

use boat_dynamics::{
    discrete::{
        backward_euler_residual_dt_derivative, euler_step_dt_derivative, euler_step_jacobians,
    },
    dynamics_and_jacobians, InputJacobian, StateJacobian, NU, NX,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

use super::context::Ctx;
use super::rows::{clearance_rows, row_clearance, row_pose};
use super::step::Iterate;
use crate::settings::Transcription;

/// Distance to a goal bound (metres, radians, m/s, rad/s) within which it is active.
const GOAL_ACTIVE: f64 = 1e-3;
/// Clearance margin, metres, within which an obstacle is touching.
const CLEARANCE_ACTIVE: f64 = 1e-2;
/// Fraction of an input's range within which it is at its bound (or, for
/// the thrust, at the fuel term's kink at zero).
const BOUND_ACTIVE: f64 = 1e-3;

/// How the multipliers are fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Fit {
    /// Nonnegative least squares, the bound inputs joining where their
    /// sets do not absorb their part: an upper bound on the residual,
    /// cheap enough for every iteration.
    Fast,
    /// The sign-constrained least-squares QP over every multiplier at
    /// once (Clarabel): the least residual, for the returned plan.
    Exact,
}

/// The relative KKT residual of `it`, its multipliers fitted by `how`;
/// `None` where the exact fit failed or a backward-Euler step's Jacobian
/// in its new state is singular.
pub(super) fn kkt_residual(ctx: &Ctx, it: &Iterate, how: Fit) -> Option<f64> {
    let sc = &ctx.p.scenario;
    let jac = jacobians(ctx, it)?;
    let time = Time::of(ctx, it, &jac);
    let (gx, mut gu) = cost_gradient(ctx, it);
    let kinks = fuel(ctx, it, &mut gu);
    let scale = [
        sc.limits.thrust.max(sc.limits.astern()),
        sc.limits.thrust_angle,
    ];
    let (r, dt) = reduce(&jac, &gx, &gu, time.as_ref());
    let r0 = scaled(&r, dt + cost_dt(ctx, it), scale, time.as_ref());
    let no_inputs = vec![[0.0; NU]; gu.len()];
    let mut cols: Vec<DVector<f64>> = active(ctx, it)
        .into_iter()
        .flat_map(|(g, signed, explicit)| {
            let (r, dt) = reduce(&jac, &g, &no_inputs, time.as_ref());
            let c = scaled(&r, dt + explicit, scale, time.as_ref());
            // a free multiplier is the difference of two nonnegative ones
            let minus = (!signed).then(|| -&c);
            std::iter::once(c).chain(minus)
        })
        .collect();
    cols.extend(rate_columns(ctx, it, scale, time.as_ref()));
    let mut sets = bound_sets(ctx, it, &kinks, scale);
    if let Some(t) = &time {
        sets.push(t.set(it.dt));
    }
    let e = match how {
        Fit::Fast => fit(&r0, &cols, &sets),
        Fit::Exact => fit_exact(&r0, &cols, &sets)?,
    };
    let size = r0.amax();
    Some(e / size.max(1.0))
}

/// Each step's `(A_k, B_k) = (d x[k+1] / d x[k], d x[k+1] / d u[k])` at
/// the iterate; `None` where a backward-Euler step's is not defined
/// ([`implicit`]).
fn jacobians(ctx: &Ctx, it: &Iterate) -> Option<Vec<(StateJacobian, InputJacobian)>> {
    let sc = &ctx.p.scenario;
    (0..ctx.p.steps())
        .map(|k| match ctx.set.transcription {
            Transcription::ForwardEuler => {
                let t = k as f64 * it.dt;
                let (_, a, b) =
                    euler_step_jacobians(&sc.boat, &sc.current, &it.xs[k], &it.us[k], t, it.dt);
                Some((a, b))
            }
            Transcription::BackwardEuler => {
                let (e_inv, b) = implicit(ctx, it, k)?;
                Some((e_inv, e_inv * b * it.dt))
            }
        })
        .collect()
}

/// Backward Euler's step `k` solves `R = x[k+1] - x[k] - dt f(x[k+1], u[k],
/// (k+1) dt) = 0` for `x[k+1]`; by the implicit function theorem its
/// derivatives are `-E^-1` times `R`'s, with `E = dR/dx[k+1] = I - dt
/// f_x`. Returns `E^-1` and `f_u` at `(x[k+1], u[k])`; `None` where `E` is
/// singular.
fn implicit(ctx: &Ctx, it: &Iterate, k: usize) -> Option<(StateJacobian, InputJacobian)> {
    let sc = &ctx.p.scenario;
    let t = (k + 1) as f64 * it.dt;
    let (_, a, b) = dynamics_and_jacobians(&sc.boat, &sc.current, &it.xs[k + 1], &it.us[k], t);
    let e_inv = (StateJacobian::identity() - a * it.dt).try_inverse()?;
    Some((e_inv, b))
}

/// The reduced gradient over the inputs of a function with state gradient
/// `gx` (knots `0..=N`) and input gradient `gu`, the start fixed: the
/// adjoint recursion `lambda_N = gx_N`, `lambda_k = gx_k + A_k' lambda_{k+1}`;
/// and, with free time, its part over the step length through the
/// states, `sum_k lambda_{k+1}' d x[k+1] / d dt` (0 without).
fn reduce(
    jac: &[(StateJacobian, InputJacobian)],
    gx: &[[f64; NX]],
    gu: &[[f64; NU]],
    time: Option<&Time>,
) -> (Vec<[f64; NU]>, f64) {
    let n = jac.len();
    let mut lam = nalgebra::SVector::<f64, NX>::from(gx[n]);
    let mut r = vec![[0.0; NU]; n];
    let mut dt = 0.0;
    for k in (0..n).rev() {
        let (a, b) = &jac[k];
        let bl = b.transpose() * lam;
        r[k] = [gu[k][0] + bl[0], gu[k][1] + bl[1]];
        if let Some(t) = time {
            dt += t.hs[k].dot(&lam);
        }
        lam = nalgebra::SVector::<f64, NX>::from(gx[k]) + a.transpose() * lam;
    }
    (r, dt)
}

/// A reduced gradient as one vector (step-major), each input in cost per
/// full range; with free time the step length's part `dt` last, in cost
/// per its range.
fn scaled(r: &[[f64; NU]], dt: f64, scale: [f64; NU], time: Option<&Time>) -> DVector<f64> {
    let inputs = r.iter().flat_map(|rk| [rk[0] * scale[0], rk[1] * scale[1]]);
    let step = time.map(|t| dt * t.scale);
    DVector::from_iterator(
        NU * r.len() + usize::from(time.is_some()),
        inputs.chain(step),
    )
}

/// Free final time: the step length is one more variable.
struct Time {
    /// Each step's `d x[k+1] / d dt`, its time `k dt` (forward Euler) or
    /// `(k+1) dt` (backward) moving with the step length.
    hs: Vec<nalgebra::SVector<f64, NX>>,
    /// The step length's range `max_dt - min_dt` (at least 1e-9 s).
    scale: f64,
    lo: f64,
    hi: f64,
}

impl Time {
    /// The step length as a variable of `it`, with free time; else `None`.
    /// `jac` are the steps' [`jacobians`]: a backward-Euler step's `A_k` is
    /// its `E^-1` ([`implicit`]), so `d x[k+1] / d dt = -A_k dR/d dt`.
    fn of(ctx: &Ctx, it: &Iterate, jac: &[(StateJacobian, InputJacobian)]) -> Option<Time> {
        let (lo, hi) = ctx.p.free_time()?;
        let (sc, dt) = (&ctx.p.scenario, it.dt);
        let (boat, current) = (&sc.boat, &sc.current);
        let hs = (0..ctx.p.steps())
            .map(|k| match ctx.set.transcription {
                Transcription::ForwardEuler => {
                    euler_step_dt_derivative(boat, current, &it.xs[k], &it.us[k], k, dt)
                }
                Transcription::BackwardEuler => {
                    let r_dt = backward_euler_residual_dt_derivative(
                        boat,
                        current,
                        &it.xs[k + 1],
                        &it.us[k],
                        k,
                        dt,
                    );
                    -(jac[k].0 * r_dt)
                }
            })
            .collect();
        Some(Time {
            hs,
            scale: (hi - lo).max(1e-9),
            lo,
            hi,
        })
    }

    /// What the step length's bound multiplier may add to its scaled
    /// entry: unbounded on the side of an active bound, else 0.
    fn set(&self, dt: f64) -> (f64, f64) {
        let near = BOUND_ACTIVE * self.scale;
        let top = if dt >= self.hi - near {
            f64::INFINITY
        } else {
            0.0
        };
        let bottom = if dt <= self.lo + near {
            f64::NEG_INFINITY
        } else {
            0.0
        };
        (bottom, top)
    }
}

/// The cost's explicit derivative in the step length (the states held),
/// from the evaluated cost itself: every term is `dt` times a sum except
/// the smoothness `S / dt` (`verify::cost`), so `J = dt A + S / dt` and
/// `dJ/d dt = A - S / dt^2 = (J - 2 S / dt) / dt`. Only read with free time.
fn cost_dt(ctx: &Ctx, it: &Iterate) -> f64 {
    let smooth = crate::rates::smoothness(&ctx.p.scenario, &it.us, it.dt);
    (it.eval.cost - 2.0 * smooth) / it.dt
}

/// The gradient of the distance and smoothness costs (the fuel term is
/// [`fuel`]'s; the time term is constant at a fixed step).
fn cost_gradient(ctx: &Ctx, it: &Iterate) -> (Vec<[f64; NX]>, Vec<[f64; NU]>) {
    let (sc, n, dt) = (&ctx.p.scenario, ctx.p.steps(), it.dt);
    let c = &sc.costs;
    let mut gx = vec![[0.0; NX]; n + 1];
    let mut gu = vec![[0.0; NU]; n];
    for k in 0..n {
        gx[k][3] = 2.0 * c.distance * dt * it.xs[k][3];
        gx[k][4] = 2.0 * c.distance * dt * it.xs[k][4];
    }
    if c.smoothness > 0.0 {
        for k in 0..n.saturating_sub(1) {
            for m in 0..NU {
                let s = crate::rates::smoothness_scale(sc, m);
                let g = 2.0 * c.smoothness / dt * (it.us[k + 1][m] - it.us[k][m]) / (s * s);
                gu[k + 1][m] += g;
                gu[k][m] -= g;
            }
        }
    }
    (gx, gu)
}

/// The fuel term's gradient where the thrust is away from zero (added to
/// `gu`), and per step the half-width of its subgradient where it is not.
fn fuel(ctx: &Ctx, it: &Iterate, gu: &mut [[f64; NU]]) -> Vec<f64> {
    let sc = &ctx.p.scenario;
    let price = sc.costs.fuel * it.dt;
    let near = BOUND_ACTIVE * sc.limits.thrust;
    it.us
        .iter()
        .zip(gu.iter_mut())
        .map(|(u, g)| {
            if price == 0.0 {
                0.0
            } else if u[0].abs() <= near {
                price
            } else {
                g[0] += price * u[0].signum();
                0.0
            }
        })
        .collect()
}

/// The active goal bounds and clearances as state gradients over the
/// knots, each with whether its multiplier has a sign (an inequality) or
/// not (a goal component without tolerance).
fn active(ctx: &Ctx, it: &Iterate) -> Vec<(Vec<[f64; NX]>, bool, f64)> {
    let (sc, n) = (&ctx.p.scenario, ctx.p.steps());
    let mut out = Vec::new();
    for i in 0..NX {
        let Some(goal) = sc.goal[i] else { continue };
        let (tol, e) = (sc.goal_tolerance[i], it.xs[n][i] - goal);
        let mut g = vec![[0.0; NX]; n + 1];
        if tol == 0.0 {
            g[n][i] = 1.0;
            out.push((g, false, 0.0));
        } else if e >= tol - GOAL_ACTIVE || e <= -tol + GOAL_ACTIVE {
            g[n][i] = e.signum();
            out.push((g, true, 0.0));
        }
    }
    for c in clearance_rows(ctx, it) {
        let t = (c.knot as f64 + c.s) * it.dt;
        let cl = row_clearance(ctx, &c, row_pose(&it.xs, &c), t);
        if cl.distance - sc.clearance > CLEARANCE_ACTIVE {
            continue;
        }
        // `clearance - distance <= 0`, the pose interpolated between knots
        let mut g = vec![[0.0; NX]; n + 1];
        for (knot, wgt) in [(c.knot, 1.0 - c.s), ((c.knot + 1).min(n), c.s)] {
            for i in 0..3 {
                g[knot][i] -= cl.gradient[i] * wgt;
            }
        }
        // with free time a moving obstacle is met at `(k + s) dt`
        let explicit = if ctx.p.free_time().is_some() {
            let h = 1e-6 * t.max(1.0);
            let at = |t: f64| row_clearance(ctx, &c, row_pose(&it.xs, &c), t).distance;
            -(at(t + h) - at(t - h)) / (2.0 * h) * (c.knot as f64 + c.s)
        } else {
            0.0
        };
        out.push((g, true, explicit));
    }
    out
}

/// The active rate limits as scaled columns over the inputs (step-major),
/// each with a nonnegative multiplier: `|u[k] - u[k-1]| <= rate dt` (from
/// the start's actuator state at `k = 0`, where the scenario fixes it) has
/// the gradient `s (e[k] - e[k-1])` with `s` the sign of the change. A
/// rate counts as active within [`BOUND_ACTIVE`] of its allowance.
fn rate_columns(
    ctx: &Ctx,
    it: &Iterate,
    scale: [f64; NU],
    time: Option<&Time>,
) -> Vec<DVector<f64>> {
    let sc = &ctx.p.scenario;
    let n = it.us.len();
    let mut out = Vec::new();
    for (m, rate) in sc.limits.rates().iter().enumerate() {
        let Some(rate) = *rate else { continue };
        let allowed = rate * it.dt;
        for k in 0..n {
            let Some(prev) = crate::rates::before(sc, &it.us, k, m) else {
                continue;
            };
            let change = it.us[k][m] - prev;
            if change.abs() < allowed * (1.0 - BOUND_ACTIVE) {
                continue;
            }
            let sign = change.signum();
            let mut c = DVector::zeros(NU * n + usize::from(time.is_some()));
            c[NU * k + m] = sign * scale[m];
            if k > 0 {
                c[NU * (k - 1) + m] = -sign * scale[m];
            }
            if let Some(t) = time {
                // the allowance `rate dt` grows with the step length
                c[NU * n] = -rate * t.scale;
            }
            out.push(c);
        }
    }
    out
}

/// Per step and input (step-major), what a bound's multiplier may add to
/// the scaled reduced gradient: `(lo, hi)`, unbounded on the side an
/// active bound allows, the fuel kink's interval at zero thrust, else 0.
fn bound_sets(ctx: &Ctx, it: &Iterate, kinks: &[f64], scale: [f64; NU]) -> Vec<(f64, f64)> {
    let l = &ctx.p.scenario.limits;
    let bounds = [(-l.astern(), l.thrust), (-l.thrust_angle, l.thrust_angle)];
    let mut out = Vec::with_capacity(NU * it.us.len());
    for (u, &kink) in it.us.iter().zip(kinks) {
        for m in 0..NU {
            let (lo, hi) = bounds[m];
            let near = BOUND_ACTIVE * (hi - lo);
            let k = if m == 0 { kink * scale[0] } else { 0.0 };
            // at the upper bound the multiplier adds a nonnegative amount
            let top = if u[m] >= hi - near { f64::INFINITY } else { k };
            let bottom = if u[m] <= lo + near {
                f64::NEG_INFINITY
            } else {
                -k
            };
            out.push((bottom, top));
        }
    }
    out
}

/// The largest residual component left by nonnegative multipliers of the
/// columns `cols`, fitted by least squares; an input with a bound set
/// takes what its set absorbs, and joins the fit (at the edge of its set)
/// only where that is not all, until those inputs no longer change.
fn fit(r0: &DVector<f64>, cols: &[DVector<f64>], sets: &[(f64, f64)]) -> f64 {
    // the rows of the fit: an input and the part of its set it uses up
    let mut rows: Vec<(usize, f64)> = (0..r0.len())
        .filter(|&i| sets[i] == (0.0, 0.0))
        .map(|i| (i, 0.0))
        .collect();
    let mut e = r0.clone();
    for _ in 0..8 {
        let a = DMatrix::from_fn(rows.len(), cols.len(), |r, c| cols[c][rows[r].0]);
        let b = DVector::from_iterator(rows.len(), rows.iter().map(|&(i, edge)| -(r0[i] + edge)));
        let theta = nnls(&a, &b);
        e = r0.clone();
        for (c, th) in cols.iter().zip(theta.iter()) {
            e.axpy(*th, c, 1.0);
        }
        let next: Vec<(usize, f64)> = (0..r0.len())
            .filter_map(|i| {
                let (lo, hi) = sets[i];
                if (lo, hi) == (0.0, 0.0) {
                    return Some((i, 0.0));
                }
                let used = (-e[i]).clamp(lo, hi);
                (e[i] + used != 0.0).then_some((i, used))
            })
            .collect();
        let same = next.len() == rows.len() && next.iter().zip(&rows).all(|(p, q)| p.0 == q.0);
        rows = next;
        if same {
            break;
        }
    }
    e.iter()
        .zip(sets)
        .map(|(v, &(lo, hi))| (v + (-v).clamp(lo, hi)).abs())
        .fold(0.0f64, f64::max)
}

/// `min |A x - b|` over `x >= 0` (Lawson and Hanson's active set, on the
/// normal equations: the columns are few).
fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
    let n = a.ncols();
    let g = a.transpose() * a;
    let h = a.transpose() * b;
    let ridge = 1e-12 * (1.0 + g.diagonal().amax());
    let mut x = DVector::zeros(n);
    let mut passive = vec![false; n];
    let tol = 1e-12 * (1.0 + h.amax());
    for _ in 0..3 * n + 3 {
        let w = &h - &g * &x;
        let pick = (0..n)
            .filter(|&j| !passive[j] && w[j] > tol)
            .max_by(|&i, &j| w[i].total_cmp(&w[j]));
        let Some(j) = pick else { break };
        passive[j] = true;
        for _ in 0..n {
            let s = passive_solution(&g, &h, &passive, ridge);
            let blocked: Vec<usize> = (0..n).filter(|&i| passive[i] && s[i] <= 0.0).collect();
            if blocked.is_empty() {
                x = s;
                break;
            }
            let alpha = blocked
                .iter()
                .map(|&i| x[i] / (x[i] - s[i]))
                .fold(1.0f64, f64::min);
            x += (s - &x) * alpha;
            for i in 0..n {
                if passive[i] && x[i] <= 1e-15 {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
    }
    x
}

/// The least-squares solution on the passive columns (normal equations
/// `G x = h` restricted to them), zero elsewhere.
fn passive_solution(
    g: &DMatrix<f64>,
    h: &DVector<f64>,
    passive: &[bool],
    ridge: f64,
) -> DVector<f64> {
    let idx: Vec<usize> = (0..passive.len()).filter(|&j| passive[j]).collect();
    let k = idx.len();
    let gp = DMatrix::from_fn(k, k, |r, c| {
        g[(idx[r], idx[c])] + if r == c { ridge } else { 0.0 }
    });
    let hp = DVector::from_iterator(k, idx.iter().map(|&j| h[j]));
    let mut s = DVector::zeros(passive.len());
    if let Some(ch) = gp.cholesky() {
        let sol = ch.solve(&hp);
        for (r, &j) in idx.iter().enumerate() {
            s[j] = sol[r];
        }
    }
    s
}

/// The least residual: `min |e|^2` over `e = r0 + sum theta_j col_j +
/// beta`, `theta >= 0`, each `beta_i` in its set, as one QP for Clarabel
/// (variables `e`, `theta`, the `beta` of the inputs with a set).
fn fit_exact(r0: &DVector<f64>, cols: &[DVector<f64>], sets: &[(f64, f64)]) -> Option<f64> {
    let (nr, m) = (r0.len(), cols.len());
    let free: Vec<usize> = (0..nr).filter(|&i| sets[i].0 < sets[i].1).collect();
    let nv = nr + m + free.len();
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..nr {
        ai.push(i);
        aj.push(i);
        av.push(1.0);
        for (j, c) in cols.iter().enumerate() {
            if c[i] != 0.0 {
                ai.push(i);
                aj.push(nr + j);
                av.push(-c[i]);
            }
        }
        b.push(r0[i]);
    }
    for (k, &i) in free.iter().enumerate() {
        ai.push(i);
        aj.push(nr + m + k);
        av.push(-1.0);
    }
    let mut rows = nr;
    let mut bound = |var: usize, sign: f64, rhs: f64| {
        if rhs.is_finite() {
            ai.push(rows);
            aj.push(var);
            av.push(sign);
            b.push(rhs);
            rows += 1;
        }
    };
    for j in 0..m {
        bound(nr + j, -1.0, 0.0);
    }
    for (k, &i) in free.iter().enumerate() {
        bound(nr + m + k, 1.0, sets[i].1);
        bound(nr + m + k, -1.0, -sets[i].0);
    }
    let a = CscMatrix::new_from_triplets(rows, nv, ai, aj, av);
    let p =
        CscMatrix::new_from_triplets(nv, nv, (0..nr).collect(), (0..nr).collect(), vec![1.0; nr]);
    let cones = [
        SupportedConeT::ZeroConeT(nr),
        SupportedConeT::NonnegativeConeT(rows - nr),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .ok()?;
    let mut solver = DefaultSolver::new(&p, &vec![0.0; nv], &a, &b, &cones, settings).ok()?;
    solver.solve();
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| {
        solver.solution.x[..nr]
            .iter()
            .fold(0.0f64, |w, v| w.max(v.abs()))
    })
}
