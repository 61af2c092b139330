//! Water-current fields: velocity `(cx, cy)` and its 2x2 Jacobian at `(x, y, t)`.
//!
//! The analytic fields are those of `MODEL.md`; [`GridField`] interpolates
//! sampled data (an ocean or river model's output), optionally in time too,
//! and [`CurrentField::Tidal`] scales any other field by a sum of harmonic
//! constituents, so that the water rises, falls and reverses with the tide.
//! Every field takes the scenario time `t` (`t = 0` at the start knot, knot
//! `k` at `k dt`) and gives, besides its velocity, the Jacobian in `(x, y)`
//! and the derivative in `t` that the planner linearizes with.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::{check_finite, check_positive, check_range, ModelError};

/// Largest current speed parameter or sample, m/s: ten times the fastest
/// tidal races; beyond it no thrust matters and the transcription loses its
/// digits.
pub const MAX_CURRENT: f64 = 50.0;

/// A current speed (parameter or sample) within `MAX_CURRENT` m/s.
fn check_speed(field: &str, v: f64) -> Result<(), ModelError> {
    check_range(field, v, -MAX_CURRENT, MAX_CURRENT, " m/s")
}

fn one() -> f64 {
    1.0
}

/// A water-current field, tagged by `kind` in scenario files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum CurrentField {
    /// Still water. (A struct variant, so that unknown keys are rejected:
    /// serde ignores them on unit variants of internally tagged enums.)
    None {},
    /// The same velocity everywhere.
    Uniform {
        /// East component, m/s.
        #[serde(default)]
        vx: f64,
        /// North component, m/s.
        #[serde(default)]
        vy: f64,
    },
    /// The authors' spiral: `scale * (-Y, -X - Y) / (sqrt(X^2 + Y^2) + 1)`.
    Whirlpool {
        /// Multiplies the velocity.
        #[serde(default = "one")]
        scale: f64,
        /// Centre `[x0, y0]`.
        #[serde(default)]
        center: [f64; 2],
    },
    /// Pure rotation: `scale * (-Y, X) / (sqrt(X^2 + Y^2) + 1)`.
    Vortex {
        /// Multiplies the velocity.
        #[serde(default = "one")]
        scale: f64,
        /// Centre `[x0, y0]`.
        #[serde(default)]
        center: [f64; 2],
    },
    /// A channel along direction `angle` (measured like a heading) through
    /// `center`, with speed `vmax (1 - (n / half_width)^2)` at signed
    /// distance `n` across it; still water beyond the banks (`|n| > half_width`).
    River {
        /// Speed on the centre line, m/s.
        vmax: f64,
        /// Half the channel width, m.
        half_width: f64,
        /// A point on the centre line.
        #[serde(default)]
        center: [f64; 2],
        /// Flow direction, radians from +y toward +x.
        #[serde(default)]
        angle: f64,
    },
    /// Samples on a regular grid, interpolated (in time too when `shape`
    /// has a third entry).
    Grid(GridField),
    /// `s(t) * base(x, y, t)` with `s(t) = mean + sum_i amplitude_i cos(2 pi
    /// t / period_i - phase_i)`: a field whose strength rises, falls and
    /// reverses with the tide (a tidal river or estuary).
    Tidal {
        /// The field that the tide scales: any kind but `tidal`.
        base: Box<CurrentField>,
        /// The constant part of `s(t)` (a river's own flow, as a fraction of `base`).
        #[serde(default)]
        mean: f64,
        /// The harmonic constituents of `s(t)`.
        #[serde(default)]
        constituents: Vec<Constituent>,
    },
}

/// One harmonic constituent of a [`CurrentField::Tidal`] field:
/// `amplitude * cos(2 pi t / period - phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constituent {
    /// Multiplies the base field at the constituent's peak (dimensionless).
    pub amplitude: f64,
    /// Period in seconds, > 0 (the principal lunar semidiurnal M2: 44714 s).
    pub period: f64,
    /// Phase in radians: the constituent peaks at `t = phase period / (2 pi)`.
    #[serde(default)]
    pub phase: f64,
}

/// Largest peak `|mean| + sum |amplitude|` of a tidal factor `s(t)`: a base
/// of 1 m/s then stays within [`MAX_CURRENT`].
pub const MAX_TIDAL_FACTOR: f64 = MAX_CURRENT;

impl Default for CurrentField {
    /// Still water.
    fn default() -> Self {
        CurrentField::None {}
    }
}

/// How a [`GridField`] interpolates between samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Catmull-Rom bicubic: continuous value and gradient (the default).
    #[default]
    Bicubic,
    /// Bilinear: continuous value, gradient jumps at cell edges.
    Bilinear,
}

/// A current sampled at `origin + (i * spacing[0], j * spacing[1])`:
/// `vx[j][i]`, `vy[j][i]` with `shape = [nx, ny]`, or, varying in time,
/// `vx[n][j][i]` at time `time_origin + n * time_step` with `shape = [nx,
/// ny, nt]`. Outside the grid, before the first frame and after the last,
/// the field holds its edge values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridField {
    /// World position of sample `(0, 0)`.
    pub origin: [f64; 2],
    /// Sample spacing `[dx, dy]`, both > 0.
    pub spacing: [f64; 2],
    /// `[nx, ny]` (steady) or `[nx, ny, nt]` (in time): samples per row,
    /// number of rows and number of frames, each >= 2.
    pub shape: Vec<usize>,
    /// East components: `ny` rows of `nx` samples, or `nt` frames of them.
    pub vx: Samples,
    /// North components, laid out as `vx`.
    pub vy: Samples,
    /// Interpolation scheme, in space and in time alike.
    #[serde(default)]
    pub interpolation: Interpolation,
    /// Scenario time of frame 0, seconds (only with `nt` frames; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_origin: Option<f64>,
    /// Seconds between frames, > 0 (required with `nt` frames, else absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
}

/// The samples of one component of a [`GridField`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Samples {
    /// `[j][i]`: `ny` rows of `nx` samples (a steady grid).
    Steady(Vec<Vec<f64>>),
    /// `[n][j][i]`: `nt` frames of `ny` rows of `nx` samples.
    Frames(Vec<Vec<Vec<f64>>>),
}

/// A number or a list of them, nested to any depth: what a sample array
/// is read as before its depth decides between [`Samples`]' variants.
enum Nested {
    Num(f64),
    List(Vec<Nested>),
}

impl<'de> Deserialize<'de> for Nested {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Nested;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a list of samples")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Nested, E> {
                Ok(Nested::Num(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Nested, E> {
                Ok(Nested::Num(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Nested, E> {
                Ok(Nested::Num(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Nested, A::Error> {
                let mut out = Vec::with_capacity(a.size_hint().unwrap_or(0));
                while let Some(e) = a.next_element()? {
                    out.push(e);
                }
                Ok(Nested::List(out))
            }
        }
        d.deserialize_any(V)
    }
}

impl Nested {
    /// Lists down to the first number (`None` when every list is empty).
    fn depth(&self) -> Option<usize> {
        match self {
            Nested::Num(_) => Some(0),
            Nested::List(items) => items.iter().find_map(Nested::depth).map(|d| d + 1),
        }
    }

    fn numbers(self) -> Option<Vec<f64>> {
        match self {
            Nested::List(items) => items
                .into_iter()
                .map(|n| match n {
                    Nested::Num(v) => Some(v),
                    Nested::List(_) => None,
                })
                .collect(),
            Nested::Num(_) => None,
        }
    }

    fn rows(self) -> Option<Vec<Vec<f64>>> {
        match self {
            Nested::List(items) => items.into_iter().map(Nested::numbers).collect(),
            Nested::Num(_) => None,
        }
    }

    fn frames(self) -> Option<Vec<Vec<Vec<f64>>>> {
        match self {
            Nested::List(items) => items.into_iter().map(Nested::rows).collect(),
            Nested::Num(_) => None,
        }
    }
}

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let n = Nested::deserialize(d)?;
        let parsed = match n.depth() {
            Some(3) => n.frames().map(Samples::Frames),
            Some(2) | None => n.rows().map(Samples::Steady),
            _ => None,
        };
        parsed.ok_or_else(|| {
            serde::de::Error::custom(
                "expected rows of numbers [j][i] (shape [nx, ny]) or frames of rows \
                 [n][j][i] (shape [nx, ny, nt]), nested alike throughout",
            )
        })
    }
}

impl Samples {
    /// Sample `(n, j, i)`; a steady grid has the one frame 0. NaN where
    /// the samples do not reach (a grid that was not validated: ragged
    /// rows panicked here).
    fn at(&self, n: usize, j: usize, i: usize) -> f64 {
        let sample = match self {
            Samples::Steady(rows) => rows.get(j).and_then(|r| r.get(i)),
            Samples::Frames(frames) => frames.get(n).and_then(|f| f.get(j)).and_then(|r| r.get(i)),
        };
        sample.copied().unwrap_or(f64::NAN)
    }
}

/// Velocity of the water and its Jacobian `d(cx, cy)/d(x, y)`.
pub type CurrentSample = (Vector2<f64>, Matrix2<f64>);

/// Velocity of the water, its Jacobian `d(cx, cy)/d(x, y)` and its
/// derivative in time `d(cx, cy)/dt`.
pub type CurrentRates = (Vector2<f64>, Matrix2<f64>, Vector2<f64>);

impl CurrentField {
    /// Reject non-finite or out-of-range parameters, naming the field (`current.*`).
    pub fn validate(&self) -> Result<(), ModelError> {
        let r = match self {
            CurrentField::None {} => Ok(()),
            CurrentField::Uniform { vx, vy } => check_speed("vx", *vx).and(check_speed("vy", *vy)),
            CurrentField::Whirlpool { scale, center } | CurrentField::Vortex { scale, center } => {
                check_speed("scale", *scale)
                    .and(check_finite("center[0]", center[0]))
                    .and(check_finite("center[1]", center[1]))
            }
            CurrentField::River {
                vmax,
                half_width,
                center,
                angle,
            } => check_speed("vmax", *vmax)
                .and(check_positive("half_width", *half_width))
                .and(check_finite("center[0]", center[0]))
                .and(check_finite("center[1]", center[1]))
                .and(check_finite("angle", *angle)),
            CurrentField::Grid(g) => g.validate(),
            CurrentField::Tidal {
                base,
                mean,
                constituents,
            } => validate_tidal(base, *mean, constituents),
        };
        r.map_err(|e| e.within("current"))
    }

    /// Whether the field is the same at every time: `false` for a grid with
    /// frames in time and for a tidal field with constituents (or over a
    /// field that varies), which give their
    /// [`velocity_time_derivative`](Self::velocity_time_derivative).
    pub fn is_steady(&self) -> bool {
        match self {
            CurrentField::Grid(g) => g.is_steady(),
            CurrentField::Tidal {
                base, constituents, ..
            } => constituents.is_empty() && base.is_steady(),
            _ => true,
        }
    }

    /// The same water on a clock advanced by `t0`: `shifted(t0)` at time
    /// `t` is this field at `t + t0` (a plan that starts `t0` seconds into
    /// the scenario, as a replan does). A tidal field's phases move by
    /// `2 pi t0 / period`, a grid's frames by `t0`; a steady field is
    /// itself.
    pub fn shifted(&self, t0: f64) -> CurrentField {
        match self {
            CurrentField::Grid(g) if !g.is_steady() => {
                let mut g = g.clone();
                g.time_origin = Some(g.time_origin.unwrap_or(0.0) - t0);
                CurrentField::Grid(g)
            }
            CurrentField::Tidal {
                base,
                mean,
                constituents,
            } => CurrentField::Tidal {
                base: Box::new(base.shifted(t0)),
                mean: *mean,
                constituents: constituents
                    .iter()
                    .map(|c| Constituent {
                        phase: c.phase - 2.0 * std::f64::consts::PI * t0 / c.period,
                        ..c.clone()
                    })
                    .collect(),
            },
            other => other.clone(),
        }
    }

    /// `d(cx, cy)/dt` at `(x, y, t)`: zero for a steady field. A planner
    /// that chooses `dt` moves every knot in time, so it needs this.
    pub fn velocity_time_derivative(&self, x: f64, y: f64, t: f64) -> Vector2<f64> {
        if self.is_steady() {
            return Vector2::zeros();
        }
        self.velocity_jacobian_and_rate(x, y, t).2
    }

    /// Velocity `(cx, cy)` of the water at `(x, y)` and time `t`.
    pub fn velocity(&self, x: f64, y: f64, t: f64) -> Vector2<f64> {
        self.velocity_and_jacobian(x, y, t).0
    }

    /// Velocity and its Jacobian with respect to `(x, y)` at `(x, y, t)`.
    pub fn velocity_and_jacobian(&self, x: f64, y: f64, t: f64) -> CurrentSample {
        let (v, j, _) = self.velocity_jacobian_and_rate(x, y, t);
        (v, j)
    }

    /// Velocity, its Jacobian with respect to `(x, y)` and its derivative in
    /// `t`, at `(x, y, t)`, in one pass.
    pub fn velocity_jacobian_and_rate(&self, x: f64, y: f64, t: f64) -> CurrentRates {
        let steady = |(v, j): CurrentSample| (v, j, Vector2::zeros());
        match self {
            CurrentField::None {} => steady((Vector2::zeros(), Matrix2::zeros())),
            CurrentField::Uniform { vx, vy } => steady((Vector2::new(*vx, *vy), Matrix2::zeros())),
            CurrentField::Whirlpool { scale, center } => {
                // g = (-Y, -X - Y), dg/dX = (0, -1), dg/dY = (-1, -1)
                steady(radial(*scale, *center, x, y, |xx, yy| {
                    (
                        Vector2::new(-yy, -xx - yy),
                        Matrix2::new(0.0, -1.0, -1.0, -1.0),
                    )
                }))
            }
            CurrentField::Vortex { scale, center } => {
                steady(radial(*scale, *center, x, y, |xx, yy| {
                    (Vector2::new(-yy, xx), Matrix2::new(0.0, -1.0, 1.0, 0.0))
                }))
            }
            CurrentField::River {
                vmax,
                half_width,
                center,
                angle,
            } => steady(river(*vmax, *half_width, *center, *angle, x, y)),
            CurrentField::Grid(g) => g.sample(x, y, t),
            CurrentField::Tidal {
                base,
                mean,
                constituents,
            } => {
                let (s, ds) = tidal_factor(*mean, constituents, t);
                let (bv, bj, bdt) = base.velocity_jacobian_and_rate(x, y, t);
                (bv * s, bj * s, bv * ds + bdt * s)
            }
        }
    }
}

/// The river channel of MODEL.md: speed `vmax (1 - (n / half_width)^2)`
/// along `angle` at signed distance `n` across the centre line.
fn river(
    vmax: f64,
    half_width: f64,
    center: [f64; 2],
    angle: f64,
    x: f64,
    y: f64,
) -> CurrentSample {
    let (sa, ca) = angle.sin_cos();
    let along = Vector2::new(sa, ca);
    // unit normal to starboard of the flow direction
    let across = Vector2::new(ca, -sa);
    let n = (x - center[0]) * across.x + (y - center[1]) * across.y;
    let q = n / half_width;
    if q.abs() >= 1.0 {
        return (Vector2::zeros(), Matrix2::zeros());
    }
    let speed = vmax * (1.0 - q * q);
    let dspeed_dn = -2.0 * vmax * q / half_width;
    (along * speed, along * (across * dspeed_dn).transpose())
}

/// `s(t)` of a tidal field and its derivative `s'(t)`.
fn tidal_factor(mean: f64, constituents: &[Constituent], t: f64) -> (f64, f64) {
    let mut s = mean;
    let mut ds = 0.0;
    for c in constituents {
        let w = 2.0 * std::f64::consts::PI / c.period;
        let (sin, cos) = (w * t - c.phase).sin_cos();
        s += c.amplitude * cos;
        ds -= c.amplitude * w * sin;
    }
    (s, ds)
}

/// The parameters of a tidal field, named within `current`.
fn validate_tidal(
    base: &CurrentField,
    mean: f64,
    constituents: &[Constituent],
) -> Result<(), ModelError> {
    if matches!(base, CurrentField::Tidal { .. }) {
        return Err(ModelError::invalid(
            "base.kind",
            "tidal",
            "the base of a tidal field is any kind but tidal",
        ));
    }
    base.validate().map_err(|e| match e {
        // base.validate() named its fields within `current`: re-root them at `base`
        ModelError::InvalidParameter {
            field,
            value,
            reason,
        } => ModelError::InvalidParameter {
            field: format!("base.{}", field.strip_prefix("current.").unwrap_or(&field)),
            value,
            reason,
        },
    })?;
    check_finite("mean", mean)?;
    let mut peak = mean.abs();
    for (i, c) in constituents.iter().enumerate() {
        let name = |f: &str| format!("constituents[{i}].{f}");
        check_finite(&name("amplitude"), c.amplitude)?;
        check_positive(&name("period"), c.period)?;
        check_finite(&name("phase"), c.phase)?;
        peak += c.amplitude.abs();
    }
    if peak > MAX_TIDAL_FACTOR {
        return Err(ModelError::invalid(
            "constituents",
            format!("a peak |mean| + sum |amplitude| of {}", crate::number(peak)),
            &format!(
                "must be <= {} (the tidal factor multiplies a field in m/s)",
                crate::number(MAX_TIDAL_FACTOR)
            ),
        ));
    }
    Ok(())
}

/// Fields of the form `scale * g(X, Y) / (sqrt(X^2 + Y^2) + 1)` with linear `g`.
fn radial(
    scale: f64,
    center: [f64; 2],
    x: f64,
    y: f64,
    g: impl Fn(f64, f64) -> (Vector2<f64>, Matrix2<f64>),
) -> CurrentSample {
    let xx = x - center[0];
    let yy = y - center[1];
    let rho = (xx * xx + yy * yy).sqrt();
    let r1 = rho + 1.0;
    let (gv, gj) = g(xx, yy);
    // d r1 / d(X, Y) = (X, Y) / rho; the field is not differentiable at the
    // centre itself, where we take the one-sided value 0.
    let dr = if rho > 0.0 {
        Vector2::new(xx / rho, yy / rho)
    } else {
        Vector2::zeros()
    };
    let v = gv * (scale / r1);
    let jac = (gj / r1 - gv * dr.transpose() / (r1 * r1)) * scale;
    (v, jac)
}

/// Catmull-Rom weights and their derivatives at `t` in [0, 1] for samples
/// `p[-1], p[0], p[1], p[2]`: continuous value and first derivative across cells.
fn catmull_rom(t: f64) -> ([f64; 4], [f64; 4]) {
    let t2 = t * t;
    let t3 = t2 * t;
    (
        [
            0.5 * (-t + 2.0 * t2 - t3),
            0.5 * (2.0 - 5.0 * t2 + 3.0 * t3),
            0.5 * (t + 4.0 * t2 - 3.0 * t3),
            0.5 * (-t2 + t3),
        ],
        [
            0.5 * (-1.0 + 4.0 * t - 3.0 * t2),
            0.5 * (-10.0 * t + 9.0 * t2),
            0.5 * (1.0 + 8.0 * t - 9.0 * t2),
            0.5 * (-2.0 * t + 3.0 * t2),
        ],
    )
}

/// Weights, their derivatives and the sample offsets of one axis at
/// fraction `t` in a cell: Catmull-Rom over four samples or linear over two.
fn axis_weights(interpolation: Interpolation, t: f64) -> ([f64; 4], [f64; 4], [isize; 4]) {
    match interpolation {
        Interpolation::Bicubic => {
            let (w, dw) = catmull_rom(t);
            (w, dw, [-1, 0, 1, 2])
        }
        Interpolation::Bilinear => ([1.0 - t, t, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0], [0, 1, 1, 1]),
    }
}

/// Sample index `k` along an axis of `n` samples: the index clamped to the
/// axis, its inner neighbour, and 1 when `k` is a ghost one beyond an end
/// (extrapolated linearly, `2 p0 - p1`), else 0.
fn ghost_axis(k: isize, n: usize) -> (usize, usize, f64) {
    let last = n as isize - 1;
    if k < 0 {
        (0, 1, -k as f64)
    } else if k > last {
        (last as usize, (last - 1) as usize, (k - last) as f64)
    } else {
        (k as usize, k as usize, 0.0)
    }
}

/// One frame of a time-varying grid's interpolation in time: the frame (its
/// inner neighbour and ghost weight when it is a ghost frame), its weight
/// and the weight's derivative in the cell fraction.
#[derive(Clone, Copy)]
struct Tap {
    n0: usize,
    n1: usize,
    ghost: f64,
    w: f64,
    dw: f64,
}

impl GridField {
    /// A steady grid, `vx[j][i]`, `vy[j][i]` at `origin + (i dx, j dy)`,
    /// its shape taken from the rows (check it with [`validate`](Self::validate)).
    pub fn steady(
        origin: [f64; 2],
        spacing: [f64; 2],
        vx: Vec<Vec<f64>>,
        vy: Vec<Vec<f64>>,
        interpolation: Interpolation,
    ) -> GridField {
        let shape = vec![vx.first().map_or(0, Vec::len), vx.len()];
        GridField {
            origin,
            spacing,
            shape,
            vx: Samples::Steady(vx),
            vy: Samples::Steady(vy),
            interpolation,
            time_origin: None,
            time_step: None,
        }
    }

    /// A grid that varies in time: frames `vx[n][j][i]` at scenario time
    /// `time_origin + n time_step`, its shape taken from the frames (check
    /// it with [`validate`](Self::validate)).
    pub fn in_time(
        origin: [f64; 2],
        spacing: [f64; 2],
        time_origin: f64,
        time_step: f64,
        vx: Vec<Vec<Vec<f64>>>,
        vy: Vec<Vec<Vec<f64>>>,
        interpolation: Interpolation,
    ) -> GridField {
        let first = vx.first();
        let shape = vec![
            first.and_then(|f| f.first()).map_or(0, Vec::len),
            first.map_or(0, Vec::len),
            vx.len(),
        ];
        GridField {
            origin,
            spacing,
            shape,
            vx: Samples::Frames(vx),
            vy: Samples::Frames(vy),
            interpolation,
            time_origin: Some(time_origin),
            time_step: Some(time_step),
        }
    }

    /// Whether the grid has one set of samples for all time (`shape` [nx, ny]).
    pub fn is_steady(&self) -> bool {
        self.shape.len() < 3
    }

    /// Check shape, spacing, sample counts and that every sample is finite.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_finite("origin[0]", self.origin[0])?;
        check_finite("origin[1]", self.origin[1])?;
        check_positive("spacing[0]", self.spacing[0])?;
        check_positive("spacing[1]", self.spacing[1])?;
        let (nx, ny, nt) = self.check_shape()?;
        self.check_time_axis(nt)?;
        self.check_samples(nx, ny, nt)
    }

    /// `shape` is `[nx, ny]` or `[nx, ny, nt]` with at least 2 samples per
    /// row and 2 rows: `(nx, ny, nt)`.
    fn check_shape(&self) -> Result<(usize, usize, Option<usize>), ModelError> {
        let (nx, ny, nt) = match self.shape[..] {
            [nx, ny] => (nx, ny, None),
            [nx, ny, nt] => (nx, ny, Some(nt)),
            _ => {
                return Err(ModelError::invalid(
                    "shape",
                    format!("{:?}", self.shape),
                    "must be [nx, ny] or, varying in time, [nx, ny, nt]",
                ))
            }
        };
        if nx < 2 {
            return Err(ModelError::invalid(
                "shape[0]",
                nx,
                "a grid needs >= 2 samples per row",
            ));
        }
        if ny < 2 {
            return Err(ModelError::invalid(
                "shape[1]",
                ny,
                "a grid needs >= 2 rows",
            ));
        }
        Ok((nx, ny, nt))
    }

    /// A steady grid has no time axis; one in time has >= 2 frames, a
    /// finite origin and a positive step.
    fn check_time_axis(&self, nt: Option<usize>) -> Result<(), ModelError> {
        match nt {
            None => {
                for (name, v) in [
                    ("time_origin", self.time_origin),
                    ("time_step", self.time_step),
                ] {
                    if let Some(v) = v {
                        return Err(ModelError::invalid(
                            name,
                            crate::number(v),
                            "a steady grid (shape [nx, ny]) has no time axis: give shape [nx, ny, nt] and frames vx[n][j][i]",
                        ));
                    }
                }
            }
            Some(nt) => {
                if nt < 2 {
                    return Err(ModelError::invalid(
                        "shape[2]",
                        nt,
                        "a grid in time needs >= 2 frames (one frame: give shape [nx, ny] and vx[j][i])",
                    ));
                }
                check_finite("time_origin", self.time_origin.unwrap_or(0.0))?;
                match self.time_step {
                    Some(step) => check_positive("time_step", step)?,
                    None => {
                        return Err(ModelError::invalid(
                            "time_step",
                            "missing",
                            "a grid in time (shape [nx, ny, nt]) needs the seconds between frames",
                        ))
                    }
                }
            }
        }
        Ok(())
    }

    /// `vx` and `vy` hold rows (steady) or frames of rows (in time) of the
    /// shape's sizes, every sample finite.
    fn check_samples(&self, nx: usize, ny: usize, nt: Option<usize>) -> Result<(), ModelError> {
        for (name, data) in [("vx", &self.vx), ("vy", &self.vy)] {
            match (data, nt) {
                (Samples::Steady(rows), None) => check_rows(name, rows, nx, ny)?,
                (Samples::Frames(frames), Some(nt)) => {
                    if frames.len() != nt {
                        return Err(ModelError::invalid(
                            name,
                            format!("{} frames", frames.len()),
                            &format!("shape says {nt} frames"),
                        ));
                    }
                    for (n, rows) in frames.iter().enumerate() {
                        check_rows(&format!("{name}[{n}]"), rows, nx, ny)?;
                    }
                }
                (Samples::Steady(_), Some(_)) => {
                    return Err(ModelError::invalid(
                        name,
                        "rows [j][i]",
                        "shape [nx, ny, nt] needs frames of rows, [n][j][i]",
                    ))
                }
                (Samples::Frames(_), None) => {
                    return Err(ModelError::invalid(
                        name,
                        "frames [n][j][i]",
                        "shape [nx, ny] needs rows, [j][i] (frames need shape [nx, ny, nt])",
                    ))
                }
            }
        }
        Ok(())
    }

    /// Grid coordinate along one axis, clamped to the grid: the cell index,
    /// the fraction within it, and whether the point lies inside (so that the
    /// gradient along that axis is nonzero).
    fn locate(coord: f64, origin: f64, spacing: f64, n: usize) -> (usize, f64, bool) {
        let g = (coord - origin) / spacing;
        let max = (n - 1) as f64;
        if g <= 0.0 {
            (0, 0.0, false)
        } else if g >= max {
            (n - 2, 1.0, false)
        } else {
            let i = (g.floor() as usize).min(n - 2);
            (i, g - i as f64, true)
        }
    }

    /// The taps of the interpolation in time at `t` and the factor that
    /// turns derivatives in the cell fraction into derivatives in seconds
    /// (0 before the first frame and after the last, where frames are held).
    fn time_taps(&self, t: f64) -> ([Tap; 4], f64) {
        let nt = self.shape[2];
        let step = self.time_step.unwrap_or(1.0);
        let (n, frac, inside) = Self::locate(t, self.time_origin.unwrap_or(0.0), step, nt);
        let (w, dw, offsets) = axis_weights(self.interpolation, frac);
        let tap = |c: usize| {
            let (n0, n1, ghost) = ghost_axis(n as isize + offsets[c], nt);
            Tap {
                n0,
                n1,
                ghost,
                w: w[c],
                dw: dw[c],
            }
        };
        (
            [tap(0), tap(1), tap(2), tap(3)],
            if inside { 1.0 / step } else { 0.0 },
        )
    }

    pub(crate) fn sample(&self, x: f64, y: f64, t: f64) -> CurrentRates {
        // a grid that was not validated (`validate` refuses these): NaN,
        // not an index out of bounds
        let frames_ok = self.is_steady() || self.shape.get(2).is_some_and(|&nt| nt >= 2);
        let (nx, ny) = match (self.shape.first(), self.shape.get(1)) {
            (Some(&nx), Some(&ny)) if nx >= 2 && ny >= 2 && frames_ok => (nx, ny),
            _ => {
                let nan = Vector2::repeat(f64::NAN);
                return (nan, Matrix2::repeat(f64::NAN), nan);
            }
        };
        let (i, tx, inx) = Self::locate(x, self.origin[0], self.spacing[0], nx);
        let (j, ty, iny) = Self::locate(y, self.origin[1], self.spacing[1], ny);
        let (wx, dwx, offsets) = axis_weights(self.interpolation, tx);
        let (wy, dwy, _) = axis_weights(self.interpolation, ty);
        let s =
            |n: usize, j: usize, i: usize| Vector2::new(self.vx.at(n, j, i), self.vy.at(n, j, i));
        // Ghost samples beyond an edge are extrapolated linearly (2 p0 - p1)
        // along each axis they lie beyond, the corrections added (the planar
        // rule, which tests/check follows too), so that a linear field is
        // reproduced in the outermost cells and frames.
        let at = |tap: Tap, jj: isize, ii: isize| -> Vector2<f64> {
            let (j0, j1, wj) = ghost_axis(jj, ny);
            let (i0, i1, wi) = ghost_axis(ii, nx);
            let base = s(tap.n0, j0, i0);
            let planar = base + (base - s(tap.n0, j0, i1)) * wi + (base - s(tap.n0, j1, i0)) * wj;
            if tap.ghost > 0.0 {
                planar + (base - s(tap.n1, j0, i0)) * tap.ghost
            } else {
                planar
            }
        };
        let (taps, rate_scale) = if self.is_steady() {
            let only = Tap {
                n0: 0,
                n1: 0,
                ghost: 0.0,
                w: 1.0,
                dw: 0.0,
            };
            ([only; 4], 0.0)
        } else {
            self.time_taps(t)
        };
        let mut v = Vector2::zeros();
        let mut gx = Vector2::zeros();
        let mut gy = Vector2::zeros();
        let mut gt = Vector2::zeros();
        for (b, &ob) in offsets.iter().enumerate() {
            let jj = j as isize + ob;
            for (a, &oa) in offsets.iter().enumerate() {
                let ii = i as isize + oa;
                // the sample at (jj, ii) interpolated in time, and its rate
                let (s, st) = if self.is_steady() {
                    (at(taps[0], jj, ii), Vector2::zeros())
                } else {
                    taps.iter()
                        .fold((Vector2::zeros(), Vector2::zeros()), |(s, st), &tap| {
                            let p = at(tap, jj, ii);
                            (s + p * tap.w, st + p * tap.dw)
                        })
                };
                v += s * (wx[a] * wy[b]);
                gx += s * (dwx[a] * wy[b]);
                gy += s * (wx[a] * dwy[b]);
                gt += st * (wx[a] * wy[b]);
            }
        }
        let sx = if inx { 1.0 / self.spacing[0] } else { 0.0 };
        let sy = if iny { 1.0 / self.spacing[1] } else { 0.0 };
        let jac = Matrix2::new(gx.x * sx, gy.x * sy, gx.y * sx, gy.y * sy);
        (v, jac, gt * rate_scale)
    }
}

/// Check that `rows` holds `ny` rows of `nx` finite samples within
/// [`MAX_CURRENT`], naming the first that does not (`vx[j]`, `vx[n][j][i]`).
fn check_rows(name: &str, rows: &[Vec<f64>], nx: usize, ny: usize) -> Result<(), ModelError> {
    if rows.len() != ny {
        return Err(ModelError::invalid(
            name,
            format!("{} rows", rows.len()),
            &format!("shape says {ny} rows"),
        ));
    }
    for (j, row) in rows.iter().enumerate() {
        if row.len() != nx {
            return Err(ModelError::invalid(
                &format!("{name}[{j}]"),
                format!("{} samples", row.len()),
                &format!("shape says {nx} samples per row"),
            ));
        }
        for (i, v) in row.iter().enumerate() {
            check_speed(&format!("{name}[{j}][{i}]"), *v)?;
        }
    }
    Ok(())
}
