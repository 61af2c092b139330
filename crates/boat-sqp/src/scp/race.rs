//! The starts of a costed round, run side by side round by round, and
//! those that fall far behind the best dropped.
//!
//! Costed plans land in different local minima depending on the start,
//! often far apart (astern against turning first: 40 % and more). Every
//! start advances one iteration per round (on the rayon pool's threads,
//! without a barrier between rounds: [`schedule`]); after each round, a
//! start in the optimality phase whose reference costs more than
//! [`DROP_MARGIN`] above the best standing cost (a finished start's plan,
//! or another start's reference in the optimality phase) stops, once both
//! have taken [`DROP_AFTER`] optimality steps; so does one that costs
//! more than [`SETTLED_MARGIN`] above it with a KKT residual of at most
//! [`SETTLED_KKT`] (nearly stationary, it has little descent left; not
//! with rate limits or free time). Once a start has finished with a
//! verified plan, the starts still looking for a feasible point outside
//! the optimality phase stop (they would need more than that whole solve
//! again: on the costed example's 167 problems of four seed pairs, such a
//! start never ended cheapest), and so does one in an optimality phase
//! entered before it was feasible, still without a feasible point, whose
//! cost, at the rate it fell over its
//! last three accepted steps, would not reach that plan in the iterations
//! it has left, or did not fall ([`Why::Slow`]; not with rate limits;
//! docs/benchmarks.md, session 21). The decision reads only the
//! runs' states after whole rounds, so the result does not depend on
//! which thread runs faster.
//!
//! Owns: the rounds' drop rule ([`drop_rule`], on what [`Snap`] records of
//! each start after a round). Each start is an ordinary run ([`Run`]);
//! which thread advances which start is [`schedule`]'s; choosing among the
//! results and the messages are `auto`'s.

use std::time::Instant;

use rayon::prelude::*;

mod schedule;

use super::prepare;
use super::solver::{Run, Standing};
use crate::budget::Budget;
use crate::error::PlanError;
use crate::result::SolveResult;
use crate::scenario::Scenario;
use crate::settings::InitialGuess;

/// How far (a fraction of the best cost) a start may stand above the best
/// before it is dropped. A start can still fall a long way late: with
/// the astern start on every costed problem, seed20261212/random_0's
/// obstacle-aware start stood 30 % above the astern one after 16
/// iterations and ended 4 % below it; on seed2029/random_20 the straight
/// line stood 22 % above the other start's final plan after 30
/// iterations and ended 17 % below it. Chosen by replaying the starts'
/// histories (docs/benchmarks.md): 0.3 lost the first, 0.5 nothing.
pub(super) const DROP_MARGIN: f64 = 0.5;

/// Optimality steps a start takes before its cost is compared, or
/// compared against.
const DROP_AFTER: usize = 3;

/// How far above the best a nearly stationary start may stand: one whose
/// reference's relative KKT residual is at most [`SETTLED_KKT`] has
/// settled in its basin, and the late winners that [`DROP_MARGIN`] keeps
/// were still far from stationary. Chosen by replaying the starts'
/// histories with their KKT residuals (`benches/drop_replay.py`) on the
/// costed example's 128 problems of seeds 20261212 and 7, 99 and 2027, 13
/// and 2031: iterations over all starts 7036 -> 6270, no best plan lost
/// (0.05 lost one); checked on the 82 of seeds 11 and 2029, 5 and 2030,
/// on which nothing was chosen: 4944 -> 4425, no plan lost that the
/// margin alone keeps (a residual of 0.1 lost two more there).
/// docs/benchmarks.md.
pub(super) const SETTLED_MARGIN: f64 = 0.1;

/// The relative KKT residual at or below which a start counts as settled
/// for [`SETTLED_MARGIN`]. Not used with rate limits: there a start with a
/// residual of 0.023 still fell from 46 % above the best to the best plan
/// (seed20261212/random_18 of `examples/rates.rs`, 84.95 -> 58.30; on
/// random_29 0.026, 11 % above, -> 0.5 % cheaper than the kept plan).
/// Nor with free time: mintime_docking's straight-line start, settled 10 %
/// above the best after 9 iterations, ends 0.18 % below the others.
pub(super) const SETTLED_KKT: f64 = 0.03;

/// Which of the drop rules that can lose a late winner apply: the settled
/// one ([`SETTLED_MARGIN`]; not with rate limits or free time) and the
/// too-slow one ([`Why::Slow`]; not with rate limits: there it left
/// seed20261212/random_0 and random_18 of `examples/rates.rs`'s tight
/// mode 20 % and 2.7 % costlier, docs/benchmarks.md, session 21).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rules {
    pub settled: bool,
    pub slow: bool,
}

impl Rules {
    /// Only the rules that apply everywhere.
    #[cfg(test)]
    pub const NONE: Rules = Rules {
        settled: false,
        slow: false,
    };

    /// The rules for `scenario`.
    fn of(scenario: &Scenario) -> Rules {
        let rates = scenario.limits.has_rates();
        Rules {
            settled: !rates && scenario.horizon.free_time.is_none(),
            slow: !rates,
        }
    }
}

/// A start that was stopped, and why.
#[derive(Debug, Clone, Copy)]
pub(super) struct Dropped {
    pub kind: InitialGuess,
    /// Iterations it had spent.
    pub iterations: usize,
    pub why: Why,
}

/// Why a start was stopped.
#[derive(Debug, Clone, Copy)]
pub(super) enum Why {
    /// Its reference cost `cost`, more than [`DROP_MARGIN`] above the best
    /// standing cost `best`.
    Behind { cost: f64, best: f64 },
    /// Its reference cost `cost`, more than [`SETTLED_MARGIN`] above the
    /// best standing cost `best`, with the relative KKT residual `kkt` (at
    /// most [`SETTLED_KKT`]).
    Settled { cost: f64, best: f64, kkt: f64 },
    /// Without a feasible point yet, its reference cost `cost`, above the
    /// verified plan `best` of a finished start, and fell by `descent` per
    /// accepted step (over its last [`super::solver::DESCENT_STEPS`]
    /// accepted optimality steps): at that rate it would not reach `best`
    /// in the `left` iterations it had left (or it did not fall).
    Slow {
        cost: f64,
        best: f64,
        descent: f64,
        left: usize,
    },
    /// It had no feasible point yet when another start had finished with
    /// a verified plan.
    Unfeasible,
}

impl Why {
    /// The same reason with its costs multiplied by `unit` (the user's
    /// units, `super::units`).
    pub fn in_units(self, unit: f64) -> Why {
        match self {
            Why::Behind { cost, best } => Why::Behind {
                cost: cost * unit,
                best: best * unit,
            },
            Why::Settled { cost, best, kkt } => Why::Settled {
                cost: cost * unit,
                best: best * unit,
                kkt,
            },
            Why::Slow {
                cost,
                best,
                descent,
                left,
            } => Why::Slow {
                cost: cost * unit,
                best: best * unit,
                descent: descent * unit,
                left,
            },
            Why::Unfeasible => Why::Unfeasible,
        }
    }
}

/// What the race gave: each finished start's result, and the dropped ones.
pub(super) struct Raced {
    pub finished: Vec<(InitialGuess, SolveResult)>,
    pub dropped: Vec<Dropped>,
}

/// One start in the race.
struct Lane<'a, 'c> {
    kind: InitialGuess,
    run: Option<Run<'a, 'c>>,
    result: Option<SolveResult>,
}

impl schedule::Advance for Lane<'_, '_> {
    fn kind(&self) -> InitialGuess {
        self.kind
    }

    /// One iteration, with `grant` more iterations in its budget first; a
    /// run that ends is finished at once. Returns what the drop rule reads
    /// of the lane after it.
    fn advance(&mut self, started: Instant, grant: usize) -> Snap {
        if let Some(run) = self.run.as_mut() {
            run.grant(grant);
            if let Some(end) = run.advance() {
                if let Some(run) = self.run.take() {
                    self.result = Some(run.finish(end, started));
                }
            }
        }
        self.snap()
    }
}

impl Lane<'_, '_> {
    fn snap(&self) -> Snap {
        match (&self.run, &self.result) {
            (Some(run), _) => Snap::Running {
                standing: run.standing(),
                spent: run.spent(),
                feasible: run.has_feasible(),
            },
            (None, r) => Snap::Finished {
                verified: r.as_ref().filter(|r| r.success).map(|r| r.cost),
                spent: r.as_ref().map_or(0, |r| r.iterations),
            },
        }
    }
}

/// What the drop rule reads of a lane after a round.
#[derive(Debug, Clone, Copy)]
enum Snap {
    /// Still running: where it stands ([`Run::standing`]), the
    /// iterations it has spent, and whether it has seen a feasible point.
    Running {
        standing: Option<Standing>,
        spent: usize,
        feasible: bool,
    },
    /// Ended in this round or before: its verified plan's cost, if any,
    /// and the iterations it spent in all.
    Finished { verified: Option<f64>, spent: usize },
}

impl Snap {
    /// The standing of a running start once it has taken enough
    /// optimality steps.
    fn running(&self) -> Option<Standing> {
        match self {
            Snap::Running {
                standing: Some(s), ..
            } if s.steps >= DROP_AFTER && s.cost.is_finite() => Some(*s),
            _ => None,
        }
    }

    /// The cost a lane stands at for the others: a running start's
    /// [`Snap::running`], or a finished start's verified plan's.
    fn standing(&self) -> Option<f64> {
        match self {
            Snap::Running { .. } => self.running().map(|s| s.cost),
            Snap::Finished { verified, .. } => *verified,
        }
    }
}

/// Run the starts `kinds` of `scenario` side by side, start `i` within
/// `budgets[i]`, dropping those that fall behind.
pub(super) fn race(
    scenario: &Scenario,
    kinds: &[InitialGuess],
    budgets: &[Budget],
    started: Instant,
) -> Result<Raced, PlanError> {
    let starts = kinds
        .par_iter()
        .zip(budgets.par_iter())
        .map(|(&kind, &b)| {
            let mut sc = scenario.clone();
            sc.solver.initial_guess = kind;
            prepare(&sc, None, started, b)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let set = &scenario.solver;
    let (problems, inits): (Vec<_>, Vec<_>) = starts
        .into_iter()
        .map(|s| (s.problem, (s.init, s.history, s.used)))
        .unzip();
    let lanes: Vec<Lane> = problems
        .iter()
        .zip(inits)
        .zip(kinds.iter().zip(budgets))
        .map(|((p, (init, history, used)), (&kind, &b))| Lane {
            kind,
            run: Some(Run::new(p, set, init, b, history, used)),
            result: None,
        })
        .collect();
    let shares = budgets.iter().map(|b| b.iterations).collect();
    let raced = schedule::run(lanes, shares, Rules::of(scenario), started);
    Ok(Raced {
        finished: raced
            .kept
            .into_iter()
            .filter_map(|l| l.result.map(|r| (l.kind, r)))
            .collect(),
        dropped: raced.dropped,
    })
}

/// The cheapest verified plan of a start of `snaps` (the lanes after a
/// round, `None`: dropped before) that has finished.
fn best_verified(snaps: &[Option<Snap>]) -> Option<f64> {
    snaps
        .iter()
        .flatten()
        .filter_map(|s| match s {
            Snap::Finished { verified, .. } => *verified,
            Snap::Running { .. } => None,
        })
        .min_by(f64::total_cmp)
}

/// Whether a start standing at `s`, with no feasible point yet, cannot
/// reach the cost `best` of a finished start's verified plan at the rate
/// its cost fell over its last [`super::solver::DESCENT_STEPS`] accepted optimality steps
/// (per step), in the iterations it has left, or its cost did not fall
/// ([`Why::Slow`]). A heuristic: such a start entered the optimality phase
/// early (within [`super::phases::OPTIMALITY_FROM`] of feasibility) and still has
/// to become feasible, which the cost's descent does not measure. Only
/// starts without a feasible point: grants decided after a plan is
/// verified do not go to those (`race/schedule.rs`; one decided before
/// still arrives two rounds later, and none was pending at any drop
/// measured), so `left` is what they have
/// (less the restoration's reserve, which a nearly feasible start keeps
/// in hand); on the costed example's 210 problems every start the rule
/// stopped was such a start (session 21).
fn too_slow(s: &Standing, best: f64) -> bool {
    match s.descent {
        Some(d) if s.cost > best => d <= 0.0 || (s.cost - best) / d > s.left as f64,
        _ => false,
    }
}

/// The drop rule after a round: of the lanes still in the race (`None`:
/// dropped before), which running ones stop (with the iterations each
/// has spent) and why ([`Runner::verdict`]): more than the margin above
/// the best; with `rules.settled`, settled more than [`SETTLED_MARGIN`]
/// above it; with `rules.slow`, without a feasible point and too slow to
/// reach a finished start's verified plan ([`too_slow`]); or, once a start
/// has a verified plan, without a feasible point outside the optimality
/// phase.
fn drop_rule(snaps: &[Option<Snap>], rules: Rules) -> Vec<(usize, usize, Why)> {
    let best = snaps
        .iter()
        .flatten()
        .filter_map(Snap::standing)
        .min_by(f64::total_cmp);
    let verified = best_verified(snaps);
    let mut out = Vec::new();
    for (i, snap) in snaps.iter().enumerate() {
        let Some(Snap::Running {
            standing,
            spent,
            feasible,
        }) = snap
        else {
            continue;
        };
        let running = snap.and_then(|s| s.running());
        let lane = Runner {
            running,
            feasible: *feasible,
            in_optimality: standing.is_some(),
        };
        if let Some(why) = lane.verdict(best, verified, rules) {
            out.push((i, *spent, why));
        }
    }
    out
}

/// What the drop rule reads of one running start.
struct Runner {
    /// Its standing once it has taken enough optimality steps.
    running: Option<Standing>,
    feasible: bool,
    in_optimality: bool,
}

impl Runner {
    /// Why it stops, given the best standing cost `best` and the cheapest
    /// finished start's verified plan `verified`; `None`: it runs on.
    fn verdict(&self, best: Option<f64>, verified: Option<f64>, rules: Rules) -> Option<Why> {
        if let (Some(s), Some(best)) = (self.running, best) {
            if s.cost > (1.0 + DROP_MARGIN) * best {
                return Some(Why::Behind { cost: s.cost, best });
            }
            if let Some(kkt) = s.kkt.filter(|&k| k <= SETTLED_KKT) {
                if rules.settled && s.cost > (1.0 + SETTLED_MARGIN) * best {
                    return Some(Why::Settled {
                        cost: s.cost,
                        best,
                        kkt,
                    });
                }
            }
        }
        if let (Some(s), Some(plan)) = (self.running, verified) {
            if rules.slow && !self.feasible && too_slow(&s, plan) {
                let descent = s.descent.unwrap_or(0.0);
                let (cost, left) = (s.cost, s.left);
                return Some(Why::Slow {
                    cost,
                    best: plan,
                    descent,
                    left,
                });
            }
        }
        (verified.is_some() && !self.in_optimality && !self.feasible).then_some(Why::Unfeasible)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scp::solver::descent;

    /// A running start after enough optimality steps, without a feasible
    /// point unless `feasible`.
    fn start(cost: f64, descent: Option<f64>, left: usize, feasible: bool) -> Option<Snap> {
        Some(Snap::Running {
            standing: Some(Standing {
                cost,
                steps: DROP_AFTER + 5,
                kkt: Some(0.1),
                descent,
                left,
            }),
            spent: 40,
            feasible,
        })
    }

    fn running(cost: f64, descent: Option<f64>, left: usize) -> Option<Snap> {
        start(cost, descent, left, false)
    }

    fn finished(cost: f64) -> Option<Snap> {
        Some(Snap::Finished {
            verified: Some(cost),
            spent: 30,
        })
    }

    const ALL: Rules = Rules {
        settled: true,
        slow: true,
    };

    /// The descent over the last three of the accepted costs, per step.
    #[test]
    fn the_descent_is_over_the_last_three_accepted_steps() {
        assert_eq!(descent(&[5.0, 4.0, 3.0]), None);
        assert_eq!(descent(&[5.0, 4.0, 3.5, 2.0]), Some(1.0));
        assert_eq!(descent(&[9.0, 5.0, 4.0, 3.5, 2.0]), Some(1.0));
        assert_eq!(descent(&[1.0, 2.0, 2.0, 4.0]), Some(-1.0));
    }

    /// A start without a feasible point 1.0 above a finished plan, falling
    /// 0.01 a step, needs 100 more: dropped with 99 left, kept with 100; a
    /// rising or flat one is dropped; none before its descent is measured,
    /// or below the plan; the cheapest finished plan is the one to reach,
    /// and the margin's rule comes first.
    #[test]
    fn a_start_too_slow_to_reach_the_finished_plan_is_dropped() {
        let slow = |descent: Option<f64>, left: usize| {
            drop_rule(&[finished(10.0), running(11.0, descent, left)], ALL)
        };
        assert!(matches!(
            slow(Some(0.01), 99)[..],
            [(1, 40, Why::Slow { left: 99, .. })]
        ));
        assert!(slow(Some(0.01), 100).is_empty());
        assert!(matches!(
            slow(Some(-0.01), 400)[..],
            [(1, 40, Why::Slow { .. })]
        ));
        assert!(matches!(
            slow(Some(0.0), 400)[..],
            [(1, 40, Why::Slow { .. })]
        ));
        assert!(slow(None, 0).is_empty(), "no descent measured yet");
        let below = drop_rule(&[finished(10.0), running(9.0, Some(0.0), 10)], ALL);
        assert!(below.is_empty());
        let two = drop_rule(
            &[
                finished(10.5),
                finished(10.0),
                running(11.0, Some(0.01), 60),
            ],
            ALL,
        );
        assert!(
            matches!(two[..], [(2, 40, Why::Slow { best, .. })] if best.to_bits() == 10.0f64.to_bits()),
            "{two:?}"
        );
        let far = drop_rule(&[finished(10.0), running(16.0, Some(0.0), 10)], ALL);
        assert!(matches!(far[..], [(1, 40, Why::Behind { .. })]), "{far:?}");
    }

    /// The too-slow rule needs a finished start's verified plan, and spares
    /// a start that has seen a feasible point.
    #[test]
    fn the_too_slow_rule_spares_feasible_and_unfinished_starts() {
        let feasible = drop_rule(&[finished(10.0), start(11.0, Some(0.01), 10, true)], ALL);
        assert!(feasible.is_empty(), "{feasible:?}");
        let unverified = [
            Some(Snap::Finished {
                verified: None,
                spent: 30,
            }),
            running(11.0, Some(0.0), 10),
        ];
        assert!(drop_rule(&unverified, ALL).is_empty());
        // another running start is not a finished plan
        let unfinished = drop_rule(
            &[running(10.0, Some(0.5), 10), running(11.0, Some(0.0), 10)],
            ALL,
        );
        assert!(unfinished.is_empty(), "{unfinished:?}");
    }

    /// Once a start has a verified plan, a start outside the optimality
    /// phase stops if it has seen no feasible point, and runs on if it has
    /// (fallen back to the feasibility phase with one in hand); before any
    /// plan is verified, neither stops.
    #[test]
    fn only_starts_without_a_feasible_point_stop_outside_the_optimality_phase() {
        let outside = |feasible: bool| {
            Some(Snap::Running {
                standing: None,
                spent: 12,
                feasible,
            })
        };
        let searching = drop_rule(&[finished(10.0), outside(false)], ALL);
        assert!(
            matches!(searching[..], [(1, 12, Why::Unfeasible)]),
            "{searching:?}"
        );
        let fallen_back = drop_rule(&[finished(10.0), outside(true)], ALL);
        assert!(fallen_back.is_empty(), "{fallen_back:?}");
        let early = drop_rule(&[running(10.0, Some(0.5), 10), outside(false)], ALL);
        assert!(early.is_empty(), "{early:?}");
    }

    /// With free time the too-slow rule applies and the settled one does
    /// not; with rate limits neither.
    #[test]
    fn the_rules_follow_rate_limits_and_free_time() {
        let snaps = [finished(10.0), running(11.0, Some(0.01), 10)];
        assert!(
            drop_rule(&snaps, Rules::NONE).is_empty(),
            "with rate limits"
        );
        let mut sc = Scenario::from_json(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../scenarios/mintime_docking.json"
            ))
            .expect("reads"),
        )
        .expect("loads");
        assert!(sc.horizon.free_time.is_some());
        let free = Rules::of(&sc);
        assert_eq!((free.settled, free.slow), (false, true), "free time");
        assert!(matches!(
            drop_rule(&snaps, free)[..],
            [(1, 40, Why::Slow { .. })]
        ));
        sc.limits.thrust_rate = Some(4000.0);
        assert_eq!(Rules::of(&sc), Rules::NONE, "rates");
        // settled: the KKT residual at most SETTLED_KKT, above the margin
        let mut calm = start(11.5, Some(1.0), 100, true);
        if let Some(Snap::Running {
            standing: Some(st), ..
        }) = calm.as_mut()
        {
            st.kkt = Some(SETTLED_KKT);
        }
        assert!(drop_rule(&[finished(10.0), calm], free).is_empty());
        let settled = drop_rule(&[finished(10.0), calm], ALL);
        assert!(
            matches!(settled[..], [(1, 40, Why::Settled { .. })]),
            "{settled:?}"
        );
    }
}
