//! Currents that vary in time (MODEL.md, "Current fields"): the grid with
//! frames (`shape` [nx, ny, nt]) reproduces its samples at the frame times,
//! holds the first and last frames, reproduces fields linear in space and
//! time (quadratic in time with Catmull-Rom) and interpolates with the
//! scheme asked for; the tidal field is `s(t) base(x, y, t)` with the
//! constituents' cosines; both validate with errors that name the field.
//! Their Jacobians and time derivatives against central differences are in
//! `jacobians.rs`.

use approx::assert_abs_diff_eq;
use boat_dynamics::current::CurrentField;
use boat_dynamics::{Constituent, GridField, Interpolation, Samples};
use nalgebra::Vector2;
use std::f64::consts::PI;

const NX: usize = 6;
const NY: usize = 5;
const NT: usize = 5;
const ORIGIN: [f64; 2] = [-13.0, 4.0];
const SPACING: [f64; 2] = [3.0, 2.5];
const T0: f64 = 120.0;
const STEP: f64 = 600.0;

/// A grid in time with samples `f(x, y, t, i, j, n)` at its nodes and frames.
fn grid_in_time(
    interpolation: Interpolation,
    f: impl Fn(f64, f64, f64, usize, usize, usize) -> (f64, f64),
) -> CurrentField {
    let node = |i: usize, j: usize, n: usize| {
        let (x, y, t) = (
            ORIGIN[0] + i as f64 * SPACING[0],
            ORIGIN[1] + j as f64 * SPACING[1],
            T0 + n as f64 * STEP,
        );
        f(x, y, t, i, j, n)
    };
    let frames = |comp: usize| -> Vec<Vec<Vec<f64>>> {
        (0..NT)
            .map(|n| {
                (0..NY)
                    .map(|j| {
                        (0..NX)
                            .map(|i| {
                                let v = node(i, j, n);
                                if comp == 0 {
                                    v.0
                                } else {
                                    v.1
                                }
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect()
    };
    let g = GridField::in_time(
        ORIGIN,
        SPACING,
        T0,
        STEP,
        frames(0),
        frames(1),
        interpolation,
    );
    let c = CurrentField::Grid(g);
    c.validate().expect("a valid grid");
    c
}

/// Irregular samples in [-1, 1] (no structure for an interpolator to exploit).
fn rough(i: usize, j: usize, n: usize) -> (f64, f64) {
    let k = (i * 7919 + j * 104_729 + n * 15_485_863) as f64;
    ((k * 0.618_034).sin(), (k * 0.414_214 + 1.0).cos())
}

const BOTH: [Interpolation; 2] = [Interpolation::Bicubic, Interpolation::Bilinear];

#[test]
fn samples_reproduced_at_nodes_and_frame_times() {
    for interp in BOTH {
        let c = grid_in_time(interp, |_, _, _, i, j, n| rough(i, j, n));
        for n in 0..NT {
            for j in 0..NY {
                for i in 0..NX {
                    let (x, y, t) = (
                        ORIGIN[0] + i as f64 * SPACING[0],
                        ORIGIN[1] + j as f64 * SPACING[1],
                        T0 + n as f64 * STEP,
                    );
                    let v = c.velocity(x, y, t);
                    let (a, b) = rough(i, j, n);
                    assert_abs_diff_eq!(v.x, a, epsilon = 1e-12);
                    assert_abs_diff_eq!(v.y, b, epsilon = 1e-12);
                }
            }
        }
    }
}

#[test]
fn first_and_last_frames_held_outside_the_time_range() {
    for interp in BOTH {
        let c = grid_in_time(interp, |_, _, _, i, j, n| rough(i, j, n));
        let (x, y) = (ORIGIN[0] + 2.4 * SPACING[0], ORIGIN[1] + 1.7 * SPACING[1]);
        let last = T0 + (NT - 1) as f64 * STEP;
        for (t, frame_t) in [
            (0.0, T0),
            (T0 - 1e4, T0),
            (last + 1.0, last),
            (last + 1e6, last),
        ] {
            let v = c.velocity(x, y, t);
            let held = c.velocity(x, y, frame_t);
            assert_abs_diff_eq!(v.x, held.x, epsilon = 1e-12);
            assert_abs_diff_eq!(v.y, held.y, epsilon = 1e-12);
            assert_eq!(
                c.velocity_time_derivative(x, y, t),
                Vector2::zeros(),
                "held frames do not change, at t = {t}"
            );
        }
        // and inside the range the field does change
        let mid = T0 + 1.5 * STEP;
        assert!(c.velocity_time_derivative(x, y, mid).norm() > 1e-6);
    }
}

/// Linear in x, y and t: reproduced everywhere in the grid and its time
/// range, the outermost cells and frame intervals too (ghost samples and
/// frames are linear extrapolations), with the exact Jacobian and `d/dt`.
#[test]
fn linear_fields_in_space_and_time_reproduced() {
    let lin = |x: f64, y: f64, t: f64| {
        (
            0.3 + 0.02 * x - 0.05 * y + 1e-4 * t,
            -0.1 - 0.04 * x + 0.01 * y - 2e-4 * t,
        )
    };
    for interp in BOTH {
        let c = grid_in_time(interp, |x, y, t, _, _, _| lin(x, y, t));
        for (fx, fy, ft) in [
            (0.3, 0.6, 0.2),
            (4.7, 3.9, 3.8),
            (0.1, 3.5, 0.05),
            (4.9, 0.2, 3.95),
            (2.5, 2.5, 2.5),
        ] {
            let (x, y, t) = (
                ORIGIN[0] + fx * SPACING[0],
                ORIGIN[1] + fy * SPACING[1],
                T0 + ft * STEP,
            );
            let (v, jac, dt) = c.velocity_jacobian_and_rate(x, y, t);
            let want = lin(x, y, t);
            assert_abs_diff_eq!(v.x, want.0, epsilon = 1e-10);
            assert_abs_diff_eq!(v.y, want.1, epsilon = 1e-10);
            assert_abs_diff_eq!(jac[(0, 0)], 0.02, epsilon = 1e-10);
            assert_abs_diff_eq!(jac[(0, 1)], -0.05, epsilon = 1e-10);
            assert_abs_diff_eq!(jac[(1, 0)], -0.04, epsilon = 1e-10);
            assert_abs_diff_eq!(jac[(1, 1)], 0.01, epsilon = 1e-10);
            assert_abs_diff_eq!(dt.x, 1e-4, epsilon = 1e-12);
            assert_abs_diff_eq!(dt.y, -2e-4, epsilon = 1e-12);
        }
    }
}

/// Catmull-Rom reproduces a quadratic in time between interior frames;
/// linear interpolation does not (it is off by `a step^2 / 4` mid-interval).
#[test]
fn catmull_rom_in_time_is_quadratic_exact_linear_is_not() {
    let a = 1e-6;
    let quad = move |t: f64| a * (t - T0) * (t - T0);
    let cubic = grid_in_time(Interpolation::Bicubic, |_, _, t, _, _, _| (quad(t), 0.0));
    let linear = grid_in_time(Interpolation::Bilinear, |_, _, t, _, _, _| (quad(t), 0.0));
    let (x, y) = (ORIGIN[0] + 2.5 * SPACING[0], ORIGIN[1] + 2.5 * SPACING[1]);
    let t = T0 + 1.5 * STEP;
    assert_abs_diff_eq!(cubic.velocity(x, y, t).x, quad(t), epsilon = 1e-12);
    let off = linear.velocity(x, y, t).x - quad(t);
    assert_abs_diff_eq!(off, a * STEP * STEP / 4.0, epsilon = 1e-12);
}

/// `d/dt` is continuous across a frame time with Catmull-Rom and jumps
/// there with linear interpolation.
#[test]
fn rate_continuity_across_frames() {
    let (x, y) = (ORIGIN[0] + 2.3 * SPACING[0], ORIGIN[1] + 1.6 * SPACING[1]);
    let t = T0 + 2.0 * STEP;
    let e = 1e-6;
    for (interp, continuous) in [
        (Interpolation::Bicubic, true),
        (Interpolation::Bilinear, false),
    ] {
        let c = grid_in_time(interp, |_, _, _, i, j, n| rough(i, j, n));
        let before = c.velocity_time_derivative(x, y, t - e);
        let after = c.velocity_time_derivative(x, y, t + e);
        let jump = (after - before).norm();
        if continuous {
            assert!(jump < 1e-9, "{interp:?}: d/dt jumps by {jump:e}");
        } else {
            assert!(jump > 1e-5, "{interp:?}: d/dt does not jump ({jump:e})");
        }
    }
}

fn m2(amplitude: f64, phase: f64) -> Constituent {
    // the principal lunar semidiurnal constituent: 12.42 h
    Constituent {
        amplitude,
        period: 44_714.0,
        phase,
    }
}

#[test]
fn tidal_factor_follows_its_constituents() {
    let base = CurrentField::Uniform { vx: 1.0, vy: -0.5 };
    let c = CurrentField::Tidal {
        base: Box::new(base),
        mean: 0.2,
        constituents: vec![m2(1.0, 0.0)],
    };
    assert!(!c.is_steady());
    let p = 44_714.0;
    // flood at t = 0, slack a quarter period later, ebb (reversed) at half
    for (t, s, ds) in [
        (0.0, 1.2, 0.0),
        (p / 4.0, 0.2, -2.0 * PI / p),
        (p / 2.0, -0.8, 0.0),
        (3.0 * p / 4.0, 0.2, 2.0 * PI / p),
    ] {
        let (v, jac, rate) = c.velocity_jacobian_and_rate(30.0, -7.0, t);
        assert_abs_diff_eq!(v.x, s, epsilon = 1e-12);
        assert_abs_diff_eq!(v.y, -0.5 * s, epsilon = 1e-12);
        assert_eq!(jac, nalgebra::Matrix2::zeros());
        assert_abs_diff_eq!(rate.x, ds, epsilon = 1e-12);
        assert_abs_diff_eq!(rate.y, -0.5 * ds, epsilon = 1e-12);
    }
    // a phase delays the peak to t = phase period / (2 pi)
    let late = CurrentField::Tidal {
        base: Box::new(CurrentField::Uniform { vx: 1.0, vy: 0.0 }),
        mean: 0.0,
        constituents: vec![m2(0.7, 1.0)],
    };
    let peak = 1.0 * p / (2.0 * PI);
    assert_abs_diff_eq!(late.velocity(0.0, 0.0, peak).x, 0.7, epsilon = 1e-12);
    assert_abs_diff_eq!(
        late.velocity_time_derivative(0.0, 0.0, peak).x,
        0.0,
        epsilon = 1e-15
    );
}

#[test]
fn tidal_field_scales_its_base_and_its_jacobian() {
    let river = CurrentField::River {
        vmax: 1.5,
        half_width: 40.0,
        center: [0.0, 0.0],
        angle: 0.4,
    };
    let tidal = CurrentField::Tidal {
        base: Box::new(river.clone()),
        mean: -0.1,
        constituents: vec![
            m2(0.9, 0.3),
            Constituent {
                amplitude: 0.2,
                period: 43_200.0,
                phase: -1.0,
            },
        ],
    };
    let t = 9_000.0;
    let s = -0.1
        + 0.9 * (2.0 * PI * t / 44_714.0 - 0.3).cos()
        + 0.2 * (2.0 * PI * t / 43_200.0 + 1.0).cos();
    let (bv, bj) = river.velocity_and_jacobian(12.0, -5.0, t);
    let (v, j) = tidal.velocity_and_jacobian(12.0, -5.0, t);
    assert!(
        bv.norm() > 0.5 && bj.norm() > 1e-3,
        "a point inside the channel"
    );
    assert_abs_diff_eq!((v - bv * s).norm(), 0.0, epsilon = 1e-12);
    assert_abs_diff_eq!((j - bj * s).norm(), 0.0, epsilon = 1e-12);
}

#[test]
fn steadiness() {
    let uniform = CurrentField::Uniform { vx: 1.0, vy: 0.0 };
    let no_tide = CurrentField::Tidal {
        base: Box::new(uniform.clone()),
        mean: 0.5,
        constituents: vec![],
    };
    assert!(
        no_tide.is_steady(),
        "a tidal field without constituents is steady"
    );
    assert_abs_diff_eq!(no_tide.velocity(0.0, 0.0, 1e4).x, 0.5, epsilon = 1e-15);
    let frames = grid_in_time(Interpolation::Bicubic, |_, _, _, i, j, n| rough(i, j, n));
    assert!(!frames.is_steady());
    let over_frames = CurrentField::Tidal {
        base: Box::new(frames),
        mean: 1.0,
        constituents: vec![],
    };
    assert!(
        !over_frames.is_steady(),
        "steady factor over a field in time"
    );
}

// ------------------------------------------------------------ validation

fn frames_grid() -> GridField {
    let CurrentField::Grid(g) =
        grid_in_time(Interpolation::Bicubic, |_, _, _, i, j, n| rough(i, j, n))
    else {
        unreachable!()
    };
    g
}

fn frames(s: &mut Samples) -> &mut Vec<Vec<Vec<f64>>> {
    match s {
        Samples::Frames(f) => f,
        Samples::Steady(_) => panic!("not a grid in time"),
    }
}

fn with_frames(f: impl FnOnce(&mut GridField)) -> CurrentField {
    let mut g = frames_grid();
    f(&mut g);
    CurrentField::Grid(g)
}

fn tidal_with(f: impl FnOnce(&mut CurrentField)) -> CurrentField {
    let mut c = CurrentField::Tidal {
        base: Box::new(CurrentField::Uniform { vx: 1.0, vy: 0.0 }),
        mean: 0.1,
        constituents: vec![m2(1.0, 0.0)],
    };
    f(&mut c);
    c
}

fn constituents(c: &mut CurrentField) -> &mut Vec<Constituent> {
    match c {
        CurrentField::Tidal { constituents, .. } => constituents,
        _ => panic!("not tidal"),
    }
}

#[test]
fn invalid_time_fields_are_rejected_naming_the_field() {
    let cases: Vec<(CurrentField, &str, &str)> = vec![
        (
            with_frames(|g| g.shape = vec![NX, NY, 1]),
            "current.shape[2]",
            "= 1",
        ),
        (
            with_frames(|g| g.shape = vec![NX, NY, NT, 2]),
            "current.shape",
            "[6, 5, 5, 2]",
        ),
        (with_frames(|g| g.shape = vec![NX]), "current.shape", "[6]"),
        (
            with_frames(|g| g.time_step = None),
            "current.time_step",
            "missing",
        ),
        (
            with_frames(|g| g.time_step = Some(0.0)),
            "current.time_step",
            "= 0",
        ),
        (
            with_frames(|g| g.time_step = Some(f64::NAN)),
            "current.time_step",
            "NaN",
        ),
        (
            with_frames(|g| g.time_origin = Some(f64::INFINITY)),
            "current.time_origin",
            "inf",
        ),
        (
            with_frames(|g| g.shape = vec![NX, NY, NT + 1]),
            "current.vx",
            "5 frames",
        ),
        (
            with_frames(|g| drop(frames(&mut g.vy).pop())),
            "current.vy",
            "4 frames",
        ),
        (
            with_frames(|g| drop(frames(&mut g.vx)[2].pop())),
            "current.vx[2]",
            "4 rows",
        ),
        (
            with_frames(|g| frames(&mut g.vy)[3][1].push(0.0)),
            "current.vy[3][1]",
            "7 samples",
        ),
        (
            with_frames(|g| frames(&mut g.vx)[1][2][0] = f64::NAN),
            "current.vx[1][2][0]",
            "NaN",
        ),
        (
            with_frames(|g| frames(&mut g.vx)[4][0][5] = 80.0),
            "current.vx[4][0][5]",
            "80",
        ),
        // the layout of the samples must match the shape
        (
            with_frames(|g| g.shape = vec![NX, NY]),
            "current.time_origin",
            "no time axis",
        ),
        (
            with_frames(|g| {
                g.shape = vec![NX, NY];
                g.time_origin = None;
                g.time_step = None;
            }),
            "current.vx",
            "frames",
        ),
        (
            with_frames(|g| g.vx = Samples::Steady(vec![vec![0.0; NX]; NY])),
            "current.vx",
            "rows",
        ),
        // tidal fields
        (
            tidal_with(|c| {
                let inner = c.clone();
                if let CurrentField::Tidal { base, .. } = c {
                    **base = inner;
                }
            }),
            "current.base.kind",
            "tidal",
        ),
        (
            tidal_with(|c| {
                if let CurrentField::Tidal { base, .. } = c {
                    **base = CurrentField::River {
                        vmax: 1.0,
                        half_width: -3.0,
                        center: [0.0, 0.0],
                        angle: 0.0,
                    };
                }
            }),
            "current.base.half_width",
            "-3",
        ),
        (
            tidal_with(|c| {
                if let CurrentField::Tidal { mean, .. } = c {
                    *mean = f64::NAN;
                }
            }),
            "current.mean",
            "NaN",
        ),
        (
            tidal_with(|c| constituents(c)[0].period = 0.0),
            "current.constituents[0].period",
            "= 0",
        ),
        (
            tidal_with(|c| constituents(c).push(m2(f64::INFINITY, 0.0))),
            "current.constituents[1].amplitude",
            "inf",
        ),
        (
            tidal_with(|c| constituents(c)[0].phase = f64::NAN),
            "current.constituents[0].phase",
            "NaN",
        ),
        (
            tidal_with(|c| constituents(c)[0].amplitude = 60.0),
            "current.constituents",
            "60.1",
        ),
    ];
    for (c, field, value) in cases {
        let err = c.validate().expect_err(&format!("accepted: {field}"));
        assert_eq!(err.field(), field, "{err}");
        let msg = err.to_string();
        assert!(msg.contains(value), "{msg:?} does not show {value:?}");
    }
}

#[test]
fn valid_time_fields_pass() {
    assert_eq!(CurrentField::Grid(frames_grid()).validate(), Ok(()));
    assert_eq!(tidal_with(|_| ()).validate(), Ok(()));
    let over_grid = CurrentField::Tidal {
        base: Box::new(CurrentField::Grid(frames_grid())),
        mean: 0.0,
        constituents: vec![m2(1.0, 0.5)],
    };
    assert_eq!(over_grid.validate(), Ok(()));
}

// ------------------------------------------------------------ the file format

fn parse(json: &str) -> Result<CurrentField, serde_json::Error> {
    serde_json::from_str(json)
}

const GRID_IN_TIME: &str = r#"{
    "kind": "grid",
    "origin": [0, 0],
    "spacing": [10, 10],
    "shape": [2, 2, 3],
    "time_origin": -3600,
    "time_step": 3600,
    "interpolation": "bilinear",
    "vx": [[[1, 1], [1, 1]], [[0, 0], [0, 0]], [[-1, -1], [-1, -2]]],
    "vy": [[[0, 0], [0, 0]], [[0, 0], [0, 0]], [[0, 0], [0, 0.5]]]
}"#;

const TIDAL: &str = r#"{
    "kind": "tidal",
    "base": {"kind": "river", "vmax": 1.2, "half_width": 50, "angle": 1.5707963267948966},
    "mean": 0.1,
    "constituents": [{"amplitude": 1.0, "period": 44714}, {"amplitude": 0.3, "period": 43200, "phase": 0.5}]
}"#;

#[test]
fn time_fields_parse_and_round_trip() {
    let g = parse(GRID_IN_TIME).unwrap();
    assert_eq!(g.validate(), Ok(()));
    assert!(!g.is_steady());
    // frames at t = -3600, 0, 3600: slack at the start knot, ebbing at t = 1800
    assert_abs_diff_eq!(g.velocity(5.0, 5.0, 0.0).x, 0.0, epsilon = 1e-15);
    assert_abs_diff_eq!(g.velocity(5.0, 5.0, 1800.0).x, -0.625, epsilon = 1e-12);
    let t = parse(TIDAL).unwrap();
    assert_eq!(t.validate(), Ok(()));
    let CurrentField::Tidal { constituents, .. } = &t else {
        panic!("not tidal: {t:?}")
    };
    assert_abs_diff_eq!(constituents[0].phase, 0.0, epsilon = 0.0);
    for c in [g, t] {
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(parse(&text).unwrap(), c, "{text}");
    }
    // a steady grid writes no time keys
    let steady = GridField::steady(
        [0.0, 0.0],
        [1.0, 1.0],
        vec![vec![0.0; 2]; 2],
        vec![vec![0.0; 2]; 2],
        Interpolation::Bicubic,
    );
    let text = serde_json::to_string(&CurrentField::Grid(steady)).unwrap();
    assert!(!text.contains("time"), "{text}");
}

#[test]
fn malformed_time_fields_are_parse_errors_that_say_why() {
    for (json, says) in [
        (
            GRID_IN_TIME.replace("[[[1, 1], [1, 1]]", "[[1, [1, 1]]"),
            "expected rows of numbers",
        ),
        (
            GRID_IN_TIME.replace("[[[1, 1], [1, 1]]", "[[[[1], 1], [1, 1]]"),
            "expected rows of numbers",
        ),
        (
            GRID_IN_TIME.replace("[[[1, 1], [1, 1]]", "[[[\"a\", 1], [1, 1]]"),
            "a number or a list",
        ),
        (
            TIDAL.replace("\"phase\": 0.5", "\"phase\": 0.5, \"speed\": 2"),
            "speed",
        ),
        (
            TIDAL.replace("\"mean\": 0.1", "\"mean\": 0.1, \"amplitude\": 2"),
            "amplitude",
        ),
    ] {
        let err = parse(&json).expect_err(&json).to_string();
        assert!(err.contains(says), "{err:?} does not say {says:?}");
    }
}

/// `shifted(t0)` at `t` is the field at `t + t0`: a tide over a grid in
/// time (both clocks move), a grid alone, and a steady field.
#[test]
fn a_shifted_field_is_the_field_later() {
    let grid = grid_in_time(Interpolation::Bicubic, |_, _, _, i, j, n| rough(i, j, n));
    let tide = CurrentField::Tidal {
        base: Box::new(grid.clone()),
        mean: 0.3,
        constituents: vec![m2(1.0, 0.4), m2(0.2, -1.1)],
    };
    let steady = CurrentField::Uniform { vx: 0.4, vy: -0.2 };
    for field in [&grid, &tide, &steady] {
        for &t0 in &[0.0, 37.5, 900.0, 20_000.0] {
            let later = field.shifted(t0);
            later.validate().expect("a shifted field is valid");
            for &(x, y) in &[
                (ORIGIN[0] + 4.0, ORIGIN[1] + 3.0),
                (ORIGIN[0] + 10.1, ORIGIN[1] + 7.7),
            ] {
                for &t in &[0.0, 13.0, 700.0, 3000.0] {
                    let a = later.velocity_and_jacobian(x, y, t);
                    let b = field.velocity_and_jacobian(x, y, t + t0);
                    assert_abs_diff_eq!(a.0, b.0, epsilon = 1e-9);
                    assert_abs_diff_eq!(a.1, b.1, epsilon = 1e-9);
                    let (ra, rb) = (
                        later.velocity_time_derivative(x, y, t),
                        field.velocity_time_derivative(x, y, t + t0),
                    );
                    assert_abs_diff_eq!(ra, rb, epsilon = 1e-9);
                }
            }
        }
    }
}
