//! The sequential convex programming loop (penalized trust region).
//!
//! Each iteration linearizes the transcription defects and the clearances
//! around the reference trajectory and solves one convex QP with Clarabel:
//! the l1-penalized virtual controls on every defect and the penalized slacks
//! on the goal and the clearances make every subproblem feasible (SCvx, Mao,
//! Szmuk and Acikmese 2018; PTR, Malyuta et al. 2022, Sec. 4). A soft
//! quadratic trust region keeps the step where the linearization holds; its
//! weight adapts to the ratio of actual to predicted decrease of the
//! penalized merit. On costed problems the per-knot Hessian of the
//! Lagrangian of the dynamics (from Clarabel's duals, clipped to be positive
//! semidefinite) gives the subproblem the curvature that a linear model lacks.
//!
//! All variables are scaled (positions by a length of the problem, thrust by
//! its limit, ...), so that the trust weight and the penalties mean the same
//! on every scenario.

use std::time::Instant;

use boat_dynamics::{
    discrete::euler_step_jacobians, model::dynamics_and_jacobians, Control, State, NU, NX,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{SMatrix, SymmetricEigen};

use crate::budget::{Budget, CancelToken, Stop};
use crate::error::PlanError;
use crate::geometry::{signed_distance, Pose};
use crate::guess::{self, Guess};
use crate::result::{IterationRecord, SolveResult, SolveStatus, Violation, ViolationKind};
use crate::scenario::{Problem, Scenario};
use crate::settings::{InitialGuess, SolverSettings, Transcription};
use crate::sparse::{Pattern, Triplets};
use crate::verify::{evaluate, pose_of, Evaluation};

/// Smallest and largest trust weights.
const TRUST_MIN: f64 = 1e-6;
const TRUST_MAX: f64 = 1e9;
/// The goal and clearance slacks cost this fraction of the dynamics penalty, so
/// that a minimum-violation point blames the goal or an obstacle, which a user
/// can relax, before the physics.
/// Goal and clearance slacks cost this fraction of the dynamics penalty while
/// looking for a solution ...
const SOFT_SOLVE: f64 = 0.5;
/// ... and this one when diagnosing an infeasible problem, so that the
/// minimum-violation point blames the goal or an obstacle, which a user can
/// relax, before the physics.
const SOFT_DIAGNOSE: f64 = 0.1;

/// The weights of one subproblem and of the merit that judges its step.
#[derive(Debug, Clone, Copy)]
struct Weights<'d> {
    /// Quadratic trust-region weight.
    trust: f64,
    /// l1 penalty on the dynamics defects.
    lambda: f64,
    /// Goal and clearance slacks cost `soft * lambda`.
    soft: f64,
    /// Whether the scenario's cost terms are in the objective.
    with_cost: bool,
    /// Dynamics multipliers for the Lagrangian's curvature, if used.
    duals: Option<&'d [f64]>,
}

/// Scale of each state and input component.
#[derive(Debug, Clone, Copy)]
struct Scaling {
    sx: [f64; NX],
    su: [f64; NU],
}

impl Scaling {
    fn new(p: &Problem) -> Scaling {
        let s = p.start;
        let gx = p.scenario.goal[0].unwrap_or(s[0]);
        let gy = p.scenario.goal[1].unwrap_or(s[1]);
        let dist = ((gx - s[0]).powi(2) + (gy - s[1]).powi(2)).sqrt();
        let t = p.steps() as f64 * p.dt();
        let len = (dist / 10.0).max(1.0);
        let vel = (dist / t).max(0.5);
        Scaling {
            sx: [len, len, 1.0, vel, vel, 0.1],
            su: [p.scenario.limits.thrust, 1.0],
        }
    }
}

/// Where each variable lives in the QP vector.
#[derive(Debug, Clone, Copy)]
struct Layout {
    u0: usize,
    vp0: usize,
    vn0: usize,
    g0: usize,
    s0: usize,
    t0: usize,
    nvar: usize,
}

impl Layout {
    fn new(n: usize, nobs: usize, fuel: bool) -> Layout {
        let u0 = NX * (n + 1);
        let vp0 = u0 + NU * n;
        let vn0 = vp0 + NX * n;
        let g0 = vn0 + NX * n;
        let s0 = g0 + 2 * NX;
        let t0 = s0 + nobs;
        let nvar = t0 + if fuel { n } else { 0 };
        Layout {
            u0,
            vp0,
            vn0,
            g0,
            s0,
            t0,
            nvar,
        }
    }
    fn x(&self, k: usize, i: usize) -> usize {
        k * NX + i
    }
    fn u(&self, k: usize, i: usize) -> usize {
        self.u0 + k * NU + i
    }
}

/// A linearized clearance constraint: obstacle `obstacle` against the hull at
/// knot `knot` (`s = 0`) or at `s` of the way to knot `knot + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ClearanceRow {
    obstacle: usize,
    knot: usize,
    s: f64,
}

/// The Clarabel solver with the structure it was built for.
struct QpCache {
    p_pat: Pattern,
    a_pat: Pattern,
    solver: DefaultSolver<f64>,
}

/// The subproblem data of one iteration.
struct Qp {
    p: Triplets,
    q: Vec<f64>,
    a: Triplets,
    b: Vec<f64>,
    nzero: usize,
    nrows: usize,
    layout: Layout,
    /// Hessian blocks per knot (scaled variables), for the predicted decrease.
    hess: Vec<SMatrix<f64, 8, 8>>,
}

/// Settings of the solve with everything derived from the scenario.
struct Ctx<'a> {
    p: &'a Problem,
    set: &'a SolverSettings,
    sc: Scaling,
    target: f64,
    margin: f64,
    costed: bool,
}

impl<'a> Ctx<'a> {
    fn new(p: &'a Problem, set: &'a SolverSettings) -> Ctx<'a> {
        let sc = &p.scenario;
        Ctx {
            p,
            set,
            sc: Scaling::new(p),
            target: sc.clearance + 2.0 * set.feasibility_tolerance,
            // broad phase on top of the bounding circles: a few metres beyond the clearance
            margin: sc.clearance + 3.0,
            costed: sc.costs.any(),
        }
    }
}

/// Plan a trajectory for `scenario` with its own solver settings and initial guess.
pub fn solve(scenario: &Scenario) -> Result<SolveResult, PlanError> {
    solve_with_guess(scenario, None)
}

/// Plan from a user-given initial trajectory (a warm start), or from the
/// scenario's chosen guess when `guess` is `None`.
pub fn solve_with_guess(
    scenario: &Scenario,
    guess: Option<Guess>,
) -> Result<SolveResult, PlanError> {
    solve_cancellable(scenario, guess, &CancelToken::new())
}

/// [`solve_with_guess`] that stops with a `cancelled` result, within one
/// subproblem, once `cancel` is set from another thread.
///
/// `solver.time_limit` bounds the whole call, guess construction included,
/// and `solver.max_iterations` bounds the number of SCP iterations over
/// the whole call: every start of the `auto` guess, the still-water phase of
/// `two_phase` and the feasibility-restoration steps all count.
pub fn solve_cancellable(
    scenario: &Scenario,
    guess: Option<Guess>,
    cancel: &CancelToken,
) -> Result<SolveResult, PlanError> {
    let started = Instant::now();
    scenario.solver.validate()?;
    let budget = Budget::new(
        started,
        scenario.solver.time_limit,
        scenario.solver.max_iterations,
        cancel,
    );
    let from_one_start = guess.is_some() || scenario.solver.initial_guess != InitialGuess::Auto;
    let mut r = solve_within(scenario, guess, started, budget)?;
    if from_one_start && r.status == SolveStatus::Infeasible {
        // the verdict of one start: say so, and what else there is
        r.message = format!(
            "{}; only this start was tried (initial_guess \"auto\" tries three)",
            r.message
        );
    }
    r.solve_time = started.elapsed().as_secs_f64();
    Ok(r)
}

/// Check a user's initial trajectory against the horizon.
fn check_guess(g: &Guess, n: usize) -> Result<(), PlanError> {
    if g.states.len() != n + 1 {
        return Err(PlanError::invalid(
            "initial_guess.states",
            format!("{} rows", g.states.len()),
            &format!("expected N + 1 = {} rows", n + 1),
        ));
    }
    if g.inputs.len() != n {
        return Err(PlanError::invalid(
            "initial_guess.inputs",
            format!("{} rows", g.inputs.len()),
            &format!("expected N = {n} rows"),
        ));
    }
    for (k, x) in g.states.iter().enumerate() {
        for (i, v) in x.iter().enumerate() {
            boat_dynamics::check_finite(&format!("initial_guess.states[{k}][{i}]"), *v)?;
        }
    }
    for (k, u) in g.inputs.iter().enumerate() {
        for (i, v) in u.iter().enumerate() {
            boat_dynamics::check_finite(&format!("initial_guess.inputs[{k}][{i}]"), *v)?;
        }
    }
    Ok(())
}

/// One solve (or one start of `auto`, or one phase) within `budget`.
fn solve_within(
    scenario: &Scenario,
    guess: Option<Guess>,
    started: Instant,
    budget: Budget,
) -> Result<SolveResult, PlanError> {
    let problem = scenario.resolve()?;
    if let Some(g) = &guess {
        check_guess(g, problem.steps())?;
    }
    let set = &scenario.solver;
    if guess.is_none() && set.initial_guess == InitialGuess::Auto {
        return solve_auto(scenario, started, budget);
    }
    let mut history = Vec::new();
    let mut used = 0;
    let stop = || budget.interrupted().is_some();
    let init = match guess {
        Some(g) => g,
        None => match set.initial_guess {
            InitialGuess::StraightLine => guess::straight_line(&problem),
            InitialGuess::ObstacleAware | InitialGuess::Auto => {
                guess::obstacle_aware_until(&problem, &stop)
            }
            // Phase 1 (paper Sec. IV-A): the same problem in still water,
            // with half the time and half the iterations
            InitialGuess::TwoPhase if budget.iterations >= 2 => {
                let mut still = scenario.clone();
                still.current = boat_dynamics::CurrentField::None {};
                still.solver.initial_guess = InitialGuess::StraightLine;
                let phase1 = budget
                    .with_iterations(budget.iterations / 2)
                    .with_time_fraction(0.5);
                let r = solve_within(&still, None, started, phase1)?;
                used = r.iterations;
                history.extend(r.history.iter().cloned());
                Guess {
                    states: r.states.iter().map(|s| State::from(*s)).collect(),
                    inputs: r.inputs.iter().map(|u| Control::from(*u)).collect(),
                }
            }
            InitialGuess::TwoPhase => guess::straight_line(&problem),
        },
    };
    let mut r = run(
        &problem,
        set,
        init,
        started,
        budget.with_iterations(budget.iterations - used),
        history,
        used,
    );
    r.iterations += used;
    Ok(r)
}

/// Build and solve the first subproblem of `scenario` from its initial guess
/// once, returning Clarabel's status: what one SCP iteration costs, for benchmarks.
pub fn first_subproblem(scenario: &Scenario) -> Result<String, PlanError> {
    let problem = scenario.resolve()?;
    let set = &scenario.solver;
    let init = guess::obstacle_aware(&problem);
    let ctx = Ctx::new(&problem, set);
    let e = eval(&ctx, &init.states, &init.inputs);
    let cur = Iterate {
        xs: init.states,
        us: init.inputs,
        eval: e,
    };
    let rows = clearance_rows(&cur.eval);
    let mut cache = None;
    let w = Weights {
        trust: set.trust_weight,
        lambda: set.penalty,
        soft: SOFT_SOLVE,
        with_cost: false,
        duals: None,
    };
    match step(&ctx, &cur, &rows, &w, &mut cache, set.time_limit).map_err(PlanError::Internal)? {
        Ok(st) => Ok(format!("{:?}", st.qstatus)),
        Err((status, _)) => Ok(format!("{status:?}")),
    }
}

/// The snake_case name of a guess, for messages.
fn guess_name(kind: InitialGuess) -> &'static str {
    match kind {
        InitialGuess::StraightLine => "straight_line",
        InitialGuess::TwoPhase => "two_phase",
        InitialGuess::ObstacleAware => "obstacle_aware",
        InitialGuess::Auto => "auto",
    }
}

/// The `auto` strategy: several starts within one budget. Cost-free
/// problems try the obstacle-aware guess, then the straight line, then the
/// two-phase solve, stopping at the first solution; each start may use what
/// the earlier ones left. Costed problems solve from the obstacle-aware
/// guess and the straight line side by side (rayon), each with half the
/// iterations left (so that the result does not depend on which thread runs
/// faster), and keep the cheaper verified plan: costed plans land in
/// different local minima depending on the guess.
fn solve_auto(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
) -> Result<SolveResult, PlanError> {
    let from = |kind: InitialGuess, b: Budget| {
        // two-phase needs one iteration per phase
        if b.stop(0).is_some() || (kind == InitialGuess::TwoPhase && b.iterations < 2) {
            return Ok(None);
        }
        let mut sc = scenario.clone();
        sc.solver.initial_guess = kind;
        solve_within(&sc, None, started, b).map(Some)
    };
    let mut tried: Vec<(InitialGuess, SolveResult)> = Vec::new();
    let mut skipped: Vec<&str> = Vec::new();
    let mut used = 0;
    let plan: &[&[InitialGuess]] = if scenario.costs.any() {
        &[
            &[InitialGuess::ObstacleAware, InitialGuess::StraightLine],
            &[InitialGuess::TwoPhase],
        ]
    } else {
        &[
            &[InitialGuess::ObstacleAware],
            &[InitialGuess::StraightLine],
            &[InitialGuess::TwoPhase],
        ]
    };
    for round in plan {
        let left = budget.iterations - used;
        let results: Vec<(InitialGuess, Result<Option<SolveResult>, PlanError>)> = match round {
            [a, b] => {
                let (na, nb) = (left - left / 2, left / 2);
                let (ra, rb) = rayon::join(
                    || from(*a, budget.with_iterations(na)),
                    || from(*b, budget.with_iterations(nb)),
                );
                vec![(*a, ra), (*b, rb)]
            }
            _ => round
                .iter()
                .map(|k| (*k, from(*k, budget.with_iterations(left))))
                .collect(),
        };
        for (kind, r) in results {
            match r? {
                Some(r) => {
                    used += r.iterations;
                    tried.push((kind, r));
                }
                None => skipped.push(guess_name(kind)),
            }
        }
        if tried.iter().any(|(_, r)| r.success) {
            skipped.clear();
            break;
        }
    }
    // a verified plan first, the cheapest among them; else the first diagnosis
    let best = tried
        .iter()
        .enumerate()
        .filter(|(_, (_, r))| r.success)
        .min_by(|(_, (_, a)), (_, (_, b))| a.cost.total_cmp(&b.cost))
        .map(|(i, _)| i)
        .unwrap_or(0);
    if tried.is_empty() {
        // the budget was spent before the first start: report why, with the
        // straight line as the (unverified) trajectory
        let problem = scenario.resolve()?;
        let init = guess::straight_line(&problem);
        let r = run(
            &problem,
            &scenario.solver,
            init,
            started,
            budget.with_iterations(0),
            Vec::new(),
            0,
        );
        tried.push((InitialGuess::StraightLine, r));
    }
    let starts = tried.len();
    let all_infeasible = tried
        .iter()
        .all(|(_, r)| r.status == SolveStatus::Infeasible);
    let limited = |st: SolveStatus| {
        matches!(
            st,
            SolveStatus::MaxIterations | SolveStatus::TimeLimit | SolveStatus::Cancelled
        )
    };
    let cut: Vec<(&'static str, SolveStatus)> = tried
        .iter()
        .filter(|(_, r)| limited(r.status))
        .map(|(k, r)| (guess_name(*k), r.status))
        .collect();
    let (_, mut r) = tried.swap_remove(best);
    r.iterations = used;
    if starts > 1 {
        r.message = if all_infeasible {
            format!(
                "{} (each of {starts} starts ended infeasible; {used} iterations in all)",
                r.message
            )
        } else {
            format!(
                "{} (this start; {used} iterations over {starts} starts)",
                r.message
            )
        };
    }
    if r.success {
        return Ok(r);
    }
    // Without a solution, a start that a limit cut short or left untried
    // means that the search did not finish: the result says which limit,
    // not the verdict of an earlier start.
    let why = |st: SolveStatus| match st {
        SolveStatus::Cancelled => "the solve was cancelled",
        SolveStatus::TimeLimit => "the time limit was spent",
        _ => "the iteration limit was spent",
    };
    if !skipped.is_empty() {
        let status = match budget.stop(used) {
            Some(Stop::Cancelled) => SolveStatus::Cancelled,
            Some(Stop::TimeLimit) => SolveStatus::TimeLimit,
            _ => SolveStatus::MaxIterations,
        };
        r.status = status;
        r.message = format!(
            "{}; the {} not tried: {}",
            r.message,
            name_list(&skipped, "start was", "starts were"),
            why(status)
        );
    } else if let Some(&(name, status)) = cut.last() {
        if r.status != status {
            r.message = format!(
                "{}; the {name} start was cut short: {}",
                r.message,
                why(status)
            );
        }
        r.status = status;
    }
    Ok(r)
}

/// `a`, `a and b`, `a, b and c`, followed by the singular or plural noun.
fn name_list(names: &[&str], one: &str, many: &str) -> String {
    let list = match names {
        [] => String::new(),
        [a] => (*a).to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    };
    format!("{list} {}", if names.len() == 1 { one } else { many })
}

fn merit(ctx: &Ctx, e: &Evaluation, w: &Weights) -> f64 {
    let (lambda, soft) = (w.lambda, w.soft);
    let sx = ctx.sc.sx;
    let mut dyn_pen = 0.0;
    for d in &e.defects {
        for i in 0..NX {
            dyn_pen += d[i].abs() / sx[i];
        }
    }
    let mut goal_pen = 0.0;
    for i in 0..NX {
        goal_pen += e.goal_excess[i] / sx[i];
    }
    let obs_pen: f64 = e
        .clearances
        .iter()
        .map(|c| (ctx.target - c.distance).max(0.0))
        .sum::<f64>()
        / sx[0];
    let cost = if w.with_cost { e.cost } else { 0.0 };
    cost + lambda * dyn_pen + soft * lambda * (goal_pen + obs_pen)
}

fn feasible(ctx: &Ctx, e: &Evaluation) -> bool {
    let tol = ctx.set.feasibility_tolerance;
    e.max_defect <= tol
        && e.goal_violation() <= tol
        && e.clearance_violation(ctx.p.scenario.clearance) <= tol
        && e.limit_excess <= tol
}

fn eval(ctx: &Ctx, states: &[State], inputs: &[Control]) -> Evaluation {
    evaluate(
        ctx.p,
        states,
        inputs,
        ctx.set.transcription,
        ctx.margin,
        ctx.set.check_between_knots && !ctx.p.obstacles.is_empty(),
    )
}

/// Second derivatives of `f_i` over `(x, u)` by central differences of the
/// analytic Jacobians, combined with weights `w_i`: `sum_i w_i d2 f_i`.
fn weighted_hessian(
    p: &Problem,
    x: &State,
    u: &Control,
    t: f64,
    w: &[f64; NX],
) -> SMatrix<f64, 8, 8> {
    let sc = &p.scenario;
    let mut h = SMatrix::<f64, 8, 8>::zeros();
    for j in 0..8 {
        let step = if j < NX {
            1e-6 * x[j].abs().max(1.0)
        } else if j == NX {
            1e-6 * u[0].abs().max(1e3)
        } else {
            1e-6
        };
        let (mut xp, mut xm, mut up, mut um) = (*x, *x, *u, *u);
        if j < NX {
            xp[j] += step;
            xm[j] -= step;
        } else {
            up[j - NX] += step;
            um[j - NX] -= step;
        }
        let (_, ap, bp) = dynamics_and_jacobians(&sc.boat, &sc.current, &xp, &up, t);
        let (_, am, bm) = dynamics_and_jacobians(&sc.boat, &sc.current, &xm, &um, t);
        for i in 0..NX {
            if w[i] == 0.0 {
                continue;
            }
            for c in 0..8 {
                let d = if c < NX {
                    ap[(i, c)] - am[(i, c)]
                } else {
                    bp[(i, c - NX)] - bm[(i, c - NX)]
                };
                h[(c, j)] += w[i] * d / (2.0 * step);
            }
        }
    }
    (h + h.transpose()) * 0.5
}

fn clip_psd(h: SMatrix<f64, 8, 8>) -> SMatrix<f64, 8, 8> {
    let eig = SymmetricEigen::new(h);
    let mut d = eig.eigenvalues;
    for v in d.iter_mut() {
        *v = v.max(0.0);
    }
    eig.eigenvectors * SMatrix::<f64, 8, 8>::from_diagonal(&d) * eig.eigenvectors.transpose()
}

/// Build the QP linearized at `(xs, us)`.
fn build_qp(ctx: &Ctx, xs: &[State], us: &[Control], rows: &[ClearanceRow], w: &Weights) -> Qp {
    let (trust, lambda, soft, with_cost, duals) = (w.trust, w.lambda, w.soft, w.with_cost, w.duals);
    let p = ctx.p;
    let scen = &p.scenario;
    let n = p.steps();
    let dt = p.dt();
    let (sx, su) = (ctx.sc.sx, ctx.sc.su);
    let fuel = with_cost && scen.costs.fuel > 0.0;
    let lay = Layout::new(n, rows.len(), fuel);
    let mut a = Triplets::with_capacity(n * 80 + rows.len() * 8);
    let mut b = Vec::with_capacity(n * 30);
    let mut row = 0usize;
    // start
    for i in 0..NX {
        a.push(row, lay.x(0, i), 1.0);
        b.push(p.start[i] / sx[i]);
        row += 1;
    }
    // dynamics: E x[k+1] + F x[k] + G u[k] - vp + vn = r
    for k in 0..n {
        let t = k as f64 * dt;
        let (e_m, f_m, g_m, r) = match ctx.set.transcription {
            Transcription::ForwardEuler => {
                let (xn, ad, bd) =
                    euler_step_jacobians(&scen.boat, &scen.current, &xs[k], &us[k], t, dt);
                // x[k+1] = xn + Ad (x - xk) + Bd (u - uk)
                let r = xn - ad * xs[k] - bd * us[k];
                (None, -ad, -bd, r)
            }
            Transcription::BackwardEuler => {
                let (f, am, bm) =
                    dynamics_and_jacobians(&scen.boat, &scen.current, &xs[k + 1], &us[k], t + dt);
                let e = SMatrix::<f64, 6, 6>::identity() - am * dt;
                let r = f * dt - am * xs[k + 1] * dt - bm * us[k] * dt;
                (Some(e), -SMatrix::<f64, 6, 6>::identity(), -bm * dt, r)
            }
        };
        for i in 0..NX {
            match &e_m {
                None => a.push(row, lay.x(k + 1, i), 1.0),
                Some(e) => {
                    for j in 0..NX {
                        a.push(row, lay.x(k + 1, j), e[(i, j)] * sx[j] / sx[i]);
                    }
                }
            }
            match ctx.set.transcription {
                Transcription::ForwardEuler => {
                    for j in 0..NX {
                        a.push(row, lay.x(k, j), f_m[(i, j)] * sx[j] / sx[i]);
                    }
                }
                Transcription::BackwardEuler => a.push(row, lay.x(k, i), -1.0),
            }
            for m in 0..NU {
                a.push(row, lay.u(k, m), g_m[(i, m)] * su[m] / sx[i]);
            }
            a.push(row, lay.vp0 + k * NX + i, -1.0);
            a.push(row, lay.vn0 + k * NX + i, 1.0);
            b.push(r[i] / sx[i]);
            row += 1;
        }
    }
    let nzero = row;
    // input bounds
    let lim = [scen.limits.thrust / su[0], scen.limits.thrust_angle / su[1]];
    for k in 0..n {
        for m in 0..NU {
            a.push(row, lay.u(k, m), 1.0);
            b.push(lim[m]);
            row += 1;
            a.push(row, lay.u(k, m), -1.0);
            b.push(lim[m]);
            row += 1;
        }
    }
    // virtual controls and goal slacks >= 0
    for v in lay.vp0..lay.s0 {
        a.push(row, v, -1.0);
        b.push(0.0);
        row += 1;
    }
    // goal within tolerance, softly
    for i in 0..NX {
        if let Some(g) = scen.goal[i] {
            let tol = scen.goal_tolerance[i];
            a.push(row, lay.x(n, i), 1.0);
            a.push(row, lay.g0 + i, -1.0);
            b.push((g + tol) / sx[i]);
            row += 1;
            a.push(row, lay.x(n, i), -1.0);
            a.push(row, lay.g0 + NX + i, -1.0);
            b.push(-(g - tol) / sx[i]);
            row += 1;
        }
    }
    // clearances: d + grad . (pose - pose_ref) + len * slack >= target
    for (r, c) in rows.iter().enumerate() {
        let o = &p.obstacles[c.obstacle];
        let k = c.knot;
        let (pa, pb) = (
            pose_of(&xs[k]),
            if c.s > 0.0 {
                pose_of(&xs[k + 1])
            } else {
                pose_of(&xs[k])
            },
        );
        let pose = Pose {
            x: pa.x + c.s * (pb.x - pa.x),
            y: pa.y + c.s * (pb.y - pa.y),
            theta: pa.theta + c.s * (pb.theta - pa.theta),
        };
        let t = (k as f64 + c.s) * dt;
        let cl = signed_distance(&p.hull, pose, &o.collider, o.pose_at(t));
        let g = cl.gradient;
        let pref = [pose.x, pose.y, pose.theta];
        let mut rhs = cl.distance - ctx.target;
        for (knot, wgt) in [(k, 1.0 - c.s), (k + 1, c.s)] {
            if wgt == 0.0 && knot != k {
                continue;
            }
            for i in 0..3 {
                a.push(row, lay.x(knot.min(n), i), -g[i] * wgt * sx[i]);
            }
        }
        for i in 0..3 {
            rhs -= g[i] * pref[i];
        }
        a.push(row, lay.s0 + r, -sx[0]);
        b.push(rhs);
        row += 1;
        a.push(row, lay.s0 + r, -1.0);
        b.push(0.0);
        row += 1;
    }
    // fuel epigraph: |u0| <= t
    if fuel {
        for k in 0..n {
            a.push(row, lay.u(k, 0), 1.0);
            a.push(row, lay.t0 + k, -1.0);
            b.push(0.0);
            row += 1;
            a.push(row, lay.u(k, 0), -1.0);
            a.push(row, lay.t0 + k, -1.0);
            b.push(0.0);
            row += 1;
        }
    }
    let nrows = row;

    // objective
    let mut q = vec![0.0; lay.nvar];
    let mut pm = Triplets::with_capacity(lay.nvar + n * 36);
    for v in lay.vp0..lay.g0 {
        q[v] = lambda;
    }
    for i in 0..NX {
        if scen.goal[i].is_some() {
            q[lay.g0 + i] = soft * lambda;
            q[lay.g0 + NX + i] = soft * lambda;
        }
    }
    for r in 0..rows.len() {
        q[lay.s0 + r] = soft * lambda;
    }
    if fuel {
        for k in 0..n {
            q[lay.t0 + k] = scen.costs.fuel * dt * su[0];
        }
    }
    let dist_w = if with_cost {
        2.0 * scen.costs.distance * dt
    } else {
        0.0
    };
    let mut hess = Vec::new();
    let second = duals.is_some() && ctx.set.second_order && ctx.costed && with_cost;
    for k in 0..=n {
        for i in 0..NX {
            let mut d = 2.0 * trust;
            if k < n && (i == 3 || i == 4) {
                d += dist_w * sx[i] * sx[i];
            }
            let v = lay.x(k, i);
            pm.push(v, v, d);
            q[v] -= 2.0 * trust * xs[k][i] / sx[i];
        }
        if k < n {
            for m in 0..NU {
                let v = lay.u(k, m);
                pm.push(v, v, 2.0 * trust);
                q[v] -= 2.0 * trust * us[k][m] / su[m];
            }
        }
    }
    if ctx.set.second_order && ctx.costed && with_cost {
        // H_k = sum_i z_ki d2 c_ki with c = x[k+1]/s - (x[k] + dt f)/s, in scaled variables
        let scale8: [f64; 8] = [sx[0], sx[1], sx[2], sx[3], sx[4], sx[5], su[0], su[1]];
        for k in 0..n {
            let mut h = SMatrix::<f64, 8, 8>::zeros();
            if let (true, Some(z)) = (second, duals) {
                let mut w = [0.0; NX];
                for i in 0..NX {
                    w[i] = -z[NX + k * NX + i] * dt / sx[i];
                }
                let raw = weighted_hessian(p, &xs[k], &us[k], k as f64 * dt, &w);
                let mut scaled = raw;
                for r in 0..8 {
                    for c in 0..8 {
                        scaled[(r, c)] *= scale8[r] * scale8[c];
                    }
                }
                h = clip_psd(scaled);
            }
            let idx = |j: usize| {
                if j < NX {
                    lay.x(k, j)
                } else {
                    lay.u(k, j - NX)
                }
            };
            let mut zbar = [0.0; 8];
            for j in 0..8 {
                zbar[j] = if j < NX {
                    xs[k][j] / sx[j]
                } else {
                    us[k][j - NX] / su[j - NX]
                };
            }
            for c in 0..8 {
                for r in 0..=c {
                    pm.push(idx(r), idx(c), h[(r, c)]);
                }
                let hz: f64 = (0..8).map(|j| h[(c, j)] * zbar[j]).sum();
                q[idx(c)] -= hz;
            }
            hess.push(h);
        }
    }
    Qp {
        p: pm,
        q,
        a,
        b,
        nzero,
        nrows,
        layout: lay,
        hess,
    }
}

/// Solve the QP, reusing the previous Clarabel solver when the structure is unchanged.
fn solve_qp(
    qp: &Qp,
    cache: &mut Option<QpCache>,
    time_left: f64,
) -> Result<(SolverStatus, Vec<f64>, Vec<f64>, f64), String> {
    let nvar = qp.layout.nvar;
    let m = qp.nrows;
    let reuse = cache
        .as_ref()
        .is_some_and(|c| c.p_pat.matches(nvar, nvar, &qp.p) && c.a_pat.matches(m, nvar, &qp.a));
    let t0 = Instant::now();
    // Far from the origin the scaled positions reach 1e5 and the solution
    // needs every digit (shifted by 1e6 m, the defects stall at 1e-4 m
    // without refinement).
    let refine = qp.b.iter().fold(0.0f64, |m, v| m.max(v.abs())) > 1e4;
    if reuse {
        let c = cache.as_mut().ok_or("cache vanished")?;
        let pv = c.p_pat.values(&qp.p);
        let av = c.a_pat.values(&qp.a);
        c.solver
            .update_data(&pv, &qp.q, &av, &qp.b)
            .map_err(|e| format!("clarabel update: {e:?}"))?;
        let mut s = c.solver.settings().clone();
        s.time_limit = time_left.max(1e-3);
        s.iterative_refinement_enable = refine;
        c.solver
            .update_settings(s)
            .map_err(|e| format!("clarabel settings: {e:?}"))?;
    } else {
        let p_pat = Pattern::new(nvar, nvar, &qp.p);
        let a_pat = Pattern::new(m, nvar, &qp.a);
        let pm: CscMatrix<f64> = p_pat.matrix(&qp.p);
        let am: CscMatrix<f64> = a_pat.matrix(&qp.a);
        let cones = vec![
            SupportedConeT::ZeroConeT(qp.nzero),
            SupportedConeT::NonnegativeConeT(m - qp.nzero),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .time_limit(time_left.max(1e-3))
            .max_iter(200)
            // Iterative refinement of every KKT solve (one extra triangular
            // solve and one KKT product per solve) cost a third of the solve
            // time; the interior-point iterations correct an inexact Newton
            // step themselves, so it stays off unless a solve fails (below)
            // or the data are large (above).
            .iterative_refinement_enable(refine)
            .build()
            .map_err(|e| format!("clarabel settings: {e:?}"))?;
        let solver = DefaultSolver::new(&pm, &qp.q, &am, &qp.b, &cones, settings)
            .map_err(|e| format!("clarabel setup: {e:?}"))?;
        *cache = Some(QpCache {
            p_pat,
            a_pat,
            solver,
        });
    }
    let c = cache.as_mut().ok_or("cache vanished")?;
    c.solver.solve();
    // without refinement a badly conditioned KKT system (coordinates far
    // from the origin, say) can stall the interior-point method short of
    // full accuracy: solve once more with it
    if !c.solver.settings().iterative_refinement_enable
        && !matches!(
            c.solver.solution.status,
            SolverStatus::Solved | SolverStatus::MaxTime | SolverStatus::CallbackTerminated
        )
    {
        let mut s = c.solver.settings().clone();
        s.iterative_refinement_enable = true;
        s.time_limit = (time_left - t0.elapsed().as_secs_f64()).max(1e-3);
        c.solver
            .update_settings(s)
            .map_err(|e| format!("clarabel settings: {e:?}"))?;
        c.solver.solve();
    }
    let sol = &c.solver.solution;
    Ok((
        sol.status,
        sol.x.clone(),
        sol.z.clone(),
        t0.elapsed().as_secs_f64(),
    ))
}

/// Choose the clearance rows: every knot (and swept segment) sample within the margin.
fn clearance_rows(e: &Evaluation) -> Vec<ClearanceRow> {
    e.clearances
        .iter()
        .map(|c| ClearanceRow {
            obstacle: c.obstacle,
            knot: c.knot,
            s: c.s,
        })
        .collect()
}

fn to_arrays(xs: &[State], us: &[Control]) -> (Vec<[f64; 6]>, Vec<[f64; 2]>) {
    (
        xs.iter()
            .map(|x| [x[0], x[1], x[2], x[3], x[4], x[5]])
            .collect(),
        us.iter().map(|u| [u[0], u[1]]).collect(),
    )
}

const NAMES: [&str; 6] = ["x", "y", "theta", "vx", "vy", "omega"];
const UNITS: [&str; 6] = ["m", "m", "rad", "m/s", "m/s", "rad/s"];

/// Which constraints the trajectory violates, grouped for a person.
fn diagnose(ctx: &Ctx, e: &Evaluation) -> Vec<Violation> {
    let p = ctx.p;
    let sc = &p.scenario;
    let tol = ctx.set.feasibility_tolerance;
    let n = p.steps();
    let mut out = Vec::new();
    for i in 0..NX {
        if e.goal_excess[i] > tol {
            out.push(Violation {
                kind: ViolationKind::Goal,
                index: i,
                knots: [n, n],
                size: e.goal_excess[i],
                message: format!(
                    "goal {} = {} missed by {:.4} {} beyond its tolerance {}",
                    NAMES[i],
                    sc.goal[i].unwrap_or(f64::NAN),
                    e.goal_excess[i],
                    UNITS[i],
                    sc.goal_tolerance[i]
                ),
            });
        }
    }
    for (j, _) in p.obstacles.iter().enumerate() {
        let bad: Vec<_> = e
            .clearances
            .iter()
            .filter(|c| c.obstacle == j && c.distance < sc.clearance - tol)
            .collect();
        if let (Some(first), Some(last)) = (
            bad.iter().map(|c| c.knot).min(),
            bad.iter().map(|c| c.knot).max(),
        ) {
            let worst = bad
                .iter()
                .map(|c| sc.clearance - c.distance)
                .fold(0.0, f64::max);
            out.push(Violation {
                kind: ViolationKind::Obstacle,
                index: j,
                knots: [first, last],
                size: worst,
                message: format!(
                    "obstacles[{j}] is {worst:.4} m inside the required clearance at knots {first}..{last}"
                ),
            });
        }
    }
    for i in 0..NX {
        let bad: Vec<usize> = (0..e.defects.len())
            .filter(|&k| e.defects[k][i].abs() > tol)
            .collect();
        if let (Some(&first), Some(&last)) = (bad.first(), bad.last()) {
            let worst = bad
                .iter()
                .map(|&k| e.defects[k][i].abs())
                .fold(0.0, f64::max);
            out.push(Violation {
                kind: ViolationKind::Dynamics,
                index: i,
                knots: [first, last + 1],
                size: worst,
                message: format!(
                    "the dynamics of {} cannot be met at knots {first}..{} (defect up to {worst:.3e} {})",
                    NAMES[i],
                    last + 1,
                    UNITS[i]
                ),
            });
        }
    }
    if e.limit_excess > tol {
        out.push(Violation {
            kind: ViolationKind::Limit,
            index: 0,
            knots: [e.limit_knot, e.limit_knot],
            size: e.limit_excess,
            message: format!(
                "an input bound is exceeded by {:.3e} at knot {}",
                e.limit_excess, e.limit_knot
            ),
        });
    }
    out
}

/// Where the solve stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Penalized trust region with fixed weights, every step taken (PTR):
    /// drives the violations to zero fast.
    Feasibility,
    /// From a feasible point, steps accepted by the merit ratio with the
    /// Lagrangian's curvature: lowers the cost while staying feasible.
    Optimality,
    /// The feasibility phase stalled: find the minimum-violation point with
    /// the goal and clearances cheaper to violate than the dynamics.
    Diagnosis,
}

/// The reference trajectory and what is known about it.
struct Iterate {
    xs: Vec<State>,
    us: Vec<Control>,
    eval: Evaluation,
}

/// Outcome of one subproblem.
struct Step {
    cand: Iterate,
    predicted: f64,
    actual: f64,
    ratio: f64,
    duals: Vec<f64>,
    qstatus: SolverStatus,
    qtime: f64,
}

/// Largest violation of any constraint.
fn violation(ctx: &Ctx, e: &Evaluation) -> f64 {
    e.max_defect
        .max(e.goal_violation())
        .max(e.clearance_violation(ctx.p.scenario.clearance))
        .max(e.limit_excess)
}

/// Largest dual of the dynamics rows.
fn max_dynamics_dual(z: &[f64], n: usize) -> f64 {
    z[NX..NX + NX * n].iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// The candidate a QP solution describes, with its model value.
fn candidate(ctx: &Ctx, cur: &Iterate, qp: &Qp, zsol: &[f64], w: &Weights) -> (Iterate, f64) {
    let (lambda, soft, with_cost) = (w.lambda, w.soft, w.with_cost);
    let p = ctx.p;
    let sc = &p.scenario;
    let n = p.steps();
    let lay = qp.layout;
    let mut xn = cur.xs.clone();
    let mut un = cur.us.clone();
    for k in 0..=n {
        for i in 0..NX {
            xn[k][i] = zsol[lay.x(k, i)] * ctx.sc.sx[i];
        }
    }
    for k in 0..n {
        for m in 0..NU {
            un[k][m] = zsol[lay.u(k, m)] * ctx.sc.su[m];
        }
        // the bounds are hard: drop the interior-point solver's last digits of excess
        un[k][0] = un[k][0].clamp(-sc.limits.thrust, sc.limits.thrust);
        un[k][1] = un[k][1].clamp(-sc.limits.thrust_angle, sc.limits.thrust_angle);
    }
    xn[0] = p.start;
    let e_new = eval(ctx, &xn, &un);
    // model value: the exact convex cost, the penalties and the curvature
    let pen: f64 = zsol[lay.vp0..lay.g0]
        .iter()
        .map(|v| v.max(0.0))
        .sum::<f64>()
        * lambda;
    let slack: f64 = (0..2 * NX)
        .filter(|&i| sc.goal[i % NX].is_some())
        .map(|i| zsol[lay.g0 + i].max(0.0))
        .sum::<f64>()
        + zsol[lay.s0..lay.t0].iter().map(|v| v.max(0.0)).sum::<f64>();
    let mut curv = 0.0;
    for (k, h) in qp.hess.iter().enumerate() {
        let mut d = nalgebra::SVector::<f64, 8>::zeros();
        for j in 0..NX {
            d[j] = (xn[k][j] - cur.xs[k][j]) / ctx.sc.sx[j];
        }
        for m in 0..NU {
            d[NX + m] = (un[k][m] - cur.us[k][m]) / ctx.sc.su[m];
        }
        curv += 0.5 * (d.transpose() * h * d)[(0, 0)];
    }
    let cost = if with_cost { e_new.cost } else { 0.0 };
    let model = cost + pen + soft * lambda * slack + curv;
    (
        Iterate {
            xs: xn,
            us: un,
            eval: e_new,
        },
        model,
    )
}

fn step(
    ctx: &Ctx,
    cur: &Iterate,
    rows: &[ClearanceRow],
    w: &Weights,
    cache: &mut Option<QpCache>,
    time_left: f64,
) -> Result<Result<Step, (SolverStatus, f64)>, String> {
    let n = ctx.p.steps();
    let mut qp = build_qp(ctx, &cur.xs, &cur.us, rows, w);
    let (qstatus, zsol, zdual, mut qtime) = solve_qp(&qp, cache, time_left)?;
    if !matches!(qstatus, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return Ok(Err((qstatus, qtime)));
    }
    let (mut cand, model) = candidate(ctx, cur, &qp, &zsol, w);
    let m_ref = merit(ctx, &cur.eval, w);
    let mut m_new = merit(ctx, &cand.eval, w);
    let predicted = m_ref - model;
    // Second-order correction (Nocedal & Wright, Sec. 18.3): the merit sees
    // the defects' curvature that the linear model misses (the Maratos
    // effect), so steps along the dynamics are cut short. Re-solve with the
    // candidate's nonlinear defects moved into the right-hand side; only `b`
    // changes, so Clarabel keeps its structure.
    if w.with_cost && predicted > 0.0 && (m_ref - m_new) < 0.75 * predicted {
        let sx = ctx.sc.sx;
        for k in 0..n {
            let d = cand.eval.defects[k];
            for i in 0..NX {
                qp.b[NX + k * NX + i] -= d[i] / sx[i];
            }
        }
        let (s2, z2, _, t2) = solve_qp(&qp, cache, (time_left - qtime).max(1e-3))?;
        qtime += t2;
        if matches!(s2, SolverStatus::Solved | SolverStatus::AlmostSolved) {
            let (c2, _) = candidate(ctx, cur, &qp, &z2, w);
            let m2 = merit(ctx, &c2.eval, w);
            if m2 < m_new {
                cand = c2;
                m_new = m2;
            }
        }
    }
    let actual = m_ref - m_new;
    let ratio = if predicted > 0.0 {
        actual / predicted
    } else {
        f64::NAN
    };
    Ok(Ok(Step {
        cand,
        predicted,
        actual,
        ratio,
        duals: zdual,
        qstatus,
        qtime,
    }))
}

/// Whether the last `k` violations fell by less than the fraction `tol`.
fn stagnant(v: &[f64], k: usize, tol: f64) -> bool {
    v.len() >= k && {
        let w = &v[v.len() - k..];
        let hi = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = w.iter().copied().fold(f64::INFINITY, f64::min);
        hi - lo <= tol * hi
    }
}

/// Whether the last `k` costs agree to the relative tolerance.
fn settled(costs: &[f64], k: usize, tol: f64) -> bool {
    costs.len() >= k && {
        let c = &costs[costs.len() - k..];
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        hi - lo <= tol * (1.0 + lo.abs())
    }
}

/// Largest violation from which [`restore`] is tried.
const RESTORE_FROM: f64 = 1e-2;
/// Most iterations of one feasibility restoration.
const RESTORE_STEPS: usize = 8;

/// Feasibility restoration: from a nearly feasible costed iterate (the
/// optimality phase's steps leave defects of 1e-6 .. 1e-3 along the
/// constraints' curvature), a few cost-free PTR steps with a firm trust
/// weight land on a feasible point next to it. Returns it, if found.
fn restore(
    ctx: &Ctx,
    cur: &Iterate,
    cache: &mut Option<QpCache>,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Iterate> {
    let set = ctx.set;
    let w = Weights {
        trust: set.trust_weight * 10.0,
        lambda: set.penalty,
        soft: SOFT_SOLVE,
        with_cost: false,
        duals: None,
    };
    let mut it = Iterate {
        xs: cur.xs.clone(),
        us: cur.us.clone(),
        eval: cur.eval.clone(),
    };
    for _ in 0..RESTORE_STEPS {
        if budget.stop(*used).is_some() {
            return None;
        }
        *used += 1;
        let rows = clearance_rows(&it.eval);
        let st = match step(ctx, &it, &rows, &w, cache, budget.time_left()) {
            Ok(Ok(st)) => st,
            _ => return None,
        };
        history.push(IterationRecord {
            iteration: history.len() + 1,
            cost: st.cand.eval.cost,
            defect: st.cand.eval.max_defect,
            violation: violation(ctx, &st.cand.eval),
            trust_weight: w.trust,
            penalty: w.lambda,
            ratio: st.ratio,
            accepted: true,
            subproblem_status: format!("{:?} (restoration)", st.qstatus),
            subproblem_time: st.qtime,
        });
        it = st.cand;
        if feasible(ctx, &it.eval) {
            return Some(it);
        }
    }
    None
}

#[allow(clippy::too_many_lines)]
fn run(
    p: &Problem,
    set: &SolverSettings,
    init: Guess,
    started: Instant,
    budget: Budget,
    mut history: Vec<IterationRecord>,
    prior: usize,
) -> SolveResult {
    let sc = &p.scenario;
    let n = p.steps();
    let costed = sc.costs.any();
    let ctx = Ctx::new(p, set);
    let mut xs = init.states;
    xs[0] = p.start;
    let e0 = eval(&ctx, &xs, &init.inputs);
    let mut cur = Iterate {
        xs,
        us: init.inputs,
        eval: e0,
    };
    let mut phase = Phase::Feasibility;
    let mut phase_iters = 0;
    let mut trust = set.trust_weight;
    let mut lambda = set.penalty;
    let mut cache: Option<QpCache> = None;
    let mut duals: Option<Vec<f64>> = None;
    let mut status: SolveStatus;
    let mut message: String;
    // subproblems solved by this run, restoration steps included
    let mut used = 0;
    let mut failures = 0;
    let mut costs_seen: Vec<f64> = Vec::new();
    let mut best_violation = f64::INFINITY;
    let mut since_best = 0;
    let mut viol_seen: Vec<f64> = Vec::new();
    let mut best_feasible: Option<Iterate> = None;
    let mut rows = clearance_rows(&cur.eval);
    loop {
        // a nearly feasible costed iterate keeps a few iterations in hand
        // for the feasibility restoration after the loop
        let reserve = if phase == Phase::Optimality
            && budget.iterations > 4 * RESTORE_STEPS
            && !feasible(&ctx, &cur.eval)
            && violation(&ctx, &cur.eval) <= RESTORE_FROM
        {
            RESTORE_STEPS
        } else {
            0
        };
        match budget.stop(used + reserve) {
            Some(Stop::Cancelled) => {
                status = SolveStatus::Cancelled;
                message = format!("cancelled after {} iterations", prior + used);
                break;
            }
            Some(Stop::TimeLimit) => {
                status = SolveStatus::TimeLimit;
                message = format!(
                    "time limit of {} s reached after {} iterations",
                    budget.time_limit,
                    prior + used
                );
                break;
            }
            Some(Stop::Iterations) => {
                status = SolveStatus::MaxIterations;
                message = if prior + budget.iterations < set.max_iterations {
                    format!(
                        "this start's share ({}) of the iteration limit of {} spent",
                        prior + budget.iterations,
                        set.max_iterations
                    )
                } else {
                    format!("iteration limit of {} reached", set.max_iterations)
                };
                if reserve > 0 {
                    message = format!(
                        "{message} (the last {RESTORE_STEPS} kept for a feasibility restoration)"
                    );
                }
                break;
            }
            None => {}
        }
        used += 1;
        let it = history.len() + 1;
        phase_iters += 1;
        let soft = if phase == Phase::Diagnosis {
            SOFT_DIAGNOSE
        } else {
            SOFT_SOLVE
        };
        let with_cost = phase == Phase::Optimality;
        let w = Weights {
            trust,
            lambda,
            soft,
            with_cost,
            duals: if with_cost { duals.as_deref() } else { None },
        };
        let outcome = match step(&ctx, &cur, &rows, &w, &mut cache, budget.time_left()) {
            Ok(o) => o,
            Err(msg) => {
                status = SolveStatus::NumericalError;
                message = msg;
                break;
            }
        };
        let st = match outcome {
            Ok(st) => st,
            Err((qstatus, qtime)) => {
                failures += 1;
                history.push(IterationRecord {
                    iteration: it,
                    cost: cur.eval.cost,
                    defect: cur.eval.max_defect,
                    violation: violation(&ctx, &cur.eval),
                    trust_weight: trust,
                    penalty: lambda,
                    ratio: f64::NAN,
                    accepted: false,
                    subproblem_status: format!("{qstatus:?}"),
                    subproblem_time: qtime,
                });
                if matches!(qstatus, SolverStatus::MaxTime) {
                    status = SolveStatus::TimeLimit;
                    message = format!(
                        "time limit of {} s reached inside a subproblem",
                        budget.time_limit
                    );
                    break;
                }
                if failures >= 5 {
                    status = SolveStatus::NumericalError;
                    message = format!(
                        "the convex subproblem failed {failures} times in a row ({qstatus:?})"
                    );
                    break;
                }
                trust = (trust * 10.0).min(TRUST_MAX);
                cache = None;
                continue;
            }
        };
        failures = 0;
        let tiny = 1e-9 * (1.0 + merit(&ctx, &cur.eval, &w).abs());
        let accepted = match phase {
            Phase::Feasibility | Phase::Diagnosis => true,
            Phase::Optimality => st.actual > -tiny && (st.ratio > 1e-4 || st.predicted <= tiny),
        };
        let viol_new = violation(&ctx, &st.cand.eval);
        history.push(IterationRecord {
            iteration: it,
            cost: st.cand.eval.cost,
            defect: st.cand.eval.max_defect,
            violation: viol_new,
            trust_weight: trust,
            penalty: lambda,
            ratio: st.ratio,
            accepted,
            subproblem_status: format!("{:?}", st.qstatus),
            subproblem_time: st.qtime,
        });
        if set.verbose {
            eprintln!(
                "iter {it:3} {:11} cost {:12.6e}  defect {:9.2e}  violation {:9.2e}  trust {:9.2e}  penalty {:9.2e}  ratio {:8.3}  {}  qp {:.1} ms",
                format!("{phase:?}").to_lowercase(),
                st.cand.eval.cost,
                st.cand.eval.max_defect,
                viol_new,
                trust,
                lambda,
                st.ratio,
                if accepted { "accept" } else { "reject" },
                st.qtime * 1e3
            );
        }
        let predicted = st.predicted;
        let ratio = st.ratio;
        let m_ref = merit(&ctx, &cur.eval, &w);
        let zmax = max_dynamics_dual(&st.duals, n);
        if accepted {
            cur = st.cand;
            duals = Some(st.duals);
            rows = clearance_rows(&cur.eval);
            costs_seen.push(cur.eval.cost);
        }
        let feas = feasible(&ctx, &cur.eval);
        if feas
            && best_feasible
                .as_ref()
                .is_none_or(|b| cur.eval.cost < b.eval.cost)
        {
            best_feasible = Some(Iterate {
                xs: cur.xs.clone(),
                us: cur.us.clone(),
                eval: cur.eval.clone(),
            });
        }
        let viol = violation(&ctx, &cur.eval);
        viol_seen.push(viol);
        if viol < 0.99 * best_violation {
            best_violation = viol;
            since_best = 0;
        } else {
            since_best += 1;
        }
        match phase {
            Phase::Feasibility | Phase::Diagnosis => {
                // PTR takes every step; a step that raised the merit damps the
                // next one (the fixed-weight loop can otherwise oscillate), and
                // good steps return the weight to its base value
                if ratio.is_nan() || ratio < 0.0 {
                    trust = (trust * 2.0).min(set.trust_weight * 1e3);
                } else if ratio > 0.5 {
                    trust = (trust / 2.0).max(set.trust_weight);
                }
                if feas {
                    if !costed {
                        status = SolveStatus::Converged;
                        message = format!("converged in {} iterations", prior + used);
                        break;
                    }
                    // the first costed subproblem gives the multipliers that the
                    // penalty is then tied to
                    lambda = set.penalty;
                    trust = set.trust_weight;
                    duals = None;
                    phase = Phase::Optimality;
                    phase_iters = 0;
                    costs_seen.clear();
                    continue;
                }
                let stalled = since_best >= 10 || phase_iters >= 80;
                if phase == Phase::Feasibility && stalled {
                    phase = Phase::Diagnosis;
                    phase_iters = 0;
                    since_best = 0;
                    best_violation = f64::INFINITY;
                } else if phase == Phase::Diagnosis
                    && phase_iters >= 8
                    && (stagnant(&viol_seen, 5, 1e-2) || since_best >= 10 || phase_iters >= 60)
                {
                    status = SolveStatus::Infeasible;
                    // SCP certifies only locally: no step from here lowers
                    // the violation; `auto` tries other starts before it says so
                    message = format!(
                        "infeasible after {} iterations (a local minimum of the \
                         constraint violation)",
                        prior + used
                    );
                    break;
                }
            }
            Phase::Optimality => {
                if !accepted || ratio < 0.1 {
                    trust = (trust * 4.0).min(TRUST_MAX);
                } else if ratio > 0.5 {
                    trust = (trust / 2.0).max(TRUST_MIN);
                }
                // exact penalty: a few times the largest multiplier suffices; a
                // penalty far above it pins the trust region (the merit then
                // sees the constraints' curvature but the model does not)
                if phase_iters == 1 {
                    lambda = (3.0 * zmax).clamp(set.penalty * 1e-4, set.penalty);
                } else if 2.0 * zmax > lambda {
                    lambda = (3.0 * zmax).min(set.penalty);
                }
                let stationary = predicted.abs() <= 1e-9 * (1.0 + m_ref.abs());
                let done =
                    (accepted && settled(&costs_seen, 3, set.optimality_tolerance)) || stationary;
                if done && feas {
                    status = SolveStatus::Converged;
                    message = format!("converged in {} iterations", prior + used);
                    break;
                }
                if done && viol <= RESTORE_FROM {
                    // stationary but a hair infeasible: restore next to it
                    if let Some(r) =
                        restore(&ctx, &cur, &mut cache, &budget, &mut used, &mut history)
                    {
                        cur = r;
                        status = SolveStatus::Converged;
                        message = format!(
                            "converged in {} iterations (with feasibility restoration)",
                            prior + used
                        );
                        break;
                    }
                }
                if trust >= TRUST_MAX {
                    status = if best_feasible.is_some() {
                        SolveStatus::Converged
                    } else {
                        SolveStatus::NumericalError
                    };
                    message = format!(
                        "no further progress after {} iterations (trust region collapsed)",
                        prior + used
                    );
                    break;
                }
            }
        }
    }
    // stopped on a nearly feasible costed iterate cheaper than any feasible
    // one seen (by the iteration limit, which kept RESTORE_STEPS in hand, a
    // collapsed trust region or failed subproblems; not after the time limit
    // or a cancel): try to restore next to it
    let cheaper = best_feasible
        .as_ref()
        .is_none_or(|b| cur.eval.cost < b.eval.cost);
    if phase == Phase::Optimality
        && !feasible(&ctx, &cur.eval)
        && violation(&ctx, &cur.eval) <= RESTORE_FROM
        && cheaper
    {
        if let Some(r) = restore(&ctx, &cur, &mut cache, &budget, &mut used, &mut history) {
            cur = r;
        }
    }
    // on a costed problem, the cheapest feasible iterate seen is the answer
    if let Some(b) = best_feasible {
        if !feasible(&ctx, &cur.eval) || b.eval.cost < cur.eval.cost {
            cur = b;
        }
    }
    let success = feasible(&ctx, &cur.eval);
    if status == SolveStatus::Converged && !success {
        status = SolveStatus::NumericalError;
        message = "the solver stopped on a trajectory that does not verify".into();
    }
    let diagnosis = if success {
        Vec::new()
    } else {
        diagnose(&ctx, &cur.eval)
    };
    if !success && !diagnosis.is_empty() {
        let worst: Vec<&str> = diagnosis
            .iter()
            .map(|v| v.message.as_str())
            .take(3)
            .collect();
        message = format!("{message}: {}", worst.join("; "));
    } else if success && status != SolveStatus::Converged {
        message = format!("{message}; the returned trajectory is feasible but not proven optimal");
    }
    let (states, inputs) = to_arrays(&cur.xs, &cur.us);
    SolveResult {
        name: sc.name.clone(),
        status,
        success,
        message,
        dt: p.dt(),
        times: (0..=n).map(|k| k as f64 * p.dt()).collect(),
        states,
        inputs,
        iterations: used,
        solve_time: started.elapsed().as_secs_f64(),
        cost: cur.eval.cost,
        max_defect: cur.eval.max_defect,
        min_clearance: cur.eval.min_clearance,
        min_swept_clearance: cur.eval.min_swept_clearance,
        diagnosis,
        history,
    }
}
