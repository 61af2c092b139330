//! Boat parameters: Table I of the seed paper, with the field names of `SCENARIO.md`.

use serde::{Deserialize, Serialize};

use crate::{check_positive, check_range, ModelError};

/// Physical parameters of the boat. Every field missing from a scenario file
/// takes its Table I default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoatParams {
    /// Mass `m` in kg.
    pub mass: f64,
    /// Half the hull length `l` in m; thrust acts `l` behind the centre of mass.
    pub half_length: f64,
    /// Hull width `w` in m.
    pub width: f64,
    /// Submerged depth `h` in m.
    pub draft: f64,
    /// Distance `d` from the centre of mass to the centre of drag, in m.
    pub drag_arm: f64,
    /// Drag coefficient moving bow first.
    pub c_front: f64,
    /// Drag coefficient moving sideways.
    pub c_side: f64,
    /// Water density `rho` in kg/m^3.
    pub water_density: f64,
    /// `eps` of the smooth absolute value `|a| ~ sqrt(a^2 + eps)` (paper Sec. IV).
    pub abs_smoothing: f64,
}

impl Default for BoatParams {
    /// Table I of the seed paper; `rho` and `eps` from its text.
    fn default() -> Self {
        BoatParams {
            mass: 15000.0,
            half_length: 8.0,
            width: 5.0,
            draft: 2.0,
            drag_arm: 7.0,
            c_front: 0.05,
            c_side: 0.4,
            water_density: 1000.0,
            abs_smoothing: 0.1,
        }
    }
}

impl BoatParams {
    /// Reject non-finite, zero or negative values, and values outside a
    /// physical range wide enough for any boat (a 1 g toy to a 10 Mt
    /// tanker, hulls of 1 mm to 10 km), naming the field and the value:
    /// beyond it the model's numbers overflow or vanish in floating point.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, value, lo, hi, unit) in [
            ("mass", self.mass, 1e-3, 1e10, " kg"),
            ("half_length", self.half_length, 1e-3, 1e4, " m"),
            ("width", self.width, 1e-3, 1e4, " m"),
            ("draft", self.draft, 1e-3, 1e4, " m"),
            ("drag_arm", self.drag_arm, 1e-3, 1e4, " m"),
            ("c_front", self.c_front, 1e-6, 1e3, ""),
            ("c_side", self.c_side, 1e-6, 1e3, ""),
            ("water_density", self.water_density, 1e-3, 1e5, " kg/m^3"),
            ("abs_smoothing", self.abs_smoothing, 1e-12, 1e6, " (m/s)^2"),
        ] {
            check_positive(name, value)?;
            check_range(name, value, lo, hi, unit)?;
        }
        Ok(())
    }

    /// Yaw moment of inertia of a `2l x w` rectangle, `m ((2l)^2 + w^2) / 12` (MODEL.md).
    pub fn inertia(&self) -> f64 {
        let len = 2.0 * self.half_length;
        self.mass * (len * len + self.width * self.width) / 12.0
    }
}
