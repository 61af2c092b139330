//! The shortest horizon at which a fixed-time problem without a solution
//! becomes feasible: one free-time solve with a time cost, its step length
//! free from the scenario's up to [`STRETCH`] times it, bounded to
//! [`HORIZON_ITERATIONS`] and half the time left, so that the verdict stays
//! comparable to a solve. It is tried only when the route to the goal is
//! longer than the boat can make in the horizon ([`guess::makeable_duration`]):
//! a goal shut in by obstacles, or one the boat cannot hold against the
//! current, is not reached with more time either.
//!
//! Owns: [`shortest_horizon`] and its bounds. It changes nothing of the run
//! but the iterations used and the history (its steps marked "horizon
//! search"), except when the duration it finds is the scenario's own: then
//! the verdict was wrong (a start's local minimum of the violation), and
//! the fixed-time solve from the search's plan is the result
//! ([`Finding::Solved`]).

use std::time::Instant;

use super::context::Ctx;
use super::solve_within;
use crate::budget::Budget;
use crate::guess;
use boat_dynamics::{Control, State};

use crate::guess::Guess;
use crate::result::{IterationRecord, SolveResult, Violation, ViolationKind};
use crate::scenario::{Costs, FreeTime, Scenario};
use crate::settings::InitialGuess;

/// The longest horizon searched, as a multiple of the scenario's.
const STRETCH: f64 = 4.0;
/// Most iterations of the search.
const HORIZON_ITERATIONS: usize = 120;

/// A free-time plan whose step is within this fraction of the scenario's
/// is at the search's lower bound: the scenario's own duration is
/// feasible, and the verdict was a start's local minimum of the violation.
const SAME_DT: f64 = 1e-3;

/// What the horizon search found.
pub(super) enum Finding {
    /// The scenario is feasible with more time: the diagnosis entry
    /// (`size`: the seconds missing).
    Longer(Violation),
    /// The scenario's own duration was feasible: the fixed-time solve from
    /// the search's plan, which succeeded.
    Solved(Box<SolveResult>),
}

/// The shortest horizon a free-time solve of `scenario` finds, within
/// `budget` after `used` iterations; its steps join `history`. When that
/// is the scenario's own horizon, the fixed-time problem is solved from
/// the search's plan.
pub(super) fn shortest_horizon(
    scenario: &Scenario,
    ctx: &Ctx,
    started: Instant,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Finding> {
    let (n, dt) = (scenario.horizon.steps, scenario.horizon.dt);
    if scenario.horizon.free_time.is_some() || !too_far(ctx, budget) {
        return None;
    }
    let left = budget
        .iterations
        .saturating_sub(*used)
        .min(HORIZON_ITERATIONS);
    if left == 0 || budget.stop(*used).is_some() {
        return None;
    }
    let mut sc = scenario.clone();
    sc.horizon.free_time = Some(FreeTime {
        min_dt: dt,
        max_dt: dt * STRETCH,
    });
    sc.costs = Costs {
        time: 1.0,
        ..Costs::default()
    };
    sc.solver.initial_guess = InitialGuess::ObstacleAware;
    let b = budget.with_iterations(left).with_time_fraction(0.5);
    let mut r = solve_within(&sc, None, started, b).ok()?;
    *used += r.iterations;
    // the search's cost is its own (seconds), not the scenario's, which
    // `units::restore` multiplies every record by the unit to give back:
    // divided here, it comes back in seconds
    history.extend(std::mem::take(&mut r.history).into_iter().map(|mut h| {
        h.subproblem_status = format!("{} (horizon search)", h.subproblem_status);
        h.cost /= budget.cost_unit;
        h
    }));
    if !r.success {
        return None;
    }
    if r.dt <= dt * (1.0 + SAME_DT) {
        return from_search_plan(scenario, &r, started, budget, used, history).map(Finding::Solved);
    }
    let (have, need) = (n as f64 * dt, n as f64 * r.dt);
    Some(Finding::Longer(Violation {
        kind: ViolationKind::Horizon,
        index: 0,
        knots: [n, n],
        size: need - have,
        message: format!(
            "feasible with {need:.1} s instead of {have:.1} s (horizon.dt {:.4} instead of {dt}, found by a free-time solve)",
            r.dt
        ),
    }))
}

/// The fixed-time solve of `scenario` from the search's plan `found`, if it
/// succeeds within what `budget` has left after `used` iterations (which
/// it adds to; its steps are marked "from the horizon search", and join
/// `history` when it fails, while a successful one keeps them).
fn from_search_plan(
    scenario: &Scenario,
    found: &SolveResult,
    started: Instant,
    budget: &Budget,
    used: &mut usize,
    history: &mut Vec<IterationRecord>,
) -> Option<Box<SolveResult>> {
    let left = budget.iterations.saturating_sub(*used);
    if left == 0 || budget.stop(*used).is_some() {
        return None;
    }
    let guess = Guess {
        states: found.states.iter().map(|x| State::from(*x)).collect(),
        inputs: found.inputs.iter().map(|u| Control::from(*u)).collect(),
        dt: None,
    };
    let mut r = solve_within(scenario, Some(guess), started, budget.with_iterations(left)).ok()?;
    *used += r.iterations;
    for h in &mut r.history {
        h.subproblem_status = format!("{} (from the horizon search)", h.subproblem_status);
    }
    if r.success {
        return Some(Box::new(r));
    }
    history.append(&mut r.history);
    None
}

/// Whether the route to the goal, when there is one, is longer than the
/// boat can make in the horizon.
fn too_far(ctx: &Ctx, budget: &Budget) -> bool {
    let stop = || budget.interrupted().is_some();
    let Some(route) = guess::reachable_route_until(ctx.p, &stop) else {
        return false;
    };
    let p = ctx.p;
    let goal = (
        p.scenario.goal[0].unwrap_or(p.start[0]),
        p.scenario.goal[1].unwrap_or(p.start[1]),
    );
    let reached = route
        .last()
        .is_some_and(|e| (e.0 - goal.0).hypot(e.1 - goal.1) <= 1e-9);
    reached && guess::makeable_duration(p, &route) > p.steps() as f64 * p.dt()
}
