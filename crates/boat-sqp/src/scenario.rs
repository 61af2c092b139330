//! The scenario file of `SCENARIO.md`: the boat, the water, where to go,
//! what to avoid and what to minimize.
//!
//! Parsing is strict (unknown keys are errors) and [`Scenario::validate`]
//! checks every number, naming the field (`obstacles[2].radius`) and the value.

use std::f64::consts::PI;

use boat_dynamics::{
    check_finite, check_nonnegative, check_positive, check_range, number, BoatParams, CurrentField,
    State,
};
use serde::{Deserialize, Serialize};

use crate::error::PlanError;
use crate::geometry::{Collider, Pose, Shape};
use crate::settings::SolverSettings;

/// One planning problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text.
    #[serde(default)]
    pub name: String,
    /// Boat parameters; missing ones take Table I values.
    #[serde(default)]
    pub boat: BoatParams,
    /// Hull shape for clearance; default a disc of radius `width / 2`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hull: Option<Hull>,
    /// The water-current field.
    #[serde(default)]
    pub current: CurrentField,
    /// Start state `[x, y, theta, vx, vy, omega]`.
    pub start: [f64; 6],
    /// Goal state; `None` (JSON `null`) leaves a component free.
    pub goal: [Option<f64>; 6],
    /// `|x[N][i] - goal[i]| <= goal_tolerance[i]`.
    #[serde(default)]
    pub goal_tolerance: [f64; 6],
    /// Number of steps and step length.
    pub horizon: Horizon,
    /// Input bounds.
    #[serde(default)]
    pub limits: Limits,
    /// `[F, delta]` the actuators hold at the start, for the rate limits of
    /// the first step; `None`: the first input is free.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_inputs: Option<[f64; 2]>,
    /// Static and moving obstacles.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Extra margin in metres between hull and every obstacle.
    #[serde(default)]
    pub clearance: f64,
    /// Cost weights.
    #[serde(default)]
    pub costs: Costs,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverSettings,
}

/// `steps` N (knots 0..=N) of length `dt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Horizon {
    /// Number of steps N (N + 1 knots), >= 1.
    pub steps: usize,
    /// Step length in seconds, > 0.
    pub dt: f64,
    /// Let the solver choose one dt for every step within these bounds
    /// (`dt` is then its starting value).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_time: Option<FreeTime>,
}

/// Bounds on a solver-chosen step length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeTime {
    /// Smallest dt.
    pub min_dt: f64,
    /// Largest dt.
    pub max_dt: f64,
}

/// Input bounds: `-reverse_thrust <= F <= thrust`, `|delta| <= thrust_angle`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// `F <= thrust` (and `-F <= thrust` unless `reverse_thrust` says less), newtons.
    pub thrust: f64,
    /// `|delta| <= thrust_angle`, radians.
    pub thrust_angle: f64,
    /// The largest astern thrust, `-F <= reverse_thrust`, newtons, when it
    /// is less than `thrust` (an outboard backs up less hard than it goes
    /// ahead); `None`: the bound is symmetric.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reverse_thrust: Option<f64>,
    /// `|F[k+1] - F[k]| <= thrust_rate * dt`, N/s; `None`: no rate limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_rate: Option<f64>,
    /// `|delta[k+1] - delta[k]| <= thrust_angle_rate * dt`, rad/s; `None`:
    /// no rate limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thrust_angle_rate: Option<f64>,
}

impl Limits {
    /// The largest astern thrust: `reverse_thrust`, else `thrust`.
    pub fn astern(&self) -> f64 {
        self.reverse_thrust.unwrap_or(self.thrust)
    }

    /// The rate limits `[thrust_rate, thrust_angle_rate]` (per second).
    pub fn rates(&self) -> [Option<f64>; 2] {
        [self.thrust_rate, self.thrust_angle_rate]
    }

    /// Whether any rate limit is set.
    pub fn has_rates(&self) -> bool {
        self.thrust_rate.is_some() || self.thrust_angle_rate.is_some()
    }

    /// These limits without the rate limits that cannot bind at steps of
    /// at least `dt`: a rate whose one step `rate * dt` spans its input's
    /// whole range says nothing the bounds do not (and
    /// thrust_angle_rate = 1e12 rad/s left the rate rows without digits:
    /// a numerical error).
    pub fn binding_rates(&self, dt: f64) -> Limits {
        let binds = |rate: Option<f64>, range: f64| rate.filter(|r| r * dt < range);
        Limits {
            thrust_rate: binds(self.thrust_rate, self.thrust + self.astern()),
            thrust_angle_rate: binds(self.thrust_angle_rate, 2.0 * self.thrust_angle),
            ..*self
        }
    }
}

impl Default for Limits {
    /// The paper's limits: 10 kN and 2 pi / 5.
    fn default() -> Self {
        Limits {
            thrust: 10000.0,
            thrust_angle: 2.0 * PI / 5.0,
            reverse_thrust: None,
            thrust_rate: None,
            thrust_angle_rate: None,
        }
    }
}

/// Cost weights; all zero is the paper's feasibility problem.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Costs {
    /// Weight on `sum dt |F|`.
    pub fuel: f64,
    /// Weight on `sum dt (vx^2 + vy^2)`.
    pub distance: f64,
    /// Weight on the total time `N dt` (needs `horizon.free_time`).
    pub time: f64,
    /// Weight on `sum dt ((dF/dt / thrust)^2 + (ddelta/dt)^2)` over
    /// consecutive inputs (`dF/dt = (F[k+1] - F[k]) / dt`).
    pub smoothness: f64,
}

impl Costs {
    /// Whether any cost is switched on.
    pub fn any(&self) -> bool {
        self.fuel > 0.0 || self.distance > 0.0 || self.time > 0.0 || self.smoothness > 0.0
    }
}

/// Shape names of hulls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HullShape {
    /// A disc of `radius`.
    Disc,
    /// A rectangle, `2 half_length x width` or `half_extents`.
    Rectangle,
    /// A convex polygon in the body frame.
    Polygon,
}

/// The hull: a convex shape in the body frame (x starboard, y forward).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hull {
    /// Which shape.
    pub shape: HullShape,
    /// Disc radius.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Rectangle `[across, along]` half extents; default `[width / 2, half_length]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_extents: Option<[f64; 2]>,
    /// Polygon vertices in the body frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
}

/// Shape names of obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleShape {
    /// `center`, `radius`.
    Circle,
    /// `center`, `half_extents`, `angle`.
    Rectangle,
    /// `points`, convex, world frame.
    Polygon,
}

/// An obstacle, static or moving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Which shape.
    pub shape: ObstacleShape,
    /// Centre (circle, rectangle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<[f64; 2]>,
    /// Radius (circle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Half extents across and along `angle` (rectangle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_extents: Option<[f64; 2]>,
    /// Rotation like a heading (rectangle), radians.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle: Option<f64>,
    /// Vertices in the world frame at t = 0 (polygon).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    /// Constant velocity: position = initial + velocity * t.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// Timed path `[[t, x, y], ...]` of the centre (piecewise linear, held at its ends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 3]>>,
}

/// An obstacle resolved for queries: its collider in a local frame and its motion.
#[derive(Debug, Clone)]
pub struct ResolvedObstacle {
    /// Parry shape in the local frame.
    pub collider: Collider,
    /// Shape description in the local frame.
    pub shape: Shape,
    /// Pose of the local frame at t = 0.
    pub pose0: Pose,
    /// Velocity of the local frame, if moving at constant velocity.
    pub velocity: Option<[f64; 2]>,
    /// Timed path of the local frame origin, if given.
    pub path: Option<Vec<[f64; 3]>>,
    /// Bounding radius about the local origin.
    pub radius: f64,
}

impl ResolvedObstacle {
    /// Pose of the obstacle at time `t`.
    pub fn pose_at(&self, t: f64) -> Pose {
        if let Some(v) = self.velocity {
            return Pose {
                x: self.pose0.x + v[0] * t,
                y: self.pose0.y + v[1] * t,
                theta: self.pose0.theta,
            };
        }
        if let Some(path) = &self.path {
            let (x, y) = interpolate_path(path, t);
            // the path moves the reference point: the polygon centroid or the centre
            return Pose {
                x,
                y,
                theta: self.pose0.theta,
            };
        }
        self.pose0
    }

    /// Velocity `d(x, y)/dt` of the obstacle at time `t`: its constant
    /// velocity, the slope of its path's segment (the later segment at a
    /// corner, zero where the path is held at its ends), or zero.
    pub fn velocity_at(&self, t: f64) -> [f64; 2] {
        if let Some(v) = self.velocity {
            return v;
        }
        let Some(path) = &self.path else {
            return [0.0, 0.0];
        };
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let span = b[0] - a[0];
            if t >= a[0] && t < b[0] && span > 0.0 {
                return [(b[1] - a[1]) / span, (b[2] - a[2]) / span];
            }
        }
        [0.0, 0.0]
    }

    /// Whether the obstacle moves.
    pub fn is_moving(&self) -> bool {
        self.velocity.is_some() || self.path.is_some()
    }
}

fn interpolate_path(path: &[[f64; 3]], t: f64) -> (f64, f64) {
    let first = path[0];
    if t <= first[0] {
        return (first[1], first[2]);
    }
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t <= b[0] {
            let span = b[0] - a[0];
            let s = if span > 0.0 { (t - a[0]) / span } else { 1.0 };
            return (a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]));
        }
    }
    let last = path[path.len() - 1];
    (last[1], last[2])
}

/// Largest coordinate accepted, metres. Beyond it f64 geometry loses the
/// centimetres that clearances are measured in (parry's distances between
/// shapes 1e300 apart come out as nonsense), and no harbour is that large.
pub const MAX_COORDINATE: f64 = 1e7;

/// Longest time step in seconds (a day): the model's own bound on a
/// simulated step.
pub const MAX_DT: f64 = boat_dynamics::simulate::MAX_DT;
/// Longest horizon `steps * dt` in seconds (a year).
pub const MAX_HORIZON: f64 = 3.2e7;

/// Largest thrust limit, N (100 MN: beyond the largest ship's propulsion,
/// and beyond it the scaled subproblem loses every digit of the other
/// variables).
pub const MAX_THRUST: f64 = 1e8;

/// Largest speed in a start or goal state, m/s (three times the speed of
/// sound: beyond any boat, and beyond it the drag overflows).
pub const MAX_SPEED: f64 = 1e3;
/// Largest turn rate in a start or goal state, rad/s.
pub const MAX_TURN_RATE: f64 = 1e2;

/// Largest clearance, m. A clearance of 1e7 m made every subproblem
/// primal infeasible (a numerical error, not a verdict); a kilometre
/// already reaches across any harbour, and 1e4 m still ends in a verdict.
pub const MAX_CLEARANCE: f64 = 1e4;

/// The largest goal tolerance of state component `i` with its unit: the
/// whole range of the component (twice its largest value). A wider one
/// constrains nothing (a free component is `null` in `goal`), and 1e12 m
/// left the goal rows without digits: an "infeasible" verdict on a
/// problem that solves.
fn max_goal_tolerance(i: usize) -> (f64, &'static str) {
    match i {
        0 | 1 => (2.0 * MAX_COORDINATE, " m"),
        2 => (2.0 * MAX_COORDINATE, " rad"),
        3 | 4 => (2.0 * MAX_SPEED, " m/s"),
        _ => (2.0 * MAX_TURN_RATE, " rad/s"),
    }
}

/// One component of a start or goal state: positions within
/// [`MAX_COORDINATE`], a heading within it too (any number of turns),
/// velocities within [`MAX_SPEED`] and [`MAX_TURN_RATE`].
pub(crate) fn check_state_component(field: &str, i: usize, v: f64) -> Result<(), PlanError> {
    match i {
        0 | 1 => check_coordinate(field, v),
        2 => Ok(check_range(
            field,
            v,
            -MAX_COORDINATE,
            MAX_COORDINATE,
            " rad",
        )?),
        3 | 4 => Ok(check_range(field, v, -MAX_SPEED, MAX_SPEED, " m/s")?),
        _ => Ok(check_range(
            field,
            v,
            -MAX_TURN_RATE,
            MAX_TURN_RATE,
            " rad/s",
        )?),
    }
}

/// A finite number of at most [`MAX_COORDINATE`] in magnitude.
fn check_coordinate(field: &str, v: f64) -> Result<(), PlanError> {
    check_finite(field, v)?;
    if v.abs() > MAX_COORDINATE {
        return Err(PlanError::invalid(
            field,
            number(v),
            &format!("must be within +-{MAX_COORDINATE} m"),
        ));
    }
    Ok(())
}

fn check_point(field: &str, p: [f64; 2]) -> Result<(), PlanError> {
    check_coordinate(&format!("{field}[0]"), p[0])?;
    check_coordinate(&format!("{field}[1]"), p[1])?;
    Ok(())
}

fn need<T: Clone>(field: &str, v: &Option<T>, shape: &str) -> Result<T, PlanError> {
    v.clone()
        .ok_or_else(|| PlanError::invalid(field, "missing", &format!("required for shape {shape}")))
}

fn forbid<T>(field: &str, v: &Option<T>, shape: &str) -> Result<(), PlanError> {
    if v.is_some() {
        Err(PlanError::invalid(
            field,
            "given",
            &format!("not a parameter of shape {shape}"),
        ))
    } else {
        Ok(())
    }
}

fn geometry_error(field: &str, value: &str, e: crate::geometry::GeometryError) -> PlanError {
    PlanError::invalid(field, value, &e.to_string())
}

/// Vertices as the file writes them (`[[0, 0], [6, 0], [3, 1]]`), for error messages.
fn points_text(points: &[[f64; 2]]) -> String {
    let inner: Vec<String> = points
        .iter()
        .map(|p| format!("[{}, {}]", p[0], p[1]))
        .collect();
    format!("[{}]", inner.join(", "))
}

/// Largest hull size, m (a radius, a half extent, a polygon vertex's
/// distance from the body origin along each axis): the boat parameters'
/// 10 km. A disc of 1e12 m ended in a numerical error, a rectangle of
/// 1e300 m in a verdict after 15 s.
pub const MAX_HULL: f64 = 1e4;

fn check_hull_size(field: &str, v: f64) -> Result<(), PlanError> {
    Ok(check_range(field, v, 0.0, MAX_HULL, " m")?)
}

impl Hull {
    /// The hull shape in the body frame, validated.
    pub fn resolve(&self, boat: &BoatParams) -> Result<Shape, PlanError> {
        let shape = match self.shape {
            HullShape::Disc => {
                forbid("hull.half_extents", &self.half_extents, "disc")?;
                forbid("hull.points", &self.points, "disc")?;
                let r = need("hull.radius", &self.radius, "disc")?;
                check_positive("hull.radius", r)?;
                check_hull_size("hull.radius", r)?;
                Shape::Disc { radius: r }
            }
            HullShape::Rectangle => {
                forbid("hull.radius", &self.radius, "rectangle")?;
                forbid("hull.points", &self.points, "rectangle")?;
                let he = self
                    .half_extents
                    .unwrap_or([boat.width / 2.0, boat.half_length]);
                for (i, h) in he.iter().enumerate() {
                    check_positive(&format!("hull.half_extents[{i}]"), *h)?;
                    check_hull_size(&format!("hull.half_extents[{i}]"), *h)?;
                }
                Shape::Rectangle { half_extents: he }
            }
            HullShape::Polygon => {
                forbid("hull.radius", &self.radius, "polygon")?;
                forbid("hull.half_extents", &self.half_extents, "polygon")?;
                let pts = need("hull.points", &self.points, "polygon")?;
                for (i, p) in pts.iter().enumerate() {
                    check_point(&format!("hull.points[{i}]"), *p)?;
                    for (c, v) in p.iter().enumerate() {
                        let field = format!("hull.points[{i}][{c}]");
                        check_range(&field, *v, -MAX_HULL, MAX_HULL, " m")?;
                    }
                }
                let text = points_text(&pts);
                let shape = Shape::Polygon { points: pts };
                Collider::new(&shape).map_err(|e| geometry_error("hull.points", &text, e))?;
                shape
            }
        };
        Collider::new(&shape).map_err(|e| geometry_error("hull", "shape", e))?;
        Ok(shape)
    }
}

impl Obstacle {
    /// Whether the obstacle moves (a velocity or a timed path).
    pub fn is_moving(&self) -> bool {
        self.velocity.is_some() || self.path.is_some()
    }

    /// Validate and resolve into a collider in a local frame with its motion.
    pub fn resolve(&self, index: usize) -> Result<ResolvedObstacle, PlanError> {
        let f = |name: &str| format!("obstacles[{index}].{name}");
        let (shape, pose0) = match self.shape {
            ObstacleShape::Circle => self.circle(&f)?,
            ObstacleShape::Rectangle => self.rectangle(&f)?,
            ObstacleShape::Polygon => self.polygon(&f)?,
        };
        self.check_motion(&f)?;
        let collider =
            Collider::new(&shape).map_err(|e| geometry_error(&f("shape"), "shape", e))?;
        let radius = collider.local_aabb_radius();
        let mut resolved = ResolvedObstacle {
            collider,
            shape,
            pose0,
            velocity: self.velocity,
            path: self.path.clone(),
            radius,
        };
        if let Some(path) = &resolved.path {
            // a path gives the reference point's position directly
            let (x, y) = interpolate_path(path, 0.0);
            resolved.pose0.x = x;
            resolved.pose0.y = y;
        }
        Ok(resolved)
    }

    /// A circle's disc and centre.
    fn circle(&self, f: &dyn Fn(&str) -> String) -> Result<(Shape, Pose), PlanError> {
        forbid(&f("half_extents"), &self.half_extents, "circle")?;
        forbid(&f("points"), &self.points, "circle")?;
        forbid(&f("angle"), &self.angle, "circle")?;
        let c = need(&f("center"), &self.center, "circle")?;
        check_point(&f("center"), c)?;
        let r = need(&f("radius"), &self.radius, "circle")?;
        check_positive(&f("radius"), r)?;
        check_range(&f("radius"), r, 0.0, MAX_COORDINATE, " m")?;
        Ok((
            Shape::Disc { radius: r },
            Pose {
                x: c[0],
                y: c[1],
                theta: 0.0,
            },
        ))
    }

    /// A rectangle's half extents and pose.
    fn rectangle(&self, f: &dyn Fn(&str) -> String) -> Result<(Shape, Pose), PlanError> {
        forbid(&f("radius"), &self.radius, "rectangle")?;
        forbid(&f("points"), &self.points, "rectangle")?;
        let c = need(&f("center"), &self.center, "rectangle")?;
        check_point(&f("center"), c)?;
        let he = need(&f("half_extents"), &self.half_extents, "rectangle")?;
        for i in 0..2 {
            let field = format!("{}[{i}]", f("half_extents"));
            check_positive(&field, he[i])?;
            // within the coordinates' range: a 1e12 m wall leaves the
            // distances no digits below a millimetre
            check_range(&field, he[i], 0.0, MAX_COORDINATE, " m")?;
        }
        let angle = self.angle.unwrap_or(0.0);
        check_finite(&f("angle"), angle)?;
        Ok((
            Shape::Rectangle { half_extents: he },
            Pose {
                x: c[0],
                y: c[1],
                theta: angle,
            },
        ))
    }

    /// A polygon in a local frame at its vertex centroid, and that centroid.
    fn polygon(&self, f: &dyn Fn(&str) -> String) -> Result<(Shape, Pose), PlanError> {
        forbid(&f("radius"), &self.radius, "polygon")?;
        forbid(&f("half_extents"), &self.half_extents, "polygon")?;
        forbid(&f("center"), &self.center, "polygon")?;
        forbid(&f("angle"), &self.angle, "polygon")?;
        let pts = need(&f("points"), &self.points, "polygon")?;
        for (i, p) in pts.iter().enumerate() {
            check_point(&format!("{}[{i}]", f("points")), *p)?;
        }
        // checked as given, so that an error names the vertex in the
        // user's coordinates, not in the centroid frame below
        Collider::new(&Shape::Polygon {
            points: pts.clone(),
        })
        .map_err(|e| geometry_error(&f("points"), &points_text(&pts), e))?;
        // local frame at the vertex centroid, so that a `path` moves the centroid
        let n = pts.len().max(1) as f64;
        let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
        let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
        let local = pts.iter().map(|p| [p[0] - cx, p[1] - cy]).collect();
        Ok((
            Shape::Polygon { points: local },
            Pose {
                x: cx,
                y: cy,
                theta: 0.0,
            },
        ))
    }

    /// The motion: a velocity or a path (times not decreasing), not both.
    fn check_motion(&self, f: &dyn Fn(&str) -> String) -> Result<(), PlanError> {
        if self.velocity.is_some() && self.path.is_some() {
            return Err(PlanError::invalid(
                &f("path"),
                "given",
                "give either velocity or path, not both",
            ));
        }
        if let Some(v) = self.velocity {
            check_point(&f("velocity"), v)?;
        }
        if let Some(path) = &self.path {
            if path.is_empty() {
                return Err(PlanError::invalid(
                    &f("path"),
                    "[]",
                    "needs at least one [t, x, y] entry",
                ));
            }
            for (i, p) in path.iter().enumerate() {
                check_finite(&format!("{}[{i}][0]", f("path")), p[0])?;
                check_coordinate(&format!("{}[{i}][1]", f("path")), p[1])?;
                check_coordinate(&format!("{}[{i}][2]", f("path")), p[2])?;
                if i > 0 && p[0] < path[i - 1][0] {
                    return Err(PlanError::invalid(
                        &format!("{}[{i}][0]", f("path")),
                        number(p[0]),
                        "path times must not decrease",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A validated scenario with everything resolved for the solver.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The scenario as given.
    pub scenario: Scenario,
    /// Hull shape in the body frame.
    pub hull_shape: Shape,
    /// Hull collider.
    pub hull: Collider,
    /// Bounding radius of the hull about the centre of mass.
    pub hull_radius: f64,
    /// Obstacles ready for queries.
    pub obstacles: Vec<ResolvedObstacle>,
    /// Start state.
    pub start: State,
}

impl Problem {
    /// Number of steps N.
    pub fn steps(&self) -> usize {
        self.scenario.horizon.steps
    }

    /// Step length (with free time: the starting one).
    pub fn dt(&self) -> f64 {
        self.scenario.horizon.dt
    }

    /// The bounds `(min_dt, max_dt)` of a free final time, if the solver
    /// chooses `dt`.
    pub fn free_time(&self) -> Option<(f64, f64)> {
        self.scenario
            .horizon
            .free_time
            .as_ref()
            .map(|f| (f.min_dt, f.max_dt))
    }
}

/// `steps * dt` within [`MAX_HORIZON`], else an error on `field`.
fn check_span(field: &str, steps: usize, dt: f64) -> Result<(), PlanError> {
    if steps as f64 * dt > MAX_HORIZON {
        return Err(PlanError::invalid(
            field,
            number(dt),
            &format!(
                "steps * dt = {} s exceeds {} s (steps = {steps})",
                number(steps as f64 * dt),
                number(MAX_HORIZON),
            ),
        ));
    }
    Ok(())
}

/// Largest number of steps accepted (the subproblem grows linearly with N).
pub const MAX_STEPS: usize = 20_000;

impl Scenario {
    /// Parse JSON text strictly (unknown keys are errors, and so is an array
    /// in place of an object: [`crate::json::parse_strict`]) and validate.
    ///
    /// A parse error starts with the path of the bad value when there is one
    /// (`horizon.dt: invalid type: string "fast", expected f64 at line 3
    /// column 20`; `start: invalid length 5, ...`), and keeps serde_json's
    /// position.
    pub fn from_json(text: &str) -> Result<Scenario, PlanError> {
        let s: Scenario = crate::json::parse_strict(text).map_err(|f| {
            if f.path.is_empty() {
                PlanError::Parse(f.message)
            } else {
                PlanError::Parse(format!("{}: {}", f.path, f.message))
            }
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Read, parse and validate a scenario file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Scenario, PlanError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| PlanError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        // editors on Windows may start a UTF-8 file with a byte-order mark
        Scenario::from_json(text.strip_prefix('\u{feff}').unwrap_or(&text))
    }

    /// JSON text of the scenario.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Check every field; see [`Scenario::resolve`].
    pub fn validate(&self) -> Result<(), PlanError> {
        self.resolve().map(|_| ())
    }

    /// The limits without the rate limits that cannot bind at the
    /// shortest step the horizon allows ([`Limits::binding_rates`]): the
    /// ones the planner solves with.
    pub fn binding_limits(&self) -> Limits {
        let h = &self.horizon;
        let shortest = h.free_time.as_ref().map_or(h.dt, |f| f.min_dt);
        self.limits.binding_rates(shortest)
    }

    /// Check every field and resolve the shapes for the solver.
    pub fn resolve(&self) -> Result<Problem, PlanError> {
        self.check_states()?;
        self.check_horizon()?;
        self.check_limits_and_costs()?;
        self.solver.validate()?;
        let hull_shape = match &self.hull {
            Some(h) => h.resolve(&self.boat)?,
            None => Shape::Disc {
                radius: self.boat.width / 2.0,
            },
        };
        let hull = Collider::new(&hull_shape).map_err(|e| geometry_error("hull", "shape", e))?;
        let hull_radius = hull.local_aabb_radius();
        let obstacles = self
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| o.resolve(i))
            .collect::<Result<Vec<_>, _>>()?;
        self.check_goal_outside(&obstacles)?;
        let mut scenario = self.clone();
        scenario.limits = self.binding_limits();
        Ok(Problem {
            scenario,
            hull_shape,
            hull,
            hull_radius,
            obstacles,
            start: State::from(self.start),
        })
    }

    /// The boat, the current, the start, the goal and its tolerances.
    fn check_states(&self) -> Result<(), PlanError> {
        self.boat.validate().map_err(|e| e.within("boat"))?;
        self.current.validate()?;
        for (i, v) in self.start.iter().enumerate() {
            check_state_component(&format!("start[{i}]"), i, *v)?;
        }
        for (i, v) in self.goal.iter().enumerate() {
            if let Some(v) = v {
                check_state_component(&format!("goal[{i}]"), i, *v)?;
            }
        }
        for (i, v) in self.goal_tolerance.iter().enumerate() {
            let field = format!("goal_tolerance[{i}]");
            check_nonnegative(&field, *v)?;
            let (most, unit) = max_goal_tolerance(i);
            if *v > most {
                return Err(PlanError::invalid(
                    &field,
                    number(*v),
                    &format!(
                        "must be within [0, {}]{unit}, the component's whole range; a free component is null in goal",
                        number(most)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Steps, `dt` and the free-time bounds within their ranges, the starting
    /// `dt` within the bounds.
    fn check_horizon(&self) -> Result<(), PlanError> {
        let h = &self.horizon;
        if h.steps == 0 || h.steps > MAX_STEPS {
            return Err(PlanError::invalid(
                "horizon.steps",
                h.steps,
                &format!("must be in 1..={MAX_STEPS}"),
            ));
        }
        check_positive("horizon.dt", h.dt)?;
        // a step of a day at most, over a horizon of at most a year: beyond
        // that the transcription's numbers (and the obstacles' motion) lose
        // all meaning in floating point
        check_range("horizon.dt", h.dt, 1e-6, MAX_DT, " s")?;
        check_span("horizon.dt", h.steps, h.dt)?;
        if let Some(ft) = &h.free_time {
            check_positive("horizon.free_time.min_dt", ft.min_dt)?;
            check_range("horizon.free_time.min_dt", ft.min_dt, 1e-6, MAX_DT, " s")?;
            check_positive("horizon.free_time.max_dt", ft.max_dt)?;
            check_range(
                "horizon.free_time.max_dt",
                ft.max_dt,
                ft.min_dt,
                MAX_DT,
                " s",
            )?;
            check_span("horizon.free_time.max_dt", h.steps, ft.max_dt)?;
            if h.dt < ft.min_dt || h.dt > ft.max_dt {
                return Err(PlanError::invalid(
                    "horizon.dt",
                    number(h.dt),
                    &format!(
                        "the starting dt must lie within horizon.free_time [{}, {}]",
                        number(ft.min_dt),
                        number(ft.max_dt)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Thrust limits, clearance and cost weights.
    fn check_limits_and_costs(&self) -> Result<(), PlanError> {
        check_positive("limits.thrust", self.limits.thrust)?;
        check_range("limits.thrust", self.limits.thrust, 0.0, MAX_THRUST, " N")?;
        check_positive("limits.thrust_angle", self.limits.thrust_angle)?;
        if let Some(r) = self.limits.reverse_thrust {
            check_positive("limits.reverse_thrust", r)?;
            if r > self.limits.thrust {
                return Err(PlanError::invalid(
                    "limits.reverse_thrust",
                    number(r),
                    &format!("must be <= limits.thrust = {}", number(self.limits.thrust)),
                ));
            }
        }
        if self.limits.thrust_angle > PI {
            return Err(PlanError::invalid(
                "limits.thrust_angle",
                number(self.limits.thrust_angle),
                "must be <= pi",
            ));
        }
        self.check_rates()?;
        check_nonnegative("clearance", self.clearance)?;
        check_range("clearance", self.clearance, 0.0, MAX_CLEARANCE, " m")?;
        check_nonnegative("costs.fuel", self.costs.fuel)?;
        check_nonnegative("costs.distance", self.costs.distance)?;
        check_nonnegative("costs.time", self.costs.time)?;
        check_nonnegative("costs.smoothness", self.costs.smoothness)?;
        if self.costs.time > 0.0 && self.horizon.free_time.is_none() {
            return Err(PlanError::invalid(
                "costs.time",
                number(self.costs.time),
                "a time cost needs horizon.free_time {min_dt, max_dt}: at a fixed dt the total time is fixed",
            ));
        }
        Ok(())
    }

    /// Rate limits positive and finite, the start's actuator state within
    /// the input bounds.
    fn check_rates(&self) -> Result<(), PlanError> {
        let l = &self.limits;
        if let Some(r) = l.thrust_rate {
            check_positive("limits.thrust_rate", r)?;
        }
        if let Some(r) = l.thrust_angle_rate {
            check_positive("limits.thrust_angle_rate", r)?;
        }
        if let Some([f, d]) = self.start_inputs {
            check_finite("start_inputs[0]", f)?;
            check_finite("start_inputs[1]", d)?;
            if f > l.thrust || -f > l.astern() {
                return Err(PlanError::invalid(
                    "start_inputs[0]",
                    number(f),
                    &format!(
                        "the starting thrust must lie within [-{}, {}] N",
                        number(l.astern()),
                        number(l.thrust)
                    ),
                ));
            }
            if d.abs() > l.thrust_angle {
                return Err(PlanError::invalid(
                    "start_inputs[1]",
                    number(d),
                    &format!(
                        "the starting thrust angle must lie within +-{} rad",
                        number(l.thrust_angle)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A goal inside an obstacle (at the final time) can never be reached:
    /// say so up front.
    fn check_goal_outside(&self, obstacles: &[ResolvedObstacle]) -> Result<(), PlanError> {
        let h = &self.horizon;
        if let (Some(gx), Some(gy)) = (self.goal[0], self.goal[1]) {
            let t_end = h.steps as f64 * h.dt;
            let probe = Collider::new(&Shape::Disc { radius: 1e-3 })
                .map_err(|e| geometry_error("goal", "probe", e))?;
            // with free time the final time is the solver's: only the
            // obstacles that stay put are sure to cover the goal
            let sure = |o: &&ResolvedObstacle| h.free_time.is_none() || !o.is_moving();
            for (i, o) in obstacles.iter().enumerate().filter(|(_, o)| sure(o)) {
                let c = crate::geometry::signed_distance(
                    &probe,
                    Pose {
                        x: gx,
                        y: gy,
                        theta: 0.0,
                    },
                    &o.collider,
                    o.pose_at(t_end),
                );
                if c.distance < 0.0 {
                    return Err(PlanError::invalid(
                        "goal",
                        format!("[{gx}, {gy}]"),
                        &format!("lies inside obstacles[{i}] at the final time {t_end} s"),
                    ));
                }
            }
        }
        Ok(())
    }
}
