//! Seeded noise for rollouts: uncertain water, thrust and heading measurement.
//!
//! The water is the nominal [`CurrentField`] plus a spatially correlated
//! perturbation: a sum of `modes` random Fourier modes (Rahimi & Recht's
//! random features for a Gaussian covariance of correlation length
//! `length`), each with its own amplitude per velocity component, and each
//! amplitude an Ornstein-Uhlenbeck process of time constant `tau` with unit
//! stationary variance, so that every component of the perturbation has
//! standard deviation `sigma` at every point and time.
//!
//! The one idea: every random number of run `r` comes from ChaCha8 streams
//! keyed by `(seed, r)` ([`Draws::new`]), drawn up front in a fixed order.
//! A run's water does not depend on the controller, the thread it runs on
//! or the machine: the same seed gives the same water everywhere (ChaCha is
//! specified bit for bit), and the controllers of one run meet the same
//! water (common random numbers).

use boat_dynamics::current::{CurrentField, CurrentSample};
use boat_dynamics::{check_nonnegative, check_positive, number};
use nalgebra::{Matrix2, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::PlanError;

/// Largest number of Fourier modes.
pub const MAX_MODES: usize = 4096;
/// Most amplitudes one run's water holds (modes x components x grid
/// times): 128 MB.
pub const MAX_AMPLITUDES: usize = 1 << 24;

/// The noise of a campaign. Each field is validated by [`NoiseSpec::validate`],
/// which names it (`noise.sigma`) in its error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseSpec {
    /// Standard deviation of each component of the current's perturbation,
    /// m/s, >= 0 (0: the nominal water).
    pub sigma: f64,
    /// Correlation length of the perturbation in space, m, > 0.
    pub length: f64,
    /// Time constant of its Ornstein-Uhlenbeck drift, s, > 0 (large: frozen).
    pub tau: f64,
    /// Number of random Fourier modes, 1 ..= 4096.
    pub modes: usize,
    /// Relative standard deviation of the thrust the propeller delivers,
    /// drawn once per plan step (`F (1 + thrust n)`), >= 0.
    pub thrust: f64,
    /// Standard deviation of the heading measurement the feedback
    /// controllers see, rad, drawn once per plan step, >= 0.
    pub heading: f64,
}

impl Default for NoiseSpec {
    fn default() -> Self {
        NoiseSpec {
            sigma: 0.1,
            length: 20.0,
            tau: 10.0,
            modes: 32,
            thrust: 0.0,
            heading: 0.0,
        }
    }
}

impl NoiseSpec {
    /// The same noise with standard deviation `sigma`.
    pub fn with_sigma(sigma: f64) -> Self {
        NoiseSpec {
            sigma,
            ..NoiseSpec::default()
        }
    }

    /// Reject bad values, naming the field (`noise.sigma`) and the value.
    pub fn validate(&self) -> Result<(), PlanError> {
        check_nonnegative("sigma", self.sigma)
            .and(check_positive("length", self.length))
            .and(check_positive("tau", self.tau))
            .and(check_nonnegative("thrust", self.thrust))
            .and(check_nonnegative("heading", self.heading))
            .map_err(|e| PlanError::from(e.within("noise")))?;
        if self.modes == 0 || self.modes > MAX_MODES {
            return Err(PlanError::invalid(
                "noise.modes",
                self.modes,
                &format!("must be within 1 ..= {MAX_MODES}"),
            ));
        }
        Ok(())
    }

    /// Step of the grid on which the amplitudes are drawn (linear between):
    /// a tenth of `tau`, at most 1 s (a run's water widens it to keep within
    /// [`MAX_AMPLITUDES`]).
    pub fn grid_step(&self) -> f64 {
        (self.tau / 10.0).min(1.0)
    }
}

/// One Fourier mode: wave vector and phase.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    k: [f64; 2],
    phase: f64,
}

/// A realization of the water: the nominal field plus the perturbation of
/// one run, for times `0 ..= duration` (held at its last value after).
#[derive(Debug, Clone)]
pub struct NoisyWater {
    nominal: CurrentField,
    scale: f64,
    modes: Vec<Mode>,
    step: f64,
    /// `amplitudes[i * 2 m + 2 j + c]`: mode `j`, component `c`, grid time `i`.
    amplitudes: Vec<f64>,
}

impl NoisyWater {
    /// Draw the water of `spec` over `duration` seconds from `rng`.
    fn draw(nominal: &CurrentField, spec: &NoiseSpec, duration: f64, rng: &mut ChaCha8Rng) -> Self {
        let m = spec.modes;
        let mut normal = || -> f64 { rng.sample(StandardNormal) };
        let modes: Vec<Mode> = (0..m)
            .map(|_| {
                let k = [normal() / spec.length, normal() / spec.length];
                Mode { k, phase: 0.0 }
            })
            .collect();
        let mut modes = modes;
        for mode in &mut modes {
            mode.phase = rng.gen_range(0.0..std::f64::consts::TAU);
        }
        // at most MAX_AMPLITUDES values: a tau of 1e-6 s asked for 150 GB
        // (and 1e-300 overflowed the count); the drift is drawn exactly at
        // any step, so a coarser grid only interpolates it more coarsely
        let most = (MAX_AMPLITUDES / (2 * m)).max(3) - 2;
        let step = spec.grid_step().max(duration / most as f64);
        let points = ((duration / step).ceil() as usize).min(most) + 2;
        let decay = (-step / spec.tau).exp();
        let kick = (1.0 - decay * decay).sqrt();
        let mut amplitudes = Vec::with_capacity(points * 2 * m);
        for _ in 0..2 * m {
            amplitudes.push(rng.sample::<f64, _>(StandardNormal));
        }
        for i in 1..points {
            for c in 0..2 * m {
                let prev = amplitudes[(i - 1) * 2 * m + c];
                let n: f64 = rng.sample(StandardNormal);
                amplitudes.push(decay * prev + kick * n);
            }
        }
        NoisyWater {
            nominal: nominal.clone(),
            scale: spec.sigma * (2.0 / m as f64).sqrt(),
            modes,
            step,
            amplitudes,
        }
    }

    /// The nominal field it perturbs.
    pub fn nominal(&self) -> &CurrentField {
        &self.nominal
    }

    /// Grid index and weight of time `t` (held at the ends).
    fn slot(&self, t: f64) -> (usize, f64) {
        let last = self.amplitudes.len() / (2 * self.modes.len()) - 1;
        let s = (t / self.step).max(0.0);
        let i = s.floor() as usize;
        if i >= last {
            (last - 1, 1.0)
        } else {
            (i, s - i as f64)
        }
    }

    /// The perturbation alone: velocity and its Jacobian at `(x, y, t)`.
    pub fn perturbation(&self, x: f64, y: f64, t: f64) -> CurrentSample {
        let m = self.modes.len();
        let (i, w) = self.slot(t);
        let (a0, a1) = (
            &self.amplitudes[i * 2 * m..(i + 1) * 2 * m],
            &self.amplitudes[(i + 1) * 2 * m..(i + 2) * 2 * m],
        );
        let mut v = Vector2::zeros();
        let mut jac = Matrix2::zeros();
        for (j, mode) in self.modes.iter().enumerate() {
            let (s, c) = (mode.k[0] * x + mode.k[1] * y + mode.phase).sin_cos();
            for comp in 0..2 {
                let a = a0[2 * j + comp] + w * (a1[2 * j + comp] - a0[2 * j + comp]);
                v[comp] += a * c;
                jac[(comp, 0)] -= a * s * mode.k[0];
                jac[(comp, 1)] -= a * s * mode.k[1];
            }
        }
        (v * self.scale, jac * self.scale)
    }

    /// Velocity of the water and its Jacobian at `(x, y, t)`: the nominal
    /// field's plus the perturbation (exactly the nominal one when
    /// `sigma = 0`).
    pub fn sample(&self, x: f64, y: f64, t: f64) -> CurrentSample {
        let (v, j) = self.nominal.velocity_and_jacobian(x, y, t);
        if self.scale > 0.0 {
            let (dv, dj) = self.perturbation(x, y, t);
            (v + dv, j + dj)
        } else {
            (v, j)
        }
    }
}

/// Everything random about one run: the water, and per plan step the
/// thrust factor and the heading-measurement error.
#[derive(Debug, Clone)]
pub struct Draws {
    /// The water of the run.
    pub water: NoisyWater,
    /// `1 + thrust n_k`: the factor on the commanded thrust of step `k`.
    pub thrust_factor: Vec<f64>,
    /// Heading-measurement error at knot `k`, rad.
    pub heading_error: Vec<f64>,
}

/// The ChaCha8 generator of stream `stream` of run `run` under `seed`.
fn generator(seed: u64, run: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(run.wrapping_mul(4).wrapping_add(stream));
    rng
}

/// `n` standard normals times `scale` from `rng` (zeros when `scale = 0`,
/// without drawing).
fn normals(rng: &mut ChaCha8Rng, n: usize, scale: f64) -> Vec<f64> {
    if scale > 0.0 {
        (0..n)
            .map(|_| scale * rng.sample::<f64, _>(StandardNormal))
            .collect()
    } else {
        vec![0.0; n]
    }
}

impl Draws {
    /// The draws of run `run` of a campaign seeded `seed`, for `steps` plan
    /// steps of `dt` seconds in `nominal` water. `spec` must be valid.
    pub fn new(
        nominal: &CurrentField,
        spec: &NoiseSpec,
        seed: u64,
        run: u64,
        steps: usize,
        dt: f64,
    ) -> Self {
        let water = NoisyWater::draw(
            nominal,
            spec,
            steps as f64 * dt,
            &mut generator(seed, run, 0),
        );
        let thrust_factor = normals(&mut generator(seed, run, 1), steps, spec.thrust)
            .into_iter()
            .map(|n| 1.0 + n)
            .collect();
        let heading_error = normals(&mut generator(seed, run, 2), steps + 1, spec.heading);
        Draws {
            water,
            thrust_factor,
            heading_error,
        }
    }
}

/// A short description of a spec for messages and reports.
pub fn describe(spec: &NoiseSpec) -> String {
    format!(
        "sigma {} m/s, length {} m, tau {} s, {} modes, thrust {}, heading {} rad",
        number(spec.sigma),
        number(spec.length),
        number(spec.tau),
        spec.modes,
        number(spec.thrust),
        number(spec.heading)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn water(seed: u64, run: u64) -> NoisyWater {
        let nominal = CurrentField::Uniform { vx: 0.5, vy: 0.0 };
        Draws::new(&nominal, &NoiseSpec::default(), seed, run, 100, 0.5).water
    }

    #[test]
    fn same_seed_same_water_other_seed_other_water() {
        let (a, b, c) = (water(7, 3), water(7, 3), water(8, 3));
        let pa = a.sample(3.0, -4.0, 12.3);
        assert_eq!(pa, b.sample(3.0, -4.0, 12.3));
        assert_ne!(pa, c.sample(3.0, -4.0, 12.3));
        assert_ne!(pa, water(7, 4).sample(3.0, -4.0, 12.3));
    }

    /// The stream is pinned, so that "the same seed gives the same water on
    /// every machine" is checked on every machine CI runs on: these digits
    /// were recorded on x86_64 Linux when the model was written (seed 7,
    /// run 3); a change of generator, distribution or draw order, or a
    /// platform whose arithmetic differs, changes them.
    #[test]
    fn stream_is_pinned() {
        let v = water(7, 3).perturbation(3.0, -4.0, 12.3).0;
        let text = format!("{:.12} {:.12}", v.x, v.y);
        assert_eq!(text, PINNED);
    }

    const PINNED: &str = "-0.245777864234 0.033312990101";

    /// A valid but tiny tau: 1e-6 s asked for 150 GB of amplitudes (the
    /// process aborted) and 1e-300 overflowed the grid's count (a panic).
    #[test]
    fn a_tiny_tau_keeps_the_water_within_its_size() {
        let nominal = CurrentField::Uniform { vx: 0.5, vy: 0.0 };
        for tau in [1e-6, 1e-300] {
            let spec = NoiseSpec {
                tau,
                modes: MAX_MODES,
                ..NoiseSpec::default()
            };
            spec.validate().expect("a valid spec");
            let w = Draws::new(&nominal, &spec, 1, 0, 20_000, 1.0).water;
            assert!(
                w.amplitudes.len() <= MAX_AMPLITUDES,
                "{}",
                w.amplitudes.len()
            );
            for t in [0.0, 7.3, 19_999.5, 30_000.0] {
                let v = w.perturbation(3.0, -4.0, t).0;
                assert!(
                    v.x.is_finite() && v.y.is_finite(),
                    "tau {tau}, t {t}: {v:?}"
                );
            }
        }
    }

    #[test]
    fn jacobian_matches_differences() {
        let w = water(1, 0);
        let (x, y, t, h) = (5.0, 2.0, 7.7, 1e-6);
        let j = w.perturbation(x, y, t).1;
        for (col, (dx, dy)) in [(h, 0.0), (0.0, h)].into_iter().enumerate() {
            let plus = w.perturbation(x + dx, y + dy, t).0;
            let minus = w.perturbation(x - dx, y - dy, t).0;
            let fd = (plus - minus) / (2.0 * h);
            for r in 0..2 {
                assert!((fd[r] - j[(r, col)]).abs() < 1e-7, "{r} {col}");
            }
        }
    }

    #[test]
    fn standard_deviation_is_sigma() {
        // over many runs at one point and time, each component has std sigma
        let spec = NoiseSpec::with_sigma(0.2);
        let nominal = CurrentField::None {};
        let n = 4000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for r in 0..n {
            let v = Draws::new(&nominal, &spec, 11, r, 10, 0.5)
                .water
                .perturbation(1.0, 2.0, 3.0)
                .0;
            s1 += v.x;
            s2 += v.x * v.x;
        }
        let mean = s1 / n as f64;
        let std = (s2 / n as f64 - mean * mean).sqrt();
        assert!((std - 0.2).abs() < 0.02, "std {std}");
        assert!(mean.abs() < 0.02, "mean {mean}");
    }

    #[test]
    fn correlated_in_space_and_time() {
        // nearby points and times agree more than distant ones
        let spec = NoiseSpec::with_sigma(1.0);
        let nominal = CurrentField::None {};
        let corr = |dx: f64, dt: f64| {
            let n = 2000;
            let mut s = 0.0;
            for r in 0..n {
                let w = Draws::new(&nominal, &spec, 5, r, 200, 0.5).water;
                s += w.perturbation(0.0, 0.0, 10.0).0.x * w.perturbation(dx, 0.0, 10.0 + dt).0.x;
            }
            s / n as f64
        };
        let (near, far) = (corr(2.0, 0.0), corr(80.0, 0.0));
        assert!(near > 0.8 && far.abs() < 0.15, "near {near} far {far}");
        let (soon, late) = (corr(0.0, 1.0), corr(0.0, 60.0));
        assert!(soon > 0.8 && late.abs() < 0.15, "soon {soon} late {late}");
    }

    #[test]
    fn zero_sigma_is_the_nominal_water() {
        let nominal = CurrentField::Whirlpool {
            scale: 0.3,
            center: [1.0, 2.0],
        };
        let d = Draws::new(&nominal, &NoiseSpec::with_sigma(0.0), 1, 0, 10, 0.5);
        assert_eq!(
            d.water.sample(3.0, 4.0, 1.0),
            nominal.velocity_and_jacobian(3.0, 4.0, 1.0)
        );
        assert!(d.thrust_factor.iter().all(|f| (f - 1.0).abs() < 1e-300));
    }

    #[test]
    fn bad_fields_are_named() {
        for (spec, field) in [
            (NoiseSpec::with_sigma(-0.1), "noise.sigma"),
            (
                NoiseSpec {
                    length: 0.0,
                    ..NoiseSpec::default()
                },
                "noise.length",
            ),
            (
                NoiseSpec {
                    tau: f64::NAN,
                    ..NoiseSpec::default()
                },
                "noise.tau",
            ),
            (
                NoiseSpec {
                    modes: 0,
                    ..NoiseSpec::default()
                },
                "noise.modes",
            ),
        ] {
            let e = spec.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
