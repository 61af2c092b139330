//! One SCP run from one initial trajectory: the loop state in [`Run`] and
//! the loop itself as a sequence of named steps.
//!
//! Each iteration: check the budget (keeping iterations in hand for a
//! restoration), solve the subproblem at the reference ([`take_step`]),
//! judge the step by the phase's rule, record it, take it, and let the
//! phase decide what comes next (move the trust weight and penalty, change
//! phase, or stop). After the loop, [`Run::finish`] restores a nearly
//! feasible final iterate, picks the best feasible one seen and reports.
//!
//! Owns: the loop state and its transitions. The subproblem, the step, the
//! merit, the weights' policies, the exit tests and the diagnosis live in
//! their own files and are only called from here.

use boat_dynamics::NX;
use std::time::Instant;

use clarabel::solver::SolverStatus;

use super::coast;
use super::context::Ctx;
use super::curvature::starts_hold;
use super::diagnose::diagnose;
use super::kkt::{kkt_residual, Fit};
use super::merit::Weights;
use super::phases::{Filter, Phase, Progress, Verdict, OPTIMALITY_FROM};
use super::qp::QpSolver;
use super::restore::{restorable, restore, RESTORE_STEPS};
use super::rows::{clearance_rows, ClearanceRow};
use super::sailable::sailable;
use super::step::{take_step, Iterate, Outcome, Step};
use super::thrust::{self, THRUST_FROM};
use super::trust::{max_dynamics_dual, Penalty, TrustRegion};
use crate::budget::{Budget, Stop};
use crate::guess::Guess;
use crate::result::{IterationRecord, SolveResult, SolveStatus};
use crate::scenario::Problem;
use crate::settings::SolverSettings;

/// Subproblems that may fail in a row before the run gives up.
const MAX_FAILURES: usize = 5;

/// Why the loop stopped.
pub(super) struct End {
    status: SolveStatus,
    message: String,
}

impl End {
    fn new(status: SolveStatus, message: String) -> End {
        End { status, message }
    }
}

/// The facts of one solved subproblem that the phase decisions read.
struct Review {
    verdict: Verdict,
    predicted: f64,
    ratio: f64,
    /// Merit of the reference under the step's weights.
    m_ref: f64,
    /// Largest dual of the dynamics rows.
    zmax: f64,
    /// Largest dual of the goal and clearance rows on the penalty's scale.
    slack_dual: f64,
    /// The candidate's relative KKT residual.
    kkt: Option<f64>,
}

/// How the optimality phase was entered before the run was feasible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Early {
    /// Not (yet): from a feasible point, or not entered.
    No,
    /// Within [`OPTIMALITY_FROM`] of feasible.
    Entered,
    /// Entered so and settled infeasible: back to the feasibility phase,
    /// which now runs until the run is feasible.
    FellBack,
}

/// The KKT residual above which a plan restored at the stopping test is
/// not returned but optimized on, once ([`Run::resume_from`]). Chosen on
/// the costed problems of `examples/costed.rs`, seeds 20261212 and 7, 99
/// and 2027: at 1e-1 only seed2027/random_16 goes on (0.94 -> 5.1e-3,
/// 0.60 % cheaper, 31 more iterations over the 85 problems); 1e-2 also
/// went on from plans restored at 2e-2 to 4e-2, for 2.5-3 % more
/// iterations and one plan 0.17 % cheaper. Checked on seeds 13 and 2031,
/// 11 and 2029, 5 and 2030: no change; docs/benchmarks.md, session 14.
/// Since the re-aimed coasting steps (session 23) 1e-2: their steps after a
/// re-aim can end a hair infeasible, and harbor_polygons' obstacle-aware
/// start then returned a restored plan at 4.6e-2 (at 1e-2 it goes on to
/// 7.6e-5, 70.5206 -> 70.4937); on seeds 20261212 and 7, 99 and 2027, 13
/// and 2031: 2466 -> 2488, 2564 -> 2601, 2901 -> 2925 iterations, no plan
/// costlier, the checker's largest residual 4.6e-2 -> 7.3e-3, 4.6e-2 ->
/// 1.0e-2, 6.2e-2 -> 5.7e-2.
const RESUME_ABOVE: f64 = 1e-2;

/// What replaced the last accepted iterate as the plan to return.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Restored {
    /// A feasibility restoration at the stopping test (the converged
    /// message says so).
    AtStop,
    /// A feasibility restoration after the loop, next to the last iterate.
    AfterLoop,
    /// The cheapest feasible iterate seen.
    BestFeasible,
}

/// Where a run in the optimality phase stands ([`Run::standing`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Standing {
    /// The reference's cost.
    pub cost: f64,
    /// Steps the optimality phase has accepted.
    pub steps: usize,
    /// The reference's relative KKT residual (`None` where it could not
    /// be measured).
    pub kkt: Option<f64>,
    /// How much the cost fell per accepted optimality step over the last
    /// [`DESCENT_STEPS`] of them ([`descent`]; `None` before
    /// `DESCENT_STEPS + 1` were accepted since the phase began, fell back
    /// to feasibility or went on from a restored plan).
    pub descent: Option<f64>,
    /// Iterations left in the run's budget.
    pub left: usize,
}

/// Accepted optimality steps over which [`Standing::descent`] is measured,
/// for the race's too-slow rule. Chosen on replays of the starts'
/// histories (`benches/drop_replay.py --slow W`): over 2 steps the rule
/// lost seed2029/random_20's best plan (+6.4 %), over 5 it saved fewer
/// iterations (docs/benchmarks.md, session 21).
pub(super) const DESCENT_STEPS: usize = 3;

/// The cost's fall per step over the last [`DESCENT_STEPS`] of `costs`
/// (the accepted optimality references' costs, oldest first); `None`
/// with fewer than `DESCENT_STEPS + 1` of them.
pub(super) fn descent(costs: &[f64]) -> Option<f64> {
    let n = costs.len();
    (n > DESCENT_STEPS)
        .then(|| (costs[n - 1 - DESCENT_STEPS] - costs[n - 1]) / DESCENT_STEPS as f64)
}

/// The state of one run.
pub(super) struct Run<'a, 'c> {
    ctx: Ctx<'a>,
    budget: Budget<'c>,
    /// Iterations spent before this run (an earlier phase of `two_phase`).
    prior: usize,
    /// The reference trajectory.
    cur: Iterate,
    /// Its clearance rows.
    rows: Vec<ClearanceRow>,
    phase: Phase,
    /// Iterations of the current phase.
    phase_iters: usize,
    trust: TrustRegion,
    penalty: Penalty,
    /// Duals of the last accepted subproblem, for the curvature.
    duals: Option<Vec<f64>>,
    qp: QpSolver,
    /// Subproblems solved by this run, restoration steps included.
    used: usize,
    /// Subproblems failed in a row.
    failures: usize,
    progress: Progress,
    /// The cheapest feasible iterate seen.
    best_feasible: Option<Iterate>,
    /// The optimality phase's filter.
    filter: Filter,
    /// Steps the optimality phase has accepted.
    accepted_optimal: usize,
    /// The costs of the last `DESCENT_STEPS + 1` references the optimality
    /// phase accepted since it began or went on from a restored plan.
    accepted_costs: Vec<f64>,
    /// The reference's relative KKT residual, where its step measured one.
    ref_kkt: Option<f64>,
    /// What replaced the last accepted iterate, if anything did (the
    /// message then gives the returned plan's KKT residual: the stopping
    /// test saw another point).
    restored: Option<Restored>,
    /// Whether the optimality phase has gone on once from a plan restored
    /// at its stopping test ([`Run::resume_from`]).
    resumed: bool,
    /// Whether the optimality phase began before the run was feasible.
    early: Early,
    history: Vec<IterationRecord>,
}

/// Run SCP on `p` from `init` within `budget`; `history` and `prior` carry
/// an earlier phase's iterations, which count against `budget` and in the
/// result's.
pub(super) fn run(
    p: &Problem,
    set: &SolverSettings,
    init: Guess,
    started: Instant,
    budget: Budget,
    history: Vec<IterationRecord>,
    prior: usize,
) -> SolveResult {
    let mut r = Run::new(p, set, init, budget, history, prior);
    let end = loop {
        if let Some(end) = r.advance() {
            break end;
        }
    };
    r.finish(end, started)
}

/// Why the optimality phase stops, for the message: the KKT residual met
/// the optimality tolerance, or the cost settled (with the residual it
/// left), or the model predicted no decrease.
fn stop_reason(optimal: bool, settled: bool, kkt: Option<f64>) -> String {
    match (optimal, settled, kkt) {
        (true, _, Some(r)) => format!("KKT residual {r:.1e}"),
        (false, true, Some(r)) => format!("cost settled, KKT residual {r:.1e}"),
        (false, true, None) => "cost settled".to_string(),
        _ => "no decrease predicted".to_string(),
    }
}

/// The weights of the next subproblem in `phase`.
fn weights<'d>(
    phase: Phase,
    trust: &TrustRegion,
    penalty: &Penalty,
    duals: Option<&'d [f64]>,
) -> Weights<'d> {
    let with_cost = phase.with_cost();
    Weights {
        trust: trust.weight,
        lambda: penalty.lambda,
        soft: phase.soft(),
        with_cost,
        duals: if with_cost { duals } else { None },
        goal_prices: None,
        goal_pins: [None; NX],
    }
}

impl<'a, 'c> Run<'a, 'c> {
    /// A run on `p` from `init` within `budget`; `history` and `prior`
    /// carry an earlier phase's iterations, which count against `budget`
    /// (the run may spend what is left) and in the result's.
    pub fn new(
        p: &'a Problem,
        set: &'a SolverSettings,
        init: Guess,
        budget: Budget<'c>,
        history: Vec<IterationRecord>,
        prior: usize,
    ) -> Run<'a, 'c> {
        let ctx = Ctx::new(p, set);
        // a fixed duration is the scenario's; a free one starts where the
        // guess was timed (`solve_within` timed it for `p.dt()`)
        let dt = match (p.free_time(), init.dt) {
            (Some((lo, hi)), Some(dt)) => dt.clamp(lo, hi),
            _ => p.dt(),
        };
        // the rates are hard: a guess that breaks them starts where it keeps them
        let mut inputs = init.inputs;
        crate::rates::project(&p.scenario, &mut inputs, dt);
        let cur = Iterate::new(&ctx, init.states, inputs, dt);
        let rows = clearance_rows(&ctx, &cur);
        Run {
            ctx,
            budget: budget.with_iterations(budget.iterations.saturating_sub(prior)),
            prior,
            cur,
            rows,
            phase: Phase::Feasibility,
            phase_iters: 0,
            trust: TrustRegion::new(set.trust_weight),
            penalty: Penalty::new(set.penalty),
            duals: None,
            qp: QpSolver::default(),
            used: 0,
            failures: 0,
            progress: Progress::new(),
            best_feasible: None,
            filter: Filter::default(),
            accepted_optimal: 0,
            accepted_costs: Vec::new(),
            ref_kkt: None,
            restored: None,
            resumed: false,
            early: Early::No,
            history,
        }
    }

    /// Iterations spent so far, earlier phases included.
    pub fn spent(&self) -> usize {
        self.prior + self.used
    }

    /// One iteration, unless the budget is spent; `Some` when the loop
    /// ends (then [`Run::finish`] gives the answer).
    pub fn advance(&mut self) -> Option<End> {
        self.check_budget().or_else(|| self.iterate())
    }

    /// `extra` more iterations for this run (a race passes on what the
    /// starts it stopped left unspent).
    pub fn grant(&mut self, extra: usize) {
        self.budget.iterations += extra;
    }

    /// Whether the run has seen a feasible iterate.
    pub fn has_feasible(&self) -> bool {
        self.best_feasible.is_some()
    }

    /// In the optimality phase, where the reference stands; `None` before it.
    pub fn standing(&self) -> Option<Standing> {
        let descent = descent(&self.accepted_costs);
        (self.phase == Phase::Optimality).then_some(Standing {
            cost: self.cur.eval.cost,
            steps: self.accepted_optimal,
            kkt: self.ref_kkt,
            descent,
            left: self.budget.iterations.saturating_sub(self.used),
        })
    }

    /// Iterations kept in hand: a nearly feasible costed iterate keeps a few
    /// for the feasibility restoration after the loop.
    fn reserve(&self) -> usize {
        if self.phase == Phase::Optimality
            && self.budget.iterations > 4 * RESTORE_STEPS
            && restorable(&self.ctx, &self.cur)
        {
            RESTORE_STEPS
        } else {
            0
        }
    }

    /// Stop if the budget (less the reserve) is spent.
    fn check_budget(&self) -> Option<End> {
        let reserve = self.reserve();
        let end = match self.budget.stop(self.used + reserve)? {
            Stop::Cancelled => End::new(
                SolveStatus::Cancelled,
                format!("cancelled after {} iterations", self.spent()),
            ),
            Stop::TimeLimit => End::new(
                SolveStatus::TimeLimit,
                format!(
                    "time limit of {} s reached after {} iterations",
                    boat_dynamics::number(self.budget.time_limit),
                    self.spent()
                ),
            ),
            Stop::Iterations => End::new(SolveStatus::MaxIterations, self.limit_message(reserve)),
        };
        Some(end)
    }

    /// Which iteration limit was reached.
    fn limit_message(&self, reserve: usize) -> String {
        let max = self.ctx.set.max_iterations;
        let share = self.prior + self.budget.iterations;
        let message = if share < max {
            format!("this start's share ({share}) of the iteration limit of {max} spent")
        } else {
            format!("iteration limit of {max} reached")
        };
        if reserve > 0 {
            format!("{message} (the last {RESTORE_STEPS} kept for a feasibility restoration)")
        } else {
            message
        }
    }

    /// One iteration: solve, judge, record, take, decide.
    fn iterate(&mut self) -> Option<End> {
        self.used += 1;
        self.phase_iters += 1;
        let it = self.history.len() + 1;
        let w = weights(
            self.phase,
            &self.trust,
            &self.penalty,
            self.duals.as_deref(),
        );
        let m_ref = w.merit(&self.ctx, &self.cur.eval);
        let time_left = self.budget.time_left();
        let outcome = take_step(
            &self.ctx,
            &self.cur,
            &self.rows,
            &w,
            &mut self.qp,
            time_left,
        );
        let st = match outcome {
            Err(msg) => return Some(End::new(SolveStatus::NumericalError, msg)),
            Ok(Outcome::Failed(qstatus, qtime)) => return self.on_failure(it, qstatus, qtime),
            Ok(Outcome::Step(st)) => *st,
        };
        self.failures = 0;
        let verdict = self.judge(&st, m_ref);
        let accepted = verdict.accepted();
        self.record(it, &st, accepted);
        let review = Review {
            verdict,
            predicted: st.predicted,
            ratio: st.ratio,
            m_ref,
            zmax: max_dynamics_dual(&st.duals, self.ctx.p.steps()),
            slack_dual: st.slack_dual,
            kkt: st.kkt,
        };
        if accepted {
            self.take(st);
            if self.phase == Phase::Optimality {
                self.accepted_optimal += 1;
                if self.accepted_costs.len() > DESCENT_STEPS {
                    self.accepted_costs.remove(0);
                }
                self.accepted_costs.push(self.cur.eval.cost);
            }
        }
        let feas = self.ctx.feasible(&self.cur.eval);
        self.remember(feas);
        match self.phase {
            Phase::Feasibility | Phase::Diagnosis => self.after_ptr_step(&review, feas),
            Phase::Optimality => self.after_optimality_step(&review, feas),
        }
    }

    /// Judge a step: by the phase's merit rule, else (optimality) by the filter.
    fn judge(&mut self, st: &Step, m_ref: f64) -> Verdict {
        let tiny = 1e-9 * (1.0 + m_ref.abs());
        if self.phase.accepts(st, tiny) {
            return Verdict::Merit;
        }
        let cand = (self.ctx.violation(&st.cand.eval), st.cand.eval.cost);
        let cur = (self.ctx.violation(&self.cur.eval), self.cur.eval.cost);
        if self.phase == Phase::Optimality && self.filter.admit(cand, cur) {
            Verdict::Filter
        } else {
            Verdict::Rejected
        }
    }

    /// Clarabel failed on the subproblem: record it, and retry with a
    /// smaller region and a fresh solver, or stop.
    fn on_failure(&mut self, it: usize, qstatus: SolverStatus, qtime: f64) -> Option<End> {
        self.failures += 1;
        self.history.push(IterationRecord {
            iteration: it,
            cost: self.cur.eval.cost,
            defect: self.cur.eval.max_defect,
            violation: self.ctx.violation(&self.cur.eval),
            trust_weight: self.trust.weight,
            penalty: self.penalty.lambda,
            ratio: f64::NAN,
            accepted: false,
            subproblem_status: format!("{qstatus:?}"),
            subproblem_time: qtime,
            kkt: None,
        });
        if self.ctx.set.verbose {
            eprintln!(
                "iter {it:3} {:11} subproblem failed ({qstatus:?}) at trust {:9.2e}, qp {:.1} ms",
                self.phase.name(),
                self.trust.weight,
                qtime * 1e3
            );
        }
        if matches!(qstatus, SolverStatus::MaxTime) {
            let message = format!(
                "time limit of {} s reached inside a subproblem",
                self.budget.time_limit
            );
            return Some(End::new(SolveStatus::TimeLimit, message));
        }
        if self.failures >= MAX_FAILURES {
            let message = format!(
                "the convex subproblem failed {} times in a row ({qstatus:?})",
                self.failures
            );
            return Some(End::new(SolveStatus::NumericalError, message));
        }
        self.trust.after_failure();
        self.qp.reset();
        None
    }

    /// Add the step to the history (and the verbose log).
    fn record(&mut self, it: usize, st: &Step, accepted: bool) {
        let note = self.ctx.thrust.then_some("thrust coordinates");
        let entry = st.record(
            &self.ctx,
            it,
            (self.trust.weight, self.penalty.lambda),
            accepted,
            note,
        );
        let viol = entry.violation;
        self.history.push(entry);
        if self.ctx.set.verbose {
            eprintln!(
                "iter {it:3} {:11} cost {:12.6e}  defect {:9.2e}  violation {:9.2e}  trust {:9.2e}  penalty {:9.2e}  ratio {:8.3}  {}  kkt {:9.2e}  qp {:.1} ms",
                self.phase.name(),
                st.cand.eval.cost * self.budget.cost_unit,
                st.cand.eval.max_defect,
                viol,
                self.trust.weight,
                self.penalty.lambda,
                st.ratio,
                if accepted { "accept" } else { "reject" },
                st.kkt.unwrap_or(f64::NAN),
                st.qtime * 1e3
            );
        }
    }

    /// At the optimality phase's stopping test (after its first accepted
    /// step): the reference's coasting steps aimed along the steepest
    /// thrust direction where thrust there pays for its fuel
    /// ([`coast::reaim`]); whether any was, and the phase goes on. Only at
    /// the test: re-aiming every step from a residual of 0.1, or from the
    /// phase's start, took fewer iterations but left plans up to 10 %
    /// costlier (docs/benchmarks.md, session 23).
    fn reaim_coasting(&mut self) -> bool {
        if self.phase != Phase::Optimality || self.accepted_optimal == 0 {
            return false;
        }
        match self.duals.as_deref().filter(|_| coast::applies(&self.ctx)) {
            Some(z) => {
                let changed = coast::reaim(&self.ctx, &mut self.cur, z) > 0;
                if changed {
                    // the residual that passed the test was not the re-aimed
                    // plan's (the race's settled rule reads it)
                    self.ref_kkt = None;
                }
                changed
            }
            None => false,
        }
    }

    /// The candidate becomes the reference.
    fn take(&mut self, st: Step) {
        self.cur = st.cand;
        self.ref_kkt = st.kkt;
        self.restored = None;
        self.duals = Some(st.duals);
        self.refresh_rows();
        self.progress.accepted_cost(self.cur.eval.cost);
    }

    /// The clearance rows of the reference, with the vertex rows where the
    /// phase has them: after every change of the reference or the phase.
    fn refresh_rows(&mut self) {
        self.rows = clearance_rows(&self.ctx, &self.cur);
    }

    /// Keep the cheapest feasible iterate and the violation seen.
    fn remember(&mut self, feas: bool) {
        if feas {
            self.keep_if_cheapest();
        }
        self.progress.violation(self.ctx.violation(&self.cur.eval));
    }

    /// Keep the reference if it is the cheapest feasible iterate seen; the
    /// callers pass only feasible references (a feasible step, a restored
    /// plan, which `restore_in` returns only once feasible).
    fn keep_if_cheapest(&mut self) {
        if self
            .best_feasible
            .as_ref()
            .is_none_or(|b| self.cur.eval.cost < b.eval.cost)
        {
            self.best_feasible = Some(self.cur.clone());
        }
    }

    /// After a feasibility or diagnosis step: converge, move to the
    /// optimality phase, to diagnosis, or declare the problem infeasible.
    fn after_ptr_step(&mut self, rv: &Review, feas: bool) -> Option<End> {
        self.trust.after_ptr_step(rv.ratio);
        let early = self.ctx.costed
            && self.phase == Phase::Feasibility
            && self.early == Early::No
            && self.ctx.violation(&self.cur.eval) <= OPTIMALITY_FROM;
        if feas || early {
            if !self.ctx.costed {
                return Some(self.converged(""));
            }
            if !feas {
                self.early = Early::Entered;
                self.progress.restart();
            }
            // the first costed subproblem gives the multipliers that the
            // penalty is then tied to
            self.penalty.reset();
            self.trust.enter_optimality();
            self.ctx.vertex_rows = true;
            self.duals = None;
            self.enter(Phase::Optimality);
            self.progress.clear_costs();
            self.filter.clear();
            return None;
        }
        if self.phase == Phase::Feasibility && self.progress.stalled(self.phase_iters) {
            self.enter(Phase::Diagnosis);
            self.progress.restart();
        } else if self.phase == Phase::Diagnosis && self.progress.diagnosed(self.phase_iters) {
            // SCP certifies only locally: no step from here lowers the
            // violation; `auto` tries other starts before it says so
            let message = format!(
                "infeasible after {} iterations (a local minimum of the constraint violation)",
                self.spent()
            );
            return Some(End::new(SolveStatus::Infeasible, message));
        }
        None
    }

    /// After an optimality step: move the weights, and converge (restoring
    /// feasibility if needed) or stop when the trust region collapsed.
    fn after_optimality_step(&mut self, rv: &Review, feas: bool) -> Option<End> {
        let lambda = self.penalty.lambda;
        self.trust.after_optimality_step(rv.verdict, rv.ratio);
        self.penalty.tie_to_duals(self.phase_iters == 1, rv.zmax);
        let stationary = rv.predicted.abs() <= 1e-9 * (1.0 + rv.m_ref.abs());
        let (tol, acc) = (self.ctx.set.optimality_tolerance, rv.verdict.accepted());
        // stationary to first order, and the model sees at most the
        // tolerance's share of the merit left to gain: a residual over a
        // large reduced gradient can pass while the cost still falls
        // (seed99/random_0 with backward Euler stopped 0.34 % above where
        // it settled; docs/benchmarks.md, session 12)
        let optimal = acc
            && self.stops_on_kkt()
            && rv.kkt.is_some_and(|r| r <= tol)
            && rv.predicted.abs() <= tol * (1.0 + rv.m_ref.abs());
        let settled = acc && self.progress.settled(tol);
        let done = optimal || settled || stationary;
        let why = stop_reason(optimal, settled, rv.kkt);
        if acc && starts_hold(rv.kkt, rv.ratio, self.trust.fraction()) {
            self.ctx.hold_inputs = true;
        }
        if !optimal && acc && rv.kkt.is_some_and(|r| r <= THRUST_FROM) && self.switch_to_thrust() {
            return None;
        }
        if done && self.reaim_coasting() {
            self.progress.clear_costs();
            return None;
        }
        if done && feas {
            return Some(self.converged(&format!(" ({why})")));
        }
        if done && !feas && rv.slack_dual >= 0.99 * lambda && self.penalty.raise() {
            // settled where the subproblem prefers a goal or clearance
            // violation to the cost: the slack's price (a fraction of the
            // penalty) is below the row's multiplier, and the merit then
            // settles on the violation; a higher penalty rather than a
            // restoration next to it
            self.progress.clear_costs();
            return None;
        }
        if done && restorable(&self.ctx, &self.cur) {
            if let Some(end) = self.restore_at_stop(&why) {
                return end;
            }
        }
        if done && !feas && self.stuck_early() {
            self.fall_back();
            return None;
        }
        if self.trust.collapsed() {
            // a plan a hair infeasible is restored after the loop
            // (`settle_final_iterate`), which says so if that fails;
            // seed7/harbour_0 returned a verified plan as numerical_error
            let status = if self.best_feasible.is_some() || restorable(&self.ctx, &self.cur) {
                SolveStatus::Converged
            } else {
                SolveStatus::NumericalError
            };
            let message = format!(
                "no further progress after {} iterations (trust region collapsed)",
                self.spent()
            );
            return Some(End::new(status, message));
        }
        None
    }

    /// Stopped (`why`) but a hair infeasible: restore next to the
    /// reference. `None` where the restoration failed; otherwise the run
    /// goes on from the restored plan (`Some(None)`, where
    /// [`Run::resume_from`] says so) or converges there.
    fn restore_at_stop(&mut self, why: &str) -> Option<Option<End>> {
        let r = self.restore()?;
        if self.resume_from(&r) {
            self.resume(r);
            return Some(None);
        }
        self.cur = r;
        self.restored = Some(Restored::AtStop);
        Some(Some(self.converged(&format!(
            " ({why}; with feasibility restoration)"
        ))))
    }

    /// Go on with the optimality phase from the restored plan `r`. It is
    /// feasible: the run has seen a feasible point, which the race's rules
    /// and the answer after the loop go by.
    fn resume(&mut self, r: Iterate) {
        self.cur = r;
        self.keep_if_cheapest();
        self.refresh_rows();
        self.progress.clear_costs();
        // the restoration moved the cost: the descent starts anew
        self.accepted_costs.clear();
        self.filter.clear();
    }

    /// Whether the KKT test may stop the optimality phase. Not with free
    /// time, where the residual is measured and reported only: stopping on
    /// it there saved 12 % of the iterations of the free-time benchmark
    /// (`cargo run --release --example benchmark -- 30 20261212 0 30`:
    /// 3134 -> 2746) but left 6 of 43 plans costlier, free/random_28 by
    /// 13 %: its straight-line start finished at 23 iterations instead of
    /// 31, and the race then stopped the astern start, still without a
    /// feasible point after 22, which alone converges at 27 to the
    /// cheapest plan (docs/benchmarks.md). Since the KKT stop also asks
    /// for a small predicted decrease, stopping on it saves 1.4 % there
    /// (3134 -> 3089) and leaves free/random_10 0.18 % costlier.
    fn stops_on_kkt(&self) -> bool {
        self.ctx.p.free_time().is_none()
    }

    /// Switch to thrust coordinates ([`super::thrust`]) where the run may
    /// and has not yet; whether it did. The cost-settling test counts
    /// from here.
    fn switch_to_thrust(&mut self) -> bool {
        if self.ctx.thrust || !thrust::usable(self.ctx.p, self.ctx.set) {
            return false;
        }
        self.ctx.use_thrust_coordinates();
        self.progress.clear_costs();
        if self.ctx.set.verbose {
            eprintln!("         optimality  thrust coordinates from here");
        }
        true
    }

    /// Whether an optimality phase entered before the run was feasible is
    /// stuck away from feasibility: too far for a restoration, and the
    /// violation no longer falling ([`Progress::stalled`]).
    fn stuck_early(&self) -> bool {
        self.early == Early::Entered
            && !restorable(&self.ctx, &self.cur)
            && self.progress.stalled(self.phase_iters)
    }

    /// Back from an optimality phase entered early and settled infeasible
    /// to the feasibility phase, at the settings' weights; the next entry
    /// waits for a feasible point.
    fn fall_back(&mut self) {
        self.early = Early::FellBack;
        // the costs of the early phase's infeasible references; the other
        // drop rules keep counting its accepted steps
        self.accepted_costs.clear();
        // the optimality phase's rows and hold start anew with it
        self.ctx.vertex_rows = false;
        self.ctx.hold_inputs = false;
        self.refresh_rows();
        self.trust = TrustRegion::new(self.ctx.set.trust_weight);
        self.penalty.reset();
        self.duals = None;
        self.progress.restart();
        self.enter(Phase::Feasibility);
    }

    /// Start `phase`.
    fn enter(&mut self, phase: Phase) {
        self.phase = phase;
        self.phase_iters = 0;
    }

    /// Converged now, with `note` after the iteration count.
    fn converged(&self, note: &str) -> End {
        let message = format!("converged in {} iterations{note}", self.spent());
        End::new(SolveStatus::Converged, message)
    }

    /// Whether to go on from `restored`, the plan a feasibility restoration
    /// gave at the stopping test, rather than return it: once per run,
    /// where its KKT residual is above [`RESUME_ABOVE`]. A stop on the cost
    /// settling can come after steps the filter took with a growing
    /// violation; the restoration then moves the plan far from where the
    /// test looked (seed2027/random_16 of `examples/costed.rs`: residual
    /// 8.6e-2 at the test, 0.94 returned; going on, 14.919 -> 14.829 at
    /// 5.1e-3).
    fn resume_from(&mut self, restored: &Iterate) -> bool {
        if self.resumed {
            return false;
        }
        let far = kkt_residual(&self.ctx, restored, Fit::Fast).is_some_and(|r| r > RESUME_ABOVE);
        self.resumed = far;
        far
    }

    /// A feasibility restoration from the reference.
    fn restore(&mut self) -> Option<Iterate> {
        restore(
            &self.ctx,
            &self.cur,
            &mut self.qp,
            &self.budget,
            &mut self.used,
            &mut self.history,
        )
    }

    /// The answer: restore a nearly feasible final iterate cheaper than any
    /// feasible one seen, else the cheapest feasible one; then verify,
    /// diagnose and report.
    pub fn finish(mut self, end: End, started: Instant) -> SolveResult {
        self.settle_final_iterate();
        let End {
            mut status,
            mut message,
        } = end;
        if status == SolveStatus::Infeasible {
            self.sail();
        }
        let success = self.ctx.feasible(&self.cur.eval);
        if status == SolveStatus::Converged && !success {
            status = SolveStatus::NumericalError;
            message = "the solver stopped on a trajectory that does not verify".into();
        }
        let diagnosis = if success {
            Vec::new()
        } else {
            diagnose(&self.ctx, &self.cur.eval)
        };
        // the diagnosis is explained once, by the solve that returns it
        if success && status != SolveStatus::Converged {
            message =
                format!("{message}; the returned trajectory is feasible but not proven optimal");
        }
        let kkt = if success && self.ctx.costed {
            kkt_residual(&self.ctx, &self.cur, Fit::Exact)
        } else {
            None
        };
        if let (Some(r), Some(at)) = (kkt, self.restored) {
            let how = match at {
                Restored::AtStop => "",
                Restored::AfterLoop => "; feasibility restored next to the last iterate",
                Restored::BestFeasible => "; the cheapest feasible iterate seen is returned",
            };
            message = format!("{message}{how}; the returned plan's KKT residual {r:.1e}");
        }
        let (p, e) = (self.ctx.p, &self.cur.eval);
        let n = p.steps();
        SolveResult {
            name: p.scenario.name.clone(),
            status,
            success,
            message,
            dt: self.cur.dt,
            times: (0..=n).map(|k| k as f64 * self.cur.dt).collect(),
            states: self
                .cur
                .xs
                .iter()
                .map(|x| [x[0], x[1], x[2], x[3], x[4], x[5]])
                .collect(),
            inputs: self.cur.us.iter().map(|u| [u[0], u[1]]).collect(),
            iterations: self.spent(),
            solve_time: started.elapsed().as_secs_f64(),
            cost: e.cost,
            max_defect: e.max_defect,
            min_clearance: e.min_clearance,
            min_swept_clearance: e.min_swept_clearance,
            kkt,
            diagnosis,
            history: self.history,
        }
    }

    /// After an infeasible verdict: replace the minimum-violation point by
    /// a plan the boat can sail, if one is found next to it (the solve
    /// that returns the verdict then looks for the closest one).
    fn sail(&mut self) {
        let plan = sailable(
            &self.ctx,
            &self.cur,
            &mut self.qp,
            &self.budget,
            &mut self.used,
            &mut self.history,
        );
        if let Some(p) = plan {
            self.cur = p;
            self.restored = None;
        }
    }

    /// Stopped on a nearly feasible costed iterate cheaper than any feasible
    /// one seen (by the iteration limit, which kept [`RESTORE_STEPS`] in
    /// hand, a collapsed trust region or failed subproblems; not after the
    /// time limit or a cancel): try to restore next to it. Then, on a
    /// costed problem, the cheapest feasible iterate seen is the answer.
    fn settle_final_iterate(&mut self) {
        let cheaper = self
            .best_feasible
            .as_ref()
            .is_none_or(|b| self.cur.eval.cost < b.eval.cost);
        if self.phase == Phase::Optimality && restorable(&self.ctx, &self.cur) && cheaper {
            if let Some(r) = self.restore() {
                self.cur = r;
                self.restored = Some(Restored::AfterLoop);
            }
        }
        if let Some(b) = self.best_feasible.take() {
            if !self.ctx.feasible(&self.cur.eval) || b.eval.cost < self.cur.eval.cost {
                self.cur = b;
                self.restored = Some(Restored::BestFeasible);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::budget::CancelToken;
    use crate::scenario::Scenario;

    /// The estuary from the obstacle-aware start (the straight-line one
    /// until its fuel plan's coasting steps were re-aimed, session 23)
    /// stops its optimality phase a hair infeasible, far from a KKT point, before any of its iterates
    /// was feasible; the restoration gives a feasible plan and the phase
    /// goes on from it. From then on the run has seen a feasible point (the
    /// race's rules and the answer after the loop go by it).
    #[test]
    fn a_start_resumed_from_a_restored_plan_has_seen_a_feasible_point() {
        let path = format!(
            "{}/../../scenarios/estuary.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let sc = Scenario::from_file(path).expect("scenario loads");
        let p = sc.resolve().expect("resolves");
        let set = sc.solver.clone();
        let cancel = CancelToken::new();
        let budget = Budget::new(Instant::now(), 600.0, set.max_iterations, &cancel);
        let init = crate::guess::obstacle_aware(&p);
        let mut r = Run::new(&p, &set, init, budget, Vec::new(), 0);
        loop {
            let before = (r.resumed, r.has_feasible());
            let end = r.advance();
            if !before.0 && r.resumed {
                assert!(
                    !before.1,
                    "a feasible point before the resume: the test shows nothing"
                );
                assert!(
                    r.ctx.feasible(&r.cur.eval),
                    "the resumed reference is feasible"
                );
                assert!(
                    r.has_feasible(),
                    "the restored plan is not counted as feasible"
                );
                return;
            }
            assert!(end.is_none(), "ended without resuming from a restored plan");
        }
    }
}
