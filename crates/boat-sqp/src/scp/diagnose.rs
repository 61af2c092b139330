//! What an unsolved run reports: the violated constraints at the final
//! trajectory, grouped for a person (goal components, obstacles with their
//! knot ranges, dynamics components, input bounds), and the message that
//! names the worst of them.
//!
//! Owns: [`diagnose`] and [`explain`]. Reads an evaluation; changes nothing.

use boat_dynamics::NX;

use super::context::Ctx;
use crate::result::{Violation, ViolationKind};
use crate::verify::Evaluation;

/// Names of the state components.
const NAMES: [&str; 6] = ["x", "y", "theta", "vx", "vy", "omega"];
/// Units of the state components.
const UNITS: [&str; 6] = ["m", "m", "rad", "m/s", "m/s", "rad/s"];

/// Which constraints the trajectory violates, grouped for a person.
pub(super) fn diagnose(ctx: &Ctx, e: &Evaluation) -> Vec<Violation> {
    let mut out = Vec::new();
    goal(ctx, e, &mut out);
    obstacles(ctx, e, &mut out);
    dynamics(ctx, e, &mut out);
    limits(ctx, e, &mut out);
    rates(ctx, e, &mut out);
    out
}

/// Each goal component missed beyond its tolerance.
fn goal(ctx: &Ctx, e: &Evaluation, out: &mut Vec<Violation>) {
    let sc = &ctx.p.scenario;
    let tol = ctx.set.feasibility_tolerance;
    let n = ctx.p.steps();
    for i in 0..NX {
        if e.goal_excess[i] > tol {
            out.push(Violation {
                kind: ViolationKind::Goal,
                index: i,
                knots: [n, n],
                size: e.goal_excess[i],
                message: format!(
                    "goal {} = {} missed by {:.4} {} beyond its tolerance {}",
                    NAMES[i],
                    sc.goal[i].unwrap_or(f64::NAN),
                    e.goal_excess[i],
                    UNITS[i],
                    sc.goal_tolerance[i]
                ),
            });
        }
    }
}

/// Each obstacle inside the clearance, with the knots where it is.
fn obstacles(ctx: &Ctx, e: &Evaluation, out: &mut Vec<Violation>) {
    let sc = &ctx.p.scenario;
    let tol = ctx.set.feasibility_tolerance;
    for (j, _) in ctx.p.obstacles.iter().enumerate() {
        let bad: Vec<_> = e
            .clearances
            .iter()
            .filter(|c| c.obstacle == j && c.distance < sc.clearance - tol)
            .collect();
        if let (Some(first), Some(last)) = (
            bad.iter().map(|c| c.knot).min(),
            bad.iter().map(|c| c.knot).max(),
        ) {
            let worst = bad
                .iter()
                .map(|c| sc.clearance - c.distance)
                .fold(0.0, f64::max);
            out.push(Violation {
                kind: ViolationKind::Obstacle,
                index: j,
                knots: [first, last],
                size: worst,
                message: format!(
                    "obstacles[{j}] is {worst:.4} m inside the required clearance at knots {first}..{last}"
                ),
            });
        }
    }
}

/// Each state component whose dynamics are not met, with the knots.
fn dynamics(ctx: &Ctx, e: &Evaluation, out: &mut Vec<Violation>) {
    let tol = ctx.set.feasibility_tolerance;
    for i in 0..NX {
        let bad: Vec<usize> = (0..e.defects.len())
            .filter(|&k| e.defects[k][i].abs() > tol)
            .collect();
        if let (Some(&first), Some(&last)) = (bad.first(), bad.last()) {
            let worst = bad
                .iter()
                .map(|&k| e.defects[k][i].abs())
                .fold(0.0, f64::max);
            out.push(Violation {
                kind: ViolationKind::Dynamics,
                index: i,
                knots: [first, last + 1],
                size: worst,
                message: format!(
                    "the dynamics of {} cannot be met at knots {first}..{} (defect up to {worst:.3e} {})",
                    NAMES[i],
                    last + 1,
                    UNITS[i]
                ),
            });
        }
    }
}

/// An input bound exceeded.
fn limits(ctx: &Ctx, e: &Evaluation, out: &mut Vec<Violation>) {
    let tol = ctx.set.feasibility_tolerance;
    if e.limit_excess > tol {
        out.push(Violation {
            kind: ViolationKind::Limit,
            index: 0,
            knots: [e.limit_knot, e.limit_knot],
            size: e.limit_excess,
            message: format!(
                "an input bound is exceeded by {:.3e} at knot {}",
                e.limit_excess, e.limit_knot
            ),
        });
    }
}

/// A rate limit exceeded (only a trajectory that was never projected onto
/// the rates, such as a run stopped before its first step, can).
fn rates(ctx: &Ctx, e: &Evaluation, out: &mut Vec<Violation>) {
    let r = e.rate_excess;
    if r.size > ctx.set.feasibility_tolerance {
        let field = ["limits.thrust_rate", "limits.thrust_angle_rate"][r.input];
        out.push(Violation {
            kind: ViolationKind::Rate,
            index: r.input,
            knots: [r.knot, r.knot],
            size: r.size,
            message: format!("{field} is exceeded by {:.3e} at step {}", r.size, r.knot),
        });
    }
}

/// `message` followed by the first three violations of `diagnosis`.
pub(super) fn explain(message: &str, diagnosis: &[Violation]) -> String {
    let worst: Vec<&str> = diagnosis
        .iter()
        .map(|v| v.message.as_str())
        .take(3)
        .collect();
    format!("{message}: {}", worst.join("; "))
}
