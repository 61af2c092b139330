//! The `auto` strategy: several starts within one budget, and one result
//! that says what was tried.
//!
//! Cost-free problems try the obstacle-aware guess, then (where a moving
//! obstacle meets its timing, fixed time only) the let-by guess, then the
//! straight line, then the two-phase solve, stopping at the first
//! solution; each start may
//! use what the earlier ones left. Costed problems solve from the
//! `solver.costed_starts` (by default the obstacle-aware guess, the
//! straight line and the astern guess) side by side, round by round
//! ([`race`]), each with an equal share of the iterations left (what a
//! stopped start leaves goes to those still running), dropping
//! the starts that fall far behind the best (so that the result does not
//! depend on which thread runs faster), and keep the cheapest verified
//! plan: costed plans land in different local minima depending on the
//! guess.
//!
//! Owns: the order of the starts, the choice among their results and the
//! messages about starts and limits. Each start is an ordinary solve
//! ([`solve_within`]) or run ([`race`]); nothing here enters the SCP loop.

use std::time::Instant;

use super::race::{race, Dropped, Why, DROP_MARGIN, SETTLED_MARGIN};
use super::sailable;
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

/// What the rounds of starts gave.
#[derive(Default)]
struct Starts {
    /// The starts that ran to the end, with their results.
    tried: Tried,
    /// The starts left untried (the budget was spent).
    skipped: Vec<&'static str>,
    /// The starts stopped for standing far above the best.
    dropped: Vec<Dropped>,
    /// Iterations over all starts.
    used: usize,
}

impl Starts {
    fn push(&mut self, kind: InitialGuess, r: SolveResult) {
        self.used += r.iterations;
        self.tried.push((kind, r));
    }
}

/// Solve `scenario` from several starts within `budget`.
pub(super) fn solve_auto(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
) -> Result<SolveResult, PlanError> {
    let mut s = try_starts(scenario, started, budget)?;
    if s.tried.is_empty() {
        // the budget was spent before the first start: report why, with the
        // straight line as the (unverified) trajectory
        let problem = scenario.resolve()?;
        let init = guess::straight_line(&problem);
        let b = budget.with_iterations(0);
        let r = run(&problem, &scenario.solver, init, started, b, Vec::new(), 0);
        s.tried.push((InitialGuess::StraightLine, r));
    }
    let (mut r, cut_verdict) = report(s, &budget);
    if cut_verdict {
        // the result names the limit that cut another start short, but its
        // plan is a start's minimum-violation point: the closest plan the
        // boat can sail replaces it, as after a verdict (SCENARIO.md)
        sailable::settle(scenario, &mut r, started, &budget);
    }
    Ok(r)
}

/// Run the starts, round by round, until one succeeds or the budget is
/// spent; the starts left untried are named.
fn try_starts(scenario: &Scenario, started: Instant, budget: Budget) -> Result<Starts, PlanError> {
    let mut s = Starts::default();
    for round in &rounds(scenario) {
        let b = budget.with_iterations(budget.iterations - s.used);
        if round.len() > 1 {
            race_round(scenario, round, b, started, &mut s)?;
        } else {
            let kind = round[0];
            if kind == InitialGuess::LetBy && !meets_traffic(scenario, &b) {
                // the let-by guess would be the obstacle-aware one again
                continue;
            }
            // two-phase needs one iteration per phase
            if b.stop(0).is_some() || (kind == InitialGuess::TwoPhase && b.iterations < 2) {
                s.skipped.push(guess_name(kind));
            } else {
                let mut sc = scenario.clone();
                sc.solver.initial_guess = kind;
                s.push(kind, solve_within(&sc, None, started, b)?);
            }
        }
        if s.tried.iter().any(|(_, r)| r.success) {
            s.skipped.clear();
            break;
        }
    }
    Ok(s)
}

/// The starts of a costed `round` side by side, round by round ([`race`]),
/// each with a share of `budget` (the first ones get the remainder; the
/// race passes on what a stopped start leaves), so that no result depends
/// on which thread runs faster.
fn race_round(
    scenario: &Scenario,
    round: &[InitialGuess],
    budget: Budget,
    started: Instant,
    s: &mut Starts,
) -> Result<(), PlanError> {
    let (left, n) = (budget.iterations, round.len());
    let share = |i: usize| left / n + usize::from(i < left % n);
    let (kinds, budgets): (Vec<InitialGuess>, Vec<Budget>) = round
        .iter()
        .enumerate()
        .map(|(i, k)| (*k, budget.with_iterations(share(i))))
        .filter(|(_, b)| b.stop(0).is_none())
        .unzip();
    let raced = race(scenario, &kinds, &budgets, started)?;
    for (kind, r) in raced.finished {
        s.push(kind, r);
    }
    s.used += raced.dropped.iter().map(|d| d.iterations).sum::<usize>();
    s.dropped.extend(raced.dropped);
    let untried = round.iter().filter(|k| !kinds.contains(k));
    s.skipped.extend(untried.map(|k| guess_name(*k)));
    Ok(())
}

/// The rounds of starts; the starts of a round run side by side. Costed
/// problems first race `solver.costed_starts` (by default the
/// obstacle-aware, straight-line and astern starts: going astern wherever
/// the goal lies, since the race drops it early where it falls behind and
/// it often ends cheapest even with the goal ahead; docs/benchmarks.md),
/// then try the other starts one at a time. Cost-free problems try the
/// obstacle-aware start, the let-by start where something moves (run only
/// where a moving obstacle meets the obstacle-aware guess's timing:
/// [`meets_traffic`], asked when its turn comes), the straight line and
/// two-phase.
/// (The let-by start in the costed race as a fourth took 12-23 % more
/// iterations on the traffic problems of four seeds than without it, for
/// plans cheaper on some and dearer on others; docs/benchmarks.md,
/// session 18.) With free time the let-by start is not tried: the timing
/// depends on the step length a start begins from.
fn rounds(scenario: &Scenario) -> Vec<Vec<InitialGuess>> {
    use InitialGuess::{Astern, LetBy, ObstacleAware, StraightLine, TwoPhase};
    if !scenario.costs.any() {
        let moves = scenario
            .obstacles
            .iter()
            .any(|o| o.velocity.is_some() || o.path.is_some());
        let after = (moves && scenario.horizon.free_time.is_none()).then_some(vec![LetBy]);
        return std::iter::once(vec![ObstacleAware])
            .chain(after)
            .chain([vec![StraightLine], vec![TwoPhase]])
            .collect();
    }
    let first = &scenario.solver.costed_starts;
    let rest = [ObstacleAware, StraightLine, Astern, TwoPhase]
        .into_iter()
        .filter(|k| !first.contains(k))
        .map(|k| vec![k]);
    std::iter::once(first.clone()).chain(rest).collect()
}

/// Whether a moving obstacle meets the obstacle-aware guess's timing (so
/// that the let-by start differs from it).
fn meets_traffic(scenario: &Scenario, budget: &Budget) -> bool {
    let Ok(p) = scenario.resolve() else {
        return false;
    };
    let stop = || budget.interrupted().is_some();
    guess::let_by_along(&p, &guess::route_until(&p, &stop)).is_some()
}

/// The result of `auto`: the cheapest verified plan, else the first
/// start's diagnosis, with a message that counts the starts, names those
/// dropped and, without a solution, names the limit that cut the search
/// short; and whether that limit took the place of the first start's
/// infeasible verdict.
fn report(s: Starts, budget: &Budget) -> (SolveResult, bool) {
    let Starts {
        mut tried,
        skipped,
        dropped,
        used,
    } = s;
    let best = tried
        .iter()
        .enumerate()
        .filter(|(_, (_, r))| r.success)
        .min_by(|(_, (_, a)), (_, (_, b))| a.cost.total_cmp(&b.cost))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let starts = tried.len() + dropped.len();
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
        r.message = if all_infeasible && dropped.is_empty() {
            format!(
                "{} (each of {starts} starts ended infeasible; {used} iterations in all)",
                r.message
            )
        } else {
            format!(
                "{} (this start; {used} iterations over {starts} starts{})",
                r.message,
                dropped_note(&dropped)
            )
        };
    }
    let verdict = r.status == SolveStatus::Infeasible;
    if !r.success {
        cut_short(&mut r, &skipped, &cut, used, budget);
    }
    let cut_verdict = verdict && r.status != SolveStatus::Infeasible;
    (r, cut_verdict)
}

/// "; the straight_line start stopped after 21 iterations, its cost 73.06
/// more than 50 % above the best 40.34", for each dropped start.
fn dropped_note(dropped: &[Dropped]) -> String {
    dropped
        .iter()
        .map(|d| {
            let why = match d.why {
                Why::Behind { cost, best } => format!(
                    "its cost {cost:.4} more than {:.0} % above the best {best:.4}",
                    100.0 * DROP_MARGIN
                ),
                Why::Settled { cost, best, kkt } => format!(
                    "its cost {cost:.4} more than {:.0} % above the best {best:.4} with a KKT residual of {kkt:.1e} (settled in a costlier basin)",
                    100.0 * SETTLED_MARGIN
                ),
                Why::Unfeasible => {
                    "without a feasible point when another start had a verified plan".to_string()
                }
            };
            format!(
                "; the {} start stopped after {} iterations, {why}",
                guess_name(d.kind),
                d.iterations
            )
        })
        .collect()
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
        InitialGuess::LetBy => "let_by",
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
