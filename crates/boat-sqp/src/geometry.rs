//! Hull-to-obstacle clearance: signed distance, its gradient with respect to
//! the hull's pose, and the smallest clearance over a straight-line motion.
//!
//! # Conventions (MODEL.md, SCENARIO.md)
//! World frame: x east, y north. A [`Pose`] `(x, y, theta)` has its heading
//! `theta` measured from +y toward +x (clockwise seen from above). A shape is
//! described in its own body frame: x to starboard, y forward, origin at the
//! centre of mass (for an obstacle: its centre). A body point `b` maps to the
//! world point
//!
//! ```text
//! p = (x, y) + R(theta) b,    R(theta) = [[cos, sin], [-sin, cos]]
//! ```
//!
//! so body +y goes to world `(sin theta, cos theta)` and body +x to
//! `(cos theta, -sin theta)`. A rectangle's `half_extents = [a, b]` lie across
//! (`a`, along body x) and along (`b`, along body y): a hull rectangle
//! `[2.5, 8]` at `theta = pi/2` is 16 m long along world x.
//!
//! # Implementation
//! Queries go through parry2d-f64 (`query::contact` with an unbounded
//! prediction distance, so it answers for shapes at any distance: GJK when
//! apart, EPA or point projection when overlapping). parry counts angles
//! counter-clockwise and uses glam vectors; every conversion between this
//! module's types and parry's happens in the private `convert` helpers (our
//! heading `theta` is a parry rotation by `-theta`). Should parry ever return
//! no contact or a non-finite / non-unit answer (degenerate configurations),
//! an exact in-house computation for convex polygons and discs takes over, so
//! [`signed_distance`] always returns a finite clearance with a unit normal
//! for finite poses (in tests this happens only for polygon pairs within
//! about 1e-8 m of touching, where parry's EPA gives up).
//!
//! # Notes for the planner
//! - While the shapes are apart the distance is C1 in translation and the
//!   normal turns continuously. Once they overlap, the normal is the direction
//!   of least penetration: it jumps when the deepest-escape face changes
//!   (e.g. a disc obstacle crossing the diagonal of a rectangle hull's
//!   corner), so a linearized constraint may switch faces between iterations.
//! - Rotating a disc hull never changes the distance: its theta gradient is 0.
//! - Between two polygons the distance has a kink in the heading where two
//!   vertices tie (a rectangle hull parallel to a wall);
//!   [`vertex_clearances`] gives each vertex's own smooth clearance there.
//! - For a constraint `distance >= margin` linearize as
//!   `distance + gradient . (pose - pose_0) >= margin`; for a swept minimum
//!   at `s`, split the gradient over the two knots (see [`swept_clearance`]).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use parry2d_f64::query;
use parry2d_f64::shape::{Ball, ConvexPolygon, Cuboid};

/// A convex shape in its own local (body) frame: x to starboard, y forward,
/// origin at the centre of mass (the point the pose places and turns about).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A disc centred on the local origin.
    Disc {
        /// Radius in metres, finite and positive.
        radius: f64,
    },
    /// A rectangle centred on the local origin.
    Rectangle {
        /// `[a, b]`: half width across (local x) and half length along (local y),
        /// in metres, finite and positive.
        half_extents: [f64; 2],
    },
    /// A convex polygon, vertices `[x, y]` in the local frame, in either
    /// orientation (clockwise or counter-clockwise).
    Polygon {
        /// At least three vertices in order around the boundary.
        points: Vec<[f64; 2]>,
    },
}

/// A planar pose: position of the local origin and heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// World x (east), metres.
    pub x: f64,
    /// World y (north), metres.
    pub y: f64,
    /// Heading in radians from +y toward +x (clockwise).
    pub theta: f64,
}

impl Pose {
    /// A pose from its components.
    pub const fn new(x: f64, y: f64, theta: f64) -> Pose {
        Pose { x, y, theta }
    }

    /// The pose `(1 - s) * self + s * other`, componentwise (heading
    /// interpolated linearly, not wrapped): the interpolation that
    /// [`swept_clearance`] uses.
    pub fn lerp(&self, other: &Pose, s: f64) -> Pose {
        Pose {
            x: self.x + s * (other.x - self.x),
            y: self.y + s * (other.y - self.y),
            theta: self.theta + s * (other.theta - self.theta),
        }
    }

    /// Maps a body-frame point to the world frame: `(x, y) + R(theta) b`.
    pub fn transform_point(&self, b: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * b[0] + s * b[1], self.y - s * b[0] + c * b[1]]
    }

    /// Maps a world point to the body frame (inverse of [`Pose::transform_point`]).
    pub fn inverse_transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        let d = [p[0] - self.x, p[1] - self.y];
        [c * d[0] - s * d[1], s * d[0] + c * d[1]]
    }

    fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// Signed distance between two posed shapes: gap when apart, minus
/// penetration depth when overlapping.
///
/// The penetration depth is the length of the shortest translation of the
/// hull that separates the shapes; `normal` is its direction reversed (the
/// obstacle would have to move by `-distance` along `normal`, or the hull by
/// `-distance` along `-normal`). In every case
/// `distance = normal . (point_obstacle - point_hull)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Signed distance in metres (negative: penetration).
    pub distance: f64,
    /// d distance / d (x, y, theta) of the FIRST shape's (the hull's) pose,
    /// obstacle held fixed: `[-n_x, -n_y, -(n_x w_y - n_y w_x)]` with `n` the
    /// normal and `w = point_hull - (x, y)` the lever arm of the hull witness
    /// point. A subgradient where the distance is not differentiable (the
    /// nearest features switch, a face lies parallel to a face, a disc centre
    /// sits exactly on an obstacle's centre).
    pub gradient: [f64; 3],
    /// Witness point on the hull, world frame.
    pub point_hull: [f64; 2],
    /// Witness point on the obstacle, world frame.
    pub point_obstacle: [f64; 2],
    /// Unit normal from the hull toward the obstacle, world frame.
    pub normal: [f64; 2],
}

impl Clearance {
    fn nan() -> Clearance {
        Clearance {
            distance: f64::NAN,
            gradient: [f64::NAN; 3],
            point_hull: [f64::NAN; 2],
            point_obstacle: [f64::NAN; 2],
            normal: [f64::NAN; 2],
        }
    }
}

/// Why a [`Shape`] cannot be prepared into a [`Collider`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A disc radius that is zero, negative, NaN or infinite.
    #[error("disc radius must be finite and positive, got {0}")]
    InvalidRadius(f64),
    /// Rectangle half extents that are zero, negative, NaN or infinite.
    #[error("rectangle half_extents must be finite and positive, got [{}, {}]", .0[0], .0[1])]
    InvalidHalfExtents([f64; 2]),
    /// A polygon with fewer than three points.
    #[error("polygon needs at least 3 points, got {0}")]
    TooFewPoints(usize),
    /// A polygon vertex with a NaN or infinite coordinate.
    #[error("polygon point {index} is not finite: [{}, {}]", .point[0], .point[1])]
    NonFinitePoint {
        /// Index of the vertex in the given list.
        index: usize,
        /// The offending vertex.
        point: [f64; 2],
    },
    /// A polygon whose boundary turns the wrong way (or folds back) at a vertex.
    #[error("polygon is not convex: its boundary turns the wrong way at point {index} [{}, {}]", .point[0], .point[1])]
    NonConvex {
        /// Index of the vertex in the given list.
        index: usize,
        /// The offending vertex.
        point: [f64; 2],
    },
    /// A polygon whose boundary always turns the same way but winds around
    /// more than once (a star such as a pentagram).
    #[error("polygon is not convex: its boundary is self-intersecting, turning {turning_degrees} degrees in total instead of 360")]
    SelfIntersecting {
        /// Total turning of the boundary, in degrees.
        turning_degrees: f64,
    },
    /// A polygon with (numerically) zero area: collinear or coincident points.
    #[error("polygon is degenerate: its area is {area} (points collinear or coincident)")]
    Degenerate {
        /// Signed area (shoelace formula) of the polygon as given.
        area: f64,
    },
}

/// The parry shape behind a [`Collider`].
#[derive(Debug, Clone)]
enum ParryShape {
    Ball(Ball),
    Cuboid(Cuboid),
    Polygon(ConvexPolygon),
}

impl ParryShape {
    fn as_dyn(&self) -> &dyn parry2d_f64::shape::Shape {
        match self {
            ParryShape::Ball(s) => s,
            ParryShape::Cuboid(s) => s,
            ParryShape::Polygon(s) => s,
        }
    }
}

/// A shape prepared once for clearance queries (validated, polygon oriented
/// counter-clockwise, the parry shape built once, not per query).
#[derive(Debug, Clone)]
pub struct Collider {
    shape: Shape,
    parry: ParryShape,
    /// Core of the shape as a rounded polygon: counter-clockwise vertices
    /// (a single `[0, 0]` for a disc) and a rounding radius (0 for polygons).
    core: Vec<[f64; 2]>,
    round: f64,
    bound: f64,
}

impl Collider {
    /// Validates `shape` and builds its parry shape.
    ///
    /// Polygons are accepted in either orientation; repeated consecutive
    /// points and vertices collinear with their neighbours (within a relative
    /// 1e-12) are dropped. Errors: a non-positive or non-finite radius or half
    /// extent, fewer than 3 points, a non-finite point, a non-convex or
    /// self-intersecting polygon, a zero-area polygon.
    pub fn new(shape: &Shape) -> Result<Collider, GeometryError> {
        match shape {
            Shape::Disc { radius } => {
                let r = *radius;
                if !(r.is_finite() && r > 0.0) {
                    return Err(GeometryError::InvalidRadius(r));
                }
                Ok(Collider {
                    shape: shape.clone(),
                    parry: ParryShape::Ball(Ball::new(r)),
                    core: vec![[0.0, 0.0]],
                    round: r,
                    bound: r,
                })
            }
            Shape::Rectangle { half_extents } => {
                let [a, b] = *half_extents;
                if !(a.is_finite() && a > 0.0 && b.is_finite() && b > 0.0) {
                    return Err(GeometryError::InvalidHalfExtents([a, b]));
                }
                Ok(Collider {
                    shape: shape.clone(),
                    parry: ParryShape::Cuboid(Cuboid::new(convert::vector([a, b]))),
                    core: vec![[-a, -b], [a, -b], [a, b], [-a, b]],
                    round: 0.0,
                    bound: a.hypot(b),
                })
            }
            Shape::Polygon { points } => {
                let ccw = prepare_polygon(points)?;
                let parry = ConvexPolygon::from_convex_polyline_unmodified(
                    ccw.iter().map(|p| convert::vector(*p)).collect(),
                )
                .ok_or(GeometryError::Degenerate {
                    area: shoelace(points),
                })?;
                let bound = ccw.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
                Ok(Collider {
                    shape: Shape::Polygon {
                        points: ccw.clone(),
                    },
                    parry: ParryShape::Polygon(parry),
                    core: ccw,
                    round: 0.0,
                    bound,
                })
            }
        }
    }

    /// Bounding radius about the local origin: no point of the shape is
    /// farther than this from the origin (the point the pose turns about).
    pub fn local_aabb_radius(&self) -> f64 {
        self.bound
    }

    /// The shape as prepared (a polygon counter-clockwise, without repeated
    /// or collinear vertices).
    pub fn shape(&self) -> &Shape {
        &self.shape
    }
}

/// Signed area (shoelace formula), positive counter-clockwise.
fn shoelace(points: &[[f64; 2]]) -> f64 {
    let n = points.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = points[i];
        let q = points[(i + 1) % n];
        a += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * a
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// Relative tolerance of the polygon checks (areas, repeated points, straight corners).
const POLYGON_TOL: f64 = 1e-12;

/// Validates a polygon and returns its vertices counter-clockwise, cleaned.
fn prepare_polygon(points: &[[f64; 2]]) -> Result<Vec<[f64; 2]>, GeometryError> {
    if points.len() < 3 {
        return Err(GeometryError::TooFewPoints(points.len()));
    }
    if let Some((index, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(GeometryError::NonFinitePoint { index, point: *p });
    }
    let area = shoelace(points);
    let scale = extent(points);
    if area.abs() <= POLYGON_TOL * scale * scale {
        return Err(GeometryError::Degenerate { area });
    }
    // (original index, point), counter-clockwise.
    let mut pts: Vec<(usize, [f64; 2])> = points.iter().copied().enumerate().collect();
    if area < 0.0 {
        pts.reverse();
    }
    let dedup = without_repeats(&pts, POLYGON_TOL * scale);
    let keep = corners(&dedup)?;
    let out: Vec<[f64; 2]> = dedup
        .iter()
        .zip(&keep)
        .filter(|(_, &k)| k)
        .map(|(&(_, p), _)| p)
        .collect();
    if out.len() < 3 {
        return Err(GeometryError::Degenerate { area });
    }
    Ok(out)
}

/// The diagonal of the points' bounding box: the polygon's size, for
/// relative tolerances.
fn extent(points: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    norm(sub(hi, lo))
}

/// The points without repeated consecutive ones (cyclically, within `tol`).
fn without_repeats(pts: &[(usize, [f64; 2])], tol: f64) -> Vec<(usize, [f64; 2])> {
    let mut dedup: Vec<(usize, [f64; 2])> = Vec::with_capacity(pts.len());
    for &(i, p) in pts {
        if dedup.last().is_none_or(|&(_, q)| norm(sub(p, q)) > tol) {
            dedup.push((i, p));
        }
    }
    while dedup.len() > 1 && norm(sub(dedup[0].1, dedup[dedup.len() - 1].1)) <= tol {
        dedup.pop();
    }
    dedup
}

/// Classify the turn at each vertex of a counter-clockwise polygon: which
/// are corners (`false` for straight ones); an error for a clockwise turn
/// or a total turning other than one revolution.
fn corners(dedup: &[(usize, [f64; 2])]) -> Result<Vec<bool>, GeometryError> {
    let n = dedup.len();
    let mut keep = vec![true; n];
    let mut turning = 0.0;
    for k in 0..n {
        let prev = dedup[(k + n - 1) % n].1;
        let (index, p) = dedup[k];
        let next = dedup[(k + 1) % n].1;
        let e1 = sub(p, prev);
        let e2 = sub(next, p);
        let c = cross(e1, e2);
        let d = dot(e1, e2);
        let tol = POLYGON_TOL * norm(e1) * norm(e2);
        if c < -tol || (c.abs() <= tol && d < 0.0) {
            return Err(GeometryError::NonConvex { index, point: p });
        }
        if c.abs() <= tol {
            keep[k] = false;
        } else {
            turning += c.atan2(d);
        }
    }
    if (turning - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(GeometryError::SelfIntersecting {
            turning_degrees: turning.to_degrees(),
        });
    }
    Ok(keep)
}

/// The one place where this module's types meet parry's (glam) types.
mod convert {
    use super::Pose;
    use parry2d_f64::math::{Pose as PPose, Rotation, Vector};

    /// `[x, y]` to a parry vector.
    pub(super) fn vector(a: [f64; 2]) -> Vector {
        Vector::new(a[0], a[1])
    }

    /// A parry vector to `[x, y]`.
    pub(super) fn array(v: Vector) -> [f64; 2] {
        [v.x, v.y]
    }

    /// Our pose (heading clockwise from +y) to parry's: the body-to-world
    /// rotation `R(theta) = [[cos, sin], [-sin, cos]]` is parry's
    /// counter-clockwise rotation by `-theta`.
    pub(super) fn pose(p: &Pose) -> PPose {
        let (s, c) = p.theta.sin_cos();
        PPose::from_parts(
            Vector::new(p.x, p.y),
            Rotation::from_cos_sin_unchecked(c, -s),
        )
    }
}

/// Signed distance between `hull` at `hull_pose` and `obstacle` at
/// `obstacle_pose`, with witness points, normal and the gradient with respect
/// to the hull's pose (see [`Clearance`]).
///
/// Always finite with a unit normal for finite poses, also when the shapes
/// touch or overlap; when the normal is not unique it is picked
/// deterministically (e.g. a disc centred exactly on a disc obstacle's
/// centre: the hull's body +x axis, mapped to the world). Shapes more than
/// about 1e16 times their size apart are measured by their bounding circles,
/// exact to rounding there (GJK's squared distances would overflow).
/// Non-finite poses give a [`Clearance`] whose fields are all NaN (no panic).
pub fn signed_distance(
    hull: &Collider,
    hull_pose: Pose,
    obstacle: &Collider,
    obstacle_pose: Pose,
) -> Clearance {
    if !(hull_pose.is_finite() && obstacle_pose.is_finite()) {
        return Clearance::nan();
    }
    if let Some(far) = far_apart(hull, hull_pose, obstacle, obstacle_pose) {
        return far.into_clearance(hull_pose);
    }
    let ph = convert::pose(&hull_pose);
    let po = convert::pose(&obstacle_pose);
    let parry = query::contact(
        &ph,
        hull.parry.as_dyn(),
        &po,
        obstacle.parry.as_dyn(),
        f64::INFINITY,
    );
    let raw = match parry {
        Ok(Some(c)) => {
            let n = convert::array(c.normal1);
            let candidate = Raw {
                distance: c.dist,
                point_hull: convert::array(c.point1),
                point_obstacle: convert::array(c.point2),
                normal: n,
            };
            if candidate.is_sane() {
                Some(candidate)
            } else {
                None
            }
        }
        _ => None,
    };
    let raw =
        raw.unwrap_or_else(|| exact_signed_distance(hull, hull_pose, obstacle, obstacle_pose));
    raw.into_clearance(hull_pose)
}

/// The vertex clearances of a pair of polygons (rectangles or polygons, no
/// discs): every vertex of the hull against the obstacle, then every
/// vertex of the obstacle against the hull, each a [`Clearance`] with its
/// hull-pose gradient (the vertex and its nearest point on the other shape
/// as the witnesses).
///
/// While two convex polygons are apart the closest pair of points always
/// has a vertex of one of them, so the smallest of these is the signed
/// distance. Each is smooth where its vertex keeps its nearest edge,
/// whereas the signed distance has a kink in the heading wherever two of
/// them tie: a rectangle hull parallel to a wall has two corners equally
/// near it, and turning the hull brings one or the other closer. A linear
/// model of the signed distance alone takes one side of that kink (its
/// gradient is the witness's); the vertices' clearances give both.
/// Overlapping polygons can cross without a vertex inside the other (two
/// triangles as a star), so these do not replace the signed distance
/// there. Empty when either shape is a disc (its distance to a convex
/// shape is smooth in the pose while apart) or a pose is not finite.
pub fn vertex_clearances(
    hull: &Collider,
    hull_pose: Pose,
    obstacle: &Collider,
    obstacle_pose: Pose,
) -> Vec<Clearance> {
    let polygonal = |c: &Collider| c.round == 0.0 && c.core.len() >= 3;
    let usable = polygonal(hull)
        && polygonal(obstacle)
        && hull_pose.is_finite()
        && obstacle_pose.is_finite();
    if !usable {
        return Vec::new();
    }
    let world = |c: &Collider, pose: Pose| -> Vec<[f64; 2]> {
        c.core.iter().map(|v| pose.transform_point(*v)).collect()
    };
    let (h, o) = (world(hull, hull_pose), world(obstacle, obstacle_pose));
    let mut out = Vec::with_capacity(h.len() + o.len());
    for &v in &h {
        let (distance, c, edge) = point_to_polygon(v, &o);
        // the obstacle's outward normal, reversed, points from the hull in
        let n = unit_or(sub(c, v), distance, [-edge[0], -edge[1]]);
        out.push(witnessed(distance, v, c, n, hull_pose));
    }
    for &v in &o {
        let (distance, c, edge) = point_to_polygon(v, &h);
        let n = unit_or(sub(v, c), distance, edge);
        out.push(witnessed(distance, c, v, n, hull_pose));
    }
    out
}

/// The [`Clearance`] of witnesses `point_hull` and `point_obstacle` at
/// `distance` along the unit normal `n` (from the hull toward the
/// obstacle).
fn witnessed(
    distance: f64,
    point_hull: [f64; 2],
    point_obstacle: [f64; 2],
    n: [f64; 2],
    hull_pose: Pose,
) -> Clearance {
    Raw {
        distance,
        point_hull,
        point_obstacle,
        normal: n,
    }
    .into_clearance(hull_pose)
}

/// `v / distance` (the unit normal with `distance = n . v`), or `fallback`
/// where the witnesses (nearly) coincide.
fn unit_or(v: [f64; 2], distance: f64, fallback: [f64; 2]) -> [f64; 2] {
    if distance.abs() > 1e-12 {
        [v[0] / distance, v[1] / distance]
    } else {
        fallback
    }
}

/// Signed distance from `p` to the convex polygon `poly` (counter-clockwise;
/// negative inside), the nearest boundary point, and the outward unit
/// normal of the edge it lies on.
fn point_to_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> (f64, [f64; 2], [f64; 2]) {
    let mut inside = true;
    let (mut best, mut point, mut normal) = (f64::INFINITY, p, [0.0, 0.0]);
    for (i, &a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        let e = sub(b, a);
        if cross(e, sub(p, a)) < 0.0 {
            inside = false;
        }
        let c = closest_on_segment(p, a, b);
        let d = norm(sub(p, c));
        if d < best {
            let l = norm(e).max(f64::MIN_POSITIVE);
            (best, point, normal) = (d, c, [e[1] / l, -e[0] / l]);
        }
    }
    (if inside { -best } else { best }, point, normal)
}

/// Shapes farther apart than this many times their size (plus one metre)
/// are measured by their bounding circles: the shapes' extent is then below
/// the rounding error of the distance itself.
const FAR_APART: f64 = 1e16;

/// The signed distance of shapes so far apart that their bounding circles
/// give it to within rounding, or `None`. GJK squares distances: beyond
/// about 1e154 m they overflow, and parry then reports a penetration of
/// shapes that are light years apart.
fn far_apart(
    hull: &Collider,
    hull_pose: Pose,
    obstacle: &Collider,
    obstacle_pose: Pose,
) -> Option<Raw> {
    let (dx, dy) = (obstacle_pose.x - hull_pose.x, obstacle_pose.y - hull_pose.y);
    let centres = dx.hypot(dy);
    let size = hull.bound + obstacle.bound;
    // false for NaN too: then the ordinary query answers
    let apart = centres - size > FAR_APART * (1.0 + size);
    if !apart {
        return None;
    }
    // the unit normal without overflow, also when the difference is infinite
    let big = dx.abs().max(dy.abs());
    let (ux, uy) = if big.is_finite() {
        (dx / big, dy / big)
    } else {
        (
            if dx.is_infinite() { dx.signum() } else { 0.0 },
            if dy.is_infinite() { dy.signum() } else { 0.0 },
        )
    };
    let l = ux.hypot(uy);
    let n = [ux / l, uy / l];
    Some(Raw {
        // finite like every other answer, even past f64::MAX
        distance: (centres - size).min(f64::MAX),
        point_hull: [
            hull_pose.x + hull.bound * n[0],
            hull_pose.y + hull.bound * n[1],
        ],
        point_obstacle: [
            obstacle_pose.x - obstacle.bound * n[0],
            obstacle_pose.y - obstacle.bound * n[1],
        ],
        normal: n,
    })
}

/// A signed distance before the gradient is attached.
#[derive(Debug, Clone, Copy)]
struct Raw {
    distance: f64,
    point_hull: [f64; 2],
    point_obstacle: [f64; 2],
    normal: [f64; 2],
}

impl Raw {
    fn is_sane(&self) -> bool {
        let finite = self.distance.is_finite()
            && self.point_hull.iter().all(|v| v.is_finite())
            && self.point_obstacle.iter().all(|v| v.is_finite())
            && self.normal.iter().all(|v| v.is_finite());
        finite && (norm(self.normal) - 1.0).abs() < 1e-6
    }

    fn into_clearance(self, hull_pose: Pose) -> Clearance {
        let l = norm(self.normal);
        let n = [self.normal[0] / l, self.normal[1] / l];
        // Lever arm w = R(theta) b_h; d(R b_h)/d theta = (w_y, -w_x).
        let w = [
            self.point_hull[0] - hull_pose.x,
            self.point_hull[1] - hull_pose.y,
        ];
        Clearance {
            distance: self.distance,
            gradient: [-n[0], -n[1], -(n[0] * w[1] - n[1] * w[0])],
            point_hull: self.point_hull,
            point_obstacle: self.point_obstacle,
            normal: n,
        }
    }
}

/// Exact signed distance for rounded convex polygons (a disc is a rounded
/// point), without parry: the fallback when parry gives no usable answer.
/// Separating axis test over the edge normals of both cores; when the cores
/// overlap, the best axis gives the penetration depth; when apart, the
/// closest vertex-edge pair gives the gap. The rounding radii are then
/// subtracted (exact for Minkowski sums with discs).
fn exact_signed_distance(
    hull: &Collider,
    hull_pose: Pose,
    obstacle: &Collider,
    obstacle_pose: Pose,
) -> Raw {
    let a: Vec<[f64; 2]> = hull
        .core
        .iter()
        .map(|b| hull_pose.transform_point(*b))
        .collect();
    let b: Vec<[f64; 2]> = obstacle
        .core
        .iter()
        .map(|p| obstacle_pose.transform_point(*p))
        .collect();
    let radius = hull.round + obstacle.round;
    let core = exact_core_distance(&a, &b, hull_pose);
    Raw {
        distance: core.distance - radius,
        point_hull: [
            core.point_hull[0] + hull.round * core.normal[0],
            core.point_hull[1] + hull.round * core.normal[1],
        ],
        point_obstacle: [
            core.point_obstacle[0] - obstacle.round * core.normal[0],
            core.point_obstacle[1] - obstacle.round * core.normal[1],
        ],
        normal: core.normal,
    }
}

/// Signed distance between two convex point sets given counter-clockwise
/// (one point, or a polygon of at least 3 vertices).
fn exact_core_distance(a: &[[f64; 2]], b: &[[f64; 2]], hull_pose: Pose) -> Raw {
    penetration(a, b).unwrap_or_else(|| closest_pair(a, b, hull_pose))
}

/// The penetration of overlapping (or touching) cores along the separating
/// axis of least overlap, or `None` when the cores are apart.
fn penetration(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<Raw> {
    // Separating axis over outward edge normals (of A, and the reversed ones of B).
    let mut best: Option<(f64, [f64; 2], bool)> = None;
    let mut consider = |u: [f64; 2], from_a: bool| {
        let max_a = a
            .iter()
            .map(|p| dot(u, *p))
            .fold(f64::NEG_INFINITY, f64::max);
        let min_b = b.iter().map(|p| dot(u, *p)).fold(f64::INFINITY, f64::min);
        let sep = min_b - max_a;
        if best.is_none_or(|(s, ..)| sep > s) {
            best = Some((sep, u, from_a));
        }
    };
    for (poly, from_a) in [(a, true), (b, false)] {
        if poly.len() < 3 {
            continue;
        }
        for i in 0..poly.len() {
            let e = sub(poly[(i + 1) % poly.len()], poly[i]);
            let l = norm(e);
            if l > 0.0 {
                let out = [e[1] / l, -e[0] / l];
                let u = if from_a { out } else { [-out[0], -out[1]] };
                consider(u, from_a);
            }
        }
    }
    if let Some((sep, u, from_a)) = best {
        if sep <= 0.0 {
            // Overlapping (or touching) cores: the best axis is the penetration direction.
            return Some(if from_a {
                let pb = *b
                    .iter()
                    .min_by(|p, q| dot(u, **p).total_cmp(&dot(u, **q)))
                    .expect("non-empty");
                Raw {
                    distance: sep,
                    point_hull: [pb[0] - sep * u[0], pb[1] - sep * u[1]],
                    point_obstacle: pb,
                    normal: u,
                }
            } else {
                let pa = *a
                    .iter()
                    .max_by(|p, q| dot(u, **p).total_cmp(&dot(u, **q)))
                    .expect("non-empty");
                Raw {
                    distance: sep,
                    point_hull: pa,
                    point_obstacle: [pa[0] + sep * u[0], pa[1] + sep * u[1]],
                    normal: u,
                }
            });
        }
    }
    None
}

/// Cores apart: the closest pair is a vertex of one against an edge of the other.
fn closest_pair(a: &[[f64; 2]], b: &[[f64; 2]], hull_pose: Pose) -> Raw {
    let mut closest = (f64::INFINITY, [0.0; 2], [0.0; 2]);
    let mut update = |pa: [f64; 2], pb: [f64; 2]| {
        let d = norm(sub(pb, pa));
        if d < closest.0 {
            closest = (d, pa, pb);
        }
    };
    for &p in a {
        for j in 0..b.len() {
            let q = closest_on_segment(p, b[j], b[(j + 1) % b.len()]);
            update(p, q);
        }
    }
    for &q in b {
        for i in 0..a.len() {
            let p = closest_on_segment(q, a[i], a[(i + 1) % a.len()]);
            update(p, q);
        }
    }
    let (d, pa, pb) = closest;
    let normal = if d > 0.0 {
        [(pb[0] - pa[0]) / d, (pb[1] - pa[1]) / d]
    } else {
        // Two coincident points: the hull's body +x axis, in the world.
        let (s, c) = hull_pose.theta.sin_cos();
        [c, -s]
    };
    Raw {
        distance: d,
        point_hull: pa,
        point_obstacle: pb,
        normal,
    }
}

fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    if l2 <= 0.0 {
        return a;
    }
    let t = (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0);
    [a[0] + t * ab[0], a[1] + t * ab[1]]
}

/// Absolute tolerance (metres) of [`swept_clearance`].
pub const SWEEP_TOLERANCE: f64 = 1e-3;

/// Most signed-distance evaluations one sweep query may spend.
pub const SWEEP_MAX_EVALUATIONS: usize = 4096;

/// Smallest clearance over the straight-line motion of the hull from `from`
/// to `to` (position and heading linear in `s`, see [`Pose::lerp`]), the
/// obstacle moving linearly from `obs_from` to `obs_to` over the same `s`.
/// Returns `(minimum distance, s in [0, 1] where it occurs, the Clearance
/// there)`. Same as [`swept_clearance_with_tolerance`] with
/// [`SWEEP_TOLERANCE`] (1 mm).
///
/// To linearize a constraint at the returned `s` in terms of the two knots:
/// `d dist / d from = (1 - s) * gradient`, `d dist / d to = s * gradient`.
pub fn swept_clearance(
    hull: &Collider,
    from: Pose,
    to: Pose,
    obstacle: &Collider,
    obs_from: Pose,
    obs_to: Pose,
) -> (f64, f64, Clearance) {
    swept_clearance_with_tolerance(hull, from, to, obstacle, obs_from, obs_to, SWEEP_TOLERANCE)
}

/// [`swept_clearance`] with a chosen absolute tolerance in metres (at least
/// 1e-9; NaN means 1e-9): the returned minimum is a sampled clearance, and no
/// `s` in `[0, 1]` has a clearance lower than it by more than `tolerance`.
/// It cannot miss a thin obstacle that the hull passes through between the
/// knots (no tunnelling).
///
/// # Method
/// Branch and bound over `s` with a rigorous lower bound per interval, from
/// samples at its ends. With both headings frozen at a sample's values the
/// relative motion is a translation linear in `s`, and the signed distance
/// between two convex shapes is a convex function of their relative
/// translation; its slope `sigma = -normal . (dp_hull - dp_obstacle)` at the
/// sample is a subgradient. Turning moves any point of a shape by at most its
/// bounding radius times the angle, so the true clearance differs from the
/// frozen-heading one by at most `K |s - s_i|` with
/// `K = r_hull |dtheta_hull| + r_obs |dtheta_obs|`. Hence, for every `s`,
/// `dist(s) >= dist(s_i) + sigma_i (s - s_i) - K |s - s_i|`; the interval's
/// bound is the minimum of the larger of the two ends' cones. (This is
/// never worse than the plain Lipschitz bound with the speed bound
/// `|dp| + |dtheta| r_bound` of all points, and exact for pure translations:
/// a motion parallel to a wall or away from an obstacle is settled with two
/// or three evaluations.) The interval with the lowest bound is split at the
/// bound's minimizer (kept within the middle 80 %), until no bound is below
/// the best sample by more than the tolerance, or
/// [`SWEEP_MAX_EVALUATIONS`] are spent (then the best sample is returned,
/// without the guarantee; not reached in practice for a 1 mm tolerance).
///
/// parry's nonlinear shape cast was not used: it reports the first time the
/// shapes come within a target distance, not the smallest clearance over the
/// motion, nor the deepest penetration once they overlap, which is what the
/// planner linearizes.
///
/// Non-finite poses give `(NaN, 0, Clearance of NaNs)`.
pub fn swept_clearance_with_tolerance(
    hull: &Collider,
    from: Pose,
    to: Pose,
    obstacle: &Collider,
    obs_from: Pose,
    obs_to: Pose,
    tolerance: f64,
) -> (f64, f64, Clearance) {
    if !(from.is_finite() && to.is_finite() && obs_from.is_finite() && obs_to.is_finite()) {
        return (f64::NAN, 0.0, Clearance::nan());
    }
    let tol = 1e-9_f64.max(tolerance);
    let dp = [
        (to.x - from.x) - (obs_to.x - obs_from.x),
        (to.y - from.y) - (obs_to.y - obs_from.y),
    ];
    let k = hull.bound * (to.theta - from.theta).abs()
        + obstacle.bound * (obs_to.theta - obs_from.theta).abs();
    let eval = |s: f64| -> Sample {
        let c = signed_distance(hull, from.lerp(&to, s), obstacle, obs_from.lerp(&obs_to, s));
        Sample {
            s,
            f: c.distance,
            slope: -dot(c.normal, dp),
            clearance: c,
        }
    };
    let s0 = eval(0.0);
    let s1 = eval(1.0);
    let mut evaluations = 2;
    let mut best = if s1.f < s0.f { s1 } else { s0 };
    let mut heap = BinaryHeap::new();
    heap.push(Interval::new(s0, s1, k));
    while let Some(iv) = heap.pop() {
        if iv.bound >= best.f - tol || evaluations >= SWEEP_MAX_EVALUATIONS {
            break;
        }
        let (a, b) = (iv.left.s, iv.right.s);
        let w = b - a;
        if w <= 1e-12 {
            continue;
        }
        let m = iv.split.clamp(a + 0.1 * w, b - 0.1 * w);
        let sm = eval(m);
        evaluations += 1;
        if sm.f < best.f {
            best = sm;
        }
        for child in [
            Interval::new(iv.left, sm, k),
            Interval::new(sm, iv.right, k),
        ] {
            if child.bound < best.f - tol {
                heap.push(child);
            }
        }
    }
    (best.f, best.s, best.clearance)
}

/// One evaluation of the sweep: parameter, distance, its translational slope in `s`.
#[derive(Debug, Clone, Copy)]
struct Sample {
    s: f64,
    f: f64,
    slope: f64,
    clearance: Clearance,
}

/// An interval of the sweep with its lower bound and where that bound is smallest.
#[derive(Debug, Clone, Copy)]
struct Interval {
    left: Sample,
    right: Sample,
    bound: f64,
    split: f64,
}

impl Interval {
    /// Lower bound on `[a, b]`: the minimum over `s` of
    /// `max(f_a + (sigma_a - K)(s - a), f_b + (sigma_b + K)(s - b))`.
    fn new(left: Sample, right: Sample, k: f64) -> Interval {
        let (a, b) = (left.s, right.s);
        let alpha = left.slope - k;
        let beta = right.slope + k;
        let l1 = |s: f64| left.f + alpha * (s - a);
        let l2 = |s: f64| right.f + beta * (s - b);
        let h = |s: f64| l1(s).max(l2(s));
        let mut bound = h(a);
        let mut split = a;
        let hb = h(b);
        if hb < bound {
            bound = hb;
            split = b;
        }
        let den = alpha - beta;
        if den != 0.0 {
            let s = (right.f - left.f + alpha * a - beta * b) / den;
            if s > a && s < b {
                let hs = h(s);
                if hs < bound {
                    bound = hs;
                    split = s;
                }
            }
        }
        if !bound.is_finite() {
            bound = f64::NEG_INFINITY;
            split = 0.5 * (a + b);
        }
        Interval {
            left,
            right,
            bound,
            split,
        }
    }
}

impl PartialEq for Interval {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Interval {}

impl PartialOrd for Interval {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Interval {
    /// Max-heap order: the interval with the LOWEST bound is the greatest.
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly_collider(points: &[[f64; 2]]) -> Collider {
        Collider::new(&Shape::Polygon {
            points: points.to_vec(),
        })
        .unwrap()
    }

    /// The in-house fallback agrees with parry on a grid of configurations.
    #[test]
    fn fallback_matches_parry() {
        let shapes = [
            Collider::new(&Shape::Disc { radius: 1.3 }).unwrap(),
            Collider::new(&Shape::Rectangle {
                half_extents: [2.5, 8.0],
            })
            .unwrap(),
            poly_collider(&[[0.0, 3.0], [2.0, -1.0], [-1.5, -2.0], [-2.0, 0.5]]),
        ];
        let mut n = 0;
        for h in &shapes {
            for o in &shapes {
                for i in 0..15 {
                    for j in 0..15 {
                        for t in 0..4 {
                            let hp = Pose::new(0.0, 0.0, 0.3 + 0.7 * t as f64);
                            let op = Pose::new(
                                -9.0 + 1.31 * i as f64,
                                -12.0 + 1.77 * j as f64,
                                -0.4 * t as f64 + 0.1,
                            );
                            let c = signed_distance(h, hp, o, op);
                            let e = exact_signed_distance(h, hp, o, op).into_clearance(hp);
                            assert!(
                                (c.distance - e.distance).abs() < 1e-7,
                                "{h:?} {o:?} {hp:?} {op:?}: parry {c:?} exact {e:?}"
                            );
                            n += 1;
                        }
                    }
                }
            }
        }
        assert!(n > 0);
    }

    #[test]
    fn fallback_coincident_discs() {
        let d = Collider::new(&Shape::Disc { radius: 1.0 }).unwrap();
        let p = Pose::new(2.0, 3.0, 0.0);
        let e = exact_signed_distance(&d, p, &d, p).into_clearance(p);
        assert!((e.distance + 2.0).abs() < 1e-12);
        assert!((norm(e.normal) - 1.0).abs() < 1e-12);
    }
}
