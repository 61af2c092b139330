//! Water-current fields: velocity `(cx, cy)` and its 2x2 Jacobian at `(x, y, t)`.
//!
//! The analytic fields are those of `MODEL.md`; [`GridField`] interpolates
//! sampled data (an ocean or river model's output). Every field takes the
//! time `t`, so fields that vary in time (tides) can be added as new variants
//! without changing the evaluation API.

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
    /// Samples on a regular grid, interpolated.
    Grid(GridField),
}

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
/// `vx[j][i]`, `vy[j][i]` with `shape = [nx, ny]`. Outside the grid the
/// field holds its edge values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridField {
    /// World position of sample `(0, 0)`.
    pub origin: [f64; 2],
    /// Sample spacing `[dx, dy]`, both > 0.
    pub spacing: [f64; 2],
    /// `[nx, ny]`: samples per row and number of rows, both >= 2.
    pub shape: [usize; 2],
    /// East components, `ny` rows of `nx` samples.
    pub vx: Vec<Vec<f64>>,
    /// North components, `ny` rows of `nx` samples.
    pub vy: Vec<Vec<f64>>,
    /// Interpolation scheme.
    #[serde(default)]
    pub interpolation: Interpolation,
}

/// Velocity of the water and its Jacobian `d(cx, cy)/d(x, y)`.
pub type CurrentSample = (Vector2<f64>, Matrix2<f64>);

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
        };
        r.map_err(|e| e.within("current"))
    }

    /// Whether the field is the same at every time. Every field of today's
    /// `CurrentField` is; fields that vary in time return `false` and give
    /// their [`velocity_time_derivative`](Self::velocity_time_derivative).
    pub fn is_steady(&self) -> bool {
        true
    }

    /// `d(cx, cy)/dt` at `(x, y, t)`: zero for a steady field. A planner
    /// that chooses `dt` moves every knot in time, so it needs this.
    pub fn velocity_time_derivative(&self, _x: f64, _y: f64, _t: f64) -> Vector2<f64> {
        Vector2::zeros()
    }

    /// Velocity `(cx, cy)` of the water at `(x, y)` and time `t`.
    pub fn velocity(&self, x: f64, y: f64, t: f64) -> Vector2<f64> {
        self.velocity_and_jacobian(x, y, t).0
    }

    /// Velocity and its Jacobian with respect to `(x, y)` at `(x, y, t)`.
    pub fn velocity_and_jacobian(&self, x: f64, y: f64, _t: f64) -> CurrentSample {
        match self {
            CurrentField::None {} => (Vector2::zeros(), Matrix2::zeros()),
            CurrentField::Uniform { vx, vy } => (Vector2::new(*vx, *vy), Matrix2::zeros()),
            CurrentField::Whirlpool { scale, center } => {
                // g = (-Y, -X - Y), dg/dX = (0, -1), dg/dY = (-1, -1)
                radial(*scale, *center, x, y, |xx, yy| {
                    (
                        Vector2::new(-yy, -xx - yy),
                        Matrix2::new(0.0, -1.0, -1.0, -1.0),
                    )
                })
            }
            CurrentField::Vortex { scale, center } => radial(*scale, *center, x, y, |xx, yy| {
                (Vector2::new(-yy, xx), Matrix2::new(0.0, -1.0, 1.0, 0.0))
            }),
            CurrentField::River {
                vmax,
                half_width,
                center,
                angle,
            } => {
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
            CurrentField::Grid(g) => g.sample(x, y),
        }
    }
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

impl GridField {
    /// Check shape, spacing, sample counts and that every sample is finite.
    pub fn validate(&self) -> Result<(), ModelError> {
        check_finite("origin[0]", self.origin[0])?;
        check_finite("origin[1]", self.origin[1])?;
        check_positive("spacing[0]", self.spacing[0])?;
        check_positive("spacing[1]", self.spacing[1])?;
        let [nx, ny] = self.shape;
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
        for (name, data) in [("vx", &self.vx), ("vy", &self.vy)] {
            if data.len() != ny {
                return Err(ModelError::invalid(
                    name,
                    format!("{} rows", data.len()),
                    &format!("shape says {ny} rows"),
                ));
            }
            for (j, row) in data.iter().enumerate() {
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

    fn sample(&self, x: f64, y: f64) -> CurrentSample {
        let [nx, ny] = self.shape;
        let (i, tx, inx) = Self::locate(x, self.origin[0], self.spacing[0], nx);
        let (j, ty, iny) = Self::locate(y, self.origin[1], self.spacing[1], ny);
        let (wx, dwx, offsets): ([f64; 4], [f64; 4], [isize; 4]) = match self.interpolation {
            Interpolation::Bicubic => {
                let (w, dw) = catmull_rom(tx);
                (w, dw, [-1, 0, 1, 2])
            }
            Interpolation::Bilinear => (
                [1.0 - tx, tx, 0.0, 0.0],
                [-1.0, 1.0, 0.0, 0.0],
                [0, 1, 1, 1],
            ),
        };
        let (wy, dwy) = match self.interpolation {
            Interpolation::Bicubic => catmull_rom(ty),
            Interpolation::Bilinear => ([1.0 - ty, ty, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0]),
        };
        // Ghost samples beyond the edge are extrapolated linearly (2 p0 - p1),
        // so that a linear field is reproduced in the outermost cells too.
        let at = |jj: isize, ii: isize| -> Vector2<f64> {
            let axis = |k: isize, n: usize| -> (usize, usize, f64) {
                let last = n as isize - 1;
                if k < 0 {
                    (0, 1, -k as f64)
                } else if k > last {
                    (last as usize, (last - 1) as usize, (k - last) as f64)
                } else {
                    (k as usize, k as usize, 0.0)
                }
            };
            let (j0, j1, wj) = axis(jj, ny);
            let (i0, i1, wi) = axis(ii, nx);
            let s = |j: usize, i: usize| Vector2::new(self.vx[j][i], self.vy[j][i]);
            // bilinear-free linear extrapolation along each axis
            let base = s(j0, i0);
            base + (base - s(j0, i1)) * wi + (base - s(j1, i0)) * wj
        };
        let mut v = Vector2::zeros();
        let mut gx = Vector2::zeros();
        let mut gy = Vector2::zeros();
        for (b, &ob) in offsets.iter().enumerate() {
            let jj = j as isize + ob;
            for (a, &oa) in offsets.iter().enumerate() {
                let ii = i as isize + oa;
                let s = at(jj, ii);
                v += s * (wx[a] * wy[b]);
                gx += s * (dwx[a] * wy[b]);
                gy += s * (wx[a] * dwy[b]);
            }
        }
        let sx = if inx { 1.0 / self.spacing[0] } else { 0.0 };
        let sy = if iny { 1.0 / self.spacing[1] } else { 0.0 };
        let jac = Matrix2::new(gx.x * sx, gy.x * sy, gx.y * sx, gy.y * sy);
        (v, jac)
    }
}
