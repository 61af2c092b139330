//! The `auto` strategy: several starts within one budget, and one result
//! that says what was tried.
//!
//! Cost-free problems try the obstacle-aware guess, then the straight line,
//! then the two-phase solve, stopping at the first solution; each start may
//! use what the earlier ones left. Costed problems solve from the
//! obstacle-aware guess and the straight line (and, when the goal lies
//! behind the bow, the astern guess) side by side (rayon), each with an
//! equal share of the iterations left (so that the result does not depend on
//! which thread runs faster), and keep the cheaper verified plan: costed
//! plans land in different local minima depending on the guess.
//!
//! Owns: the order of the starts, the choice among their results and the
//! messages about starts and limits. Each start is an ordinary solve
//! ([`solve_within`]); nothing here enters the SCP loop.

use std::time::Instant;

use rayon::prelude::*;

use super::solve_within;
use super::solver::run;
use crate::budget::{Budget, Stop};
use crate::error::PlanError;
use crate::guess;
use crate::result::{SolveResult, SolveStatus};
use crate::scenario::Scenario;
use crate::settings::InitialGuess;

/// The starts that were run, each with its result.
type Tried = Vec<(InitialGuess, SolveResult)>;

/// Solve `scenario` from several starts within `budget`.
pub(super) fn solve_auto(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
) -> Result<SolveResult, PlanError> {
    let (mut tried, skipped, used) = try_starts(scenario, started, budget)?;
    if tried.is_empty() {
        // the budget was spent before the first start: report why, with the
        // straight line as the (unverified) trajectory
        let problem = scenario.resolve()?;
        let init = guess::straight_line(&problem);
        let b = budget.with_iterations(0);
        let r = run(&problem, &scenario.solver, init, started, b, Vec::new(), 0);
        tried.push((InitialGuess::StraightLine, r));
    }
    Ok(report(tried, &skipped, used, &budget))
}

/// Run the starts, round by round, until one succeeds or the budget is
/// spent; the starts left untried are named.
fn try_starts(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
) -> Result<(Tried, Vec<&'static str>, usize), PlanError> {
    let from = |kind: InitialGuess, b: Budget| {
        // two-phase needs one iteration per phase
        if b.stop(0).is_some() || (kind == InitialGuess::TwoPhase && b.iterations < 2) {
            return Ok(None);
        }
        let mut sc = scenario.clone();
        sc.solver.initial_guess = kind;
        solve_within(&sc, None, started, b).map(Some)
    };
    let mut tried: Tried = Vec::new();
    let mut skipped: Vec<&'static str> = Vec::new();
    let mut used = 0;
    let behind = scenario.resolve().is_ok_and(|p| guess::goal_behind(&p));
    for round in rounds(scenario.costs.any(), behind) {
        let left = budget.iterations - used;
        // side by side, each with a fixed share of what is left (the first
        // ones get the remainder), so that no result depends on which
        // thread runs faster
        let share = |i: usize| left / round.len() + usize::from(i < left % round.len());
        let results: Vec<(InitialGuess, Result<Option<SolveResult>, PlanError>)> = round
            .par_iter()
            .enumerate()
            .map(|(i, k)| (*k, from(*k, budget.with_iterations(share(i)))))
            .collect();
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
    Ok((tried, skipped, used))
}

/// The rounds of starts; the starts of a round run side by side. Costed
/// problems whose goal lies `behind` the bow also try going astern.
fn rounds(costed: bool, behind: bool) -> &'static [&'static [InitialGuess]] {
    if costed && behind {
        &[
            &[
                InitialGuess::ObstacleAware,
                InitialGuess::StraightLine,
                InitialGuess::Astern,
            ],
            &[InitialGuess::TwoPhase],
        ]
    } else if costed {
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
    }
}

/// The result of `auto`: the cheapest verified plan, else the first
/// start's diagnosis, with a message that counts the starts and, without a
/// solution, names the limit that cut the search short.
fn report(mut tried: Tried, skipped: &[&str], used: usize, budget: &Budget) -> SolveResult {
    let best = tried
        .iter()
        .enumerate()
        .filter(|(_, (_, r))| r.success)
        .min_by(|(_, (_, a)), (_, (_, b))| a.cost.total_cmp(&b.cost))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let starts = tried.len();
    let all_infeasible = tried
        .iter()
        .all(|(_, r)| r.status == SolveStatus::Infeasible);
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
    if !r.success {
        cut_short(&mut r, skipped, &cut, used, budget);
    }
    r
}

/// Whether a start ended on a limit.
fn limited(st: SolveStatus) -> bool {
    matches!(
        st,
        SolveStatus::MaxIterations | SolveStatus::TimeLimit | SolveStatus::Cancelled
    )
}

/// Without a solution, a start that a limit cut short or left untried
/// means that the search did not finish: the result says which limit, not
/// the verdict of an earlier start.
fn cut_short(
    r: &mut SolveResult,
    skipped: &[&str],
    cut: &[(&'static str, SolveStatus)],
    used: usize,
    budget: &Budget,
) {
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
            name_list(skipped, "start was", "starts were"),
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
}

/// The snake_case name of a guess, for messages.
fn guess_name(kind: InitialGuess) -> &'static str {
    match kind {
        InitialGuess::StraightLine => "straight_line",
        InitialGuess::TwoPhase => "two_phase",
        InitialGuess::ObstacleAware => "obstacle_aware",
        InitialGuess::Astern => "astern",
        InitialGuess::Auto => "auto",
    }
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
