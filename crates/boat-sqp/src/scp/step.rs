//! One subproblem from reference to candidate: build it, solve it, read the
//! candidate trajectory and its model value out of the solution, try a
//! second-order correction, and measure the predicted and actual decrease of
//! the merit.
//!
//! Owns: [`Iterate`] (a trajectory with its evaluation), [`Step`] and
//! [`Outcome`], and [`take_step`]. It does not decide whether a step is
//! accepted, nor change any weight: the phases and the trust policy do.

use boat_dynamics::{Control, State, NU, NX};
use clarabel::solver::SolverStatus;
use nalgebra::SVector;

use super::context::Ctx;
use super::kkt::{kkt_residual, Fit};
use super::merit::Weights;
use super::qp::{QpSolution, QpSolver};
use super::rows::ClearanceRow;
use super::subproblem::{hard_rows, Qp};
use super::thrust;
use crate::result::IterationRecord;
use crate::verify::Evaluation;

/// A trajectory, its step length and what is known about it.
#[derive(Clone)]
pub(super) struct Iterate {
    pub xs: Vec<State>,
    pub us: Vec<Control>,
    /// The step length (the scenario's, or with free time the solver's).
    pub dt: f64,
    pub eval: Evaluation,
}

impl Iterate {
    /// Whether every state, input and the evaluation's cost and defect are
    /// finite numbers.
    pub fn finite(&self) -> bool {
        let e = &self.eval;
        e.cost.is_finite()
            && e.max_defect.is_finite()
            && self.xs.iter().all(|x| x.iter().all(|v| v.is_finite()))
            && self.us.iter().all(|u| u.iter().all(|v| v.is_finite()))
    }

    /// The trajectory `(xs, us)` at step length `dt` with its first knot on
    /// the start, evaluated.
    pub fn new(ctx: &Ctx, mut xs: Vec<State>, us: Vec<Control>, dt: f64) -> Iterate {
        xs[0] = ctx.p.start;
        let eval = ctx.eval(&xs, &us, dt);
        Iterate { xs, us, dt, eval }
    }
}

/// A solved subproblem.
pub(super) struct Step {
    pub cand: Iterate,
    pub predicted: f64,
    pub actual: f64,
    /// `actual / predicted`, NaN when nothing was predicted.
    pub ratio: f64,
    pub duals: Vec<f64>,
    /// The largest dual of the goal and clearance rows on the penalty's
    /// scale ([`Qp::max_slack_dual`]).
    pub slack_dual: f64,
    pub qstatus: SolverStatus,
    pub qtime: f64,
    /// The candidate's relative KKT residual (optimality phase; see
    /// [`kkt_residual`]).
    pub kkt: Option<f64>,
}

impl Step {
    /// The history's entry for this step, iteration `iteration`, solved
    /// with `trust` and `penalty`; `note` follows the subproblem status in
    /// parentheses (the phase that took it, for the extra phases).
    pub fn record(
        &self,
        ctx: &Ctx,
        iteration: usize,
        (trust, penalty): (f64, f64),
        accepted: bool,
        note: Option<&str>,
    ) -> IterationRecord {
        let status = match note {
            Some(n) => format!("{:?} ({n})", self.qstatus),
            None => format!("{:?}", self.qstatus),
        };
        IterationRecord {
            iteration,
            cost: self.cand.eval.cost,
            defect: self.cand.eval.max_defect,
            violation: ctx.violation(&self.cand.eval),
            trust_weight: trust,
            penalty,
            ratio: self.ratio,
            accepted,
            subproblem_status: status,
            subproblem_time: self.qtime,
            kkt: self.kkt,
        }
    }
}

/// What one subproblem gave.
pub(super) enum Outcome {
    /// A solution, as a candidate step.
    Step(Box<Step>),
    /// Clarabel did not solve it: its status and the time it spent.
    Failed(SolverStatus, f64),
}

/// Solve the subproblem at `cur` with clearance `rows` and weights `w`.
/// `Err` is a failure to set up or update Clarabel.
pub(super) fn take_step(
    ctx: &Ctx,
    cur: &Iterate,
    rows: &[ClearanceRow],
    w: &Weights,
    solver: &mut QpSolver,
    time_left: f64,
) -> Result<Outcome, String> {
    let mut qp = Qp::build(ctx, cur, rows, w, !hard_rows(ctx, w));
    let mut sol = solver.solve(&qp, time_left)?;
    let mut qtime = sol.time;
    if !sol.usable() && !qp.layout.elastic() {
        // the hard rows are consistent, but Clarabel may still fail on
        // them: the elastic subproblem of the same step instead
        qp = Qp::build(ctx, cur, rows, w, true);
        sol = solver.solve(&qp, (time_left - qtime).max(1e-3))?;
        qtime += sol.time;
    }
    if !sol.usable() {
        return Ok(Outcome::Failed(sol.status, qtime));
    }
    let (mut cand, model) = candidate(ctx, cur, &qp, &sol.x, w);
    let m_ref = w.merit(ctx, &cur.eval);
    let mut m_new = w.merit(ctx, &cand.eval);
    let predicted = m_ref - model;
    if w.with_cost && predicted > 0.0 && (m_ref - m_new) < 0.75 * predicted {
        let left = (time_left - qtime).max(1e-3);
        let (c2, m2, t2) =
            second_order_correction(ctx, cur, &cand, (&mut qp, &sol), w, solver, left)?;
        qtime += t2;
        if let Some(c2) = c2 {
            if m2 < m_new {
                cand = c2;
                m_new = m2;
            }
        }
    }
    let kkt = if w.with_cost {
        kkt_residual(ctx, &cand, Fit::Fast)
    } else {
        None
    };
    let actual = m_ref - m_new;
    let ratio = if predicted > 0.0 {
        actual / predicted
    } else {
        f64::NAN
    };
    Ok(Outcome::Step(Box::new(Step {
        cand,
        predicted,
        actual,
        ratio,
        slack_dual: qp.max_slack_dual(&sol.z),
        duals: sol.z,
        qstatus: sol.status,
        qtime,
        kkt,
    })))
}

/// Second-order correction (Nocedal & Wright, Sec. 18.3): the merit sees
/// the defects' curvature that the linear model misses (the Maratos
/// effect), so steps along the dynamics are cut short. Re-solve with the
/// candidate's nonlinear defects moved into the right-hand side; only `b`
/// (and with hard rows `q`) changes, so the re-solve starts from `first`,
/// the subproblem's solution ([`QpSolver::resolve`]). Returns the
/// corrected candidate (if the re-solve worked), its merit and the time
/// spent.
fn second_order_correction(
    ctx: &Ctx,
    cur: &Iterate,
    cand: &Iterate,
    (qp, first): (&mut Qp, &QpSolution),
    w: &Weights,
    solver: &mut QpSolver,
    time_left: f64,
) -> Result<(Option<Iterate>, f64, f64), String> {
    let sx = ctx.sc.sx;
    for k in 0..ctx.p.steps() {
        let d = cand.eval.defects[k];
        for i in 0..NX {
            qp.b[NX + k * NX + i] -= d[i] / sx[i];
        }
    }
    if !qp.layout.elastic() {
        // the rows now remove the reference's defects and the candidate's
        let removed: Vec<State> = (0..ctx.p.steps())
            .map(|k| cur.eval.defects[k] + cand.eval.defects[k])
            .collect();
        qp.center_curvature(ctx, &removed);
    }
    let sol = solver.resolve(qp, first, time_left)?;
    if !sol.usable() {
        return Ok((None, f64::INFINITY, sol.time));
    }
    let (c2, _) = candidate(ctx, cur, qp, &sol.x, w);
    let m2 = w.merit(ctx, &c2.eval);
    Ok((Some(c2), m2, sol.time))
}

/// The candidate a QP solution describes, with its model value: the exact
/// convex cost, the penalties and the curvature term.
fn candidate(ctx: &Ctx, cur: &Iterate, qp: &Qp, zsol: &[f64], w: &Weights) -> (Iterate, f64) {
    let (xn, un, dt) = unscale(ctx, cur, qp, zsol);
    let e_new = ctx.eval(&xn, &un, dt);
    let (lay, sc) = (qp.layout, &ctx.p.scenario);
    let pen: f64 = zsol[lay.vp0..lay.g0]
        .iter()
        .map(|v| v.max(0.0))
        .sum::<f64>()
        * w.lambda;
    let clear: f64 = zsol[lay.s0..lay.t0].iter().map(|v| v.max(0.0)).sum();
    let curv = curvature_term(ctx, cur, qp, &xn, &un);
    let cost = if w.with_cost { e_new.cost } else { 0.0 };
    let goal = |i: usize| zsol[lay.g0 + i].max(0.0);
    let given = |i: &usize| sc.goal[i % NX].is_some();
    let slacks = match w.goal_prices {
        None => {
            let goal: f64 = (0..2 * NX).filter(given).map(goal).sum();
            w.soft * w.lambda * (goal + clear)
        }
        Some(g) => {
            let goal: f64 = (0..2 * NX).filter(given).map(|i| g[i % NX] * goal(i)).sum();
            w.lambda * (goal + w.soft * clear)
        }
    };
    let model = cost + pen + slacks + curv;
    (
        Iterate {
            xs: xn,
            us: un,
            dt,
            eval: e_new,
        },
        model,
    )
}

/// The trajectory and step length in a QP solution, in physical units,
/// inputs and step length clamped to their (hard) bounds and rates and the first
/// knot on the start.
fn unscale(ctx: &Ctx, cur: &Iterate, qp: &Qp, zsol: &[f64]) -> (Vec<State>, Vec<Control>, f64) {
    let (p, lay) = (ctx.p, qp.layout);
    let limits = &p.scenario.limits;
    let n = p.steps();
    let mut xn = cur.xs.clone();
    let mut un = cur.us.clone();
    for k in 0..=n {
        for i in 0..NX {
            xn[k][i] = zsol[lay.x(k, i)] * ctx.sc.sx[i];
        }
    }
    for k in 0..n {
        if ctx.thrust {
            let v = [0, 1].map(|m| zsol[lay.u(k, m)] * ctx.sc.su[m]);
            un[k] = thrust::polar(v, limits);
            continue;
        }
        for m in 0..NU {
            un[k][m] = zsol[lay.u(k, m)] * ctx.sc.su[m];
        }
        // the bounds are hard: drop the interior-point solver's last digits of excess
        un[k][0] = un[k][0].clamp(-limits.astern(), limits.thrust);
        un[k][1] = un[k][1].clamp(-limits.thrust_angle, limits.thrust_angle);
    }
    xn[0] = p.start;
    let dt = match (lay.dt, p.free_time()) {
        (Some(v), Some((lo, hi))) => (zsol[v] * ctx.sc.sdt).clamp(lo, hi),
        _ => cur.dt,
    };
    // so are the rates
    crate::rates::project(&p.scenario, &mut un, dt);
    (xn, un, dt)
}

/// The model's curvature term over the step `d` from `cur` to `(xn, un)`
/// ([`Qp::curvature_along`]).
fn curvature_term(ctx: &Ctx, cur: &Iterate, qp: &Qp, xn: &[State], un: &[Control]) -> f64 {
    let d: Vec<SVector<f64, 8>> = (0..qp.hess.len())
        .map(|k| {
            let mut d = SVector::<f64, 8>::zeros();
            for j in 0..NX {
                d[j] = (xn[k][j] - cur.xs[k][j]) / ctx.sc.sx[j];
            }
            let (new, old) = (thrust::inputs(ctx, &un[k]), thrust::inputs(ctx, &cur.us[k]));
            for m in 0..NU {
                d[NX + m] = (new[m] - old[m]) / ctx.sc.su[m];
            }
            d
        })
        .collect();
    qp.curvature_along(&d)
}
