//! Sailing a plan through one realization of noisy water, under a controller.
//!
//! The one idea: the boat, its actuator and its sensor are simulated apart
//! from the controller. At each plan knot `k` the controller sees the
//! measured state (true state, heading plus its measurement error) and
//! commands an input; the actuator saturates it at the limits, moves toward
//! it no faster than the scenario's rates allow, and the propeller delivers
//! the thrust times the run's thrust factor; RK4 with `substeps` steps per
//! plan step carries the true state through the water to knot `k + 1`.
//! With `sigma = 0`, no thrust or heading noise and the open-loop
//! controller, this is exactly `simulate` with RK4 on the plan's inputs.

use std::time::Instant;

use boat_dynamics::model::dynamics_in_water;
use boat_dynamics::{number, BoatParams, Control, State};
use serde::{Deserialize, Serialize};

use crate::montecarlo::MAX_SUBSTEPS;
use crate::noise::{Draws, NoisyWater};
use crate::tracking::{Model, Tracker, TrackerWeights};
use crate::Transcription;
use crate::{solve_with_guess, Guess, PlanError, Scenario, SolveResult};

/// Fewest remaining steps a replan is attempted over: below it the plan
/// in hand is finished as it is.
pub const MIN_REPLAN_STEPS: usize = 1;

/// The iterative-LQR passes of a replan's tracker (`mpc_lqr`), which
/// re-sail the replan in the nominal water. The plan's own tracker takes
/// the default's 10, once for all runs; a replan's is built per replan.
/// On the estuary in nominal water (4 runs): 0 passes (one affine pass
/// along the replan) arrive with a goal error of 0.87 m in 44 s, 2 with
/// 0.23 m in 71 s, 10 with 0.08 m in 138 s.
const REPLAN_PASSES: usize = 2;

/// How the boat follows the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Controller {
    /// The planned inputs as they are.
    OpenLoop,
    /// The plan plus time-varying LQR feedback, saturated at the limits.
    Lqr,
    /// Replan every `replan_every` seconds from the measured state over the
    /// remaining horizon, warm-started from the shifted previous plan.
    Mpc {
        /// Seconds between replans, > 0 (rounded to whole plan steps, at
        /// least one).
        replan_every: f64,
    },
    /// MPC whose plan in hand, the first and each replan, is followed with
    /// the LQR tracker between replans instead of open loop: the tracker
    /// re-sails each plan in the boat's model, so the forward-Euler
    /// model's error over a replan interval (large at long steps) is
    /// steered out, not sailed.
    MpcLqr {
        /// Seconds between replans, > 0 (as for `Mpc`).
        replan_every: f64,
    },
}

impl Controller {
    /// The controller called `name` (`open_loop`, `lqr`, `mpc`, `mpc_lqr`);
    /// `replan_every` is used by the MPC ones only. Errors name the field
    /// and the value.
    pub fn parse(name: &str, replan_every: f64) -> Result<Controller, PlanError> {
        let c = match name {
            "open_loop" => Controller::OpenLoop,
            "lqr" => Controller::Lqr,
            "mpc" => Controller::Mpc { replan_every },
            "mpc_lqr" => Controller::MpcLqr { replan_every },
            other => {
                return Err(PlanError::invalid(
                    "controller",
                    format!("{other:?}"),
                    "must be one of \"open_loop\", \"lqr\", \"mpc\", \"mpc_lqr\"",
                ))
            }
        };
        c.validate()?;
        Ok(c)
    }

    /// Reject a non-positive or non-finite `replan_every`.
    pub fn validate(&self) -> Result<(), PlanError> {
        if let Some(replan_every) = self.replan_every() {
            boat_dynamics::check_positive("replan_every", replan_every)?;
        }
        Ok(())
    }

    /// Seconds between replans, for the MPC controllers.
    pub fn replan_every(&self) -> Option<f64> {
        match self {
            Controller::Mpc { replan_every } | Controller::MpcLqr { replan_every } => {
                Some(*replan_every)
            }
            _ => None,
        }
    }

    /// Whether it follows its plan in hand with the LQR tracker.
    fn tracks(&self) -> bool {
        matches!(self, Controller::Lqr | Controller::MpcLqr { .. })
    }

    /// Its name as [`Controller::parse`] reads it.
    pub fn name(&self) -> &'static str {
        match self {
            Controller::OpenLoop => "open_loop",
            Controller::Lqr => "lqr",
            Controller::Mpc { .. } => "mpc",
            Controller::MpcLqr { .. } => "mpc_lqr",
        }
    }
}

/// One replan of the MPC controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Replan {
    /// Time of the measured state it started from, s.
    pub time: f64,
    /// Steps it planned over.
    pub steps: usize,
    /// SCP iterations.
    pub iterations: usize,
    /// Wall time, ms.
    pub millis: f64,
    /// Whether the solve succeeded (goal within the planning tolerance).
    pub success: bool,
    /// Whether it replaced the plan in hand: it succeeded, or it ended
    /// infeasible with a plan that keeps the dynamics and the clearances
    /// and only gives up part of the goal (the closest the boat can come
    /// from where it is, better than the plan in hand, which was made
    /// from elsewhere).
    pub accepted: bool,
}

/// A sailed run: `states` at the plan's knots, the inputs the actuator
/// delivered over each step, and the replans.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// True states at `t = k dt`, `k = 0 ..= N`.
    pub states: Vec<State>,
    /// Delivered `[F, delta]` over step `k` (thrust after its noise).
    pub inputs: Vec<Control>,
    /// Plan step, s.
    pub dt: f64,
    /// MPC replans (empty for the other controllers).
    pub replans: Vec<Replan>,
}

/// The boat, its actuator and its sensor in one realization.
struct Vessel<'a> {
    boat: &'a BoatParams,
    water: &'a NoisyWater,
    draws: &'a Draws,
    bounds: [(f64, f64); 2],
    /// Largest change of each input per step (`None`: free).
    rates: [Option<f64>; 2],
    /// The actuator's position (`None` before the first command when the
    /// scenario gives no `start_inputs`).
    actuator: Option<[f64; 2]>,
    x: State,
    dt: f64,
    substeps: usize,
}

impl<'a> Vessel<'a> {
    fn new(sc: &'a Scenario, draws: &'a Draws, dt: f64, substeps: usize) -> Self {
        let lim = &sc.limits;
        Vessel {
            boat: &sc.boat,
            water: &draws.water,
            draws,
            bounds: [
                (-lim.astern(), lim.thrust),
                (-lim.thrust_angle, lim.thrust_angle),
            ],
            rates: lim.rates().map(|r| r.map(|r| r * dt)),
            actuator: sc.start_inputs,
            x: State::from(sc.start),
            dt,
            substeps,
        }
    }

    /// What the sensor reports at knot `k`.
    fn measure(&self, k: usize) -> State {
        let mut m = self.x;
        m[2] += self.draws.heading_error[k];
        m
    }

    /// The actuator's position after command `cmd`: saturated, then
    /// rate-limited from where it was.
    fn actuate(&mut self, cmd: &Control) -> [f64; 2] {
        let mut next = [0.0; 2];
        for c in 0..2 {
            let v = cmd[c].clamp(self.bounds[c].0, self.bounds[c].1);
            next[c] = match (self.actuator, self.rates[c]) {
                (Some(prev), Some(r)) => v.clamp(prev[c] - r, prev[c] + r),
                _ => v,
            };
        }
        self.actuator = Some(next);
        next
    }

    /// Carry the boat over step `k` with actuator position `a`; returns the
    /// delivered input.
    fn advance(&mut self, k: usize, a: [f64; 2]) -> Control {
        let u = Control::new(a[0] * self.draws.thrust_factor[k], a[1]);
        let h = self.dt / self.substeps as f64;
        let t0 = k as f64 * self.dt;
        for i in 0..self.substeps {
            self.x = rk4(self.boat, self.water, &self.x, &u, t0 + i as f64 * h, h);
        }
        u
    }
}

/// `f(x, u, t)` in the realization.
fn flow(p: &BoatParams, water: &NoisyWater, x: &State, u: &Control, t: f64) -> State {
    dynamics_in_water(p, &water.sample(x[0], x[1], t), x, u).0
}

/// Classic RK4 in the realization, in the operation order of
/// `boat_dynamics::discrete::rk4_step`.
fn rk4(p: &BoatParams, water: &NoisyWater, x: &State, u: &Control, t: f64, dt: f64) -> State {
    let h2 = 0.5 * dt;
    let k1 = flow(p, water, x, u, t);
    let k2 = flow(p, water, &(x + k1 * h2), u, t + h2);
    let k3 = flow(p, water, &(x + k2 * h2), u, t + h2);
    let k4 = flow(p, water, &(x + k3 * dt), u, t + dt);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// A plan in hand: its states and inputs from knot `first` of the run on.
struct Segment {
    first: usize,
    states: Vec<State>,
    inputs: Vec<Control>,
}

impl Segment {
    fn of(r: &SolveResult, first: usize) -> Self {
        Segment {
            first,
            states: r.states.iter().map(|s| State::from(*s)).collect(),
            inputs: r.inputs.iter().map(|u| Control::from(*u)).collect(),
        }
    }

    /// The planned input at run step `k` (the last one past its end).
    fn input(&self, k: usize) -> Control {
        let i = (k - self.first).min(self.inputs.len() - 1);
        self.inputs[i]
    }

    /// The plan from run knot `k` on, as a warm start (`None` when it ends).
    fn shifted(&self, k: usize) -> Option<Guess> {
        let i = k - self.first;
        (i < self.inputs.len()).then(|| Guess {
            states: self.states[i..].to_vec(),
            inputs: self.inputs[i..].to_vec(),
            dt: None,
        })
    }
}

/// Most tracking passes of a warm start (each one backward Riccati sweep
/// and a few forward-Euler roll-outs: a fraction of one subproblem).
pub const WARM_START_PASSES: usize = 1;

/// The warm start of a replan of `sc` (the remaining scenario: its start
/// is the measured state) from the plan in hand `shifted` (from its own
/// knot on, `steps + 1` states and `steps` inputs): the plan's inputs with
/// LQR feedback on the deviation from it, rolled out from the measured
/// state in the planner's forward-Euler transcription, saturated at the
/// limits and held to the rates, the end pulled onto the plan's end moved
/// into `sc`'s goal tolerance (tracking weights scaled by that tolerance,
/// at least [`ARRIVAL_FLOOR`](crate::montecarlo::ARRIVAL_FLOOR)).
/// Its defects are zero to rounding, and it keeps to the plan where the
/// linearization holds: the subproblems are left the goal's last
/// millimetres to close, not the measured state's jump off the plan. A
/// scenario solved in another transcription gets the shifted plan from
/// the measured state as it is.
pub fn warm_start(sc: &Scenario, shifted: &Guess) -> Guess {
    let mut plain = shifted.clone();
    plain.states[0] = State::from(sc.start);
    if sc.solver.transcription != Transcription::ForwardEuler || shifted.inputs.is_empty() {
        return plain;
    }
    let n = shifted.inputs.len();
    let mut end = shifted.states[n];
    for i in 0..6 {
        if let Some(g) = sc.goal[i] {
            let tol = sc.goal_tolerance[i];
            end[i] = end[i].clamp(g - tol, g + tol);
        }
    }
    let w = TrackerWeights {
        passes: WARM_START_PASSES,
        ..TrackerWeights::default()
    };
    let tol: [f64; 6] =
        std::array::from_fn(|i| sc.goal_tolerance[i].max(crate::montecarlo::ARRIVAL_FLOOR[i]));
    let t = Tracker::along(
        sc,
        &shifted.states,
        &shifted.inputs,
        sc.horizon.dt,
        Model::ForwardEuler,
        &tol,
        &end,
        &w,
    );
    if t.states.iter().all(|x| x.iter().all(|v| v.is_finite())) {
        Guess {
            states: t.states,
            inputs: t.inputs,
            dt: shifted.dt,
        }
    } else {
        plain
    }
}

/// `sc` as seen at run knot `k` from measured state `x`: the remaining
/// `steps` steps of the fixed `dt`, moving obstacles where they then are,
/// the actuator's position as `start_inputs` when there are rates.
pub fn remaining_scenario(
    sc: &Scenario,
    x: &State,
    t0: f64,
    steps: usize,
    dt: f64,
    actuator: Option<[f64; 2]>,
) -> Scenario {
    let mut s = sc.clone();
    s.start = (*x).into();
    // the water's clock too: a tide t0 seconds on
    s.current = sc.current.shifted(t0);
    s.horizon.steps = steps;
    s.horizon.dt = dt;
    s.horizon.free_time = None;
    if sc.limits.has_rates() {
        s.start_inputs = actuator.or(sc.start_inputs);
    }
    for o in &mut s.obstacles {
        if let Some(v) = o.velocity {
            if let Some(c) = &mut o.center {
                c[0] += v[0] * t0;
                c[1] += v[1] * t0;
            }
            if let Some(points) = &mut o.points {
                for p in points {
                    p[0] += v[0] * t0;
                    p[1] += v[1] * t0;
                }
            }
        }
        if let Some(path) = &mut o.path {
            for p in path.iter_mut() {
                p[0] -= t0;
            }
        }
    }
    s
}

/// Sail `plan` (a solve of `sc`) through `draws` under `controller`, with
/// `substeps` RK4 steps per plan step (>= 1); `arrival` is the tolerance
/// the run is judged by (the LQR tracker's weights are scaled by it).
/// Many runs of one plan share a [`Helm`] instead.
pub fn rollout(
    sc: &Scenario,
    plan: &SolveResult,
    draws: &Draws,
    controller: &Controller,
    substeps: usize,
    arrival: &[f64; 6],
) -> Result<Rollout, PlanError> {
    Helm::new(sc, plan, controller, substeps, arrival)?.sail(draws)
}

/// What a helm needs to sail: a valid scenario, a plan of its steps with
/// a trajectory's shapes (a positive finite dt, finite rows), substeps
/// within `1 ..= MAX_SUBSTEPS` (1e18 sailed for ever) and an arrival
/// tolerance of finite numbers >= 0; an error names the field.
fn check_sailing(
    sc: &Scenario,
    plan: &SolveResult,
    substeps: usize,
    arrival: &[f64; 6],
) -> Result<(), PlanError> {
    sc.validate()?;
    if substeps == 0 || substeps > MAX_SUBSTEPS {
        return Err(PlanError::invalid(
            "substeps",
            substeps,
            &format!("must be within 1 ..= {MAX_SUBSTEPS}"),
        ));
    }
    plan.check_trajectory().map_err(|e| match e {
        PlanError::Scenario(m) => PlanError::Scenario(m.within("plan")),
        other => other,
    })?;
    if plan.inputs.len() != sc.horizon.steps {
        return Err(PlanError::invalid(
            "plan.inputs",
            format!("{} rows", plan.inputs.len()),
            &format!("the scenario has {} steps", sc.horizon.steps),
        ));
    }
    for (i, a) in arrival.iter().enumerate() {
        boat_dynamics::check_nonnegative(&format!("arrival[{i}]"), *a)?;
    }
    Ok(())
}

/// What the runs of one plan share: the scenario, the plan, the
/// controller and, for LQR, its [`Tracker`] (built once: it depends on the
/// plan and the nominal water, not on a run's noise).
#[derive(Debug, Clone)]
pub struct Helm<'a> {
    sc: &'a Scenario,
    plan: &'a SolveResult,
    controller: Controller,
    substeps: usize,
    /// The tolerance the runs are judged by (the trackers' scaling).
    arrival: [f64; 6],
    tracker: Option<Tracker>,
}

impl<'a> Helm<'a> {
    /// The helm of `plan` (a solve of `sc`) under `controller`, with
    /// `substeps` RK4 steps per plan step (>= 1), for runs judged against
    /// `arrival`.
    pub fn new(
        sc: &'a Scenario,
        plan: &'a SolveResult,
        controller: &Controller,
        substeps: usize,
        arrival: &[f64; 6],
    ) -> Result<Self, PlanError> {
        controller.validate()?;
        check_sailing(sc, plan, substeps, arrival)?;
        let tracker = controller
            .tracks()
            .then(|| Tracker::new(sc, plan, arrival, substeps, &TrackerWeights::default()));
        Ok(Helm {
            sc,
            plan,
            controller: *controller,
            substeps,
            arrival: *arrival,
            tracker,
        })
    }

    /// The plan it sails.
    pub fn plan(&self) -> &'a SolveResult {
        self.plan
    }

    /// The LQR tracker of the plan (`None` for the controllers without one).
    pub fn tracker(&self) -> Option<&Tracker> {
        self.tracker.as_ref()
    }

    /// The error of a sailed motion that left the finite numbers over
    /// step `k` (RK4 substeps too long for the water: sigma 100 m/s gave
    /// NaN goal errors, which surfaced as a parse error).
    fn diverged(&self, k: usize, dt: f64) -> PlanError {
        PlanError::invalid(
            "substeps",
            self.substeps,
            &format!(
                "the sailed motion left the finite numbers over step {k} (t = {} s): the water's noise is too strong for RK4 steps of {} s; use more substeps or less noise",
                number(k as f64 * dt),
                number(dt / self.substeps as f64)
            ),
        )
    }

    /// Sail the plan through `draws`.
    pub fn sail(&self, draws: &Draws) -> Result<Rollout, PlanError> {
        let plan = self.plan;
        let n = plan.inputs.len();
        if draws.thrust_factor.len() < n {
            return Err(PlanError::invalid(
                "plan.inputs",
                n,
                &format!(
                    "must be between 1 and the {} steps the noise was drawn for",
                    draws.thrust_factor.len()
                ),
            ));
        }
        let dt = plan.dt;
        let mut vessel = Vessel::new(self.sc, draws, dt, self.substeps);
        let mut pilot = Pilot::new(self);
        let mut states = Vec::with_capacity(n + 1);
        let mut inputs = Vec::with_capacity(n);
        states.push(vessel.x);
        for k in 0..n {
            let measured = vessel.measure(k);
            let cmd = pilot.command(k, &measured, vessel.actuator);
            let a = vessel.actuate(&cmd);
            inputs.push(vessel.advance(k, a));
            if !vessel.x.iter().all(|v| v.is_finite()) {
                return Err(self.diverged(k, dt));
            }
            states.push(vessel.x);
        }
        Ok(Rollout {
            states,
            inputs,
            dt,
            replans: pilot.replans,
        })
    }
}

/// The controller's state along a run.
struct Pilot<'a> {
    /// The scenario, plan, controller, substeps, arrival tolerance and the
    /// plan's tracker.
    helm: &'a Helm<'a>,
    /// With `mpc_lqr`, the tracker of the last accepted replan (the plan's
    /// own is the helm's), and the run knot it starts at.
    replanned: Option<(usize, Tracker)>,
    segment: Segment,
    /// Plan steps between replans.
    every: usize,
    steps: usize,
    dt: f64,
    replans: Vec<Replan>,
}

impl<'a> Pilot<'a> {
    fn new(helm: &'a Helm<'a>) -> Self {
        let plan = helm.plan;
        let every = match helm.controller.replan_every() {
            Some(replan_every) => ((replan_every / plan.dt).round() as usize).max(1),
            None => usize::MAX,
        };
        Pilot {
            helm,
            replanned: None,
            segment: Segment::of(plan, 0),
            every,
            steps: plan.inputs.len(),
            dt: plan.dt,
            replans: Vec::new(),
        }
    }

    /// The command at knot `k` from the measured state.
    fn command(&mut self, k: usize, measured: &State, actuator: Option<[f64; 2]>) -> Control {
        match self.helm.controller {
            Controller::OpenLoop => self.segment.input(k),
            Controller::Lqr => self
                .helm
                .tracker
                .as_ref()
                .map_or_else(|| self.segment.input(k), |t| t.command(k, measured)),
            Controller::Mpc { .. } | Controller::MpcLqr { .. } => {
                if k > 0 && k.is_multiple_of(self.every) && self.steps - k >= MIN_REPLAN_STEPS {
                    self.replan(k, measured, actuator);
                }
                self.tracked(k, measured)
                    .unwrap_or_else(|| self.segment.input(k))
            }
        }
    }

    /// The tracker's command at run knot `k` (`mpc_lqr`): the last
    /// accepted replan's tracker, else the plan's.
    fn tracked(&self, k: usize, measured: &State) -> Option<Control> {
        let (first, t) = match (&self.replanned, &self.helm.tracker) {
            (Some((first, t)), _) => (*first, t),
            (None, Some(t)) => (0, t),
            (None, None) => return None,
        };
        let i = (k - first).min(t.inputs.len() - 1);
        Some(t.command(i, measured))
    }

    /// Replan from `measured` at knot `k`; keep the plan in hand if the
    /// replan fails.
    fn replan(&mut self, k: usize, measured: &State, actuator: Option<[f64; 2]>) {
        let steps = self.steps - k;
        let t0 = k as f64 * self.dt;
        let sc = remaining_scenario(self.helm.sc, measured, t0, steps, self.dt, actuator);
        let guess = self.segment.shifted(k).map(|g| warm_start(&sc, &g));
        let clock = Instant::now();
        let result = solve_with_guess(&sc, guess);
        let millis = clock.elapsed().as_secs_f64() * 1e3;
        let (iterations, success, accepted) = match &result {
            Ok(r) => (
                r.iterations,
                r.success,
                r.inputs.len() == steps && (r.success || sailable(r, &sc)),
            ),
            Err(_) => (0, false, false),
        };
        if let (Ok(r), true) = (&result, accepted) {
            self.segment = Segment::of(r, k);
            if matches!(self.helm.controller, Controller::MpcLqr { .. }) {
                let w = TrackerWeights {
                    passes: REPLAN_PASSES,
                    ..TrackerWeights::default()
                };
                let t = Tracker::new(&sc, r, &self.helm.arrival, self.helm.substeps, &w);
                self.replanned = Some((k, t));
            }
        }
        self.replans.push(Replan {
            time: t0,
            steps,
            iterations,
            millis,
            success,
            accepted,
        });
    }
}

/// Whether an unsuccessful replan `r` of `sc` can be sailed: its defects
/// within the feasibility tolerance and its swept clearance at least the
/// scenario's (less that tolerance).
fn sailable(r: &SolveResult, sc: &Scenario) -> bool {
    let tol = sc.solver.feasibility_tolerance;
    r.max_defect <= tol
        && r.min_swept_clearance
            .is_none_or(|c| c >= sc.clearance - tol)
}

/// A short description of a controller for messages and reports.
pub fn describe(c: &Controller) -> String {
    match c {
        Controller::Mpc { replan_every } => format!("mpc every {} s", number(*replan_every)),
        Controller::MpcLqr { replan_every } => {
            format!("mpc every {} s, tracked by LQR", number(*replan_every))
        }
        other => other.name().to_string(),
    }
}
