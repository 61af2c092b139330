//! The convex subproblem of one SCP iteration, linearized at the reference
//! trajectory and laid out for Clarabel: `min 1/2 z'Pz + q'z` subject to
//! `Az + s = b`, `s` in the zero cone (start and defects) and then the
//! nonnegative cone (every inequality).
//!
//! Owns: [`Qp`] and the assembly of each constraint family
//! (start, dynamics, input bounds, slack signs, goal, clearances, fuel
//! epigraph, step-length bounds) and of the objective (penalties, fuel,
//! distance, trust term, curvature, step length), in this order, which
//! fixes the rows and the sparsity pattern. It does not solve anything and
//! does not judge steps.
//!
//! With free final time the step length `dt` is one more variable: every
//! defect, every clearance to a moving obstacle (at `t = k dt`) and every
//! cost term is linearized in it too, and it has its own trust term.

use boat_dynamics::{
    discrete::{
        backward_euler_residual_dt_derivative, euler_step_dt_derivative, euler_step_jacobians,
    },
    model::dynamics_and_jacobians,
    Control, State, NU, NX,
};
use nalgebra::{SMatrix, SVector};

use super::context::{Ctx, Layout};
use super::curvature::{convexified, knot_hessian, Block};
use super::merit::Weights;
use super::rows::{row_clearance, row_pose, slack_count, ClearanceRow};
use super::step::Iterate;
use super::thrust::{self, inputs, Side};
use crate::settings::Transcription;
use crate::sparse::Triplets;

/// Whether the subproblem with weights `w` has hard dynamics rows (no
/// virtual controls): in the optimality phase with forward Euler. From a
/// fixed start the forward-Euler rows can always be met (each fixes the
/// next knot), and the goal and clearances have their own slacks, so the
/// subproblem stays feasible; the feasibility and diagnosis phases need
/// the virtual controls to measure the violation they minimize.
pub(super) fn hard_rows(ctx: &Ctx, w: &Weights) -> bool {
    w.with_cost && ctx.set.transcription == Transcription::ForwardEuler
}

/// The subproblem data of one iteration.
pub(super) struct Qp {
    pub p: Triplets,
    pub q: Vec<f64>,
    pub a: Triplets,
    pub b: Vec<f64>,
    /// Rows in the zero cone (the first ones).
    pub nzero: usize,
    /// Second-order cones of three rows each, the last rows: in thrust
    /// coordinates, the thrust limit and (with a fuel cost) the fuel
    /// epigraph of every step.
    pub nsoc: usize,
    pub nrows: usize,
    pub layout: Layout,
    /// Hessian blocks per knot (scaled variables), for the predicted decrease.
    pub hess: Vec<Block>,
    /// Where the blocks are centred, per knot, as a shift from the
    /// reference (scaled `(x, u)`): see [`Qp::center_curvature`].
    pub center: Vec<[f64; 8]>,
    /// The reference's scaled `(x, u)` per knot, with the blocks.
    zref: Vec<[f64; 8]>,
    /// The scaled step Jacobians `[A_k B_k]`, with convexified blocks.
    jac: Vec<SMatrix<f64, 6, 8>>,
    /// The goal and clearance rows, each with the factor that puts its
    /// dual on the scale of the penalty: a row whose slack is in use has
    /// the dual `lambda / factor` (its slack's price).
    soft_rows: Vec<(usize, f64)>,
    /// `q` without the blocks' linear terms.
    q_flat: Vec<f64>,
    /// The trust term's state weight relative to the inputs'
    /// ([`state_trust`]): the centre's metric, so that as the trust weight
    /// grows a hard step tends to the centre.
    state_trust: f64,
}

impl Qp {
    /// The subproblem linearized at `cur` with clearance `rows` and weights
    /// `w`; the dynamics rows `elastic` (with virtual controls) or hard.
    pub fn build(
        ctx: &Ctx,
        cur: &Iterate,
        rows: &[ClearanceRow],
        w: &Weights,
        elastic: bool,
    ) -> Qp {
        let (xs, us) = (&cur.xs[..], &cur.us[..]);
        let n = ctx.p.steps();
        let nslack = slack_count(rows);
        let lay = Layout::new(
            n,
            nslack,
            fuel_epigraph(ctx, w),
            ctx.p.free_time().is_some(),
            elastic,
        );
        let (c, models, nzero, nsoc) = Constraints::assemble(ctx, cur, rows, w, lay);
        let mut o = Objective::assemble(ctx, cur, w, lay, nslack);
        let (mut hess, mut jac) = (Vec::new(), Vec::new());
        if ctx.set.second_order && ctx.costed && w.with_cost {
            (hess, jac) = o.curvature(ctx, xs, us, cur.dt, w, &models);
        }
        let zref = scaled_reference(ctx, xs, us, hess.len());
        let mut qp = Qp {
            p: o.p,
            q_flat: o.q.clone(),
            q: o.q,
            nzero,
            nsoc,
            nrows: c.row,
            a: c.a,
            b: c.b,
            layout: lay,
            center: Vec::new(),
            zref,
            hess,
            jac,
            soft_rows: c.soft_rows,
            state_trust: state_trust(w),
        };
        let removed: Vec<State> = if lay.elastic() {
            Vec::new()
        } else {
            cur.eval.defects.clone()
        };
        qp.center_curvature(ctx, &removed);
        qp
    }

    /// Centre the curvature blocks on the rows: on the point `z_ref + delta`
    /// nearest the reference (in scaled variables, in the trust term's
    /// metric) where the linearized
    /// dynamics hold after the hard rows remove the (unscaled) defects
    /// `removed` (none: `delta = 0`). The convexified blocks equal the
    /// Lagrangian's curvature only along the homogeneous linearized
    /// dynamics (their cost-to-go terms telescope away there); a step that
    /// also removes defects leaves them, and centred on the reference the
    /// blocks would add a linear term through the cost-to-go, which carries
    /// the trust weight: the step would not shrink as the weight grows, and
    /// the model would fall with it. Centred on the rows, every feasible
    /// step differs from the centre along the homogeneous dynamics. Sets
    /// `q` from `q_flat` and the blocks.
    pub fn center_curvature(&mut self, ctx: &Ctx, removed: &[State]) {
        let n = self.hess.len();
        let center = if !removed.is_empty() && self.jac.len() == n {
            let sx = ctx.sc.sx;
            let c: Vec<SVector<f64, 6>> = removed[..n]
                .iter()
                .map(|d| SVector::<f64, 6>::from_fn(|i, _| d[i] / sx[i]))
                .collect();
            nearest_on_dynamics(&self.jac, &c, self.state_trust)
        } else {
            vec![[0.0; 8]; n]
        };
        self.q.clone_from(&self.q_flat);
        let lay = self.layout;
        for (k, h) in self.hess.iter().enumerate() {
            let zbar: [f64; 8] = std::array::from_fn(|j| self.zref[k][j] + center[k][j]);
            for c in 0..8 {
                let hz: f64 = (0..8).map(|j| h[(c, j)] * zbar[j]).sum();
                self.q[lay.knot(k, c)] -= hz;
            }
        }
        self.center = center;
    }

    /// The largest dual of the goal and clearance rows in `z`, each over
    /// its slack's price as a fraction of the penalty: like the dynamics
    /// duals of elastic rows, it reaches the penalty where a slack is in
    /// use, that is where the penalty is below the row's multiplier and
    /// the merit prefers the violation.
    pub fn max_slack_dual(&self, z: &[f64]) -> f64 {
        self.soft_rows
            .iter()
            .fold(0.0, |m, &(row, f)| m.max(z[row].abs() * f))
    }

    /// The blocks' quadratic form `sum_k 1/2 e_k' H_k e_k` over the step
    /// `d` (scaled `(x, u)` per knot, from the reference) less the centre:
    /// the curvature term of the model. With hard rows the state part of
    /// `e` is the homogeneous linearized dynamics driven by its input part
    /// (from `e_0 = 0`), not the step's own states: those meet the rows
    /// only to the solver's accuracy, and off the homogeneous dynamics the
    /// blocks' cost-to-go terms, which carry the trust weight, would turn
    /// that residual into a model error growing with the weight.
    pub fn curvature_along(&self, d: &[SVector<f64, 8>]) -> f64 {
        let hard = !self.layout.elastic() && self.jac.len() == self.hess.len();
        let mut x = SVector::<f64, 6>::zeros();
        let mut curv = 0.0;
        for (k, h) in self.hess.iter().enumerate() {
            let mut e = d[k] - SVector::<f64, 8>::from(self.center[k]);
            if hard {
                e.fixed_rows_mut::<6>(0).copy_from(&x);
                x = self.jac[k] * e;
            }
            curv += 0.5 * (e.transpose() * h * e)[(0, 0)];
        }
        curv
    }
}

/// Whether the subproblem under `w` prices the fuel term through its
/// epigraph variables (with the cost, when it has a fuel weight).
fn fuel_epigraph(ctx: &Ctx, w: &Weights) -> bool {
    w.with_cost && ctx.p.scenario.costs.fuel > 0.0
}

/// The reference's scaled `(x, u)` of the first `len` steps.
fn scaled_reference(ctx: &Ctx, xs: &[State], us: &[Control], len: usize) -> Vec<[f64; 8]> {
    let sc8 = ctx.sc.knot();
    (0..len)
        .map(|k| {
            std::array::from_fn(|j| {
                let v = if j < NX {
                    xs[k][j]
                } else {
                    inputs(ctx, &us[k])[j - NX]
                };
                v / sc8[j]
            })
        })
        .collect()
}

/// The rows of `A z + s = b` under assembly.
struct Constraints {
    a: Triplets,
    b: Vec<f64>,
    row: usize,
    lay: Layout,
    /// See [`Qp`]'s field of the name.
    soft_rows: Vec<(usize, f64)>,
}

/// One step's linear model `E x[k+1] + F x[k] + G u[k] + h dt = r`
/// (unscaled); `E` is the identity when `None`, `h` is there with free time.
struct StepModel {
    e: Option<SMatrix<f64, 6, 6>>,
    f: SMatrix<f64, 6, 6>,
    g: SMatrix<f64, 6, 2>,
    h: Option<SMatrix<f64, 6, 1>>,
    r: SMatrix<f64, 6, 1>,
}

/// The transcription of step `k` linearized at the reference `cur`, and
/// with free time in its step length too: `h = d(defect)/d(dt)` and
/// `r += h dt_ref`.
fn step_model(ctx: &Ctx, cur: &Iterate, k: usize) -> StepModel {
    let mut m = fixed_step_model(ctx, &cur.xs, &cur.us, cur.dt, k);
    if ctx.p.free_time().is_some() {
        let (scen, dt) = (&ctx.p.scenario, cur.dt);
        let (x, u) = (&cur.xs[k], &cur.us[k]);
        let h = match ctx.set.transcription {
            Transcription::ForwardEuler => {
                -euler_step_dt_derivative(&scen.boat, &scen.current, x, u, k, dt)
            }
            Transcription::BackwardEuler => backward_euler_residual_dt_derivative(
                &scen.boat,
                &scen.current,
                &cur.xs[k + 1],
                u,
                k,
                dt,
            ),
        };
        m.r += h * dt;
        m.h = Some(h);
    }
    m
}

/// The transcription of step `k` linearized in states and inputs at step length `dt`.
fn fixed_step_model(ctx: &Ctx, xs: &[State], us: &[Control], dt: f64, k: usize) -> StepModel {
    let scen = &ctx.p.scenario;
    let t = k as f64 * dt;
    match ctx.set.transcription {
        Transcription::ForwardEuler => {
            let (xn, ad, bd) = if ctx.thrust {
                thrust::euler_step(ctx.p, &xs[k], &us[k], t, dt)
            } else {
                euler_step_jacobians(&scen.boat, &scen.current, &xs[k], &us[k], t, dt)
            };
            let uk = nalgebra::Vector2::from(inputs(ctx, &us[k]));
            // x[k+1] = xn + Ad (x - xk) + Bd (u - uk)
            let r = xn - ad * xs[k] - bd * uk;
            StepModel {
                e: None,
                f: -ad,
                g: -bd,
                h: None,
                r,
            }
        }
        Transcription::BackwardEuler => {
            let (f, am, bm) =
                dynamics_and_jacobians(&scen.boat, &scen.current, &xs[k + 1], &us[k], t + dt);
            let e = SMatrix::<f64, 6, 6>::identity() - am * dt;
            let r = f * dt - am * xs[k + 1] * dt - bm * us[k] * dt;
            StepModel {
                e: Some(e),
                f: -SMatrix::<f64, 6, 6>::identity(),
                g: -bm * dt,
                h: None,
                r,
            }
        }
    }
}

impl Constraints {
    /// Every row of the subproblem at `cur` in layout `lay`, in order, with
    /// the step models, the number of zero-cone rows (start, dynamics) and
    /// that of the second-order cones (the last rows).
    fn assemble(
        ctx: &Ctx,
        cur: &Iterate,
        rows: &[ClearanceRow],
        w: &Weights,
        lay: Layout,
    ) -> (Constraints, Vec<StepModel>, usize, usize) {
        let n = ctx.p.steps();
        let mut c = Constraints {
            a: Triplets::with_capacity(n * 80 + rows.len() * 8),
            b: Vec::with_capacity(n * 30),
            row: 0,
            lay,
            soft_rows: Vec::with_capacity(2 * NX + 2 * rows.len()),
        };
        c.start(ctx);
        let models = c.dynamics(ctx, cur);
        let nzero = c.row;
        let limits = &ctx.p.scenario.limits;
        let sides: Vec<Side> = if ctx.thrust {
            cur.us.iter().map(|u| Side::of(u, limits)).collect()
        } else {
            Vec::new()
        };
        if ctx.thrust {
            c.thrust_sides(ctx, &sides);
        } else {
            c.input_bounds(ctx);
        }
        c.rate_bounds(ctx, cur.dt);
        c.slack_signs();
        c.goal(ctx, w);
        c.clearances(ctx, cur, rows, w);
        let fuel = fuel_epigraph(ctx, w);
        if fuel && !ctx.thrust {
            c.fuel_epigraph(n);
        }
        c.dt_bounds(ctx);
        let nsoc = if ctx.thrust {
            c.thrust_cones(ctx, &sides, fuel)
        } else {
            0
        };
        (c, models, nzero, nsoc)
    }

    /// Close the current row with right-hand side `b`.
    fn end_row(&mut self, b: f64) {
        self.b.push(b);
        self.row += 1;
    }

    /// `x[0]` is the start.
    fn start(&mut self, ctx: &Ctx) {
        let sx = ctx.sc.sx;
        for i in 0..NX {
            self.a.push(self.row, self.lay.x(0, i), 1.0);
            self.end_row(ctx.p.start[i] / sx[i]);
        }
    }

    /// `E x[k+1] + F x[k] + G u[k] (+ h dt) - vp + vn = r` for every step,
    /// scaled (without `vp` and `vn` when the layout has no virtual
    /// controls); returns the steps' linear models (the curvature reuses them).
    fn dynamics(&mut self, ctx: &Ctx, cur: &Iterate) -> Vec<StepModel> {
        let (sx, su, lay) = (ctx.sc.sx, ctx.sc.su, self.lay);
        let mut models = Vec::with_capacity(ctx.p.steps());
        for k in 0..ctx.p.steps() {
            let m = step_model(ctx, cur, k);
            for i in 0..NX {
                let row = self.row;
                match &m.e {
                    None => self.a.push(row, lay.x(k + 1, i), 1.0),
                    Some(e) => {
                        for j in 0..NX {
                            self.a.push(row, lay.x(k + 1, j), e[(i, j)] * sx[j] / sx[i]);
                        }
                    }
                }
                match ctx.set.transcription {
                    Transcription::ForwardEuler => {
                        for j in 0..NX {
                            self.a.push(row, lay.x(k, j), m.f[(i, j)] * sx[j] / sx[i]);
                        }
                    }
                    Transcription::BackwardEuler => self.a.push(row, lay.x(k, i), -1.0),
                }
                for c in 0..NU {
                    self.a.push(row, lay.u(k, c), m.g[(i, c)] * su[c] / sx[i]);
                }
                if let (Some(h), Some(v)) = (&m.h, lay.dt) {
                    self.a.push(row, v, h[i] * ctx.sc.sdt / sx[i]);
                }
                if lay.elastic() {
                    self.a.push(row, lay.vp0 + k * NX + i, -1.0);
                    self.a.push(row, lay.vn0 + k * NX + i, 1.0);
                }
                self.end_row(m.r[i] / sx[i]);
            }
            models.push(m);
        }
        models
    }

    /// `-low[m] <= u[k][m] <= high[m]`: thrust ahead and astern, thrust angle.
    fn input_bounds(&mut self, ctx: &Ctx) {
        let (su, limits) = (ctx.sc.su, &ctx.p.scenario.limits);
        let high = [limits.thrust / su[0], limits.thrust_angle / su[1]];
        let low = [limits.astern() / su[0], limits.thrust_angle / su[1]];
        for k in 0..ctx.p.steps() {
            for m in 0..NU {
                self.a.push(self.row, self.lay.u(k, m), 1.0);
                self.end_row(high[m]);
                self.a.push(self.row, self.lay.u(k, m), -1.0);
                self.end_row(low[m]);
            }
        }
    }

    /// Thrust coordinates: the rows of the part of the input limits each
    /// reference step is in, `sides[k]` ([`Side`]).
    fn thrust_sides(&mut self, ctx: &Ctx, sides: &[Side]) {
        let (su, limits, lay) = (ctx.sc.su[0], &ctx.p.scenario.limits, self.lay);
        for (k, side) in sides.iter().enumerate() {
            for (r, rhs) in side.rows(limits, su) {
                self.a.push(self.row, lay.u(k, 0), r[0]);
                self.a.push(self.row, lay.u(k, 1), r[1]);
                self.end_row(rhs);
            }
        }
    }

    /// Thrust coordinates: `|v[k]| <= radius` of step `k`'s side
    /// `sides[k]` and, with `fuel`, the epigraph `|v[k]| <= t[k]`, as
    /// second-order cones of three rows `(radius or t, a, b)` after every
    /// other row; returns how many.
    fn thrust_cones(&mut self, ctx: &Ctx, sides: &[Side], fuel: bool) -> usize {
        let (su, limits, lay) = (ctx.sc.su[0], &ctx.p.scenario.limits, self.lay);
        let n = sides.len();
        for (k, side) in sides.iter().enumerate() {
            self.end_row(side.radius(limits) / su);
            self.cone_vector(k);
        }
        if fuel {
            for k in 0..n {
                self.a.push(self.row, lay.t0 + k, -1.0);
                self.end_row(0.0);
                self.cone_vector(k);
            }
        }
        n * (1 + usize::from(fuel))
    }

    /// The rows `(a, b)` of step `k`'s thrust vector in a cone.
    fn cone_vector(&mut self, k: usize) {
        for m in 0..NU {
            self.a.push(self.row, self.lay.u(k, m), -1.0);
            self.end_row(0.0);
        }
    }

    /// `|u[k][m] - u[k-1][m]| <= rate[m] dt` for every step and each rate
    /// limit, from `start_inputs` at the first step when given. Linear in
    /// the inputs and, with free time, in `dt` (the bound moves with it):
    /// exact rows, nothing linearized.
    fn rate_bounds(&mut self, ctx: &Ctx, dt: f64) {
        let (sc, su, lay) = (&ctx.p.scenario, ctx.sc.su, self.lay);
        for (m, rate) in sc.limits.rates().iter().enumerate() {
            let Some(rate) = *rate else { continue };
            for k in 0..ctx.p.steps() {
                let prev = if k == 0 {
                    match sc.start_inputs {
                        Some(s) => Err(s[m] / su[m]),
                        None => continue,
                    }
                } else {
                    Ok(lay.u(k - 1, m))
                };
                for sign in [1.0, -1.0] {
                    self.a.push(self.row, lay.u(k, m), sign);
                    let mut b = 0.0;
                    match prev {
                        Ok(v) => self.a.push(self.row, v, -sign),
                        Err(start) => b += sign * start,
                    }
                    match lay.dt {
                        Some(v) => self.a.push(self.row, v, -rate * ctx.sc.sdt / su[m]),
                        None => b += rate * dt / su[m],
                    }
                    self.end_row(b);
                }
            }
        }
    }

    /// Virtual controls and goal slacks are nonnegative.
    fn slack_signs(&mut self) {
        for v in self.lay.vp0..self.lay.s0 {
            self.a.push(self.row, v, -1.0);
            self.end_row(0.0);
        }
    }

    /// `|x[N][i] - goal[i]| <= tol[i]`, softly, for every given component.
    fn goal(&mut self, ctx: &Ctx, w: &Weights) {
        let (scen, sx, n, lay) = (&ctx.p.scenario, ctx.sc.sx, ctx.p.steps(), self.lay);
        for i in 0..NX {
            if let Some(g) = scen.goal[i] {
                let (lo, hi) = match w.goal_pins[i] {
                    Some(v) => (v, v),
                    None => (g - scen.goal_tolerance[i], g + scen.goal_tolerance[i]),
                };
                let f = 1.0 / w.goal_price(i);
                self.soft_rows.push((self.row, f));
                self.soft_rows.push((self.row + 1, f));
                self.a.push(self.row, lay.x(n, i), 1.0);
                self.a.push(self.row, lay.g0 + i, -1.0);
                self.end_row(hi / sx[i]);
                self.a.push(self.row, lay.x(n, i), -1.0);
                self.a.push(self.row, lay.g0 + NX + i, -1.0);
                self.end_row(-lo / sx[i]);
            }
        }
    }

    /// `d + grad . (pose - pose_ref) (+ dd/ddt (dt - dt_ref)) + len * slack
    /// >= target` for every row, and the slack nonnegative. With free time a
    /// moving obstacle moves with `dt`: it is at `t = (k + s) dt`, and
    /// moving it by `v dt` changes the distance as moving the hull by
    /// `-v dt` does.
    fn clearances(&mut self, ctx: &Ctx, cur: &Iterate, rows: &[ClearanceRow], w: &Weights) {
        let (p, sx, n, lay) = (ctx.p, ctx.sc.sx, ctx.p.steps(), self.lay);
        let mut slack = lay.s0;
        for (r, c) in rows.iter().enumerate() {
            if r > 0 && c.vertex.is_none() {
                slack += 1;
            }
            self.soft_rows.push((self.row, sx[0] / w.soft));
            let o = &p.obstacles[c.obstacle];
            let k = c.knot;
            let pose = row_pose(&cur.xs, c);
            let t = (k as f64 + c.s) * cur.dt;
            let cl = row_clearance(ctx, c, pose, t);
            let g = cl.gradient;
            let pref = [pose.x, pose.y, pose.theta];
            let mut rhs = cl.distance - ctx.target;
            if let (Some(v), true) = (lay.dt, o.is_moving()) {
                let vel = o.velocity_at(t);
                let dd = -(g[0] * vel[0] + g[1] * vel[1]) * (k as f64 + c.s);
                self.a.push(self.row, v, -dd * ctx.sc.sdt);
                rhs -= dd * cur.dt;
            }
            for (knot, wgt) in [(k, 1.0 - c.s), (k + 1, c.s)] {
                if wgt == 0.0 && knot != k {
                    continue;
                }
                for i in 0..3 {
                    self.a
                        .push(self.row, lay.x(knot.min(n), i), -g[i] * wgt * sx[i]);
                }
            }
            for i in 0..3 {
                rhs -= g[i] * pref[i];
            }
            self.a.push(self.row, slack, -sx[0]);
            self.end_row(rhs);
            if c.vertex.is_none() {
                self.a.push(self.row, slack, -1.0);
                self.end_row(0.0);
            }
        }
    }

    /// `min_dt <= dt <= max_dt` with free time.
    fn dt_bounds(&mut self, ctx: &Ctx) {
        if let (Some(v), Some((lo, hi))) = (self.lay.dt, ctx.p.free_time()) {
            let s = ctx.sc.sdt;
            self.a.push(self.row, v, 1.0);
            self.end_row(hi / s);
            self.a.push(self.row, v, -1.0);
            self.end_row(-lo / s);
        }
    }

    /// `|F[k]| <= t[k]`.
    fn fuel_epigraph(&mut self, n: usize) {
        let lay = self.lay;
        for k in 0..n {
            self.a.push(self.row, lay.u(k, 0), 1.0);
            self.a.push(self.row, lay.t0 + k, -1.0);
            self.end_row(0.0);
            self.a.push(self.row, lay.u(k, 0), -1.0);
            self.a.push(self.row, lay.t0 + k, -1.0);
            self.end_row(0.0);
        }
    }
}

/// The trust term's weight on the states, as a fraction of its weight on
/// the inputs, in the optimality phase (1 in the other phases). With the
/// dynamics rows the states follow the inputs: over the inputs, a trust
/// term on every state weighs an input by the sum of the squared changes
/// it causes in all later states, which grows with the horizon, so moving
/// the path was many times dearer than moving one input and the costed
/// descent crept along the path. Chosen on the costed problems of
/// `examples/costed.rs` (seeds 20261212 and 7: 4435 -> 4000 iterations in
/// all, median 94 -> 84) and checked on seeds 99 and 2027, which it was
/// not chosen on (4536 -> 3969, median 103 -> 99, max 334 -> 208);
/// docs/benchmarks.md.
const STATE_TRUST: f64 = 0.1;

/// The trust term's weight on the states relative to the inputs' under `w`.
fn state_trust(w: &Weights) -> f64 {
    if w.with_cost {
        STATE_TRUST
    } else {
        1.0
    }
}

/// The diagonal Hessian of the trust and distance terms on `(x_k, u_k)`:
/// `2 trust` on every input and `2 trust` times [`state_trust`] on every
/// state component, plus the distance cost's `2 distance dt` (scaled) on
/// the velocities of the steps `k < N`.
fn diagonal(ctx: &Ctx, w: &Weights, dt: f64, k: usize) -> [f64; 8] {
    let sx = ctx.sc.sx;
    let dist_w = if w.with_cost {
        2.0 * ctx.p.scenario.costs.distance * dt
    } else {
        0.0
    };
    let mut d = [2.0 * w.trust; 8];
    for v in d.iter_mut().take(NX) {
        *v *= state_trust(w);
    }
    if k < ctx.p.steps() {
        for i in [3, 4] {
            d[i] += dist_w * sx[i] * sx[i];
        }
    }
    d
}

/// `[A_k B_k]` of a forward-Euler step model (`F = -A`, `G = -B`), in
/// scaled variables.
fn scaled_step_jacobian(ctx: &Ctx, m: &StepModel) -> SMatrix<f64, 6, 8> {
    let s8 = ctx.sc.knot();
    let mut g = SMatrix::<f64, 6, 8>::zeros();
    for i in 0..NX {
        for j in 0..NX {
            g[(i, j)] = -m.f[(i, j)] * s8[j] / s8[i];
        }
        for c in 0..NU {
            g[(i, NX + c)] = -m.g[(i, c)] * s8[NX + c] / s8[i];
        }
    }
    g
}

/// The point nearest the origin in the trust term's metric, `sum_k wx
/// |dx_k|^2 + |du_k|^2 + wx |dx_N|^2` least, of the affine dynamics `dx_{k+1} = A_k dx_k + B_k du_k - c_k`
/// from `dx_0 = 0` (`jac[k] = [A_k B_k]`), per step `(dx_k, du_k)`: an LQR
/// with an affine term, by a backward Riccati recursion and a forward
/// pass (an uncontrolled rollout of the linearized dynamics would grow
/// without bound along an unstable trajectory).
fn nearest_on_dynamics(
    jac: &[SMatrix<f64, 6, 8>],
    c: &[SVector<f64, 6>],
    wx: f64,
) -> Vec<[f64; 8]> {
    let n = jac.len();
    let eye6 = SMatrix::<f64, 6, 6>::identity() * wx;
    let eye2 = SMatrix::<f64, 2, 2>::identity();
    let mut gains = vec![(SMatrix::<f64, 2, 6>::zeros(), SVector::<f64, 2>::zeros()); n];
    // the cost-to-go 1/2 x' S x + s' x of the next knot
    let (mut s_mat, mut s_vec) = (eye6, SVector::<f64, 6>::zeros());
    for k in (0..n).rev() {
        let a = jac[k].fixed_view::<6, 6>(0, 0).into_owned();
        let b = jac[k].fixed_view::<6, 2>(0, 6).into_owned();
        let r = eye2 + b.transpose() * s_mat * b;
        let r_inv = r.try_inverse().unwrap_or(eye2);
        let gain = -r_inv * b.transpose() * s_mat * a;
        let ff = r_inv * b.transpose() * (s_mat * c[k] - s_vec);
        let ac = a + b * gain;
        let e = b * ff - c[k];
        s_vec = gain.transpose() * ff + ac.transpose() * (s_mat * e + s_vec);
        s_mat = eye6 + gain.transpose() * gain + ac.transpose() * s_mat * ac;
        s_mat = (s_mat + s_mat.transpose()) * 0.5;
        gains[k] = (gain, ff);
    }
    let mut out = vec![[0.0; 8]; n];
    let mut x = SVector::<f64, 6>::zeros();
    for k in 0..n {
        let (gain, ff) = &gains[k];
        let u = gain * x + ff;
        for j in 0..NX {
            out[k][j] = x[j];
        }
        out[k][NX] = u[0];
        out[k][NX + 1] = u[1];
        x = jac[k].fixed_view::<6, 6>(0, 0) * x + jac[k].fixed_view::<6, 2>(0, 6) * u - c[k];
    }
    out
}

/// `1/2 z'Pz + q'z` under assembly (`P` upper triangle).
struct Objective {
    q: Vec<f64>,
    p: Triplets,
    lay: Layout,
}

impl Objective {
    /// The objective of the subproblem at `cur` under `w` in layout `lay`
    /// (`nrows` clearance rows), without the curvature blocks.
    fn assemble(ctx: &Ctx, cur: &Iterate, w: &Weights, lay: Layout, nrows: usize) -> Objective {
        let n = ctx.p.steps();
        let mut o = Objective {
            q: vec![0.0; lay.nvar],
            p: Triplets::with_capacity(lay.nvar + n * 36),
            lay,
        };
        o.penalties(ctx, w, nrows);
        if fuel_epigraph(ctx, w) {
            o.fuel(ctx, cur.dt);
        }
        o.trust_and_distance(ctx, cur, w);
        if w.with_cost && ctx.p.scenario.costs.smoothness > 0.0 {
            o.smoothness(ctx, cur.dt);
        }
        o.step_length(ctx, cur, w);
        o
    }

    /// l1 prices of the virtual controls (`lambda`), the goal and the
    /// clearance slacks (`soft * lambda`).
    fn penalties(&mut self, ctx: &Ctx, w: &Weights, nrows: usize) {
        let (lay, lambda, soft) = (self.lay, w.lambda, w.soft);
        for v in lay.vp0..lay.g0 {
            self.q[v] = lambda;
        }
        for i in 0..NX {
            if ctx.p.scenario.goal[i].is_some() {
                let price = w.goal_price(i) * lambda;
                self.q[lay.g0 + i] = price;
                self.q[lay.g0 + NX + i] = price;
            }
        }
        for r in 0..nrows {
            self.q[lay.s0 + r] = soft * lambda;
        }
    }

    /// The fuel cost `fuel * dt * sum t[k]` (at the reference's `dt`; with
    /// free time its change in `dt` is in [`Objective::step_length`]).
    fn fuel(&mut self, ctx: &Ctx, dt: f64) {
        let n = ctx.p.steps();
        for k in 0..n {
            self.q[self.lay.t0 + k] = ctx.p.scenario.costs.fuel * dt * ctx.sc.su[0];
        }
    }

    /// The quadratic trust term `trust * |z - z_ref|^2` on the inputs (on
    /// the states times [`state_trust`]), and the distance cost on the
    /// velocities.
    fn trust_and_distance(&mut self, ctx: &Ctx, cur: &Iterate, w: &Weights) {
        let (n, lay, xs, us) = (ctx.p.steps(), self.lay, &cur.xs, &cur.us);
        let (sx, su, trust) = (ctx.sc.sx, ctx.sc.su, w.trust);
        let trust_x = trust * state_trust(w);
        for k in 0..=n {
            let d = diagonal(ctx, w, cur.dt, k);
            for i in 0..NX {
                let v = lay.x(k, i);
                self.p.push(v, v, d[i]);
                self.q[v] -= 2.0 * trust_x * xs[k][i] / sx[i];
            }
            if k < n {
                let uk = inputs(ctx, &us[k]);
                for m in 0..NU {
                    let v = lay.u(k, m);
                    self.p.push(v, v, 2.0 * trust);
                    self.q[v] -= 2.0 * trust * uk[m] / su[m];
                }
            }
        }
    }

    /// The smoothness cost `smoothness / dt * sum ((u[k+1] - u[k]) / scale)^2`
    /// at the reference's `dt`: exactly quadratic in the inputs (with free
    /// time its change in `dt` is in [`Objective::step_length`]).
    fn smoothness(&mut self, ctx: &Ctx, dt: f64) {
        let (sc, su, lay) = (&ctx.p.scenario, ctx.sc.su, self.lay);
        for m in 0..NU {
            let r = su[m] / crate::rates::smoothness_scale(sc, m);
            let c = 2.0 * sc.costs.smoothness / dt * r * r;
            for k in 0..ctx.p.steps().saturating_sub(1) {
                let (a, b) = (lay.u(k, m), lay.u(k + 1, m));
                self.p.push(a, a, c);
                self.p.push(b, b, c);
                self.p.push(a, b, -c);
            }
        }
    }

    /// With free time, the step length's terms: the cost's gradient in `dt`
    /// at the reference (`time N`, `fuel sum |F|`, `distance sum |v|^2`,
    /// `-smoothness sum (du / scale)^2 / dt^2`) and
    /// its trust term, `N trust` (a change of `dt` moves every knot).
    fn step_length(&mut self, ctx: &Ctx, cur: &Iterate, w: &Weights) {
        let Some(v) = self.lay.dt else {
            return;
        };
        let (n, s) = (ctx.p.steps(), ctx.sc.sdt);
        if w.with_cost {
            let c = &ctx.p.scenario.costs;
            let fuel: f64 = cur.us.iter().map(|u| u[0].abs()).sum();
            let speed2: f64 = cur.xs[..n].iter().map(|x| x[3] * x[3] + x[4] * x[4]).sum();
            let smooth = if c.smoothness > 0.0 {
                let d = cur.dt;
                -c.smoothness * crate::rates::squared_changes(&ctx.p.scenario, &cur.us) / (d * d)
            } else {
                0.0
            };
            self.q[v] += (c.time * n as f64 + c.fuel * fuel + c.distance * speed2 + smooth) * s;
        }
        let trust = w.trust * n as f64;
        self.p.push(v, v, 2.0 * trust);
        self.q[v] -= 2.0 * trust * cur.dt / s;
    }

    /// The clipped Hessian blocks of the Lagrangian (zero blocks, same
    /// pattern, without duals) in `P`; returns them and, when convexified,
    /// the scaled step Jacobians they were built with. Their linear terms
    /// are set by [`Qp::center_curvature`].
    fn curvature(
        &mut self,
        ctx: &Ctx,
        xs: &[State],
        us: &[Control],
        dt: f64,
        w: &Weights,
        models: &[StepModel],
    ) -> (Vec<Block>, Vec<SMatrix<f64, 6, 8>>) {
        let lay = self.lay;
        let n = ctx.p.steps();
        let convexify = ctx.set.transcription == Transcription::ForwardEuler;
        let mut jac = Vec::new();
        let blocks = match (w.duals, convexify) {
            (Some(z), true) => {
                let diag: Vec<[f64; 8]> = (0..n).map(|k| diagonal(ctx, w, dt, k)).collect();
                jac = models
                    .iter()
                    .map(|m| scaled_step_jacobian(ctx, m))
                    .collect();
                convexified(ctx, xs, us, dt, z, &diag, &jac)
            }
            (Some(z), false) => (0..n)
                .map(|k| knot_hessian(ctx, xs, us, dt, k, z))
                .collect(),
            (None, _) => vec![Block::zeros(); n],
        };
        for (k, h) in blocks.iter().enumerate() {
            for c in 0..8 {
                for r in 0..=c {
                    self.p.push(lay.knot(k, r), lay.knot(k, c), h[(r, c)]);
                }
            }
        }
        (blocks, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guess;
    use crate::scenario::Scenario;
    use crate::scp::merit::SOFT_SOLVE;
    use crate::scp::qp::QpSolver;
    use crate::scp::rows::clearance_rows;
    use crate::settings::SolverSettings;

    /// xorshift64*, uniform in [-1, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * u - 1.0
    }

    /// The states `x_1 .. x_N` that `(x_k, u_k)` lead to under
    /// `x_{k+1} = A_k x_k + B_k u_k - c_k`.
    fn next_states(
        jac: &[SMatrix<f64, 6, 8>],
        z: &[[f64; 8]],
        c: &[SVector<f64, 6>],
    ) -> Vec<SVector<f64, 6>> {
        (0..jac.len())
            .map(|k| jac[k] * SVector::<f64, 8>::from(z[k]) - c[k])
            .collect()
    }

    /// The centre of the curvature blocks lies on the affine dynamics (from
    /// `dx_0 = 0`) and is the least-norm point there: its gradient is
    /// orthogonal to every direction along the homogeneous dynamics. The
    /// dynamics are unstable (an uncontrolled rollout grows tenfold).
    #[test]
    fn the_centre_is_the_least_norm_point_on_the_affine_dynamics() {
        let n = 60;
        let mut seed = 0x51ed_2701_a3c4_9b1du64;
        let jac: Vec<SMatrix<f64, 6, 8>> = (0..n)
            .map(|_| {
                let mut g = SMatrix::<f64, 6, 8>::from_fn(|_, _| 0.1 * uniform(&mut seed));
                for i in 0..NX {
                    g[(i, i)] += 1.04;
                }
                g
            })
            .collect();
        let c: Vec<SVector<f64, 6>> = (0..n)
            .map(|_| SVector::<f64, 6>::from_fn(|_, _| uniform(&mut seed)))
            .collect();
        let z = nearest_on_dynamics(&jac, &c, 1.0);
        assert!(z[0][..NX].iter().all(|v| *v == 0.0), "starts at dx_0 = 0");
        let next = next_states(&jac, &z, &c);
        for k in 0..n - 1 {
            for i in 0..NX {
                assert!(
                    (z[k + 1][i] - next[k][i]).abs() <= 1e-9 * (1.0 + next[k][i].abs()),
                    "knot {}: {} against {}",
                    k + 1,
                    z[k + 1][i],
                    next[k][i]
                );
            }
        }
        let norm: f64 = z.iter().flatten().map(|v| v * v).sum::<f64>() + next[n - 1].norm_squared();
        let zero = vec![SVector::<f64, 6>::zeros(); n];
        for _ in 0..5 {
            // a direction along the homogeneous dynamics
            let mut e = vec![[0.0; 8]; n];
            let mut x = SVector::<f64, 6>::zeros();
            for k in 0..n {
                for i in 0..NX {
                    e[k][i] = x[i];
                }
                e[k][NX] = uniform(&mut seed);
                e[k][NX + 1] = uniform(&mut seed);
                x = next_states(&jac[k..=k], &e[k..=k], &zero[k..=k])[0];
            }
            let dot: f64 = (0..n)
                .map(|k| (0..8).map(|j| z[k][j] * e[k][j]).sum::<f64>())
                .sum::<f64>()
                + next[n - 1].dot(&x);
            let size: f64 = e.iter().flatten().map(|v| v * v).sum::<f64>() + x.norm_squared();
            assert!(
                dot.abs() <= 1e-8 * (norm * size).sqrt(),
                "gradient along the dynamics {dot} (|z|^2 {norm}, |e|^2 {size})"
            );
        }
    }

    /// The model's curvature term at a QP solution `x`.
    fn curvature_at(qp: &Qp, cur: &Iterate, ctx: &Ctx, x: &[f64]) -> f64 {
        let s8 = ctx.sc.knot();
        let d: Vec<SVector<f64, 8>> = (0..qp.hess.len())
            .map(|k| {
                SVector::<f64, 8>::from_fn(|j, _| {
                    let r = if j < NX {
                        cur.xs[k][j]
                    } else {
                        cur.us[k][j - NX]
                    } / s8[j];
                    x[qp.layout.knot(k, j)] - r
                })
            })
            .collect();
        qp.curvature_along(&d)
    }

    /// The largest component of the step from `cur` to a QP solution `x`
    /// less the blocks' centre (scaled states and inputs), and of the centre.
    fn off_centre(qp: &Qp, cur: &Iterate, ctx: &Ctx, x: &[f64]) -> (f64, f64) {
        let s8 = ctx.sc.knot();
        let (mut dev, mut size) = (0.0f64, 0.0f64);
        for k in 0..qp.hess.len() {
            for j in 0..8 {
                let r = if j < NX {
                    cur.xs[k][j]
                } else {
                    cur.us[k][j - NX]
                } / s8[j];
                dev = dev.max((x[qp.layout.knot(k, j)] - r - qp.center[k][j]).abs());
                size = size.max(qp.center[k][j].abs());
            }
        }
        (dev, size)
    }

    /// Half the obstacle-aware guess's inputs (inside the bounds), their
    /// Euler rollout, and the states then moved off it by a thousandth of
    /// their scales: a reference with small defects, far from the goal.
    fn perturbed_rollout(ctx: &Ctx, seed: &mut u64) -> (Vec<State>, Vec<Control>) {
        let (p, sc) = (ctx.p, &ctx.p.scenario);
        let (n, dt) = (p.steps(), p.dt());
        let g = guess::obstacle_aware(p);
        let us: Vec<Control> = g.inputs.iter().map(|u| u * 0.5).collect();
        let mut xs = vec![p.start];
        for k in 0..n {
            let x = boat_dynamics::discrete::euler_step(
                &sc.boat,
                &sc.current,
                &xs[k],
                &us[k],
                k as f64 * dt,
                dt,
            );
            xs.push(x);
        }
        for x in xs.iter_mut().skip(1) {
            for i in 0..NX {
                x[i] += 1e-3 * ctx.sc.sx[i] * uniform(seed);
            }
        }
        (xs, us)
    }

    /// In thrust coordinates, on a fuel-costed scenario (harbor_polygons)
    /// from a reference with thrust ahead, astern and none: the solution
    /// keeps every step's thrust within its side's cone and rows (the wedge
    /// of its reference's sign, the axis where it coasts), and the fuel
    /// epigraph cone holds with equality (fuel has a positive price).
    #[test]
    fn thrust_coordinates_keep_each_side_and_price_the_fuel_by_its_cone() {
        let path = format!(
            "{}/../../scenarios/harbor_polygons.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let p = Scenario::from_file(path)
            .expect("loads")
            .resolve()
            .expect("resolves");
        let set = SolverSettings::default();
        let mut ctx = Ctx::new(&p, &set);
        ctx.use_thrust_coordinates();
        let mut seed = 11u64;
        let (xs, mut us) = perturbed_rollout(&ctx, &mut seed);
        for (k, u) in us.iter_mut().enumerate() {
            match k % 3 {
                0 => *u = Control::new(4000.0, 0.5),
                1 => *u = Control::new(-3000.0, -0.4),
                _ => *u = Control::new(0.0, 0.0),
            }
        }
        let cur = Iterate::new(&ctx, xs, us, p.dt());
        let rows = clearance_rows(&ctx, &cur);
        let w = Weights {
            trust: 1e-3,
            lambda: set.penalty,
            soft: SOFT_SOLVE,
            with_cost: true,
            duals: None,
            goal_prices: None,
            goal_pins: [None; NX],
        };
        let qp = Qp::build(&ctx, &cur, &rows, &w, !hard_rows(&ctx, &w));
        assert_eq!(
            qp.nsoc,
            2 * p.steps(),
            "a thrust cone and a fuel cone per step"
        );
        let sol = QpSolver::default().solve(&qp, 60.0).expect("clarabel runs");
        assert!(sol.usable(), "{:?}", sol.status);
        let (lay, limits, su) = (qp.layout, &p.scenario.limits, ctx.sc.su[0]);
        let tan = limits.thrust_angle.tan();
        // the largest sideways thrust taken on each side, over its limit
        let (mut ahead, mut astern) = (0.0f64, 0.0f64);
        for k in 0..p.steps() {
            let (a, b) = (sol.x[lay.u(k, 0)] * su, sol.x[lay.u(k, 1)] * su);
            let norm = a.hypot(b);
            let tol = 1e-5 * limits.thrust;
            let side = Side::of(&cur.us[k], limits);
            match side {
                Side::Ahead => ahead = ahead.max(b.abs() / limits.thrust),
                Side::Astern => astern = astern.max(b.abs() / limits.astern()),
                Side::Axis => {}
            }
            match side {
                Side::Ahead => assert!(norm <= limits.thrust + tol && b.abs() <= a * tan + tol),
                Side::Astern => assert!(norm <= limits.astern() + tol && b.abs() <= -a * tan + tol),
                Side::Axis => assert!(
                    b.abs() <= tol && a <= limits.thrust + tol && -a <= limits.astern() + tol
                ),
            }
            let t = sol.x[lay.t0 + k] * su;
            assert!(
                (t - norm).abs() <= tol,
                "step {k}: epigraph {t}, thrust {norm}"
            );
        }
        // the wedges are not the axis: on both sides some step turns the
        // thrust to the wedge's edge at full thrust (sin of the angle limit)
        let edge = limits.thrust_angle.sin();
        assert!(
            ahead > 0.99 * edge && astern > 0.99 * edge,
            "largest sideways thrust ahead {ahead}, astern {astern} of the limits, edge {edge}"
        );
    }

    /// distance_obstacles, resolved.
    fn distance_obstacles() -> crate::scenario::Problem {
        let path = format!(
            "{}/../../scenarios/distance_obstacles.json",
            env!("CARGO_MANIFEST_DIR")
        );
        Scenario::from_file(path)
            .expect("scenario loads")
            .resolve()
            .expect("resolves")
    }

    /// A perturbed rollout of `ctx`'s problem as the reference, its
    /// clearance rows and small random dynamics duals.
    fn perturbed_reference(ctx: &Ctx, seed: &mut u64) -> (Iterate, Vec<ClearanceRow>, Vec<f64>) {
        let (xs, us) = perturbed_rollout(ctx, seed);
        let cur = Iterate::new(ctx, xs, us, ctx.p.dt());
        let rows = clearance_rows(ctx, &cur);
        let z = (0..NX * (ctx.p.steps() + 1))
            .map(|_| 1e-2 * uniform(seed))
            .collect();
        (cur, rows, z)
    }

    /// The optimality phase's weights at trust weight `trust` with the
    /// dynamics duals `z`.
    fn costed_weights<'a>(trust: f64, set: &SolverSettings, z: &'a [f64]) -> Weights<'a> {
        Weights {
            trust,
            lambda: set.penalty,
            soft: SOFT_SOLVE,
            with_cost: true,
            duals: Some(z),
            goal_prices: None,
            goal_pins: [None; NX],
        }
    }

    /// `1/2 x'Px + q'x` of `qp` (its `P` triplets are the upper triangle).
    fn qp_value(qp: &Qp, x: &[f64]) -> f64 {
        let t = &qp.p;
        let quad: f64 = (0..t.vals.len())
            .map(|i| {
                let (r, c) = (t.rows[i], t.cols[i]);
                let half = if r == c { 0.5 } else { 1.0 };
                half * t.vals[i] * x[r] * x[c]
            })
            .sum();
        quad + x.iter().zip(&qp.q).map(|(a, b)| a * b).sum::<f64>()
    }

    /// A second-order correction's subproblem (the dynamics rows' right
    /// side moved, the curvature re-centred) is re-solved by the Newton
    /// step from the first solution, and that solution is optimal: the
    /// same value as Clarabel's own solve of the corrected subproblem.
    #[test]
    fn a_corrected_subproblem_is_re_solved_by_the_newton_step() {
        let p = distance_obstacles();
        let set = SolverSettings::default();
        let ctx = Ctx::new(&p, &set);
        let n = p.steps();
        let mut seed = 5u64;
        let (cur, rows, z) = perturbed_reference(&ctx, &mut seed);
        let w = costed_weights(1.0, &set, &z);
        let mut qp = Qp::build(&ctx, &cur, &rows, &w, false);
        let mut solver = QpSolver::default();
        let first = solver.solve(&qp, 60.0).expect("clarabel runs");
        assert!(first.usable(), "{:?}", first.status);
        // the correction's change: small defects moved into the rows
        let removed: Vec<State> = (0..n)
            .map(|k| {
                let d = State::from_fn(|_, _| 1e-3 * uniform(&mut seed));
                for i in 0..NX {
                    qp.b[NX + k * NX + i] -= d[i] / ctx.sc.sx[i];
                }
                cur.eval.defects[k] + d
            })
            .collect();
        qp.center_curvature(&ctx, &removed);
        let got = solver.resolve(&qp, &first, 60.0).expect("re-solves");
        assert_eq!(solver.stepped, 1, "taken by the Newton step");
        let want = QpSolver::default().solve(&qp, 60.0).expect("clarabel runs");
        assert!(want.usable(), "{:?}", want.status);
        let (g, v) = (qp_value(&qp, &got.x), qp_value(&qp, &want.x));
        assert!(
            (g - v).abs() <= 1e-6 * (1.0 + v.abs()),
            "the step's value {g} against Clarabel's {v}"
        );
    }

    /// From a reference with defects the hard rows force the step to
    /// remove them. With the blocks centred on the least correction (the
    /// input bounds inactive there) the step tends to it as the trust
    /// weight grows, and the model's curvature term does not change with
    /// the weight. Centred on the reference, the blocks' cost-to-go terms
    /// (which carry the trust weight) pull the step away from it however
    /// large the weight, and along the step itself their form falls in
    /// proportion to the weight: the model falls without bound as the
    /// region shrinks, and the region collapses (the estuary).
    #[test]
    fn hard_steps_tend_to_the_least_correction_as_the_trust_weight_grows() {
        let p = distance_obstacles();
        let set = SolverSettings::default();
        let ctx = Ctx::new(&p, &set);
        let mut seed = 3u64;
        let (cur, rows, z) = perturbed_reference(&ctx, &mut seed);
        assert!(cur.eval.max_defect > 1e-4, "the reference has defects");
        let weights = |trust: f64| costed_weights(trust, &set, &z);
        assert!(hard_rows(&ctx, &weights(1.0)));
        let mut solver = QpSolver::default();
        let mut step = |trust: f64, centred: bool| {
            let mut qp = Qp::build(&ctx, &cur, &rows, &weights(trust), false);
            assert_eq!(qp.layout.vp0, qp.layout.g0, "no virtual controls");
            let least = qp.center.clone();
            if !centred {
                qp.center_curvature(&ctx, &[]);
            }
            let sol = solver.solve(&qp, 60.0).expect("clarabel runs");
            assert!(sol.usable(), "{:?}", sol.status);
            let model = curvature_at(&qp, &cur, &ctx, &sol.x);
            qp.center = least;
            let (dev, size) = off_centre(&qp, &cur, &ctx, &sol.x);
            (dev, size, model)
        };
        let (dev4, size, model4) = step(1e4, true);
        let (dev8, _, model8) = step(1e8, true);
        let (udev8, _, _) = step(1e8, false);
        assert!(size > 0.0, "the rows move the reference");
        assert!(
            dev8 <= 1e-2 * size && dev8 <= 1e-3 * dev4,
            "centred: {dev4} (trust 1e4) and {dev8} (1e8) off the least correction {size}"
        );
        assert!(
            model8.abs() <= model4.abs() + 1e-12,
            "the model's curvature {model4} (trust 1e4) and {model8} (1e8)"
        );
        assert!(
            udev8 >= size,
            "centred on the reference: {udev8} off the least correction {size} at trust 1e8"
        );
    }

    /// A goal slack in use has the dual of its price: on the penalty's
    /// scale the largest goal and clearance dual is then the penalty, to
    /// Clarabel's accuracy (the run reads 0.99 of it as the signal that
    /// the merit prefers the violation). With a trust
    /// weight that pins the step, the reference's end, far from the goal,
    /// stays there.
    #[test]
    fn a_goal_slack_in_use_has_the_penalty_as_its_scaled_dual() {
        let p = distance_obstacles();
        let set = SolverSettings::default();
        let ctx = Ctx::new(&p, &set);
        let mut seed = 5u64;
        let (xs, us) = perturbed_rollout(&ctx, &mut seed);
        let cur = Iterate::new(&ctx, xs, us, p.dt());
        assert!(
            cur.eval.goal_violation() > 1.0,
            "the reference misses the goal"
        );
        let rows = clearance_rows(&ctx, &cur);
        let lambda = 40.0;
        let w = Weights {
            trust: 1e6,
            lambda,
            soft: SOFT_SOLVE,
            with_cost: true,
            duals: None,
            goal_prices: None,
            goal_pins: [None; NX],
        };
        let qp = Qp::build(&ctx, &cur, &rows, &w, false);
        let sol = QpSolver::default().solve(&qp, 60.0).expect("clarabel runs");
        assert!(sol.usable(), "{:?}", sol.status);
        let used = (0..2 * NX).any(|i| sol.x[qp.layout.g0 + i] > 1e-3);
        assert!(used, "a goal slack is in use");
        let scaled = qp.max_slack_dual(&sol.z);
        assert!(
            (scaled - lambda).abs() <= 1e-3 * lambda,
            "scaled dual {scaled} against the penalty {lambda}"
        );
    }
}
