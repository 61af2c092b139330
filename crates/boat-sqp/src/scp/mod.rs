//! The sequential convex programming planner (penalized trust region):
//! the public entry points and one start.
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
//! All variables are scaled (positions by a length of the problem, thrust by
//! its limit, ...), so that the trust weight and the penalties mean the same
//! on every scenario.
//!
//! The parts, in the order one iteration passes through them:
//! `solver` (the loop state and its steps) asks `step` for a step, which
//! has `subproblem` assemble the QP (with `curvature` for the Hessian
//! blocks and `context` for the scaling and layout), `qp` solve it and
//! `merit` judge the candidate; `phases` accepts it and decides what
//! comes next, `trust` moves the weights, `restore` regains feasibility
//! near a costed optimum, `sailable` turns an infeasible verdict's
//! minimum-violation point into a plan the boat can sail and `diagnose`
//! explains a failure; `binding` tells whether rate limits make a problem
//! infeasible. `auto` runs several starts.
//!
//! Owns: the public entry points ([`solve`], [`solve_with_guess`],
//! [`solve_cancellable`], [`first_subproblem`]) and one start (the user's
//! guess, a constructed guess, or the two-phase solve).

mod auto;
mod binding;
mod closest;
mod coast;
mod context;
mod curvature;
mod diagnose;
mod horizon;
mod kkt;
mod merit;
mod phases;
mod qp;
mod race;
mod restore;
mod rows;
mod sailable;
mod solver;
mod step;
mod subproblem;
mod thrust;
mod trust;
mod units;

use std::time::Instant;

use boat_dynamics::{Control, State};

use self::auto::solve_auto;
use self::context::Ctx;
use self::merit::Weights;
use self::qp::QpSolver;
use self::rows::clearance_rows;
use self::solver::run;
use self::step::{take_step, Iterate, Outcome};
use crate::budget::{Budget, CancelToken};
use crate::error::PlanError;
use crate::guess::{self, Guess};
use crate::result::{IterationRecord, SolveResult, SolveStatus};
use crate::scenario::{check_state_component, Problem, Scenario, MAX_DT, MAX_THRUST};
use crate::settings::InitialGuess;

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
    let unit = units::cost_unit(scenario)?;
    let mut solved = units::in_units(scenario, unit);
    // the rate limits that cannot bind are left out for every part of
    // the solve (the race's rules and the rate-free re-solve read them)
    let limits = solved.binding_limits();
    if limits != solved.limits {
        solved.to_mut().limits = limits;
    }
    let scenario = &*solved;
    let budget = Budget::new(
        started,
        scenario.solver.time_limit,
        scenario.solver.max_iterations,
        cancel,
    )
    .with_cost_unit(unit);
    let from_one_start = guess.is_some() || scenario.solver.initial_guess != InitialGuess::Auto;
    let mut r = solve_within(scenario, guess, started, budget)?;
    if from_one_start && r.status == SolveStatus::Infeasible {
        // the verdict of one start: say so, and what else there is
        r.message = format!(
            "{}; only this start was tried (initial_guess \"auto\" tries three or more)",
            r.message
        );
    }
    if r.status == SolveStatus::Infeasible {
        sailable::settle(scenario, &mut r, started, &budget);
    }
    // after the closest plan, whose diagnosis it adds to
    binding::name_binding_rates(scenario, started, budget, &mut r);
    if !r.success && !r.diagnosis.is_empty() {
        r.message = diagnose::explain(&r.message, &r.diagnosis);
    }
    units::restore(&mut r, unit);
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
    boat_dynamics::check_finite_rows("initial_guess.states", &g.states)?;
    boat_dynamics::check_finite_rows("initial_guess.inputs", &g.inputs)?;
    check_guess_ranges(g)?;
    if let Some(dt) = g.dt {
        boat_dynamics::check_positive("initial_guess.dt", dt)?;
        boat_dynamics::check_range("initial_guess.dt", dt, 0.0, MAX_DT, " s")?;
    }
    Ok(())
}

/// Every guessed state within the ranges of a start state (finite but huge
/// values, 1e300 m, overflow the model into NaN defects), every thrust
/// within [`MAX_THRUST`] and every angle within as many turns as a heading.
fn check_guess_ranges(g: &Guess) -> Result<(), PlanError> {
    // each check runs unnamed first: the name is formatted for the entry
    // that fails, not for each of the N x 8
    let named = |check: &dyn Fn(&str) -> Result<(), PlanError>, field: &dyn Fn() -> String| {
        check("").or_else(|_| check(&field()))
    };
    for (k, x) in g.states.iter().enumerate() {
        for (i, v) in x.iter().enumerate() {
            named(&|f| check_state_component(f, i, *v), &|| {
                format!("initial_guess.states[{k}][{i}]")
            })?;
        }
    }
    for (k, u) in g.inputs.iter().enumerate() {
        let thrust = |f: &str| {
            Ok(boat_dynamics::check_range(
                f,
                u[0],
                -MAX_THRUST,
                MAX_THRUST,
                " N",
            )?)
        };
        named(&thrust, &|| format!("initial_guess.inputs[{k}][0]"))?;
        named(&|f| check_state_component(f, 2, u[1]), &|| {
            format!("initial_guess.inputs[{k}][1]")
        })?;
    }
    Ok(())
}

/// Whether a start needs the obstacle-aware route: for its guess, or to
/// choose the duration a free-time solve starts from.
fn needs_route(p: &Problem, kind: InitialGuess, guess: Option<&Guess>) -> bool {
    match guess {
        Some(g) => p.free_time().is_some() && g.dt.is_none(),
        None => {
            p.free_time().is_some()
                || matches!(
                    kind,
                    InitialGuess::ObstacleAware
                        | InitialGuess::Auto
                        | InitialGuess::Astern
                        | InitialGuess::LetBy
                )
        }
    }
}

/// One solve (or one start of `auto`, or one phase) within `budget`.
pub(super) fn solve_within(
    scenario: &Scenario,
    guess: Option<Guess>,
    started: Instant,
    budget: Budget,
) -> Result<SolveResult, PlanError> {
    if guess.is_none() && scenario.solver.initial_guess == InitialGuess::Auto {
        // the guess is checked against the horizon by each start
        scenario.resolve()?;
        return solve_auto(scenario, started, budget);
    }
    let s = prepare(scenario, guess, started, budget)?;
    Ok(run(
        &s.problem,
        &scenario.solver,
        s.init,
        started,
        budget,
        s.history,
        s.used,
    ))
}

/// One start ready to run: the resolved problem (with a free duration
/// set to where the run starts), its first trajectory, and what an earlier
/// phase (the still water of `two_phase`) spent and recorded.
pub(super) struct Start {
    pub problem: Problem,
    pub init: Guess,
    pub history: Vec<IterationRecord>,
    pub used: usize,
}

/// Resolve `scenario` and build the first trajectory of its start: the
/// user's `guess`, or the one its `initial_guess` names (not `auto`).
pub(super) fn prepare(
    scenario: &Scenario,
    guess: Option<Guess>,
    started: Instant,
    budget: Budget,
) -> Result<Start, PlanError> {
    let mut problem = scenario.resolve()?;
    if let Some(g) = &guess {
        check_guess(g, problem.steps())?;
    }
    let set = &scenario.solver;
    let mut history = Vec::new();
    let mut used = 0;
    let stop = || budget.interrupted().is_some();
    // the obstacle-aware route, searched once for the start's duration and
    // the guess (it goes around the static obstacles: the same at any dt)
    let route = if needs_route(&problem, set.initial_guess, guess.as_ref()) {
        guess::route_until(&problem, &stop)
    } else {
        Vec::new()
    };
    // free time: the guesses are timed for the step length the run starts from
    if let Some((lo, hi)) = problem.free_time() {
        let dt = match guess.as_ref().and_then(|g| g.dt) {
            Some(dt) => dt.clamp(lo, hi),
            None => guess::free_time_start(&problem, &route),
        };
        problem.scenario.horizon.dt = dt;
    }
    let init = match guess {
        Some(g) => g,
        None => match set.initial_guess {
            InitialGuess::StraightLine => guess::straight_line(&problem),
            InitialGuess::ObstacleAware | InitialGuess::Auto => guess::timed_path(&problem, &route),
            InitialGuess::Astern => guess::astern_along(&problem, &route),
            InitialGuess::LetBy => guess::let_by_along(&problem, &route)
                .unwrap_or_else(|| guess::timed_path(&problem, &route)),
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
                    dt: Some(r.dt),
                }
            }
            InitialGuess::TwoPhase => guess::straight_line(&problem),
        },
    };
    Ok(Start {
        problem,
        init,
        history,
        used,
    })
}

/// Build and solve the first subproblem of `scenario` from its initial guess
/// once, returning Clarabel's status: what one SCP iteration costs, for
/// benchmarks. The cost weights are in the planner's units, as in a solve.
pub fn first_subproblem(scenario: &Scenario) -> Result<String, PlanError> {
    scenario.solver.validate()?;
    let scaled = units::in_units(scenario, units::cost_unit(scenario)?);
    let problem = scaled.resolve()?;
    let set = &scenario.solver;
    let init = guess::obstacle_aware(&problem);
    let ctx = Ctx::new(&problem, set);
    let cur = Iterate::new(&ctx, init.states, init.inputs, problem.dt());
    let rows = clearance_rows(&ctx, &cur);
    let w = Weights::feasibility(set.trust_weight, set.penalty);
    let mut qp = QpSolver::default();
    match take_step(&ctx, &cur, &rows, &w, &mut qp, set.time_limit).map_err(PlanError::Internal)? {
        Outcome::Step(st) => Ok(format!("{:?}", st.qstatus)),
        Outcome::Failed(status, _) => Ok(format!("{status:?}")),
    }
}
