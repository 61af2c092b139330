//! Independent evaluation of a trajectory against every constraint of a problem.
//!
//! This is what the solver reports (`max_defect`, `min_clearance`, the
//! diagnosis) and what its merit function measures: residuals recomputed
//! from the returned states and inputs with the nonlinear model, never the
//! subproblem's own figures.

use boat_dynamics::{
    discrete::{backward_euler_residual, euler_step},
    Control, State,
};

use crate::geometry::{signed_distance, swept_clearance, Pose};
use crate::rates::{self, RateExcess};
use crate::scenario::Problem;
use crate::settings::Transcription;

/// One step of the hull's motion: from `from` at knot `knot` (time `t`)
/// to `to`, `dt` later.
struct Step {
    knot: usize,
    t: f64,
    dt: f64,
    from: Pose,
    to: Pose,
}

/// The pose a fraction `s` of the way from `a` to `b` (exactly `a` and `b`
/// at 0 and 1).
fn between(a: Pose, b: Pose, s: f64) -> Pose {
    if s >= 1.0 {
        return b;
    }
    Pose {
        x: a.x + s * (b.x - a.x),
        y: a.y + s * (b.y - a.y),
        theta: a.theta + s * (b.theta - a.theta),
    }
}

/// The fractions of the step from `t` to `t + dt` at which obstacle `o`'s
/// path turns (its vertices strictly inside), between 0 and 1: between
/// them it moves on straight lines, as [`swept_clearance`] assumes. A
/// corner inside a step had been cut: an obstacle 0.5 m into the hull
/// halfway between two knots was a success.
fn straight_pieces(o: &crate::scenario::ResolvedObstacle, t: f64, dt: f64) -> Vec<f64> {
    let mut s = vec![0.0];
    if let Some(path) = &o.path {
        let inside = |f: &f64| *f > 1e-12 && *f < 1.0 - 1e-12;
        s.extend(path.iter().map(|v| (v[0] - t) / dt).filter(inside));
    }
    s.push(1.0);
    s
}

/// The clearance from obstacle `j` over one step of the hull, piece by
/// straight piece of the obstacle's motion, into `c` (the broad phase
/// skips pieces whose bounding circles stay `margin` apart).
fn swept_step(problem: &Problem, j: usize, step: &Step, margin: f64, c: &mut Clearances) {
    let o = &problem.obstacles[j];
    for w in straight_pieces(o, step.t, step.dt).windows(2) {
        let (sa, sb) = (w[0], w[1]);
        let (p, p1) = (
            between(step.from, step.to, sa),
            between(step.from, step.to, sb),
        );
        let (q, q1) = (
            o.pose_at(step.t + sa * step.dt),
            o.pose_at(step.t + sb * step.dt),
        );
        let lower =
            ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt() - problem.hull_radius - o.radius;
        let reach = ((p1.x - p.x).powi(2) + (p1.y - p.y).powi(2)).sqrt()
            + ((q1.x - q.x).powi(2) + (q1.y - q.y).powi(2)).sqrt()
            + (p1.theta - p.theta).abs() * problem.hull_radius;
        if lower >= margin + reach {
            continue;
        }
        let (dmin, s_piece, _) = swept_clearance(&problem.hull, p, p1, &o.collider, q, q1);
        c.min_swept = Some(c.min_swept.map_or(dmin, |m: f64| m.min(dmin)));
        let s = sa + s_piece * (sb - sa);
        if s > 1e-9 && s < 1.0 - 1e-9 {
            c.samples.push(ClearanceSample {
                obstacle: j,
                knot: step.knot,
                s,
                distance: dmin,
            });
        }
    }
}

/// Pose of the hull at a state.
pub fn pose_of(x: &State) -> Pose {
    Pose {
        x: x[0],
        y: x[1],
        theta: x[2],
    }
}

/// Whether the bounding circles of the hull at `p` and obstacle `j` at time `t`
/// are closer than `margin`: the broad phase.
pub fn near(problem: &Problem, j: usize, p: &Pose, t: f64, margin: f64) -> bool {
    let o = &problem.obstacles[j];
    let q = o.pose_at(t);
    let d = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt();
    d - problem.hull_radius - o.radius < margin
}

/// One hull-obstacle clearance at a knot or between knots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClearanceSample {
    /// Obstacle index.
    pub obstacle: usize,
    /// Knot (or segment start).
    pub knot: usize,
    /// Position within the segment `knot -> knot + 1` (0 at knots).
    pub s: f64,
    /// Signed distance, metres.
    pub distance: f64,
}

/// Everything measured about a trajectory.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Transcription residual of each step.
    pub defects: Vec<State>,
    /// Largest absolute defect.
    pub max_defect: f64,
    /// `max(0, |x_N[i] - goal[i]| - tol[i])` per component.
    pub goal_excess: [f64; 6],
    /// Largest excess over the input bounds.
    pub limit_excess: f64,
    /// Knot where the input bound is exceeded most.
    pub limit_knot: usize,
    /// The largest excess over the rate limits (zero without them).
    pub rate_excess: RateExcess,
    /// Clearance samples closer than the broad-phase margin (knots, and segments if asked).
    pub clearances: Vec<ClearanceSample>,
    /// Smallest knot clearance (`None` without obstacles).
    pub min_clearance: Option<f64>,
    /// Smallest clearance over the motion between knots, if checked.
    pub min_swept_clearance: Option<f64>,
    /// Cost of the scenario's cost terms.
    pub cost: f64,
}

impl Evaluation {
    /// Largest violation of the clearance margin (0 when all clear).
    pub fn clearance_violation(&self, margin: f64) -> f64 {
        self.clearances
            .iter()
            .map(|c| (margin - c.distance).max(0.0))
            .fold(0.0, f64::max)
    }

    /// Largest goal excess.
    pub fn goal_violation(&self) -> f64 {
        self.goal_excess.iter().copied().fold(0.0, f64::max)
    }
}

/// Largest absolute component; infinite when any component is NaN, so that a
/// trajectory that overflowed can never pass for feasible (`f64::max` and
/// nalgebra's `amax` skip NaN).
fn abs_max(v: &State) -> f64 {
    v.iter().fold(0.0, |m: f64, c| {
        if c.is_nan() {
            f64::INFINITY
        } else {
            m.max(c.abs())
        }
    })
}

/// `max(0, e)`, infinite for NaN: an excess that cannot be computed is not met.
fn excess(e: f64) -> f64 {
    if e.is_nan() {
        f64::INFINITY
    } else {
        e.max(0.0)
    }
}

/// Cost terms at step length `dt`: `fuel * sum dt |F| + distance * sum dt
/// (vx^2 + vy^2)` over `k = 0..N-1`, plus `time * N dt` (free time only),
/// plus the smoothness cost over consecutive inputs.
pub fn cost(problem: &Problem, states: &[State], inputs: &[Control], dt: f64) -> f64 {
    let c = &problem.scenario.costs;
    let mut j = 0.0;
    if c.time > 0.0 {
        j += c.time * inputs.len() as f64 * dt;
    }
    if c.fuel > 0.0 {
        j += c.fuel * dt * inputs.iter().map(|u| u[0].abs()).sum::<f64>();
    }
    if c.distance > 0.0 {
        j += c.distance
            * dt
            * states[..inputs.len()]
                .iter()
                .map(|x| x[3] * x[3] + x[4] * x[4])
                .sum::<f64>();
    }
    if c.smoothness > 0.0 {
        j += rates::smoothness(&problem.scenario, inputs, dt);
    }
    j
}

/// Evaluate a trajectory (`N + 1` states, `N` inputs, step length `dt`,
/// knot times `k dt`) against the problem. `margin` is the broad-phase
/// distance within which clearances are kept; `swept` also checks the
/// motion between knots.
pub fn evaluate(
    problem: &Problem,
    states: &[State],
    inputs: &[Control],
    dt: f64,
    transcription: Transcription,
    margin: f64,
    swept: bool,
) -> Evaluation {
    let (defects, max_defect) = defects(problem, states, inputs, dt, transcription);
    let (limit_excess, limit_knot) = limit_excess(problem, inputs);
    let c = clearances(problem, states, inputs.len(), dt, margin, swept);
    Evaluation {
        defects,
        max_defect,
        goal_excess: goal_excess(problem, &states[inputs.len()]),
        limit_excess,
        limit_knot,
        rate_excess: rates::excess(&problem.scenario, inputs, dt),
        clearances: c.samples,
        min_clearance: c.min_knot,
        min_swept_clearance: c.min_swept,
        cost: cost(problem, states, inputs, dt),
    }
}

/// The transcription's defect of every step, and the largest absolute
/// component over them and the start.
fn defects(
    problem: &Problem,
    states: &[State],
    inputs: &[Control],
    dt: f64,
    transcription: Transcription,
) -> (Vec<State>, f64) {
    let sc = &problem.scenario;
    let n = inputs.len();
    let mut defects = Vec::with_capacity(n);
    let mut max_defect: f64 = 0.0;
    for k in 0..n {
        let t = k as f64 * dt;
        let d = match transcription {
            Transcription::ForwardEuler => {
                states[k + 1] - euler_step(&sc.boat, &sc.current, &states[k], &inputs[k], t, dt)
            }
            Transcription::BackwardEuler => backward_euler_residual(
                &sc.boat,
                &sc.current,
                &states[k],
                &states[k + 1],
                &inputs[k],
                t,
                dt,
            ),
        };
        max_defect = max_defect.max(abs_max(&d));
        defects.push(d);
    }
    max_defect = max_defect.max(abs_max(&(states[0] - problem.start)));
    (defects, max_defect)
}

/// How far each goal component of the final state lies beyond its tolerance.
fn goal_excess(problem: &Problem, last: &State) -> [f64; 6] {
    let sc = &problem.scenario;
    let mut goal_excess = [0.0; 6];
    for i in 0..6 {
        if let Some(g) = sc.goal[i] {
            goal_excess[i] = excess((last[i] - g).abs() - sc.goal_tolerance[i]);
        }
    }
    goal_excess
}

/// The largest excess over the input bounds, and its step.
fn limit_excess(problem: &Problem, inputs: &[Control]) -> (f64, usize) {
    let sc = &problem.scenario;
    let mut limit_excess: f64 = 0.0;
    let mut limit_knot = 0;
    for (k, u) in inputs.iter().enumerate() {
        let e = excess(u[0] - sc.limits.thrust)
            .max(excess(-u[0] - sc.limits.astern()))
            .max(excess(u[1].abs() - sc.limits.thrust_angle));
        if e > limit_excess {
            limit_excess = e;
            limit_knot = k;
        }
    }
    (limit_excess, limit_knot)
}

/// The clearance samples of a trajectory and the smallest clearances.
struct Clearances {
    samples: Vec<ClearanceSample>,
    min_knot: Option<f64>,
    min_swept: Option<f64>,
}

/// Hull-obstacle clearance at every knot (exact where within `margin` or
/// where it may be the smallest, else the bounding-circle lower bound) and,
/// if `swept`, over the motion to the next knot.
fn clearances(
    problem: &Problem,
    states: &[State],
    n: usize,
    dt: f64,
    margin: f64,
    swept: bool,
) -> Clearances {
    let mut c = Clearances {
        samples: Vec::new(),
        min_knot: None,
        min_swept: None,
    };
    for (j, o) in problem.obstacles.iter().enumerate() {
        for (k, x) in states.iter().enumerate() {
            let t = k as f64 * dt;
            let p = pose_of(x);
            let q = o.pose_at(t);
            let lower =
                ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt() - problem.hull_radius - o.radius;
            let d = if lower < margin || c.min_knot.is_none_or(|m| lower < m) {
                signed_distance(&problem.hull, p, &o.collider, q).distance
            } else {
                lower
            };
            c.min_knot = Some(c.min_knot.map_or(d, |m: f64| m.min(d)));
            if lower < margin {
                c.samples.push(ClearanceSample {
                    obstacle: j,
                    knot: k,
                    s: 0.0,
                    distance: d,
                });
            }
            if swept && k < n {
                let step = Step {
                    knot: k,
                    t,
                    dt,
                    from: p,
                    to: pose_of(&states[k + 1]),
                };
                swept_step(problem, j, &step, margin, &mut c);
            }
        }
    }
    if swept {
        if let (Some(a), Some(b)) = (c.min_swept, c.min_knot) {
            c.min_swept = Some(a.min(b));
        } else if c.min_swept.is_none() {
            c.min_swept = c.min_knot;
        }
    }
    c
}
