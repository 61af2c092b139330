//! An independent checker of planner results.
//!
//! It shares nothing with the planner but the file format: it reads the
//! scenario as JSON (`serde_json::Value`, SCENARIO.md) and the result's
//! states, inputs and `dt`, and recomputes every constraint and the cost with
//! its own transcription of MODEL.md (Table I defaults, the equations, every
//! current field), its own obstacle motion and its own geometry (the `geo`
//! crate for polygon distances and intersection, closed forms for discs, a
//! separating-axis penetration depth for overlapping polygons). No item of
//! `boatsqp`, `boat_dynamics` or `boat_sqp` is used here.
//!
//! Any non-finite number in the trajectory fails the verdict, and a scenario
//! feature the checker does not implement gives an explicit "unsupported"
//! verdict, never a pass.
//!
//! Included with `#[path = ".../tests/check/mod.rs"] mod check;` by the root
//! tests, the boat-sqp tests, the benchmark example and the criterion scenes.

#![allow(dead_code)]
// exact comparisons are meant: equal infinities, a dt copied from the
// scenario, and self-test values that are exact in floating point
#![allow(clippy::float_cmp)]

use std::f64::consts::PI;
use std::fmt::Write as _;

use geo::{Contains, Distance, Euclidean, Intersects, LineString, Point, Polygon};
use serde_json::Value;

mod kkt;
#[allow(unused_imports)]
pub use kkt::{kkt, reduced_cost_gradient, rollout, Kkt};

// ------------------------------------------------------------------ model

/// Boat parameters of MODEL.md, Table I defaults where the file gives none.
#[derive(Debug, Clone, Copy)]
struct Boat {
    m: f64,
    l: f64,
    w: f64,
    h: f64,
    d: f64,
    c_front: f64,
    c_side: f64,
    rho: f64,
    eps: f64,
}

impl Boat {
    fn from_json(v: Option<&Value>, errors: &mut Vec<String>) -> Boat {
        let get =
            |key: &str, default: f64, errors: &mut Vec<String>| match v.and_then(|b| b.get(key)) {
                None => default,
                Some(x) => x.as_f64().unwrap_or_else(|| {
                    errors.push(format!("boat.{key} is not a number: {x}"));
                    f64::NAN
                }),
            };
        Boat {
            m: get("mass", 15000.0, errors),
            l: get("half_length", 8.0, errors),
            w: get("width", 5.0, errors),
            h: get("draft", 2.0, errors),
            d: get("drag_arm", 7.0, errors),
            c_front: get("c_front", 0.05, errors),
            c_side: get("c_side", 0.4, errors),
            rho: get("water_density", 1000.0, errors),
            eps: get("abs_smoothing", 0.1, errors),
        }
    }

    /// MODEL.md's `f(x, u)` with the current `(cx, cy)` at the boat.
    fn f(&self, x: &[f64; 6], u: &[f64; 2], current: [f64; 2]) -> [f64; 6] {
        let (theta, vx, vy, omega) = (x[2], x[3], x[4], x[5]);
        let (force, delta) = (u[0], u[1]);
        let (s, c) = theta.sin_cos();
        let (c2, s2) = (c * c, s * s);
        let a_y = self.w * self.h * c2 + 2.0 * self.l * self.h * s2;
        let a_x = self.w * self.h * s2 + 2.0 * self.l * self.h * c2;
        let cc_y = self.c_front * c2 + self.c_side * s2;
        let cc_x = self.c_front * s2 + self.c_side * c2;
        let rx = vx - current[0];
        let ry = vy - current[1];
        let f_dx = -0.5 * self.rho * cc_x * a_x * rx * (rx * rx + self.eps).sqrt();
        let f_dy = -0.5 * self.rho * cc_y * a_y * ry * (ry * ry + self.eps).sqrt();
        let tau_w = -0.25
            * self.rho
            * self.c_side
            * self.h
            * self.l.powi(4)
            * omega
            * (omega * omega + self.eps).sqrt();
        let inertia = self.m * ((2.0 * self.l).powi(2) + self.w * self.w) / 12.0;
        [
            vx,
            vy,
            omega,
            (force * (theta + delta).sin() + f_dx) / self.m,
            (force * (theta + delta).cos() + f_dy) / self.m,
            (-force * self.l * delta.sin() + self.d * (f_dx * c - f_dy * s) + tau_w) / inertia,
        ]
    }
}

/// The current fields of MODEL.md.
#[derive(Debug, Clone)]
enum Field {
    Still,
    Uniform([f64; 2]),
    Whirlpool {
        scale: f64,
        center: [f64; 2],
    },
    Vortex {
        scale: f64,
        center: [f64; 2],
    },
    River {
        vmax: f64,
        half_width: f64,
        center: [f64; 2],
        angle: f64,
    },
    Grid(Box<Grid>),
    Tidal {
        base: Box<Field>,
        mean: f64,
        constituents: Vec<[f64; 3]>,
    },
}

/// A grid field: samples `v[n][j][i]` (one frame when it does not vary in time).
#[derive(Debug, Clone)]
struct Grid {
    origin: [f64; 2],
    spacing: [f64; 2],
    nx: usize,
    ny: usize,
    nt: usize,
    time_origin: f64,
    time_step: f64,
    cubic: bool,
    vx: Vec<f64>,
    vy: Vec<f64>,
}

impl Grid {
    fn at(&self, data: &[f64], i: usize, j: usize, n: usize) -> f64 {
        data[(n * self.ny + j) * self.nx + i]
    }

    /// Cell index and weights along one axis of `count` samples at
    /// coordinate `q` (in units of the spacing from the first sample): the
    /// samples involved (ghosts as `None` below 0 / at `count`) and their weights.
    fn weights(&self, q: f64, count: usize) -> Vec<(isize, f64)> {
        if count == 1 {
            return vec![(0, 1.0)];
        }
        let q = q.clamp(0.0, (count - 1) as f64);
        let i = (q.floor() as usize).min(count - 2);
        let u = q - i as f64;
        let i = i as isize;
        if self.cubic {
            // Catmull-Rom over p[i-1], p[i], p[i+1], p[i+2]
            let u2 = u * u;
            let u3 = u2 * u;
            vec![
                (i - 1, 0.5 * (-u + 2.0 * u2 - u3)),
                (i, 0.5 * (2.0 - 5.0 * u2 + 3.0 * u3)),
                (i + 1, 0.5 * (u + 4.0 * u2 - 3.0 * u3)),
                (i + 2, 0.5 * (-u2 + u3)),
            ]
        } else {
            vec![(i, 1.0 - u), (i + 1, u)]
        }
    }

    /// Sample along the axes; a ghost one cell beyond an edge is `2 p0 - p1`
    /// along that axis. Beyond two or three edges at once (a corner) MODEL.md
    /// does not say how to combine them: the tensor reading (ghost of the
    /// ghost row) gives `4 p00 - 2 p01 - 2 p10 + p11`, the planner uses the
    /// planar `p00 + (p00 - p01) + (p00 - p10)`. Both reproduce linear
    /// fields; this checker takes the planar one so that the two agree, and
    /// the spec should say so (see the checker's report in issue 12).
    fn sample(&self, data: &[f64], x: f64, y: f64, t: f64) -> f64 {
        let wx = self.weights((x - self.origin[0]) / self.spacing[0], self.nx);
        let wy = self.weights((y - self.origin[1]) / self.spacing[1], self.ny);
        let wt = if self.nt > 1 {
            self.weights((t - self.time_origin) / self.time_step, self.nt)
        } else {
            vec![(0, 1.0)]
        };
        // an index clamped to the grid, and the inner neighbour when it was a ghost
        let axis = |k: isize, count: usize| -> (usize, Option<usize>) {
            let last = count as isize - 1;
            if k < 0 {
                (0, Some(1))
            } else if k > last {
                (last as usize, Some(last as usize - 1))
            } else {
                (k as usize, None)
            }
        };
        let mut v = 0.0;
        for &(n, a) in &wt {
            let (n0, n1) = axis(n, self.nt);
            for &(j, b) in &wy {
                let (j0, j1) = axis(j, self.ny);
                for &(i, c) in &wx {
                    let (i0, i1) = axis(i, self.nx);
                    let base = self.at(data, i0, j0, n0);
                    let mut g = base;
                    if let Some(i1) = i1 {
                        g += base - self.at(data, i1, j0, n0);
                    }
                    if let Some(j1) = j1 {
                        g += base - self.at(data, i0, j1, n0);
                    }
                    if let Some(n1) = n1 {
                        g += base - self.at(data, i0, j0, n1);
                    }
                    v += a * b * c * g;
                }
            }
        }
        v
    }
}

impl Field {
    fn velocity(&self, x: f64, y: f64, t: f64) -> [f64; 2] {
        match self {
            Field::Still => [0.0, 0.0],
            Field::Uniform(v) => *v,
            Field::Whirlpool { scale, center } => {
                let (xx, yy) = (x - center[0], y - center[1]);
                let r1 = (xx * xx + yy * yy).sqrt() + 1.0;
                [scale * -yy / r1, scale * (-xx - yy) / r1]
            }
            Field::Vortex { scale, center } => {
                let (xx, yy) = (x - center[0], y - center[1]);
                let r1 = (xx * xx + yy * yy).sqrt() + 1.0;
                [scale * -yy / r1, scale * xx / r1]
            }
            Field::River {
                vmax,
                half_width,
                center,
                angle,
            } => {
                // along the channel like a heading: (sin a, cos a); n across it
                let along = [angle.sin(), angle.cos()];
                let n = (x - center[0]) * along[1] - (y - center[1]) * along[0];
                if n.abs() > *half_width {
                    return [0.0, 0.0];
                }
                let speed = vmax * (1.0 - (n / half_width).powi(2));
                [speed * along[0], speed * along[1]]
            }
            Field::Grid(g) => [g.sample(&g.vx, x, y, t), g.sample(&g.vy, x, y, t)],
            Field::Tidal {
                base,
                mean,
                constituents,
            } => {
                let s = mean
                    + constituents
                        .iter()
                        .map(|c| c[0] * (2.0 * PI * t / c[1] - c[2]).cos())
                        .sum::<f64>();
                let b = base.velocity(x, y, t);
                [s * b[0], s * b[1]]
            }
        }
    }
}

// ------------------------------------------------------------- JSON reading

fn num(v: &Value, key: &str, default: Option<f64>, what: &str) -> Result<f64, String> {
    match v.get(key) {
        None | Some(Value::Null) => default.ok_or_else(|| format!("{what}.{key} is missing")),
        Some(x) => x
            .as_f64()
            .ok_or_else(|| format!("{what}.{key} is not a number: {x}")),
    }
}

fn pair(v: &Value, key: &str, default: Option<[f64; 2]>, what: &str) -> Result<[f64; 2], String> {
    match v.get(key) {
        None | Some(Value::Null) => default.ok_or_else(|| format!("{what}.{key} is missing")),
        Some(x) => point(x).ok_or_else(|| format!("{what}.{key} is not a point: {x}")),
    }
}

fn point(x: &Value) -> Option<[f64; 2]> {
    let a = x.as_array()?;
    if a.len() != 2 {
        return None;
    }
    Some([a[0].as_f64()?, a[1].as_f64()?])
}

fn points(v: &Value, key: &str, what: &str) -> Result<Vec<[f64; 2]>, String> {
    let a = v
        .get(key)
        .and_then(Value::as_array)
        .ok_or_else(|| format!("{what}.{key} is missing"))?;
    a.iter()
        .map(|p| point(p).ok_or_else(|| format!("{what}.{key}: {p} is not a point")))
        .collect()
}

/// Rows of samples, flattened; `depth` 2 (`[j][i]`) or 3 (`[n][j][i]`).
fn samples(v: &Value, key: &str, shape: &[usize]) -> Result<Vec<f64>, String> {
    fn flatten(v: &Value, dims: &[usize], out: &mut Vec<f64>, key: &str) -> Result<(), String> {
        if dims.is_empty() {
            out.push(
                v.as_f64()
                    .ok_or_else(|| format!("current.{key}: {v} is not a number"))?,
            );
            return Ok(());
        }
        let a = v
            .as_array()
            .filter(|a| a.len() == dims[0])
            .ok_or_else(|| format!("current.{key}: expected {} entries", dims[0]))?;
        for c in a {
            flatten(c, &dims[1..], out, key)?;
        }
        Ok(())
    }
    let mut out = Vec::new();
    let data = v
        .get(key)
        .ok_or_else(|| format!("current.{key} is missing"))?;
    flatten(data, shape, &mut out, key)?;
    Ok(out)
}

/// `Err` for a malformed field, `Ok(Err(kind))` for a kind the checker does not know.
fn field(v: Option<&Value>) -> Result<Result<Field, String>, String> {
    let Some(v) = v else {
        return Ok(Ok(Field::Still));
    };
    let w = "current";
    let kind = v.get("kind").and_then(Value::as_str).unwrap_or("");
    let center = || pair(v, "center", Some([0.0, 0.0]), w);
    Ok(Ok(match kind {
        "none" => Field::Still,
        "uniform" => Field::Uniform([num(v, "vx", Some(0.0), w)?, num(v, "vy", Some(0.0), w)?]),
        "whirlpool" => Field::Whirlpool {
            scale: num(v, "scale", Some(1.0), w)?,
            center: center()?,
        },
        "vortex" => Field::Vortex {
            scale: num(v, "scale", Some(1.0), w)?,
            center: center()?,
        },
        "river" => Field::River {
            vmax: num(v, "vmax", None, w)?,
            half_width: num(v, "half_width", None, w)?,
            center: center()?,
            angle: num(v, "angle", Some(0.0), w)?,
        },
        "grid" => {
            let shape: Vec<usize> = v
                .get("shape")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .filter_map(|s| s.as_u64().map(|s| s as usize))
                        .collect()
                })
                .unwrap_or_default();
            if shape.len() != 2 && shape.len() != 3 {
                return Err(format!(
                    "current.shape: {shape:?} is not [nx, ny] or [nx, ny, nt]"
                ));
            }
            let (nx, ny) = (shape[0], shape[1]);
            let nt = shape.get(2).copied().unwrap_or(1);
            if nx == 0 || ny == 0 || nt == 0 {
                return Err(format!("current.shape {shape:?} has an empty axis"));
            }
            let dims: Vec<usize> = if shape.len() == 3 {
                vec![nt, ny, nx]
            } else {
                vec![ny, nx]
            };
            let cubic = match v.get("interpolation").and_then(Value::as_str) {
                None | Some("bicubic") => true,
                Some("bilinear") => false,
                Some(other) => return Ok(Err(format!("grid interpolation {other:?}"))),
            };
            Field::Grid(Box::new(Grid {
                origin: pair(v, "origin", None, w)?,
                spacing: pair(v, "spacing", None, w)?,
                nx,
                ny,
                nt,
                time_origin: num(v, "time_origin", Some(0.0), w)?,
                time_step: num(v, "time_step", if nt > 1 { None } else { Some(1.0) }, w)?,
                cubic,
                vx: samples(v, "vx", &dims)?,
                vy: samples(v, "vy", &dims)?,
            }))
        }
        "tidal" => {
            let base = match field(v.get("base"))? {
                Ok(b) => b,
                Err(k) => return Ok(Err(k)),
            };
            let constituents = v
                .get("constituents")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .map(|c| {
                            Ok([
                                num(c, "amplitude", None, "current.constituents[]")?,
                                num(c, "period", None, "current.constituents[]")?,
                                num(c, "phase", Some(0.0), "current.constituents[]")?,
                            ])
                        })
                        .collect::<Result<Vec<_>, String>>()
                })
                .transpose()?
                .unwrap_or_default();
            Field::Tidal {
                base: Box::new(base),
                mean: num(v, "mean", Some(0.0), w)?,
                constituents,
            }
        }
        other => return Ok(Err(format!("current kind {other:?}"))),
    }))
}

// ---------------------------------------------------------------- geometry

/// A convex shape in its local frame.
#[derive(Debug, Clone)]
enum Shape {
    Disc(f64),
    Convex(Vec<[f64; 2]>),
}

impl Shape {
    /// Bounding radius about the local origin.
    fn radius(&self) -> f64 {
        match self {
            Shape::Disc(r) => *r,
            Shape::Convex(p) => p.iter().map(|q| q[0].hypot(q[1])).fold(0.0, f64::max),
        }
    }
}

fn rectangle(a: f64, b: f64) -> Shape {
    Shape::Convex(vec![[-a, -b], [a, -b], [a, b], [-a, b]])
}

/// A shape placed at `(x, y)` turned by `theta` like a heading (body x
/// starboard, body y forward; `theta` from +y toward +x).
#[derive(Debug, Clone)]
enum Placed {
    Disc([f64; 2], f64),
    Convex(Vec<[f64; 2]>),
}

fn place(shape: &Shape, x: f64, y: f64, theta: f64) -> Placed {
    let (s, c) = theta.sin_cos();
    match shape {
        Shape::Disc(r) => Placed::Disc([x, y], *r),
        Shape::Convex(p) => Placed::Convex(
            p.iter()
                .map(|q| [x + q[0] * c + q[1] * s, y - q[0] * s + q[1] * c])
                .collect(),
        ),
    }
}

fn geo_polygon(p: &[[f64; 2]]) -> Polygon<f64> {
    Polygon::new(
        LineString::from(p.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// Penetration depth of two overlapping convex polygons: the smallest
/// overlap of their projections over the edge normals of both.
fn penetration(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut depth = f64::INFINITY;
    for poly in [a, b] {
        for k in 0..poly.len() {
            let p = poly[k];
            let q = poly[(k + 1) % poly.len()];
            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
            let len = ex.hypot(ey);
            if len <= 0.0 {
                continue;
            }
            let n = [-ey / len, ex / len];
            let proj = |s: &[[f64; 2]]| {
                s.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        let d = v[0] * n[0] + v[1] * n[1];
                        (lo.min(d), hi.max(d))
                    })
            };
            let (alo, ahi) = proj(a);
            let (blo, bhi) = proj(b);
            depth = depth.min((ahi - blo).min(bhi - alo));
        }
    }
    depth.max(0.0)
}

/// Signed distance between two placed shapes: the gap when apart, minus an
/// (exact for convex shapes) penetration depth when they overlap.
fn signed_distance(a: &Placed, b: &Placed) -> f64 {
    match (a, b) {
        (Placed::Disc(c1, r1), Placed::Disc(c2, r2)) => {
            (c1[0] - c2[0]).hypot(c1[1] - c2[1]) - r1 - r2
        }
        (Placed::Disc(c, r), Placed::Convex(p)) | (Placed::Convex(p), Placed::Disc(c, r)) => {
            let poly = geo_polygon(p);
            let pt = Point::new(c[0], c[1]);
            if poly.contains(&pt) || poly.exterior().intersects(&pt) {
                -Euclidean.distance(&pt, poly.exterior()) - r
            } else {
                Euclidean.distance(&pt, &poly) - r
            }
        }
        (Placed::Convex(p), Placed::Convex(q)) => {
            let (pa, pb) = (geo_polygon(p), geo_polygon(q));
            if pa.intersects(&pb) {
                -penetration(p, q)
            } else {
                Euclidean.distance(&pa, &pb)
            }
        }
    }
}

/// How an obstacle's reference point moves.
#[derive(Debug, Clone)]
enum Motion {
    Fixed,
    Velocity([f64; 2]),
    Path(Vec<[f64; 3]>),
}

/// An obstacle: a shape about its reference point (the centre, or a
/// polygon's vertex mean), that point at t = 0, its angle and its motion.
#[derive(Debug, Clone)]
struct Obstacle {
    shape: Shape,
    reference: [f64; 2],
    angle: f64,
    motion: Motion,
}

impl Obstacle {
    /// Reference point at time `t`: `reference + velocity t`, or the path
    /// interpolated linearly and held at its ends.
    fn position(&self, t: f64) -> [f64; 2] {
        match &self.motion {
            Motion::Fixed => self.reference,
            Motion::Velocity(v) => [self.reference[0] + v[0] * t, self.reference[1] + v[1] * t],
            Motion::Path(p) => {
                if t <= p[0][0] {
                    return [p[0][1], p[0][2]];
                }
                for w in p.windows(2) {
                    if t <= w[1][0] {
                        let span = w[1][0] - w[0][0];
                        let s = if span > 0.0 {
                            (t - w[0][0]) / span
                        } else {
                            1.0
                        };
                        return [
                            w[0][1] + s * (w[1][1] - w[0][1]),
                            w[0][2] + s * (w[1][2] - w[0][2]),
                        ];
                    }
                }
                let last = p[p.len() - 1];
                [last[1], last[2]]
            }
        }
    }

    fn placed(&self, t: f64) -> Placed {
        let p = self.position(t);
        place(&self.shape, p[0], p[1], self.angle)
    }

    /// Length of the reference point's track between `t0` and `t1`.
    fn travel(&self, t0: f64, t1: f64) -> f64 {
        match &self.motion {
            Motion::Fixed => 0.0,
            Motion::Velocity(v) => v[0].hypot(v[1]) * (t1 - t0),
            Motion::Path(p) => {
                let mut ts = vec![t0];
                ts.extend(p.iter().map(|q| q[0]).filter(|&t| t > t0 && t < t1));
                ts.push(t1);
                ts.windows(2)
                    .map(|w| {
                        let (a, b) = (self.position(w[0]), self.position(w[1]));
                        (a[0] - b[0]).hypot(a[1] - b[1])
                    })
                    .sum()
            }
        }
    }
}

fn hull(v: Option<&Value>, boat: &Boat) -> Result<Shape, String> {
    let Some(h) = v else {
        return Ok(Shape::Disc(boat.w / 2.0));
    };
    match h.get("shape").and_then(Value::as_str) {
        Some("disc") => Ok(Shape::Disc(num(h, "radius", None, "hull")?)),
        Some("rectangle") => {
            let he = pair(h, "half_extents", Some([boat.w / 2.0, boat.l]), "hull")?;
            Ok(rectangle(he[0], he[1]))
        }
        Some("polygon") => Ok(Shape::Convex(points(h, "points", "hull")?)),
        other => Err(format!("hull shape {other:?}")),
    }
}

fn obstacle(o: &Value, i: usize) -> Result<Obstacle, String> {
    let w = format!("obstacles[{i}]");
    let (shape, reference, angle) = match o.get("shape").and_then(Value::as_str) {
        Some("circle") => (
            Shape::Disc(num(o, "radius", None, &w)?),
            pair(o, "center", None, &w)?,
            0.0,
        ),
        Some("rectangle") => {
            let he = pair(o, "half_extents", None, &w)?;
            (
                rectangle(he[0], he[1]),
                pair(o, "center", None, &w)?,
                num(o, "angle", Some(0.0), &w)?,
            )
        }
        Some("polygon") => {
            let p = points(o, "points", &w)?;
            if p.is_empty() {
                return Err(format!("{w}.points is empty"));
            }
            let n = p.len() as f64;
            let m = [
                p.iter().map(|q| q[0]).sum::<f64>() / n,
                p.iter().map(|q| q[1]).sum::<f64>() / n,
            ];
            let local = p.iter().map(|q| [q[0] - m[0], q[1] - m[1]]).collect();
            (Shape::Convex(local), m, 0.0)
        }
        other => return Err(format!("{w}: shape {other:?}")),
    };
    let motion = if let Some(v) = o.get("velocity").filter(|v| !v.is_null()) {
        Motion::Velocity(point(v).ok_or_else(|| format!("{w}.velocity: {v}"))?)
    } else if let Some(p) = o.get("path").filter(|v| !v.is_null()) {
        let path: Vec<[f64; 3]> = p
            .as_array()
            .ok_or_else(|| format!("{w}.path: {p}"))?
            .iter()
            .map(|q| {
                let a = q.as_array().filter(|a| a.len() == 3)?;
                Some([a[0].as_f64()?, a[1].as_f64()?, a[2].as_f64()?])
            })
            .collect::<Option<_>>()
            .ok_or_else(|| format!("{w}.path: {p}"))?;
        if path.is_empty() {
            return Err(format!("{w}.path is empty"));
        }
        Motion::Path(path)
    } else {
        Motion::Fixed
    };
    Ok(Obstacle {
        shape,
        reference,
        angle,
        motion,
    })
}

// ------------------------------------------------------------------ report

/// One hull-obstacle distance: where and how close.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Signed distance hull-obstacle, metres (negative: overlap).
    pub distance: f64,
    /// `distance - clearance` of the scenario.
    pub margin: f64,
    /// Obstacle index.
    pub obstacle: usize,
    /// Knot, or the first knot of the segment.
    pub knot: usize,
    /// Position within the segment `knot -> knot + 1` (0 at the knot).
    pub s: f64,
}

/// Everything the checker recomputed from a trajectory.
#[derive(Debug, Clone)]
pub struct Report {
    /// Scenario name.
    pub name: String,
    /// Malformed input (wrong lengths, an unreadable scenario): the verdict fails.
    pub errors: Vec<String>,
    /// Scenario features this checker does not implement: the verdict is "unsupported".
    pub unsupported: Vec<String>,
    /// First non-finite number in the states, inputs or dt, if any.
    pub non_finite: Option<String>,
    /// The transcription checked (`forward_euler` or `backward_euler`).
    pub transcription: String,
    /// `max |states[0] - start|`.
    pub start_defect: f64,
    /// Largest absolute transcription residual over steps and components,
    /// and the start's (like the result's `max_defect`); infinite for NaN.
    pub max_defect: f64,
    /// Step and component of the largest dynamics residual.
    pub defect_at: (usize, usize),
    /// `max(0, |x_N[i] - goal[i]| - tol[i])` per component; `None` for a free one.
    pub goal_excess: [Option<f64>; 6],
    /// Largest `|F| - thrust` (or `-F - reverse_thrust`), newtons, >= 0.
    pub thrust_excess: f64,
    /// Largest `|delta| - thrust_angle`, radians, >= 0.
    pub angle_excess: f64,
    /// Largest excess over the rate limits, in the limit's units times dt, >= 0.
    pub rate_excess: f64,
    /// The scenario's thrust bound (for relative tolerances).
    pub thrust_limit: f64,
    /// Smallest knot clearance (`None` without obstacles).
    pub min_knot: Option<Clearance>,
    /// Smallest clearance over knots and densely sampled motion between them.
    pub min_between: Option<Clearance>,
    /// Whether the scenario asks for clearance between knots (`solver.check_between_knots`, default true).
    pub between_required: bool,
    /// Cost recomputed from the trajectory and the scenario's weights.
    pub cost: f64,
    /// `dt` of the result against the scenario's: mismatch message, if any.
    pub dt_mismatch: Option<String>,
}

/// Tolerances of a verdict.
#[derive(Debug, Clone, Copy)]
pub struct Tol {
    /// Largest accepted defect (start and dynamics).
    pub defect: f64,
    /// Largest accepted goal excess.
    pub goal: f64,
    /// Largest accepted thrust excess relative to the thrust bound.
    pub thrust_rel: f64,
    /// Largest accepted angle excess, radians.
    pub angle: f64,
    /// Largest accepted knot clearance violation, metres.
    pub clearance: f64,
    /// Largest accepted clearance violation between knots, metres.
    pub between: f64,
}

impl Default for Tol {
    /// Defect, goal and knot clearance 1e-6; bounds 1e-9; between knots 1e-3 m
    /// (the planner's sweep is exact to a millimetre).
    fn default() -> Self {
        Tol {
            defect: 1e-6,
            goal: 1e-6,
            thrust_rel: 1e-9,
            angle: 1e-9,
            clearance: 1e-6,
            between: 1.1e-3,
        }
    }
}

/// What the checker concludes.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every constraint holds within the tolerances.
    Verified,
    /// These constraints fail.
    Failed(Vec<String>),
    /// The checker cannot judge these features (never a pass).
    Unsupported(Vec<String>),
}

impl Verdict {
    /// Whether the result is verified.
    pub fn ok(&self) -> bool {
        *self == Verdict::Verified
    }

    /// One short word for a table column.
    pub fn word(&self) -> &'static str {
        match self {
            Verdict::Verified => "verified",
            Verdict::Failed(_) => "FAILED",
            Verdict::Unsupported(_) => "unsupported",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Verdict::Verified => write!(f, "verified"),
            Verdict::Failed(w) => write!(f, "FAILED: {}", w.join("; ")),
            Verdict::Unsupported(w) => write!(f, "unsupported: {}", w.join("; ")),
        }
    }
}

/// `a.max(b)`, infinite when `b` is NaN (`f64::max` skips NaN).
fn worst(a: f64, b: f64) -> f64 {
    if b.is_nan() {
        f64::INFINITY
    } else {
        a.max(b)
    }
}

impl Report {
    /// Largest goal excess over the constrained components.
    pub fn goal_max(&self) -> f64 {
        self.goal_excess
            .iter()
            .flatten()
            .fold(0.0, |m, &e| worst(m, e))
    }

    /// Largest bound excess: thrust relative to its bound, angle, rates.
    pub fn bound_excess(&self) -> f64 {
        worst(
            worst(
                self.thrust_excess / self.thrust_limit.max(1.0),
                self.angle_excess,
            ),
            self.rate_excess,
        )
    }

    /// Every constraint that fails at `tol`, in words.
    pub fn failures(&self, tol: Tol) -> Vec<String> {
        let mut w: Vec<String> = self.errors.clone();
        if let Some(nf) = &self.non_finite {
            w.push(format!("non-finite number: {nf}"));
        }
        if let Some(m) = &self.dt_mismatch {
            w.push(m.clone());
        }
        let fails = |v: f64, t: f64| v.is_nan() || v > t;
        if fails(self.start_defect, tol.defect) {
            w.push(format!(
                "states[0] is {:e} off the start",
                self.start_defect
            ));
        }
        if fails(self.max_defect, tol.defect) {
            w.push(format!(
                "{} defect {:e} (step {}, component {})",
                self.transcription, self.max_defect, self.defect_at.0, self.defect_at.1
            ));
        }
        for (i, e) in self.goal_excess.iter().enumerate() {
            if let Some(e) = e {
                if fails(*e, tol.goal) {
                    w.push(format!(
                        "goal component {i} missed by {e:e} beyond its tolerance"
                    ));
                }
            }
        }
        if fails(
            self.thrust_excess,
            tol.thrust_rel * self.thrust_limit.max(1.0),
        ) {
            w.push(format!(
                "thrust bound exceeded by {:e} N",
                self.thrust_excess
            ));
        }
        if fails(self.angle_excess, tol.angle) {
            w.push(format!(
                "thrust angle bound exceeded by {:e} rad",
                self.angle_excess
            ));
        }
        if fails(self.rate_excess, tol.angle.max(tol.thrust_rel)) {
            w.push(format!("rate limit exceeded by {:e}", self.rate_excess));
        }
        if let Some(c) = self.min_knot {
            if c.margin.is_nan() || c.margin < -tol.clearance {
                w.push(format!(
                    "obstacles[{}] at knot {}: distance {:.6} m, margin {:e} m",
                    c.obstacle, c.knot, c.distance, c.margin
                ));
            }
        }
        if self.between_required {
            if let Some(c) = self.min_between {
                if c.margin.is_nan() || c.margin < -tol.between {
                    w.push(format!(
                        "obstacles[{}] between knots {} and {} (s = {:.3}): distance {:.6} m, margin {:e} m",
                        c.obstacle,
                        c.knot,
                        c.knot + 1,
                        c.s,
                        c.distance,
                        c.margin
                    ));
                }
            }
        }
        if self.cost.is_nan() {
            w.push("cost is NaN".into());
        }
        w
    }

    /// The verdict at `tol`: unsupported features first, then failures.
    pub fn verdict(&self, tol: Tol) -> Verdict {
        if !self.unsupported.is_empty() {
            return Verdict::Unsupported(self.unsupported.clone());
        }
        let f = self.failures(tol);
        if f.is_empty() {
            Verdict::Verified
        } else {
            Verdict::Failed(f)
        }
    }

    /// Smallest knot distance (comparable to the result's `min_clearance`).
    pub fn min_distance(&self) -> Option<f64> {
        self.min_knot.map(|c| c.distance)
    }

    /// One line: defect, goal, bounds, clearances, cost.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "defect {:.1e}, goal {:.1e}, bounds {:.1e}",
            self.max_defect,
            self.goal_max(),
            self.bound_excess()
        );
        if let Some(c) = self.min_knot {
            let _ = write!(
                s,
                ", knot margin {:.4} (obstacles[{}] knot {})",
                c.margin, c.obstacle, c.knot
            );
        }
        if let Some(c) = self.min_between {
            let _ = write!(
                s,
                ", between {:.4} (obstacles[{}] knot {} s {:.2})",
                c.margin, c.obstacle, c.knot, c.s
            );
        }
        let _ = write!(s, ", cost {:.6}", self.cost);
        s
    }

    /// Compare the planner's claimed figures with the recomputed ones;
    /// `Err` names each that disagrees. Defect and cost to `1e-9 + 1e-6 |ours|`,
    /// the knot clearance to 1e-6 m (two geometry libraries).
    pub fn compare_claims(
        &self,
        max_defect: f64,
        min_clearance: Option<f64>,
        cost: f64,
    ) -> Result<(), String> {
        let mut w = Vec::new();
        // equal infinities (a NaN defect is reported infinite) agree too
        let close =
            |a: f64, b: f64, abs: f64, rel: f64| a == b || (a - b).abs() <= abs + rel * b.abs();
        if !close(max_defect, self.max_defect, 1e-9, 1e-6) {
            w.push(format!(
                "claimed max_defect {max_defect:e}, recomputed {:e}",
                self.max_defect
            ));
        }
        match (min_clearance, self.min_distance()) {
            (None, None) => {}
            (Some(a), Some(b)) if close(a, b, 1e-6, 0.0) => {}
            (a, b) => w.push(format!("claimed min_clearance {a:?}, recomputed {b:?}")),
        }
        if !close(cost, self.cost, 1e-9, 1e-9) {
            w.push(format!("claimed cost {cost}, recomputed {}", self.cost));
        }
        if w.is_empty() {
            Ok(())
        } else {
            Err(w.join("; "))
        }
    }
}

// ------------------------------------------------------------------- check

/// Check a trajectory (`states` N + 1 rows, `inputs` N rows, step `dt`)
/// against the scenario given as JSON text.
pub fn check_text(scenario: &str, states: &[[f64; 6]], inputs: &[[f64; 2]], dt: f64) -> Report {
    match serde_json::from_str::<Value>(scenario) {
        Ok(v) => check(&v, states, inputs, dt),
        Err(e) => {
            let mut r = empty_report("?");
            r.errors.push(format!("scenario JSON does not parse: {e}"));
            r
        }
    }
}

fn empty_report(name: &str) -> Report {
    Report {
        name: name.to_string(),
        errors: Vec::new(),
        unsupported: Vec::new(),
        non_finite: None,
        transcription: "forward_euler".into(),
        start_defect: 0.0,
        max_defect: 0.0,
        defect_at: (0, 0),
        goal_excess: [None; 6],
        thrust_excess: 0.0,
        angle_excess: 0.0,
        rate_excess: 0.0,
        thrust_limit: 10000.0,
        min_knot: None,
        min_between: None,
        between_required: true,
        cost: 0.0,
        dt_mismatch: None,
    }
}

/// Check a trajectory against the scenario as a JSON value.
pub fn check(sc: &Value, states: &[[f64; 6]], inputs: &[[f64; 2]], dt: f64) -> Report {
    let name = sc.get("name").and_then(Value::as_str).unwrap_or("");
    let mut r = empty_report(name);
    if let Err(e) = check_into(&mut r, sc, states, inputs, dt) {
        r.errors.push(e);
    }
    r
}

/// The checks in order: the horizon and sizes, finiteness, the start, the
/// dynamics, the goal, the input bounds and rates, the cost and the
/// clearances. A malformed scenario is an `Err`; an unsupported feature is
/// noted and its check skipped.
fn check_into(
    r: &mut Report,
    sc: &Value,
    states: &[[f64; 6]],
    inputs: &[[f64; 2]],
    dt: f64,
) -> Result<(), String> {
    let mut errors = Vec::new();
    let boat = Boat::from_json(sc.get("boat"), &mut errors);
    r.errors.extend(errors);
    let field = match field(sc.get("current"))? {
        Ok(f) => f,
        Err(kind) => {
            r.unsupported.push(kind);
            Field::Still
        }
    };
    let n = check_horizon(r, sc, states, inputs, dt)?;
    check_finite(r, states, inputs, dt);
    check_start(r, sc, states)?;
    check_dynamics(r, sc, (&boat, &field), states, inputs, dt);
    check_goal(r, sc, &states[n])?;
    let thrust = check_inputs(r, sc, inputs, dt)?;
    r.cost = recomputed_cost(sc, states, inputs, dt, thrust)?;
    check_clearances(r, sc, &boat, states, dt)
}

/// The horizon's step count (the states and inputs must fit it) and the
/// result's `dt` against the scenario's or its free-time bounds.
fn check_horizon(
    r: &mut Report,
    sc: &Value,
    states: &[[f64; 6]],
    inputs: &[[f64; 2]],
    dt: f64,
) -> Result<usize, String> {
    let horizon = sc.get("horizon").ok_or("horizon is missing")?;
    let n = horizon
        .get("steps")
        .and_then(Value::as_u64)
        .ok_or("horizon.steps is missing")? as usize;
    let sc_dt = num(horizon, "dt", None, "horizon")?;
    if let Some(ft) = horizon.get("free_time").filter(|v| !v.is_null()) {
        let lo = num(ft, "min_dt", None, "horizon.free_time")?;
        let hi = num(ft, "max_dt", None, "horizon.free_time")?;
        if !(dt >= lo && dt <= hi) {
            r.dt_mismatch = Some(format!("dt {dt} outside the free-time bounds [{lo}, {hi}]"));
        }
    } else if !(dt == sc_dt || (dt - sc_dt).abs() <= 1e-12 * sc_dt.abs()) {
        r.dt_mismatch = Some(format!("dt {dt} is not the scenario's {sc_dt}"));
    }
    if states.len() != n + 1 || inputs.len() != n {
        return Err(format!(
            "{} states and {} inputs for N = {n} (expected {} and {n})",
            states.len(),
            inputs.len(),
            n + 1
        ));
    }
    Ok(n)
}

/// The first NaN or infinity met in `dt`, the states or the inputs; every
/// measure after this one is NaN-aware.
fn check_finite(r: &mut Report, states: &[[f64; 6]], inputs: &[[f64; 2]], dt: f64) {
    if !dt.is_finite() {
        r.non_finite = Some(format!("dt = {dt}"));
    }
    let first = |what: &str, rows: &mut dyn Iterator<Item = &[f64]>| {
        rows.enumerate().find_map(|(k, x)| {
            let (i, v) = x.iter().enumerate().find(|(_, v)| !v.is_finite())?;
            Some(format!("{what}[{k}][{i}] = {v}"))
        })
    };
    // a state's names the failure before dt's, an input's only after both
    if let Some(m) = first("states", &mut states.iter().map(|x| &x[..])) {
        r.non_finite = Some(m);
    }
    if r.non_finite.is_none() {
        r.non_finite = first("inputs", &mut inputs.iter().map(|u| &u[..]));
    }
}

/// `max |states[0] - start|`, which also starts the largest defect.
fn check_start(r: &mut Report, sc: &Value, states: &[[f64; 6]]) -> Result<(), String> {
    let start = sc
        .get("start")
        .and_then(Value::as_array)
        .filter(|a| a.len() == 6)
        .ok_or("start is not 6 numbers")?;
    for i in 0..6 {
        let s = start[i].as_f64().ok_or("start is not 6 numbers")?;
        r.start_defect = worst(r.start_defect, (states[0][i] - s).abs());
    }
    r.max_defect = r.start_defect;
    Ok(())
}

/// The largest transcription residual (forward or backward Euler, as the
/// scenario's solver asks) and where it is.
fn check_dynamics(
    r: &mut Report,
    sc: &Value,
    (boat, field): (&Boat, &Field),
    states: &[[f64; 6]],
    inputs: &[[f64; 2]],
    dt: f64,
) {
    let transcription = sc
        .get("solver")
        .and_then(|s| s.get("transcription"))
        .and_then(Value::as_str)
        .unwrap_or("forward_euler");
    r.transcription = transcription.to_string();
    let backward = match transcription {
        "forward_euler" => false,
        "backward_euler" => true,
        other => {
            r.unsupported.push(format!("transcription {other:?}"));
            false
        }
    };
    let mut worst_dyn = -1.0;
    for k in 0..inputs.len() {
        let (x, t) = if backward {
            (&states[k + 1], (k + 1) as f64 * dt)
        } else {
            (&states[k], k as f64 * dt)
        };
        let c = field.velocity(x[0], x[1], t);
        let f = boat.f(x, &inputs[k], c);
        for i in 0..6 {
            let d = (states[k + 1][i] - states[k][i] - dt * f[i]).abs();
            let d = if d.is_nan() { f64::INFINITY } else { d };
            if d > worst_dyn {
                worst_dyn = d;
                r.defect_at = (k, i);
            }
        }
    }
    r.max_defect = worst(r.max_defect, worst_dyn.max(0.0));
}

/// How far the last state `end` misses each given goal component beyond
/// its tolerance (infinite for NaN).
fn check_goal(r: &mut Report, sc: &Value, end: &[f64; 6]) -> Result<(), String> {
    for (i, spec) in goal_spec(sc)?.into_iter().enumerate() {
        let Some((g, tol)) = spec else { continue };
        let e = (end[i] - g).abs() - tol;
        r.goal_excess[i] = Some(if e.is_nan() {
            f64::INFINITY
        } else {
            e.max(0.0)
        });
    }
    Ok(())
}

/// The input bounds (ahead, astern, angle) and the rate limits; returns the
/// thrust bound.
fn check_inputs(r: &mut Report, sc: &Value, inputs: &[[f64; 2]], dt: f64) -> Result<f64, String> {
    let empty = Value::Object(Default::default());
    let limits = sc.get("limits").unwrap_or(&empty);
    let thrust = num(limits, "thrust", Some(10000.0), "limits")?;
    let angle = num(limits, "thrust_angle", Some(2.0 * PI / 5.0), "limits")?;
    let reverse = num(limits, "reverse_thrust", Some(thrust), "limits")?;
    r.thrust_limit = thrust;
    for u in inputs {
        r.thrust_excess = worst(r.thrust_excess, u[0] - thrust);
        r.thrust_excess = worst(r.thrust_excess, -u[0] - reverse);
        r.angle_excess = worst(r.angle_excess, u[1].abs() - angle);
    }
    let rates = [
        limits.get("thrust_rate").and_then(Value::as_f64),
        limits.get("thrust_angle_rate").and_then(Value::as_f64),
    ];
    let start_inputs = sc.get("start_inputs").and_then(point);
    for (c, rate) in rates.iter().enumerate() {
        let Some(rate) = rate else { continue };
        // in units of the bound: newtons per thrust, radians for the angle
        let scale = if c == 0 { thrust.max(1.0) } else { 1.0 };
        let mut prev = start_inputs.map(|p| p[c]);
        for u in inputs {
            if let Some(p) = prev {
                r.rate_excess = worst(r.rate_excess, ((u[c] - p).abs() - rate * dt) / scale);
            }
            prev = Some(u[c]);
        }
    }
    Ok(thrust)
}

/// The cost from the trajectory and the scenario's weights: fuel sum dt |F|
/// and distance sum dt (vx^2 + vy^2) over k = 0..N-1, smoothness over
/// consecutive inputs (the thrust in units of `thrust`), time on the total
/// time.
fn recomputed_cost(
    sc: &Value,
    states: &[[f64; 6]],
    inputs: &[[f64; 2]],
    dt: f64,
    thrust: f64,
) -> Result<f64, String> {
    let n = inputs.len();
    let empty = Value::Object(Default::default());
    let costs = sc.get("costs").unwrap_or(&empty);
    let w_fuel = num(costs, "fuel", Some(0.0), "costs")?;
    let w_dist = num(costs, "distance", Some(0.0), "costs")?;
    let w_time = num(costs, "time", Some(0.0), "costs")?;
    let w_smooth = num(costs, "smoothness", Some(0.0), "costs")?;
    let mut cost = 0.0;
    if w_fuel != 0.0 {
        cost += w_fuel * inputs.iter().map(|u| dt * u[0].abs()).sum::<f64>();
    }
    if w_dist != 0.0 {
        cost += w_dist
            * states[..n]
                .iter()
                .map(|x| dt * (x[3] * x[3] + x[4] * x[4]))
                .sum::<f64>();
    }
    if w_time != 0.0 {
        cost += w_time * n as f64 * dt;
    }
    if w_smooth != 0.0 {
        cost += w_smooth
            * inputs
                .windows(2)
                .map(|p| {
                    let df = (p[1][0] - p[0][0]) / dt / thrust;
                    let dd = (p[1][1] - p[0][1]) / dt;
                    dt * (df * df + dd * dd)
                })
                .sum::<f64>();
    }
    Ok(cost)
}

/// The smallest clearance at the knots and over the motion between them,
/// for every obstacle of a supported shape (none when a number is not
/// finite: the verdict already fails).
fn check_clearances(
    r: &mut Report,
    sc: &Value,
    boat: &Boat,
    states: &[[f64; 6]],
    dt: f64,
) -> Result<(), String> {
    let hull = match hull(sc.get("hull"), boat) {
        Ok(h) => h,
        Err(e) if e.starts_with("hull shape") => {
            r.unsupported.push(e);
            return Ok(());
        }
        Err(e) => return Err(e),
    };
    let clearance = num(sc, "clearance", Some(0.0), "scenario")?;
    r.between_required = sc
        .get("solver")
        .and_then(|s| s.get("check_between_knots"))
        .and_then(Value::as_bool)
        .unwrap_or(true);
    let mut obstacles = Vec::new();
    for (i, o) in obstacle_values(sc).iter().enumerate() {
        match obstacle(o, i) {
            Ok(o) => obstacles.push(o),
            Err(e) if e.contains(": shape") => r.unsupported.push(e),
            Err(e) => return Err(e),
        }
    }
    if r.non_finite.is_some() {
        // distances of NaN poses mean nothing; the verdict already fails
        return Ok(());
    }
    for (j, o) in obstacles.iter().enumerate() {
        obstacle_clearances(r, (&hull, o, j), clearance, states, dt);
    }
    Ok(())
}

/// Obstacle `j`'s clearances from the hull: at every knot exactly, and
/// between knots at samples no more than 2 cm of motion apart, skipping
/// segments whose bounding circles cannot come closer than the best so far.
fn obstacle_clearances(
    r: &mut Report,
    (hull, o, j): (&Shape, &Obstacle, usize),
    clearance: f64,
    states: &[[f64; 6]],
    dt: f64,
) {
    let (rh, ro) = (hull.radius(), o.shape.radius());
    let better = |best: &mut Option<Clearance>, c: Clearance| {
        if best.is_none_or(|b| c.distance < b.distance || c.distance.is_nan()) {
            *best = Some(c);
        }
    };
    let at = |x: &[f64; 6], t: f64, knot: usize, s: f64| {
        let d = signed_distance(&place(hull, x[0], x[1], x[2]), &o.placed(t));
        Clearance {
            distance: d,
            margin: d - clearance,
            obstacle: j,
            knot,
            s,
        }
    };
    let mut centre_gap = Vec::with_capacity(states.len());
    for (k, x) in states.iter().enumerate() {
        let t = k as f64 * dt;
        let c = at(x, t, k, 0.0);
        better(&mut r.min_knot, c);
        better(&mut r.min_between, c);
        let q = o.position(t);
        centre_gap.push((x[0] - q[0]).hypot(x[1] - q[1]));
    }
    for k in 0..states.len() - 1 {
        let (a, b) = (&states[k], &states[k + 1]);
        let t = k as f64 * dt;
        let moved = (b[0] - a[0]).hypot(b[1] - a[1]) + o.travel(t, t + dt);
        let lower = 0.5 * (centre_gap[k] + centre_gap[k + 1] - moved) - rh - ro;
        if r.min_between.is_some_and(|m| lower > m.distance) {
            continue;
        }
        let sweep = moved + (b[2] - a[2]).abs() * rh;
        let m = ((sweep / 0.02).ceil() as usize).clamp(8, 4000);
        for i in 1..m {
            let s = i as f64 / m as f64;
            let mut x = [0.0; 6];
            for c in 0..6 {
                x[c] = a[c] + s * (b[c] - a[c]);
            }
            better(&mut r.min_between, at(&x, t + s * dt, k, s));
        }
    }
}

/// The goal's components with their tolerances (`None`: a free component).
fn goal_spec(sc: &Value) -> Result<Vec<Option<(f64, f64)>>, String> {
    let goal = sc
        .get("goal")
        .and_then(Value::as_array)
        .filter(|a| a.len() == 6)
        .ok_or("goal is not 6 entries")?;
    let tol: Vec<f64> = match sc.get("goal_tolerance") {
        None | Some(Value::Null) => vec![0.0; 6],
        Some(t) => t
            .as_array()
            .filter(|a| a.len() == 6)
            .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<_>>>())
            .ok_or("goal_tolerance is not 6 numbers")?,
    };
    goal.iter()
        .zip(tol)
        .map(|(g, t)| match g {
            Value::Null => Ok(None),
            g => g
                .as_f64()
                .map(|g| Some((g, t)))
                .ok_or_else(|| "goal entry is neither a number nor null".to_string()),
        })
        .collect()
}

/// The scenario's obstacle entries (none when absent).
fn obstacle_values(sc: &Value) -> &[Value] {
    sc.get("obstacles")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or(&[])
}

/// Check and panic with every failure unless the trajectory is verified at
/// the default tolerances.
pub fn assert_verified(sc: &Value, states: &[[f64; 6]], inputs: &[[f64; 2]], dt: f64) -> Report {
    let r = check(sc, states, inputs, dt);
    let v = r.verdict(Tol::default());
    assert!(v.ok(), "{}: {v}\n{}", r.name, r.summary());
    r
}

/// Parse JSON text into a value, panicking with the error.
pub fn json(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("scenario JSON: {e}"))
}

/// Directory of the shipped scenarios (the shared copy when present).
pub fn scenario_dir() -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in [root.join("scenarios"), root.join("../../scenarios")] {
        if dir.is_dir() {
            return dir;
        }
    }
    root.join("scenarios")
}

/// The JSON text of a shipped scenario.
pub fn scenario_text(name: &str) -> String {
    let path = scenario_dir().join(format!("{name}.json"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The ten shipped scenarios that have a solution.
pub const FEASIBLE: [&str; 10] = [
    "distance_obstacles",
    "fig4_uniform",
    "fig4_vortex",
    "fig4_whirlpool",
    "fig6_upstream_slalom",
    "fig7_slip_docking",
    "fig7_slip_docking_hull",
    "harbor_polygons",
    "moving_crossing",
    "reference_default",
];

/// The shipped scenarios with free final time (`horizon.free_time`): they
/// have a solution too (tests/free_time.rs).
pub const FREE_TIME: [&str; 2] = ["mintime_docking", "mintime_slalom"];

/// The shipped scenarios with actuator rate limits (`limits.thrust_rate`,
/// `limits.thrust_angle_rate`, `start_inputs`): they have a solution too
/// (tests/rates.rs).
pub const RATES: [&str; 2] = ["fig7_slip_docking_rates", "harbor_polygons_rates"];

/// The shipped scenarios whose current varies in time, made from the
/// NetCDF sample in data/ (tests/tidal.rs); they have a solution.
pub const TIDAL: [&str; 1] = ["estuary"];

/// The three shipped scenarios that have none (the goal's velocity cannot be met).
pub const INFEASIBLE: [&str; 3] = ["crossing_uniform", "crossing_whirlpool", "fuel_whirlpool"];

// ------------------------------------------------------------- self tests

/// Closed-form cases of the checker itself, run by whichever target includes it.
pub fn self_test() {
    // a rectangle hull 1 x 4 (half extents 0.5, 2) heading east (theta = pi/2)
    // lies along x: a circle of radius 1 at (4, 0) is 1 m from its bow
    let h = rectangle(0.5, 2.0);
    let d = signed_distance(
        &place(&h, 0.0, 0.0, PI / 2.0),
        &place(&Shape::Disc(1.0), 4.0, 0.0, 0.0),
    );
    assert!((d - 1.0).abs() < 1e-12, "bow distance {d}");
    // heading north, the same circle is 4 - 0.5 - 1 = 2.5 m off the starboard side
    let d = signed_distance(
        &place(&h, 0.0, 0.0, 0.0),
        &place(&Shape::Disc(1.0), 4.0, 0.0, 0.0),
    );
    assert!((d - 2.5).abs() < 1e-12, "side distance {d}");
    // overlap is negative: unit squares offset by 0.5 overlap by 1.5
    let sq = rectangle(1.0, 1.0);
    let d = signed_distance(&place(&sq, 0.0, 0.0, 0.0), &place(&sq, 0.5, 0.0, 0.0));
    assert!((d + 1.5).abs() < 1e-12, "overlap {d}");
    let d = signed_distance(&place(&sq, 0.0, 0.0, 0.0), &place(&sq, 3.0, 0.0, 0.0));
    assert!((d - 1.0).abs() < 1e-12, "gap {d}");
    // a disc centre inside a square: depth to the nearest side plus the radius
    let d = signed_distance(
        &place(&Shape::Disc(0.5), 0.8, 0.0, 0.0),
        &place(&sq, 0.0, 0.0, 0.0),
    );
    assert!((d + 0.7).abs() < 1e-12, "disc inside {d}");
    // a rectangle obstacle's angle turns it like a heading: half extents
    // [1, 5] at angle pi/2 reach 5 m along x
    let bar = rectangle(1.0, 5.0);
    let d = signed_distance(
        &place(&Shape::Disc(1.0), 7.0, 0.0, 0.0),
        &place(&bar, 0.0, 0.0, PI / 2.0),
    );
    assert!((d - 1.0).abs() < 1e-12, "turned rectangle {d}");
    // path motion: interpolated, held at both ends
    let o = Obstacle {
        shape: Shape::Disc(1.0),
        reference: [0.0, 0.0],
        angle: 0.0,
        motion: Motion::Path(vec![[1.0, 0.0, 0.0], [3.0, 4.0, 2.0]]),
    };
    assert_eq!(o.position(0.0), [0.0, 0.0]);
    assert_eq!(o.position(2.0), [2.0, 1.0]);
    assert_eq!(o.position(9.0), [4.0, 2.0]);
    // the fields at a point
    let w = Field::Whirlpool {
        scale: 1.0,
        center: [0.0, 0.0],
    }
    .velocity(3.0, 4.0, 0.0);
    assert!((w[0] + 4.0 / 6.0).abs() < 1e-15 && (w[1] + 7.0 / 6.0).abs() < 1e-15);
    let river = Field::River {
        vmax: 2.0,
        half_width: 10.0,
        center: [0.0, 0.0],
        angle: PI / 2.0,
    };
    // flowing east; 5 m north of the centre line: 2 (1 - 1/4) = 1.5 m/s east
    let v = river.velocity(100.0, 5.0, 0.0);
    assert!((v[0] - 1.5).abs() < 1e-12 && v[1].abs() < 1e-12, "{v:?}");
    assert_eq!(river.velocity(0.0, 11.0, 0.0), [0.0, 0.0]);
    // a grid of a linear function is reproduced exactly by both schemes
    // (Catmull-Rom with linear ghosts is exact on linear data), and held outside
    for cubic in [true, false] {
        let (nx, ny) = (4, 3);
        let mut vx = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                vx.push(1.0 + 2.0 * i as f64 - 0.5 * j as f64);
            }
        }
        let g = Grid {
            origin: [10.0, 20.0],
            spacing: [2.0, 4.0],
            nx,
            ny,
            nt: 1,
            time_origin: 0.0,
            time_step: 1.0,
            cubic,
            vy: vx.clone(),
            vx,
        };
        let at = |x: f64, y: f64| g.sample(&g.vx, x, y, 0.0);
        let lin = |x: f64, y: f64| 1.0 + (x - 10.0) - 0.5 * (y - 20.0) / 4.0;
        for (x, y) in [(10.0, 20.0), (11.3, 21.7), (15.9, 27.9), (13.0, 24.0)] {
            assert!((at(x, y) - lin(x, y)).abs() < 1e-12, "grid at ({x}, {y})");
        }
        assert!((at(100.0, 20.0) - lin(16.0, 20.0)).abs() < 1e-12, "held");
    }
    // the model: at rest with no thrust in still water nothing moves;
    // full thrust straight ahead accelerates along the heading at F / m
    let boat = Boat::from_json(None, &mut Vec::new());
    let f = boat.f(&[0.0; 6], &[0.0, 0.0], [0.0, 0.0]);
    assert_eq!(f, [0.0; 6]);
    let f = boat.f(
        &[0.0, 0.0, PI / 2.0, 0.0, 0.0, 0.0],
        &[15000.0, 0.0],
        [0.0, 0.0],
    );
    assert!((f[3] - 1.0).abs() < 1e-12 && f[4].abs() < 1e-12 && f[5].abs() < 1e-12);
}
