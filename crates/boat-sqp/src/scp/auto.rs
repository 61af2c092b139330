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
//! When every start ends with an infeasible verdict (a local minimum of
//! the violation) on a problem with rate limits, the starts run again
//! with the trust weight at [`WIDER`] times the settings', within what
//! the first round left: a wider first step can reach a basin the
//! default one cannot (fig4_whirlpool with an outboard's rates). Only a
//! solution from them replaces the verdict.
//!
//! Owns: the order of the starts, the choice among their results and the
//! messages about starts and limits. Each start is an ordinary solve
//! ([`solve_within`]) or run ([`race`]); nothing here enters the SCP loop.

use std::time::Instant;

use super::race::{race, Dropped, Why, DROP_MARGIN, SETTLED_MARGIN};
use super::sailable;
use super::solve_within;
use super::solver::run;
use super::solver::DESCENT_STEPS;
use crate::budget::{Budget, Stop};
use crate::error::PlanError;
use crate::guess;
use crate::result::{SolveResult, SolveStatus};
use crate::scenario::Scenario;
use crate::settings::InitialGuess;

/// The starts that were run, each with its result.
type Tried = Vec<(InitialGuess, SolveResult)>;

/// The trust weight of the second round of starts, as a fraction of the
/// settings' (after every start of a problem with rate limits ended
/// infeasible). In the feasibility
/// phase the weight never falls below the settings' (`trust.rs`), so this
/// is what lets the steps grow. fig4_whirlpool with rates of 4000 N/s and
/// 0.5 rad/s: each start infeasible at 1, and at 0.1 from the rate-free
/// plan; at 1e-2 the two-phase start converges (docs/benchmarks.md,
/// session 19).
pub(super) const WIDER: f64 = 1e-2;

/// The share of `solver.max_iterations` (and of the time left) that the
/// wider round leaves for what follows a verdict: the closest plan (13-31
/// iterations on the shipped infeasible scenarios) and the solve without
/// rate limits.
const KEPT: f64 = 0.2;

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
    /// What the wider round gave.
    wide: Wide,
}

/// The outcome of the wider round ([`widen`]).
#[derive(Default, Clone, Copy, PartialEq, Eq)]
enum Wide {
    /// Not run: a start succeeded, a limit cut the first round short, the
    /// problem has no rate limits, or too little of the budget was left.
    #[default]
    NotRun,
    /// A solution: its starts are in `tried` from this index on.
    Solved(usize),
    /// Every start of it ended infeasible too (its starts are not kept).
    Infeasible,
    /// No solution, and a limit cut it short.
    CutShort,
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
/// spent; the starts left untried are named. If every start ended
/// infeasible on a problem with rate limits, the wider round follows
/// ([`widen`]). Without rate limits it found nothing: on the 16
/// rate-free verdicts measured (the three shipped infeasible scenarios,
/// seven shipped scenarios with the step cut to 0.4-0.6 of theirs, six
/// whirlpool and vortex trips) every verdict and closest plan stood,
/// and the shipped verdicts took 241-388 iterations instead of 102-155;
/// under rate limits it solved 5 of the 12 problems of the rates grid
/// whose first round ended infeasible (docs/benchmarks.md, sessions 19
/// and 20).
fn try_starts(scenario: &Scenario, started: Instant, budget: Budget) -> Result<Starts, PlanError> {
    let mut s = Starts::default();
    run_rounds(scenario, started, budget, &mut s)?;
    if verdict_only(&s) && scenario.limits.has_rates() {
        widen(scenario, started, budget, &mut s)?;
    }
    Ok(s)
}

/// The rounds of `scenario`'s starts within `budget` (less what `s` has
/// used), until one succeeds.
fn run_rounds(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
    s: &mut Starts,
) -> Result<(), PlanError> {
    let first = s.used;
    for round in &rounds(scenario) {
        let b = budget.with_iterations(budget.iterations - (s.used - first));
        if round.len() > 1 {
            race_round(scenario, round, b, started, s)?;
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
    Ok(())
}

/// Whether every start ran and ended with an infeasible verdict (none cut
/// short, left untried or dropped).
fn verdict_only(s: &Starts) -> bool {
    !s.tried.is_empty()
        && s.skipped.is_empty()
        && s.dropped.is_empty()
        && s.tried
            .iter()
            .all(|(_, r)| r.status == SolveStatus::Infeasible)
}

/// The starts again with the trust weight at [`WIDER`] times the
/// settings', within the iterations left less [`KEPT`] of the limit and
/// within `1 - KEPT` of the time left (the rest is for the closest plan
/// and the rates' measurement that follow a verdict). A
/// solution joins `s`'s starts; without one, only the iterations count
/// and the first round's verdict stands.
fn widen(
    scenario: &Scenario,
    started: Instant,
    budget: Budget,
    s: &mut Starts,
) -> Result<(), PlanError> {
    let kept = (budget.iterations as f64 * KEPT) as usize;
    let left = budget
        .iterations
        .saturating_sub(s.used)
        .saturating_sub(kept);
    let b = budget.with_iterations(left).with_time_fraction(1.0 - KEPT);
    if b.stop(0).is_some() {
        return Ok(());
    }
    let mut sc = scenario.clone();
    // still > 0 (as the settings require) for a setting near the smallest float
    sc.solver.trust_weight = (sc.solver.trust_weight * WIDER).max(f64::MIN_POSITIVE);
    let mut w = Starts::default();
    run_rounds(&sc, started, b, &mut w)?;
    s.used += w.used;
    s.wide = if w.tried.iter().any(|(_, r)| r.success) {
        let from = s.tried.len();
        s.tried.extend(w.tried);
        s.dropped.extend(w.dropped);
        Wide::Solved(from)
    } else if verdict_only(&w) {
        Wide::Infeasible
    } else {
        Wide::CutShort
    };
    Ok(())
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
        let moves = scenario.obstacles.iter().any(|o| o.is_moving());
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
        wide,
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
        let wider = format!("the trust weight at 1/{:.0} of the setting's", 1.0 / WIDER);
        r.message = if all_infeasible && dropped.is_empty() {
            let again = match wide {
                Wide::Infeasible => format!(", and so did the starts run again with {wider}"),
                Wide::CutShort => {
                    format!("; the starts run again with {wider} were cut short by the limits")
                }
                _ => String::new(),
            };
            format!(
                "{} (each of {starts} starts ended infeasible{again}; {used} iterations in all)",
                r.message
            )
        } else {
            let this = match wide {
                Wide::Solved(w) if best >= w => format!(
                    "this start, with {wider} after each of the first {w} starts ended infeasible"
                ),
                _ => "this start".to_string(),
            };
            format!(
                "{} ({this}; {used} iterations over {starts} starts{})",
                r.message,
                dropped_note(&dropped, budget.cost_unit)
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
/// more than 50 % above the best 40.34", for each dropped start, with
/// the costs in the user's units (the solve's are divided by `unit`).
fn dropped_note(dropped: &[Dropped], unit: f64) -> String {
    dropped
        .iter()
        .map(|d| {
            let why = match d.why.in_units(unit) {
                Why::Behind { cost, best } => format!(
                    "its cost {cost:.4} more than {:.0} % above the best {best:.4}",
                    100.0 * DROP_MARGIN
                ),
                Why::Settled { cost, best, kkt } => format!(
                    "its cost {cost:.4} more than {:.0} % above the best {best:.4} with a KKT residual of {kkt:.1e} (settled in a costlier basin)",
                    100.0 * SETTLED_MARGIN
                ),
                Why::Slow {
                    cost,
                    best,
                    descent,
                    left,
                } if descent > 0.0 => format!(
                    "without a feasible point, its cost {cost:.4} above the finished plan {best:.4} and falling {descent:.2e} per accepted step: too slow to reach it in the {left} iterations it had left"
                ),
                Why::Slow { cost, best, .. } => format!(
                    "without a feasible point, its cost {cost:.4} above the finished plan {best:.4} and not lower than {DESCENT_STEPS} accepted steps before"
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
