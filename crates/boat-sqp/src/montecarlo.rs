//! Monte Carlo campaigns: many rollouts of one plan, each in its own water.
//!
//! The one idea: run `r` of a campaign is a pure function of the scenario,
//! the nominal plan, the campaign's settings and `r` ([`run_once`]); its
//! random numbers come from streams keyed by `(seed, r)`. So a campaign
//! can be cut into any chunks and spread over rayon threads or a cluster's
//! workers, and the outcomes, gathered in run order, are the same; the
//! [`Summary`] is computed from them alone.

use boat_dynamics::{number, State};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::noise::{Draws, NoiseSpec};
use crate::rollout::{Controller, Helm, Replan, Rollout};
use crate::verify::evaluate;
use crate::{solve, PlanError, Problem, Scenario, SolveResult, Transcription};

/// Least arrival tolerance per goal component, whatever the scenario's:
/// 0.5 m in position, 0.1 rad in heading, 0.2 m/s in speed, 0.1 rad/s in
/// turn rate (an exact goal cannot be met in noisy water).
pub const ARRIVAL_FLOOR: [f64; 6] = [0.5, 0.5, 0.1, 0.2, 0.2, 0.1];

/// Default fraction of the arrival tolerance the plans aim at: 0.3 in
/// position (the forward-Euler plan's position at the end is off the
/// sailed one by up to a few tenths of a metre after a hard stop), 0.7 in
/// the rest.
pub const AIM: [f64; 6] = [0.3, 0.3, 0.7, 0.7, 0.7, 0.7];

/// The least tolerance a goal weight is taken from (m, rad, m/s, rad/s):
/// an exact arrival tolerance weighs `1 / GOAL_WEIGHT_FLOOR`.
pub const GOAL_WEIGHT_FLOOR: f64 = 1e-3;

/// Largest number of runs in one campaign.
pub const MAX_RUNS: usize = 10_000_000;
/// Most RK4 substeps per plan step in a sailed run: far past any accuracy
/// the runs need (the default is 10), and 1e18 would sail for ever.
pub const MAX_SUBSTEPS: usize = 10_000;

/// Broad-phase margin of the clearance check, m: obstacles farther than
/// this from the hull's bounding circle are not measured.
const CLEARANCE_MARGIN: f64 = 3.0;

/// Stack of a campaign thread (the solver recurses in its geometry).
const STACK: usize = 8 << 20;

/// What a campaign runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// The controller every run sails under.
    pub controller: Controller,
    /// Number of runs, 1 ..= 10^7.
    pub runs: usize,
    /// The noise of every run.
    pub noise: NoiseSpec,
    /// Seed of the campaign's random streams.
    pub seed: u64,
    /// Arrival tolerance per goal component; `None`: the scenario's
    /// tolerance, at least [`ARRIVAL_FLOOR`].
    pub arrival: Option<[f64; 6]>,
    /// RK4 steps per plan step, >= 1.
    pub substeps: usize,
    /// Extra clearance the plan and every replan keep beyond the
    /// scenario's, m, >= 0 (contact is still judged at the scenario's).
    pub margin: f64,
    /// The plan and every replan aim within this fraction of the arrival
    /// tolerance (in place of the scenario's goal tolerance), 0 < aim <= 1.
    pub aim: [f64; 6],
    /// Keep each run's sailed positions (for pictures; costs 16 bytes a knot).
    pub keep_paths: bool,
}

impl Default for Campaign {
    fn default() -> Self {
        Campaign {
            controller: Controller::Mpc { replan_every: 2.0 },
            runs: 100,
            noise: NoiseSpec::default(),
            seed: 0,
            arrival: None,
            substeps: 10,
            margin: 0.25,
            aim: AIM,
            keep_paths: false,
        }
    }
}

impl Campaign {
    /// Reject bad values, naming the field and the value.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.controller.validate()?;
        self.noise.validate()?;
        if self.runs == 0 || self.runs > MAX_RUNS {
            return Err(PlanError::invalid(
                "runs",
                self.runs,
                &format!("must be within 1 ..= {MAX_RUNS}"),
            ));
        }
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(PlanError::invalid(
                "substeps",
                self.substeps,
                &format!("must be within 1 ..= {MAX_SUBSTEPS}"),
            ));
        }
        boat_dynamics::check_nonnegative("margin", self.margin)?;
        for (i, a) in self.aim.iter().enumerate() {
            if !(*a > 0.0 && *a <= 1.0) {
                return Err(PlanError::invalid(
                    &format!("aim[{i}]"),
                    number(*a),
                    "must be within (0, 1]",
                ));
            }
        }
        if let Some(a) = &self.arrival {
            for (i, v) in a.iter().enumerate() {
                boat_dynamics::check_nonnegative(&format!("arrival[{i}]"), *v)?;
            }
        }
        Ok(())
    }

    /// The scenario the plan and the replans are solved for: `sc` with
    /// `margin` more clearance, each goal tolerance `aim` times the arrival
    /// tolerance, and goal weights one over the arrival tolerance (a replan
    /// that cannot make the goal gives up as little of it as it can in
    /// units of the tolerance the run is judged by; with the default
    /// weights, a metre of position against a hundredth of a m/s, the
    /// last replans of fig6_upstream_slalom kept the position and ended
    /// 0.25-0.35 m/s off in speed).
    pub fn planning_scenario(&self, sc: &Scenario) -> Scenario {
        let tol = self.tolerance(sc);
        let mut s = sc.clone();
        s.clearance += self.margin;
        for i in 0..6 {
            s.goal_tolerance[i] = self.aim[i] * tol[i];
            s.solver.goal_weights[i] = 1.0 / tol[i].max(GOAL_WEIGHT_FLOOR);
        }
        s
    }

    /// The helm of `plan` (a solve of `planning`, this campaign's
    /// [`planning_scenario`](Campaign::planning_scenario) of `sc`) under the
    /// campaign's controller and substeps, for runs judged against `sc`'s
    /// arrival tolerance.
    fn helm<'a>(
        &self,
        planning: &'a Scenario,
        plan: &'a SolveResult,
        sc: &Scenario,
    ) -> Result<Helm<'a>, PlanError> {
        Helm::new(
            planning,
            plan,
            &self.controller,
            self.substeps,
            &self.tolerance(sc),
        )
    }

    /// The arrival tolerance of each goal component for `sc`.
    pub fn tolerance(&self, sc: &Scenario) -> [f64; 6] {
        self.arrival
            .unwrap_or_else(|| std::array::from_fn(|i| sc.goal_tolerance[i].max(ARRIVAL_FLOOR[i])))
    }
}

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Run index (its random streams).
    pub run: u64,
    /// Distance from the goal position at the end, m (over the given
    /// components of `x`, `y`).
    pub goal_error: f64,
    /// `|x_N[i] - goal[i]|` per component (0 where the goal leaves it free).
    pub goal_errors: [f64; 6],
    /// Smallest hull-obstacle distance over the sailed motion, m (`None`
    /// when no obstacle came within the broad-phase margin).
    pub min_clearance: Option<f64>,
    /// Whether the hull touched an obstacle.
    pub collision: bool,
    /// `sum |F| dt` of the delivered thrust, N s.
    pub fuel: f64,
    /// Whether the end is within the arrival tolerance of every goal component.
    pub arrived: bool,
    /// Arrived without contact.
    pub success: bool,
    /// The end state.
    pub end: [f64; 6],
    /// MPC replans.
    pub replans: Vec<Replan>,
    /// Sailed positions at the knots, if the campaign keeps them.
    pub path: Option<Vec<[f64; 2]>>,
}

/// What a campaign's outcomes add up to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of runs.
    pub runs: usize,
    /// Runs that succeeded.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// 95 % Wilson score interval of the success rate.
    pub interval: [f64; 2],
    /// Runs with contact.
    pub collisions: usize,
    /// Runs that arrived (contact or not).
    pub arrivals: usize,
    /// Median and 95th percentile of the goal position error, m.
    pub goal_error: [f64; 2],
    /// 5th percentile and median of the minimum clearance, m (runs that
    /// came near an obstacle; `None` when none did).
    pub min_clearance: Option<[f64; 2]>,
    /// Mean fuel, N s.
    pub fuel: f64,
    /// Replans over all runs.
    pub replans: usize,
    /// Replans that did not succeed (their goal missed the planning
    /// tolerance; the sailable ones still replaced the plan in hand).
    pub failed_replans: usize,
    /// Replans that were not used (the plan in hand was kept).
    pub rejected_replans: usize,
    /// Median and largest SCP iterations of a replan (0 without replans).
    pub replan_iterations: [f64; 2],
    /// Median and 95th percentile wall time of a replan, ms.
    pub replan_millis: [f64; 2],
}

/// The 95 % Wilson score interval of `successes` out of `n`.
pub fn wilson(successes: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054;
    let (nf, p) = (n as f64, successes as f64 / n as f64);
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// The `q`-quantile (0 ..= 1, nearest rank) of `v` (0 when empty).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let i = ((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1);
    v[i]
}

/// Sum up outcomes (in any order: the summary does not depend on it).
pub fn summarize(outcomes: &[RunOutcome]) -> Summary {
    let n = outcomes.len();
    let count = |f: fn(&RunOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let successes = count(|o| o.success);
    let mut goal: Vec<f64> = outcomes.iter().map(|o| o.goal_error).collect();
    let mut clear: Vec<f64> = outcomes.iter().filter_map(|o| o.min_clearance).collect();
    let replans: Vec<&Replan> = outcomes.iter().flat_map(|o| &o.replans).collect();
    let mut iters: Vec<f64> = replans.iter().map(|r| r.iterations as f64).collect();
    let mut millis: Vec<f64> = replans.iter().map(|r| r.millis).collect();
    let fuel = outcomes.iter().map(|o| o.fuel).sum::<f64>() / n.max(1) as f64;
    Summary {
        runs: n,
        successes,
        success_rate: successes as f64 / n.max(1) as f64,
        interval: wilson(successes, n),
        collisions: count(|o| o.collision),
        arrivals: count(|o| o.arrived),
        goal_error: [quantile(&mut goal, 0.5), quantile(&mut goal, 0.95)],
        min_clearance: (!clear.is_empty())
            .then(|| [quantile(&mut clear, 0.05), quantile(&mut clear, 0.5)]),
        fuel,
        replans: replans.len(),
        failed_replans: replans.iter().filter(|r| !r.success).count(),
        rejected_replans: replans.iter().filter(|r| !r.accepted).count(),
        replan_iterations: [quantile(&mut iters, 0.5), quantile(&mut iters, 1.0)],
        replan_millis: [quantile(&mut millis, 0.5), quantile(&mut millis, 0.95)],
    }
}

/// Judge a sailed run of `problem` against the arrival tolerance `tol`.
pub fn judge(problem: &Problem, run: u64, r: Rollout, tol: &[f64; 6], keep: bool) -> RunOutcome {
    let sc = &problem.scenario;
    let e = evaluate(
        problem,
        &r.states,
        &r.inputs,
        r.dt,
        Transcription::ForwardEuler,
        CLEARANCE_MARGIN,
        true,
    );
    let last: &State = r.states.last().expect("a rollout has a state");
    let goal_errors: [f64; 6] =
        std::array::from_fn(|i| sc.goal[i].map_or(0.0, |g| (last[i] - g).abs()));
    let arrived = (0..6).all(|i| goal_errors[i] <= tol[i]);
    let collision = e.min_swept_clearance.is_some_and(|c| c < 0.0);
    RunOutcome {
        run,
        goal_error: goal_errors[0].hypot(goal_errors[1]),
        goal_errors,
        min_clearance: e.min_swept_clearance,
        collision,
        fuel: r.inputs.iter().map(|u| u[0].abs()).sum::<f64>() * r.dt,
        arrived,
        success: arrived && !collision,
        end: (*last).into(),
        path: keep.then(|| r.states.iter().map(|s| [s[0], s[1]]).collect()),
        replans: r.replans,
    }
}

/// Run `run` of `campaign` on `plan`, a solve of the campaign's
/// [`planning_scenario`](Campaign::planning_scenario) of `problem`'s
/// scenario; judged against `problem`.
pub fn run_once(
    problem: &Problem,
    plan: &SolveResult,
    campaign: &Campaign,
    run: u64,
) -> Result<RunOutcome, PlanError> {
    campaign.validate()?;
    let sc = &problem.scenario;
    let planning = campaign.planning_scenario(sc);
    let helm = campaign.helm(&planning, plan, sc)?;
    run_with(problem, &helm, campaign, run)
}

/// Run `run` with `helm`, the campaign's helm of its plan.
fn run_with(
    problem: &Problem,
    helm: &Helm,
    campaign: &Campaign,
    run: u64,
) -> Result<RunOutcome, PlanError> {
    let sc = &problem.scenario;
    let plan = helm.plan();
    let draws = Draws::new(
        &sc.current,
        &campaign.noise,
        campaign.seed,
        run,
        plan.inputs.len(),
        plan.dt,
    );
    let r = helm.sail(&draws)?;
    Ok(judge(
        problem,
        run,
        r,
        &campaign.tolerance(sc),
        campaign.keep_paths,
    ))
}

/// The runs `runs` of a campaign, in that order, on `threads` rayon
/// threads (`None`: one per core; never more than the cores,
/// [`crate::budget::pool_threads`]); `progress` is called with the number of
/// runs done after each run. The runs share one [`Helm`] (for LQR, one
/// tracker): each outcome is the one [`run_once`] gives.
pub fn run_many(
    problem: &Problem,
    plan: &SolveResult,
    campaign: &Campaign,
    runs: &[u64],
    threads: Option<usize>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<RunOutcome>, PlanError> {
    campaign.validate()?;
    let n = match threads {
        Some(0) => return Err(PlanError::invalid("threads", 0, "must be >= 1")),
        other => crate::budget::pool_threads(other),
    };
    let sc = &problem.scenario;
    let planning = campaign.planning_scenario(sc);
    let helm = campaign.helm(&planning, plan, sc)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .stack_size(STACK)
        .build()
        .map_err(|e| PlanError::Internal(format!("cannot start {n} threads: {e}")))?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    pool.install(|| {
        runs.par_iter()
            .map(|&r| {
                let o = run_with(problem, &helm, campaign, r);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                o
            })
            .collect()
    })
}

/// A whole campaign: the nominal plan, every run's outcome, the summary.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// The plan every run sails.
    pub plan: SolveResult,
    /// Outcomes in run order.
    pub outcomes: Vec<RunOutcome>,
    /// What they add up to.
    pub summary: Summary,
}

/// The nominal plan of a campaign: a solve of its planning scenario.
pub fn nominal_plan(sc: &Scenario, campaign: &Campaign) -> Result<SolveResult, PlanError> {
    campaign.validate()?;
    solve(&campaign.planning_scenario(sc))
}

/// Plan `sc` once and run `campaign` on it over `threads` rayon threads.
pub fn monte_carlo(
    sc: &Scenario,
    campaign: &Campaign,
    threads: Option<usize>,
) -> Result<MonteCarlo, PlanError> {
    campaign.validate()?;
    let problem = sc.resolve()?;
    let plan = nominal_plan(sc, campaign)?;
    let runs: Vec<u64> = (0..campaign.runs as u64).collect();
    let outcomes = run_many(&problem, &plan, campaign, &runs, threads, &|_| {})?;
    let summary = summarize(&outcomes);
    Ok(MonteCarlo {
        plan,
        outcomes,
        summary,
    })
}

/// One line on a summary, for reports.
pub fn describe(s: &Summary) -> String {
    format!(
        "{} of {} succeeded ({:.1} %, 95 % interval {:.1} - {:.1} %), {} collisions, {} arrivals, goal error median {} m",
        s.successes,
        s.runs,
        100.0 * s.success_rate,
        100.0 * s.interval[0],
        100.0 * s.interval[1],
        s.collisions,
        s.arrivals,
        number((s.goal_error[0] * 1e3).round() / 1e3),
    )
}
