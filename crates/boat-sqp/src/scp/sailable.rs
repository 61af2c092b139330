//! The closest plan the boat can sail, after an infeasible verdict
//! (SCENARIO.md): dynamics exact, limits held, every obstacle cleared where
//! that is possible, and the least weighted shortfall of the goal.
//!
//! Each start's run already turns its minimum-violation point (whose l1
//! penalty trades defects against the goal) into a plan that can be sailed:
//! the problem with every missed goal component's tolerance widened by the
//! amount missed (plus a margin) is restored to feasibility ([`sailable`]),
//! or, when that point is too far from the dynamics, its inputs sailed from
//! the start are the plan. On the verdict itself, [`settle`] then runs the
//! closest phase (`closest`: the goal cheap, weighted by the settings, the
//! clearances dear) from that plan and, when it does not keep clear, from a
//! start that does (the route through the free water toward the goal, cut
//! to what the horizon can make); each result is restored the same way and
//! the plan that keeps clearest, then gives up the least weighted goal, is
//! the result. With a fixed horizon that the route says is too short,
//! `horizon` looks for the duration that would do.
//!
//! Owns: [`sailable`], [`settle`], the relaxed problem they restore
//! ([`relaxed_problem`]), the clear start and the choice among plans.

use std::time::Instant;

use boat_dynamics::{discrete::euler_step, Control, State, NX};

use super::closest::{closest, weighted_miss, Closest};
use super::context::Ctx;
use super::diagnose::diagnose;
use super::horizon::{shortest_horizon, Finding};
use super::qp::QpSolver;
use super::restore::{restore_in, Steps};
use super::step::Iterate;
use crate::budget::Budget;
use crate::guess;
use crate::result::{widened, IterationRecord, SolveResult, SolveStatus};
use crate::scenario::{check_state_component, Problem, Scenario};
use crate::settings::Transcription;
use crate::verify::Evaluation;

/// Most iterations the sailable plan may take.
pub(super) const SAIL_STEPS: usize = 20;

/// The run's problem with each goal component that `e` misses beyond the
/// feasibility tolerance allowed that much more (plus the margin of
/// [`SolveResult::relaxed_scenario`](crate::SolveResult::relaxed_scenario)).
pub(super) fn relaxed_problem(ctx: &Ctx, e: &Evaluation) -> Problem {
    let mut p = ctx.p.clone();
    let tol = ctx.set.feasibility_tolerance;
    for i in 0..NX {
        let miss = e.goal_excess[i];
        if miss > tol && miss.is_finite() {
            let tol = &mut p.scenario.goal_tolerance[i];
            *tol = widened(*tol, miss);
        }
    }
    p
}

/// A plan next to `cur` that the boat can sail (feasible for the relaxed
/// problem), evaluated against the run's own problem; `None` when the
/// restoration does not get there within [`SAIL_STEPS`] or the budget.
pub(super) fn sailable(
    ctx: &Ctx,
    cur: &Iterate,
    solver: &mut QpSolver,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Iterate> {
    let relaxed = relaxed_problem(ctx, &cur.eval);
    let rctx = Ctx::new(&relaxed, ctx.set);
    let start = Iterate::new(&rctx, cur.xs.clone(), cur.us.clone(), cur.dt);
    let steps = Steps {
        most: SAIL_STEPS,
        label: "sailable plan",
        pins: [None; NX],
    };
    let plan = if rctx.feasible(&start.eval) {
        Some(start)
    } else {
        restore_in(&rctx, &start, steps, solver, budget, used, history)
    };
    match plan {
        Some(plan) => Some(Iterate::new(ctx, plan.xs, plan.us, plan.dt)),
        None => rollout(ctx, cur),
    }
}

/// The fallback when the minimum-violation point is too far from the
/// dynamics to be restored: its inputs sailed from the start (forward
/// Euler, the transcription itself, so the defects vanish), if that keeps
/// clear of the obstacles. It gives up more of the goal than a restored
/// plan would, and says by how much.
fn rollout(ctx: &Ctx, cur: &Iterate) -> Option<Iterate> {
    let sailed = sailed(ctx, cur)?;
    let relaxed = relaxed_problem(ctx, &sailed.eval);
    let rctx = Ctx::new(&relaxed, ctx.set);
    rctx.feasible(&rctx.eval(&sailed.xs, &sailed.us, sailed.dt))
        .then_some(sailed)
}

/// The inputs of `cur` sailed from the start (forward Euler only): the
/// dynamics hold exactly, wherever that takes the boat, unless the motion
/// leaves the ranges of a start state (forward Euler at long steps can
/// blow up: 8780 rad/s at dt 2 s), which is no plan at all.
fn sailed(ctx: &Ctx, cur: &Iterate) -> Option<Iterate> {
    if ctx.set.transcription != Transcription::ForwardEuler {
        return None;
    }
    let sc = &ctx.p.scenario;
    let mut xs = Vec::with_capacity(cur.xs.len());
    xs.push(ctx.p.start);
    for (k, u) in cur.us.iter().enumerate() {
        let x = euler_step(&sc.boat, &sc.current, &xs[k], u, k as f64 * cur.dt, cur.dt);
        xs.push(x);
    }
    let plan = Iterate::new(ctx, xs, cur.us.clone(), cur.dt);
    (plan.finite() && within_state_ranges(&plan)).then_some(plan)
}

/// The start's inputs (none given: no thrust) held over the horizon and
/// sailed from the start: within every limit and rate by construction.
fn held(ctx: &Ctx, like: &Iterate) -> Option<Iterate> {
    let u = Control::from(ctx.p.scenario.start_inputs.unwrap_or([0.0, 0.0]));
    let still = Iterate::new(ctx, like.xs.clone(), vec![u; like.us.len()], like.dt);
    sailed(ctx, &still)
}

/// After an infeasible verdict `r` of `scenario`: the closest plan the
/// boat can sail becomes the result's trajectory, with the diagnosis of
/// what it gives up (and, with a fixed horizon too short, the one that
/// would do), within `budget` (`r.iterations` of it spent).
pub(super) fn settle(scenario: &Scenario, r: &mut SolveResult, started: Instant, budget: &Budget) {
    let Ok(mut problem) = scenario.resolve() else {
        return;
    };
    if problem.free_time().is_some() {
        problem.scenario.horizon.dt = r.dt;
    }
    let ctx = Ctx::new(&problem, &scenario.solver);
    let states = r.states.iter().map(|x| State::from(*x)).collect();
    let inputs = r.inputs.iter().map(|u| Control::from(*u)).collect();
    let cur = Iterate::new(&ctx, states, inputs, r.dt);
    let mut used = r.iterations;
    let mut qp = QpSolver::default();
    let mut run = Closest {
        solver: &mut qp,
        budget,
        used: &mut used,
        history: &mut r.history,
    };
    let plan = closest_plan(&ctx, &cur, &mut run).unwrap_or(cur);
    let found = shortest_horizon(scenario, &ctx, started, budget, &mut used, &mut r.history);
    let more = used - r.iterations;
    let horizon = match found {
        Some(Finding::Solved(fixed)) => return adopt(r, *fixed, used, more),
        Some(Finding::Longer(v)) => Some(v),
        None => None,
    };
    r.iterations = used;
    report(&ctx, &plan, horizon, r);
    r.message = format!("{} ({more} iterations after the verdict)", r.message);
}

/// The verdict `r` overturned: the horizon search found the scenario's own
/// duration feasible, and `fixed`, solved from its plan, is the result
/// (after `used` iterations in all, `more` of them after the verdict).
fn adopt(r: &mut SolveResult, fixed: SolveResult, used: usize, more: usize) {
    let verdict = std::mem::take(&mut r.message);
    let mut history = std::mem::take(&mut r.history);
    history.extend(fixed.history.iter().cloned());
    *r = SolveResult {
        message: format!(
            "{} from the plan of the horizon search, which found the scenario's own duration \
             feasible after the verdict \"{verdict}\" ({used} iterations in all, {more} after \
             the verdict)",
            fixed.message
        ),
        iterations: used,
        history,
        ..fixed
    };
}

/// The closest plan: from the verdict's plan `cur` and, if that does not
/// keep clear, from a clear start; the plan keeping clearest, then giving
/// up the least (`None`: no plan that the boat can sail was found).
fn closest_plan(ctx: &Ctx, cur: &Iterate, run: &mut Closest) -> Option<Iterate> {
    let mut plans: Vec<Iterate> = Vec::new();
    plans.extend(sailable_now(ctx, cur));
    plans.extend(sail_from(ctx, &closest(ctx, cur, run), run));
    if !plans.iter().any(|p| clear(ctx, &p.eval)) && !ctx.p.obstacles.is_empty() {
        if let Some(start) = clear_start(ctx, run.budget) {
            plans.extend(sail_from(ctx, &closest(ctx, &start, run), run));
        }
    }
    if !plans.iter().any(|p| clear(ctx, &p.eval)) && !ctx.p.obstacles.is_empty() {
        // tight rate limits can keep every plan toward the goal from
        // turning away in time (0.02 rad/s: 0.15 m inside), where holding
        // the start's inputs keeps clear
        if let Some(h) = held(ctx, cur).filter(|h| clear(ctx, &h.eval)) {
            plans.extend(sail_from(ctx, &closest(ctx, &h, run), run));
            plans.push(h);
        }
    }
    if plans.is_empty() {
        plans.extend(sailed(ctx, cur));
    }
    // a plan sailed by forward Euler can leave the finite numbers (a 15 m/s
    // current at dt 0.5 s: NaN states were returned as the closest plan),
    // or blow up within them (8780 rad/s at dt 2 s)
    plans.retain(|p| p.finite() && within_state_ranges(p));
    plans.into_iter().min_by(|a, b| {
        let (ra, rb) = (rank(ctx, a), rank(ctx, b));
        ra.0.total_cmp(&rb.0).then(ra.1.total_cmp(&rb.1))
    })
}

/// Whether every state of `plan` is within the ranges of a start state
/// (positions, speeds and turn rates no boat leaves).
fn within_state_ranges(plan: &Iterate) -> bool {
    plan.xs.iter().all(|x| {
        x.iter()
            .enumerate()
            .all(|(i, v)| check_state_component("state", i, *v).is_ok())
    })
}

/// `cur` itself when the boat can sail it (dynamics and limits hold).
fn sailable_now(ctx: &Ctx, cur: &Iterate) -> Option<Iterate> {
    let tol = ctx.set.feasibility_tolerance;
    let e = &cur.eval;
    let held = e.max_defect <= tol && e.limit_excess <= tol && e.rate_excess.size <= tol;
    held.then(|| cur.clone())
}

/// A plan the boat can sail next to `plan`: `plan` restored on the problem
/// relaxed by what it gives up, else its inputs sailed from the start.
fn sail_from(ctx: &Ctx, plan: &Iterate, run: &mut Closest) -> Option<Iterate> {
    let relaxed = relaxed_problem(ctx, &plan.eval);
    let rctx = Ctx::new(&relaxed, ctx.set);
    let start = Iterate::new(&rctx, plan.xs.clone(), plan.us.clone(), plan.dt);
    let steps = Steps {
        most: SAIL_STEPS,
        label: "closest plan, restored",
        pins: [None; NX],
    };
    let restored = if rctx.feasible(&start.eval) {
        Some(start)
    } else {
        restore_in(
            &rctx,
            &start,
            steps,
            run.solver,
            run.budget,
            run.used,
            run.history,
        )
    };
    match restored {
        Some(p) => Some(Iterate::new(ctx, p.xs, p.us, p.dt)),
        None => sailed(ctx, plan),
    }
}

/// Whether `e` keeps clear of every obstacle.
fn clear(ctx: &Ctx, e: &Evaluation) -> bool {
    e.clearance_violation(ctx.p.scenario.clearance) <= ctx.set.feasibility_tolerance
}

/// How a plan ranks: the depth inside an obstacle (zero when clear), then
/// the weighted goal shortfall.
fn rank(ctx: &Ctx, p: &Iterate) -> (f64, f64) {
    let depth = if clear(ctx, &p.eval) {
        0.0
    } else {
        p.eval.clearance_violation(ctx.p.scenario.clearance)
    };
    (depth, weighted_miss(ctx, &p.eval))
}

/// A start that keeps clear of the static obstacles: the route through the
/// free water toward the goal (to the reachable point nearest it when the
/// goal is shut in), cut to what the boat can make in the horizon, timed
/// along it and ending there.
fn clear_start(ctx: &Ctx, budget: &Budget) -> Option<Iterate> {
    let stop = || budget.interrupted().is_some();
    let route = guess::reachable_route_until(ctx.p, &stop)?;
    let route = makeable_part(ctx.p, &route);
    let end = *route.last()?;
    let mut sub = ctx.p.clone();
    sub.scenario.goal[0] = Some(end.0);
    sub.scenario.goal[1] = Some(end.1);
    let g = guess::timed_path(&sub, &route);
    Some(Iterate::new(ctx, g.states, g.inputs, ctx.p.dt()))
}

/// The longest beginning of `route` that the boat can make in the
/// horizon ([`guess::makeable_duration`]), by bisection on its length.
fn makeable_part(p: &Problem, route: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let horizon = p.steps() as f64 * p.dt();
    if guess::makeable_duration(p, route) <= horizon {
        return route.to_vec();
    }
    let (mut lo, mut hi) = (0.0, path_length(route));
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if guess::makeable_duration(p, &prefix(route, mid)) <= horizon {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    prefix(route, lo)
}

/// The length of a polyline.
fn path_length(path: &[(f64, f64)]) -> f64 {
    path.windows(2)
        .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
        .sum()
}

/// The first `len` metres of `path`.
fn prefix(path: &[(f64, f64)], len: f64) -> Vec<(f64, f64)> {
    let mut out = vec![path[0]];
    let mut left = len;
    for w in path.windows(2) {
        let d = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        if d >= left {
            let s = if d > 0.0 { left / d } else { 0.0 };
            out.push((
                w[0].0 + s * (w[1].0 - w[0].0),
                w[0].1 + s * (w[1].1 - w[0].1),
            ));
            return out;
        }
        left -= d;
        out.push(w[1]);
    }
    out
}

/// Write `plan` into `r` with its diagnosis (and the horizon found) and
/// the note on what the plan is.
fn report(
    ctx: &Ctx,
    plan: &Iterate,
    horizon: Option<crate::result::Violation>,
    r: &mut SolveResult,
) {
    let e = &plan.eval;
    let n = ctx.p.steps();
    r.dt = plan.dt;
    r.times = (0..=n).map(|k| k as f64 * plan.dt).collect();
    r.states = plan
        .xs
        .iter()
        .map(|x| [x[0], x[1], x[2], x[3], x[4], x[5]])
        .collect();
    r.inputs = plan.us.iter().map(|u| [u[0], u[1]]).collect();
    r.cost = e.cost;
    r.max_defect = e.max_defect;
    r.min_clearance = e.min_clearance;
    r.min_swept_clearance = e.min_swept_clearance;
    if ctx.feasible(e) {
        r.status = SolveStatus::Converged;
        r.success = true;
        r.diagnosis.clear();
        r.message = format!(
            "{}; the closest-plan phase then found a solution",
            r.message
        );
        return;
    }
    r.diagnosis = diagnose(ctx, e);
    r.diagnosis.extend(horizon);
    r.message = format!("{}; {}", r.message, note(ctx, plan));
}

/// What the returned plan is, for the message.
fn note(ctx: &Ctx, plan: &Iterate) -> &'static str {
    let tol = ctx.set.feasibility_tolerance;
    let e = &plan.eval;
    if e.max_defect > tol || e.limit_excess > tol || e.rate_excess.size > tol {
        "no plan the boat can sail was found: the plan returned is the minimum-violation one"
    } else if clear(ctx, e) {
        "the plan returned can be sailed (dynamics, limits and clearances hold)"
    } else {
        "no plan found keeps clear of every obstacle: the plan returned can be sailed (dynamics and limits hold) and goes least deep into them"
    }
}
