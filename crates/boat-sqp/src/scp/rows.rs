//! The clearance rows of a subproblem: which hull-to-obstacle samples
//! become linearized constraints, in which order, and the clearance each
//! row measures.
//!
//! Owns: [`ClearanceRow`], the rows of a reference ([`clearance_rows`]:
//! every sample within the broad-phase margin, and in the optimality phase
//! the tied vertices of polygon pairs), their slacks ([`slack_count`]) and
//! the pose and clearance of one row ([`row_pose`], [`row_clearance`]).
//! `subproblem.rs` turns them into rows of the QP; `kkt.rs` reads them at
//! a candidate.

use crate::geometry::{signed_distance, vertex_clearances, Clearance, Pose};
use crate::scenario::ResolvedObstacle;
use crate::verify::pose_of;
use boat_dynamics::State;

use super::context::Ctx;
use super::step::Iterate;

/// A linearized clearance constraint: obstacle `obstacle` against the hull at
/// knot `knot` (`s = 0`) or at `s` of the way to knot `knot + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ClearanceRow {
    pub obstacle: usize,
    pub knot: usize,
    pub s: f64,
    /// `None`: the signed distance; `Some(i)`: vertex clearance `i` of
    /// [`vertex_clearances`] at the same sample, sharing its slack.
    pub vertex: Option<usize>,
}

/// How near (metres) a vertex clearance must come to its sample's signed
/// distance to get a row of its own ([`clearance_rows`]): a tie, where the
/// signed distance has a kink. Chosen on the harbour problems of
/// `examples/benchmark.rs`, seeds 20261212 and 7 (30 each; 0.5 m took 12-24
/// % more iterations and moved more plans); docs/benchmarks.md, session 16.
const VERTEX_TIE: f64 = 0.05;

/// The clearance rows of a reference: every knot (and swept segment) sample
/// within the broad-phase margin of its evaluation. In the optimality phase
/// (`ctx.vertex_rows`), where a polygon hull is apart from a polygon
/// obstacle, also each other vertex clearance ([`vertex_clearances`])
/// within [`VERTEX_TIE`] of the sample's signed distance: where two
/// vertices tie, the signed distance has a kink in the heading, and a row
/// per vertex gives the linear model both sides of it.
pub(super) fn clearance_rows(ctx: &Ctx, it: &Iterate) -> Vec<ClearanceRow> {
    let mut rows = Vec::new();
    for c in &it.eval.clearances {
        let pair = ClearanceRow {
            obstacle: c.obstacle,
            knot: c.knot,
            s: c.s,
            vertex: None,
        };
        rows.push(pair);
        if ctx.vertex_rows {
            rows.extend(tied_vertices(ctx, it, &pair));
        }
    }
    rows
}

/// The vertex rows of sample `pair` ([`clearance_rows`]).
fn tied_vertices(ctx: &Ctx, it: &Iterate, pair: &ClearanceRow) -> Vec<ClearanceRow> {
    let (pose, o, t) = row_place(ctx, it, pair);
    // empty unless both shapes are polygons: the signed distance (a parry
    // query) only for those
    let vs = vertex_clearances(&ctx.p.hull, pose, &o.collider, o.pose_at(t));
    if vs.is_empty() {
        return Vec::new();
    }
    let whole = signed_distance(&ctx.p.hull, pose, &o.collider, o.pose_at(t));
    if whole.distance <= 0.0 {
        return Vec::new();
    }
    let same = |v: &Clearance| {
        (v.distance - whole.distance).abs() <= 1e-9
            && (0..3).all(|j| (v.gradient[j] - whole.gradient[j]).abs() <= 1e-9)
    };
    vs.iter()
        .enumerate()
        .filter(|(_, v)| v.distance <= whole.distance + VERTEX_TIE && !same(v))
        .map(|(i, _)| ClearanceRow {
            vertex: Some(i),
            ..*pair
        })
        .collect()
}

/// The clearance slacks of `rows`: one per sample (its signed distance's
/// row), shared by the sample's vertex rows, so that the subproblem prices
/// a sample's violation once, as the merit does.
pub(super) fn slack_count(rows: &[ClearanceRow]) -> usize {
    rows.iter().filter(|r| r.vertex.is_none()).count()
}

/// The hull's pose, the obstacle and the time of row `c` at `it`.
fn row_place<'p>(
    ctx: &Ctx<'p>,
    it: &Iterate,
    c: &ClearanceRow,
) -> (Pose, &'p ResolvedObstacle, f64) {
    let o = &ctx.p.obstacles[c.obstacle];
    (row_pose(&it.xs, c), o, (c.knot as f64 + c.s) * it.dt)
}

/// Row `c`'s clearance with the hull at `pose` and the obstacle where it
/// is at time `t`: the signed distance, or the row's vertex clearance.
pub(super) fn row_clearance(ctx: &Ctx, c: &ClearanceRow, pose: Pose, t: f64) -> Clearance {
    let o = &ctx.p.obstacles[c.obstacle];
    let whole = || signed_distance(&ctx.p.hull, pose, &o.collider, o.pose_at(t));
    match c.vertex {
        None => whole(),
        Some(i) => vertex_clearances(&ctx.p.hull, pose, &o.collider, o.pose_at(t))
            .get(i)
            .copied()
            .unwrap_or_else(whole),
    }
}

/// The hull's pose of a clearance row: at the knot, or interpolated `s` of
/// the way to the next one.
pub(super) fn row_pose(xs: &[State], c: &ClearanceRow) -> Pose {
    let k = c.knot;
    let pa = pose_of(&xs[k]);
    let pb = if c.s > 0.0 {
        pose_of(&xs[k + 1])
    } else {
        pose_of(&xs[k])
    };
    Pose {
        x: pa.x + c.s * (pb.x - pa.x),
        y: pa.y + c.s * (pb.y - pa.y),
        theta: pa.theta + c.s * (pb.theta - pa.theta),
    }
}
