//! Every hand-derived Jacobian (model, current fields, discretizations) against central differences, and `f` against a transcription of MODEL.md.

use boat_dynamics::current::CurrentField;
use boat_dynamics::discrete::{
    backward_euler_residual, backward_euler_residual_dt_derivative,
    backward_euler_residual_jacobians, euler_step, euler_step_dt_derivative, euler_step_jacobians,
    rk4_step, rk4_step_jacobians,
};
use boat_dynamics::model::dynamics_time_derivative;
use boat_dynamics::{
    dynamics, dynamics_and_jacobians, BoatParams, Constituent, Control, GridField, Interpolation,
    State,
};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use proptest::test_runner::TestCaseError;

/// Absolute part of the tolerance (on column-scaled entries).
const ABS_TOL: f64 = 1e-6;
/// Relative part of the tolerance, of the entry's own magnitude.
const REL_TOL: f64 = 1e-5;
/// Typical magnitudes of the state components: the step and the column scaling.
const STATE_TYP: [f64; 6] = [1.0; 6];
/// Typical magnitudes of `[F, delta]`: thrust is ~1e4 N.
const INPUT_TYP: [f64; 2] = [1e4, 1.0];
const POS_TYP: [f64; 2] = [1.0, 1.0];

/// Central differences with step `1e-6 * max(typ_c, |x_c|)` in each column.
fn central_diff<const R: usize, const C: usize>(
    f: impl Fn(&SVector<f64, C>) -> SVector<f64, R>,
    x: &SVector<f64, C>,
    typ: &[f64; C],
) -> SMatrix<f64, R, C> {
    let mut jac = SMatrix::<f64, R, C>::zeros();
    for c in 0..C {
        let h = 1e-6 * typ[c].max(x[c].abs());
        let mut xp = *x;
        let mut xm = *x;
        xp[c] += h;
        xm[c] -= h;
        let col = (f(&xp) - f(&xm)) / (xp[c] - xm[c]);
        jac.set_column(c, &col);
    }
    jac
}

/// The first entry where `analytic` and `numeric` disagree, comparing
/// column-scaled entries (`J[r][c] * typ[c]`, the change of output per typical
/// change of input `c`) with tolerance `ABS_TOL + REL_TOL * magnitude`.
fn mismatch<const R: usize, const C: usize>(
    what: &str,
    analytic: &SMatrix<f64, R, C>,
    numeric: &SMatrix<f64, R, C>,
    typ: &[f64; C],
) -> Option<String> {
    for c in 0..C {
        for r in 0..R {
            let a = analytic[(r, c)] * typ[c];
            let n = numeric[(r, c)] * typ[c];
            let tol = ABS_TOL + REL_TOL * a.abs().max(n.abs());
            if (a - n).abs() > tol || !a.is_finite() {
                return Some(format!(
                    "{what}[{r}][{c}]: analytic {} vs central difference {} (scaled diff {:e} > tol {:e})",
                    analytic[(r, c)],
                    numeric[(r, c)],
                    (a - n).abs(),
                    tol
                ));
            }
        }
    }
    None
}

fn check<const R: usize, const C: usize>(
    what: &str,
    analytic: &SMatrix<f64, R, C>,
    numeric: &SMatrix<f64, R, C>,
    typ: &[f64; C],
) -> Result<(), TestCaseError> {
    match mismatch(what, analytic, numeric, typ) {
        None => Ok(()),
        Some(msg) => Err(TestCaseError::fail(msg)),
    }
}

// ---------------------------------------------------------------------------
// Strategies: a current field with a point where it is smooth.

type Case = (CurrentField, [f64; 2]);

fn none_case() -> impl Strategy<Value = Case> {
    (-60.0f64..60.0, -60.0f64..60.0).prop_map(|(x, y)| (CurrentField::None {}, [x, y]))
}

fn uniform_case() -> impl Strategy<Value = Case> {
    (-3.0f64..3.0, -3.0f64..3.0, -60.0f64..60.0, -60.0f64..60.0)
        .prop_map(|(vx, vy, x, y)| (CurrentField::Uniform { vx, vy }, [x, y]))
}

/// A point at distance in [0.5, 60] from `center` (away from the non-smooth centre).
fn off_center() -> impl Strategy<Value = (f64, [f64; 2], [f64; 2])> {
    (
        -3.0f64..3.0,
        -10.0f64..10.0,
        -10.0f64..10.0,
        0.5f64..60.0,
        -4.0f64..4.0,
    )
        .prop_map(|(scale, x0, y0, r, phi)| {
            (scale, [x0, y0], [x0 + r * phi.cos(), y0 + r * phi.sin()])
        })
}

fn whirlpool_case() -> impl Strategy<Value = Case> {
    off_center().prop_map(|(scale, center, p)| (CurrentField::Whirlpool { scale, center }, p))
}

fn vortex_case() -> impl Strategy<Value = Case> {
    off_center().prop_map(|(scale, center, p)| (CurrentField::Vortex { scale, center }, p))
}

/// A river and a point at `q * half_width` across the channel, `s` along it.
fn river_at(
    q: impl Strategy<Value = f64>,
    half_width: impl Strategy<Value = f64>,
) -> impl Strategy<Value = Case> {
    (
        -3.0f64..3.0,
        half_width,
        -20.0f64..20.0,
        -20.0f64..20.0,
        -4.0f64..4.0,
        -60.0f64..60.0,
        q,
    )
        .prop_map(|(vmax, half_width, x0, y0, angle, s, q)| {
            let along = [angle.sin(), angle.cos()];
            let across = [along[1], -along[0]];
            let n = q * half_width;
            (
                CurrentField::River {
                    vmax,
                    half_width,
                    center: [x0, y0],
                    angle,
                },
                [
                    x0 + s * along[0] + n * across[0],
                    y0 + s * along[1] + n * across[1],
                ],
            )
        })
}

fn river_inside_case() -> impl Strategy<Value = Case> {
    river_at(-0.97f64..0.97, 5.0f64..50.0)
}

fn river_outside_case() -> impl Strategy<Value = Case> {
    river_at(prop_oneof![-3.0f64..-1.03, 1.03f64..3.0], 5.0f64..50.0)
}

/// Smooth "random-ish" samples: sums of sines with random amplitudes and phases.
fn smooth_sample(c: &[f64; 6], x: f64, y: f64) -> (f64, f64) {
    (
        c[0] * (0.13 * x + c[1]).sin() + c[2] * (0.07 * y - 0.05 * x).cos(),
        c[3] * (0.11 * x - 0.09 * y + c[4]).cos() + c[5] * (0.06 * y).sin(),
    )
}

fn build_grid(
    interpolation: Interpolation,
    shape: [usize; 2],
    spacing: [f64; 2],
    origin: [f64; 2],
    c: &[f64; 6],
) -> GridField {
    let [nx, ny] = shape;
    let mut vx = vec![vec![0.0; nx]; ny];
    let mut vy = vec![vec![0.0; nx]; ny];
    for j in 0..ny {
        for i in 0..nx {
            let (a, b) = smooth_sample(
                c,
                origin[0] + i as f64 * spacing[0],
                origin[1] + j as f64 * spacing[1],
            );
            vx[j][i] = a;
            vy[j][i] = b;
        }
    }
    GridField::steady(origin, spacing, vx, vy, interpolation)
}

/// Where a point lies along one grid axis.
struct AxisPlace {
    /// Beyond the grid (else inside a cell).
    outside: bool,
    /// Beyond the last sample (else before the first).
    beyond_max: bool,
    /// Distance beyond the grid.
    off: f64,
    /// Cell index (taken modulo the cell count) and fraction within it.
    cell: usize,
    frac: f64,
}

/// A coordinate along one grid axis: inside a cell at a fraction kept away
/// from the cell edges, or beyond either end of the grid.
fn axis_coord(origin: f64, d: f64, n: usize, at: AxisPlace) -> f64 {
    let AxisPlace {
        outside,
        beyond_max,
        off,
        cell,
        frac,
    } = at;
    if !outside {
        origin + ((cell % (n - 1)) as f64 + frac) * d
    } else if beyond_max {
        origin + (n - 1) as f64 * d + off
    } else {
        origin - off
    }
}

fn grid_case(interpolation: Interpolation) -> impl Strategy<Value = Case> {
    (
        (4usize..8, 4usize..8),
        (2.0f64..20.0, 2.0f64..20.0),
        (-50.0f64..50.0, -50.0f64..50.0),
        prop::array::uniform6(-2.0f64..2.0),
        // 0: inside, 1: beyond in x, 2: beyond in y, 3: beyond in both
        (
            0u8..4,
            any::<bool>(),
            any::<bool>(),
            0.5f64..20.0,
            0.5f64..20.0,
        ),
        (0usize..64, 0.02f64..0.98, 0usize..64, 0.02f64..0.98),
    )
        .prop_map(
            move |(
                (nx, ny),
                (dx, dy),
                (ox, oy),
                c,
                (mode, bx, by, offx, offy),
                (ci, fx, cj, fy),
            )| {
                let g = build_grid(interpolation, [nx, ny], [dx, dy], [ox, oy], &c);
                let x = axis_coord(
                    ox,
                    dx,
                    nx,
                    AxisPlace {
                        outside: mode & 1 == 1,
                        beyond_max: bx,
                        off: offx,
                        cell: ci,
                        frac: fx,
                    },
                );
                let y = axis_coord(
                    oy,
                    dy,
                    ny,
                    AxisPlace {
                        outside: mode & 2 == 2,
                        beyond_max: by,
                        off: offy,
                        cell: cj,
                        frac: fy,
                    },
                );
                (CurrentField::Grid(g), [x, y])
            },
        )
}

/// A tidal factor: a mean and one to three constituents, with periods from
/// 100 s (the tide turns within a horizon) to beyond the M2 tide's 44714 s.
fn tide() -> impl Strategy<Value = (f64, Vec<Constituent>)> {
    (
        -1.0f64..1.0,
        prop::collection::vec((-1.5f64..1.5, 100.0f64..50_000.0, -3.2f64..3.2), 1..4),
    )
        .prop_map(|(mean, cs)| {
            let constituents = cs
                .into_iter()
                .map(|(amplitude, period, phase)| Constituent {
                    amplitude,
                    period,
                    phase,
                })
                .collect();
            (mean, constituents)
        })
}

fn tidal_over(base: impl Strategy<Value = Case>) -> impl Strategy<Value = Case> {
    (base, tide()).prop_map(|((b, pos), (mean, constituents))| {
        (
            CurrentField::Tidal {
                base: Box::new(b),
                mean,
                constituents,
            },
            pos,
        )
    })
}

/// A tidal field over any steady field, at a point where the base is smooth
/// (the tidal factor is smooth at every time).
fn tidal_case() -> impl Strategy<Value = Case> {
    tidal_over(prop_oneof![
        uniform_case(),
        whirlpool_case(),
        vortex_case(),
        river_inside_case(),
        river_outside_case(),
        grid_case(Interpolation::Bicubic),
        grid_case(Interpolation::Bilinear),
    ])
}

fn any_case() -> impl Strategy<Value = Case> {
    prop_oneof![
        none_case(),
        uniform_case(),
        whirlpool_case(),
        vortex_case(),
        river_inside_case(),
        river_outside_case(),
        grid_case(Interpolation::Bicubic),
        grid_case(Interpolation::Bilinear),
        tidal_case(),
    ]
}

/// A field that varies in time, a point and a time where it is smooth.
type TimeCase = (CurrentField, [f64; 2], f64);

/// `grid_case`'s grid and point, with `nt` frames in time that differ
/// smoothly and nonlinearly (the pattern drifts and swells), and a time
/// inside a frame interval (kept off its ends) or before the first frame or
/// after the last (held there), always after `t = 0`.
fn grid_time_case(interpolation: Interpolation) -> impl Strategy<Value = TimeCase> {
    (
        grid_case(interpolation),
        prop::array::uniform6(-2.0f64..2.0),
        (3usize..8, 5.0f64..60.0, 20.0f64..80.0),
        // 0: before the first frame, 1: after the last, else inside
        (0u8..6, 0.5f64..20.0, 0usize..64, 0.02f64..0.98),
    )
        .prop_map(
            move |((g, pos), c, (nt, step, t0), (mode, off, cell, frac))| {
                let CurrentField::Grid(g) = g else {
                    unreachable!("grid_case gives grids")
                };
                let (nx, ny) = (g.shape[0], g.shape[1]);
                let frame = |n: usize, comp: usize| -> Vec<Vec<f64>> {
                    (0..ny)
                        .map(|j| {
                            (0..nx)
                                .map(|i| {
                                    let x = g.origin[0] + i as f64 * g.spacing[0] + 9.0 * n as f64;
                                    let y = g.origin[1] + j as f64 * g.spacing[1] - 4.0 * n as f64;
                                    let (a, b) = smooth_sample(&c, x, y);
                                    let swell = 1.0 + 0.3 * (n as f64 * 1.3).sin();
                                    swell * if comp == 0 { a } else { b }
                                })
                                .collect()
                        })
                        .collect()
                };
                let grid = GridField::in_time(
                    g.origin,
                    g.spacing,
                    t0,
                    step,
                    (0..nt).map(|n| frame(n, 0)).collect(),
                    (0..nt).map(|n| frame(n, 1)).collect(),
                    interpolation,
                );
                let t = match mode {
                    0 => t0 - off,
                    1 => t0 + (nt - 1) as f64 * step + off,
                    _ => t0 + ((cell % (nt - 1)) as f64 + frac) * step,
                };
                (CurrentField::Grid(grid), pos, t)
            },
        )
}

fn time_case() -> impl Strategy<Value = TimeCase> {
    let tidal_grid = (grid_time_case(Interpolation::Bicubic), tide()).prop_map(
        |((b, pos, t), (mean, constituents))| {
            (
                CurrentField::Tidal {
                    base: Box::new(b),
                    mean,
                    constituents,
                },
                pos,
                t,
            )
        },
    );
    let tidal = (tidal_case(), 0.0f64..100_000.0).prop_map(|((c, pos), t)| (c, pos, t));
    prop_oneof![
        grid_time_case(Interpolation::Bicubic),
        grid_time_case(Interpolation::Bilinear),
        tidal_grid,
        tidal,
    ]
}

/// For RK4, whose stages move up to ~8 m from the point: only currents that
/// are smooth along the whole step (central differences straddling a river
/// bank or a bilinear cell edge would be wrong, not the Jacobian).
fn rk4_case() -> impl Strategy<Value = Case> {
    prop_oneof![
        none_case(),
        uniform_case(),
        whirlpool_case(),
        vortex_case(),
        river_at(-0.5f64..0.5, 20.0f64..50.0),
        grid_interior_case(),
        tidal_over(prop_oneof![
            uniform_case(),
            whirlpool_case(),
            vortex_case(),
            grid_interior_case(),
        ]),
    ]
}

/// A bicubic grid and a point at least two cells (>= 10 m) inside it.
fn grid_interior_case() -> impl Strategy<Value = Case> {
    (
        (10usize..14, 10usize..14),
        (5.0f64..20.0, 5.0f64..20.0),
        (-50.0f64..50.0, -50.0f64..50.0),
        prop::array::uniform6(-2.0f64..2.0),
        (0usize..64, 0.0f64..1.0, 0usize..64, 0.0f64..1.0),
    )
        .prop_map(|((nx, ny), (dx, dy), (ox, oy), c, (ci, fx, cj, fy))| {
            let g = build_grid(Interpolation::Bicubic, [nx, ny], [dx, dy], [ox, oy], &c);
            let x = ox + ((2 + ci % (nx - 5)) as f64 + fx) * dx;
            let y = oy + ((2 + cj % (ny - 5)) as f64 + fy) * dy;
            (CurrentField::Grid(g), [x, y])
        })
}

/// `(theta, vx, vy, omega, F, delta, t)` with nonzero velocities and turn rates.
type Motion = (f64, f64, f64, f64, f64, f64, f64);

fn motion() -> impl Strategy<Value = Motion> {
    (
        -7.0f64..7.0,
        -4.0f64..4.0,
        -4.0f64..4.0,
        -0.6f64..0.6,
        -1e4f64..1e4,
        -1.3f64..1.3,
        0.0f64..100.0,
    )
}

fn state_input(pos: [f64; 2], m: Motion) -> (State, Control, f64) {
    let (theta, vx, vy, omega, force, delta, t) = m;
    (
        State::from([pos[0], pos[1], theta, vx, vy, omega]),
        Control::from([force, delta]),
        t,
    )
}

// ---------------------------------------------------------------------------
// The checks.

fn check_current(cur: &CurrentField, pos: [f64; 2], t: f64) -> Result<(), TestCaseError> {
    let (v, jac) = cur.velocity_and_jacobian(pos[0], pos[1], t);
    let p = Vector2::new(pos[0], pos[1]);
    let fd = central_diff(|q: &Vector2<f64>| cur.velocity(q[0], q[1], t), &p, &POS_TYP);
    prop_assert!(
        v.iter().all(|c| c.is_finite()),
        "velocity not finite: {v:?}"
    );
    prop_assert!(
        (cur.velocity(pos[0], pos[1], t) - v).norm() <= 1e-15 * (1.0 + v.norm()),
        "velocity() disagrees with velocity_and_jacobian()"
    );
    check("current jacobian", &jac, &fd, &POS_TYP)
}

fn check_model(cur: &CurrentField, pos: [f64; 2], m: Motion) -> Result<(), TestCaseError> {
    let p = BoatParams::default();
    let (x, u, t) = state_input(pos, m);
    let (f, a, b) = dynamics_and_jacobians(&p, cur, &x, &u, t);
    let f_plain = dynamics(&p, cur, &x, &u, t);
    prop_assert!((f - f_plain).norm() <= 1e-14 * (1.0 + f.norm()));
    let fd_a = central_diff(|xx: &State| dynamics(&p, cur, xx, &u, t), &x, &STATE_TYP);
    let fd_b = central_diff(|uu: &Control| dynamics(&p, cur, &x, uu, t), &u, &INPUT_TYP);
    check("A", &a, &fd_a, &STATE_TYP)?;
    check("B", &b, &fd_b, &INPUT_TYP)?;
    check_current(cur, pos, t)
}

/// `df/dt` and `dc/dt` at `(pos, t)` against central differences in `t`.
fn check_time_derivatives(
    cur: &CurrentField,
    pos: [f64; 2],
    m: Motion,
) -> Result<(), TestCaseError> {
    let p = BoatParams::default();
    let (x, u, t) = state_input(pos, m);
    let h = 1e-4;
    let fd = (dynamics(&p, cur, &x, &u, t + h) - dynamics(&p, cur, &x, &u, t - h)) / (2.0 * h);
    let d = dynamics_time_derivative(&p, cur, &x, &u, t);
    prop_assert!(
        (d - fd).amax() <= ABS_TOL + REL_TOL * fd.amax(),
        "df/dt {d:?} vs {fd:?}"
    );
    let fdc =
        (cur.velocity(pos[0], pos[1], t + h) - cur.velocity(pos[0], pos[1], t - h)) / (2.0 * h);
    let dc = cur.velocity_time_derivative(pos[0], pos[1], t);
    prop_assert!(
        (dc - fdc).amax() <= ABS_TOL + REL_TOL * fdc.amax(),
        "dc/dt {dc:?} vs {fdc:?}"
    );
    Ok(())
}

/// Straight transcription of the equations of MODEL.md, given the current velocity.
fn reference_f(p: &BoatParams, cv: Vector2<f64>, x: &State, u: &Control) -> [f64; 6] {
    let (theta, vx, vy, omega) = (x[2], x[3], x[4], x[5]);
    let (force, delta) = (u[0], u[1]);
    let (c, s) = (theta.cos(), theta.sin());
    let (l, w, h, rho, eps) = (
        p.half_length,
        p.width,
        p.draft,
        p.water_density,
        p.abs_smoothing,
    );
    let a_y = w * h * c * c + 2.0 * l * h * s * s;
    let a_x = w * h * s * s + 2.0 * l * h * c * c;
    let c_y = p.c_front * c * c + p.c_side * s * s;
    let c_x = p.c_front * s * s + p.c_side * c * c;
    let rx = vx - cv.x;
    let ry = vy - cv.y;
    let f_dx = -0.5 * rho * c_x * a_x * rx * (rx * rx + eps).sqrt();
    let f_dy = -0.5 * rho * c_y * a_y * ry * (ry * ry + eps).sqrt();
    let tau_w = -0.25 * rho * p.c_side * h * l.powi(4) * omega * (omega * omega + eps).sqrt();
    let inertia = p.mass * ((2.0 * l).powi(2) + w * w) / 12.0;
    [
        vx,
        vy,
        omega,
        (force * (theta + delta).sin() + f_dx) / p.mass,
        (force * (theta + delta).cos() + f_dy) / p.mass,
        (-force * l * delta.sin() + p.drag_arm * (f_dx * c - f_dy * s) + tau_w) / inertia,
    ]
}

// 256 cases per property (proptest's default; raise with PROPTEST_CASES).
proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/jacobians.txt",
        ))),
        ..ProptestConfig::default()
    })]
    #[test]
    fn model_jacobians_no_current((cur, pos) in none_case(), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_uniform((cur, pos) in uniform_case(), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_whirlpool((cur, pos) in whirlpool_case(), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_vortex((cur, pos) in vortex_case(), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_river_inside((cur, pos) in river_inside_case(), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_river_outside((cur, pos) in river_outside_case(), m in motion()) {
        check_model(&cur, pos, m)?;
        let (v, j) = cur.velocity_and_jacobian(pos[0], pos[1], m.6);
        prop_assert!(v.norm() < 1e-300 && j.norm() < 1e-300, "still water beyond the banks");
    }

    #[test]
    fn model_jacobians_grid_bicubic((cur, pos) in grid_case(Interpolation::Bicubic), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    #[test]
    fn model_jacobians_grid_bilinear((cur, pos) in grid_case(Interpolation::Bilinear), m in motion()) {
        check_model(&cur, pos, m)?;
    }

    /// `f` itself: the Jacobian checks only prove consistency with `f`.
    #[test]
    fn dynamics_matches_model_md((cur, pos) in any_case(), m in motion()) {
        let p = BoatParams::default();
        let (x, u, t) = state_input(pos, m);
        let f = dynamics(&p, &cur, &x, &u, t);
        let r = reference_f(&p, cur.velocity(pos[0], pos[1], t), &x, &u);
        for i in 0..6 {
            prop_assert!(
                (f[i] - r[i]).abs() <= 1e-12 * (1.0 + r[i].abs()),
                "f[{}] = {} but MODEL.md gives {}", i, f[i], r[i]
            );
        }
    }

    /// Non-default parameters: no term may hide a hard-coded Table I value.
    #[test]
    fn model_jacobians_random_params(
        (cur, pos) in any_case(),
        m in motion(),
        pv in prop::array::uniform9(0.3f64..3.0),
    ) {
        let d = BoatParams::default();
        let p = BoatParams {
            mass: d.mass * pv[0],
            half_length: d.half_length * pv[1],
            width: d.width * pv[2],
            draft: d.draft * pv[3],
            drag_arm: d.drag_arm * pv[4],
            c_front: d.c_front * pv[5],
            c_side: d.c_side * pv[6],
            water_density: d.water_density * pv[7],
            abs_smoothing: d.abs_smoothing * pv[8],
        };
        let (x, u, t) = state_input(pos, m);
        let (f, a, b) = dynamics_and_jacobians(&p, &cur, &x, &u, t);
        let r = reference_f(&p, cur.velocity(pos[0], pos[1], t), &x, &u);
        for i in 0..6 {
            prop_assert!((f[i] - r[i]).abs() <= 1e-12 * (1.0 + r[i].abs()), "f[{}]: {} vs {}", i, f[i], r[i]);
        }
        let fd_a = central_diff(|xx: &State| dynamics(&p, &cur, xx, &u, t), &x, &STATE_TYP);
        let fd_b = central_diff(|uu: &Control| dynamics(&p, &cur, &x, uu, t), &u, &INPUT_TYP);
        check("A", &a, &fd_a, &STATE_TYP)?;
        check("B", &b, &fd_b, &INPUT_TYP)?;
    }

    /// `df/dt` and `dc/dt` against central differences in `t` (zero for
    /// the steady fields, and so must the differences be).
    #[test]
    fn time_derivatives_match((cur, pos) in any_case(), m in motion()) {
        check_time_derivatives(&cur, pos, m)?;
    }

    /// Fields that vary in time (grids with frames, tidal fields over any
    /// field): the Jacobians of the model and the current in `(x, y)`, and
    /// `dc/dt`, `df/dt`, against central differences at their time.
    #[test]
    fn time_varying_fields_match((cur, pos, t) in time_case(), m in motion()) {
        let m = (m.0, m.1, m.2, m.3, m.4, m.5, t);
        check_model(&cur, pos, m)?;
        check_time_derivatives(&cur, pos, m)?;
        prop_assert!(!cur.is_steady(), "{cur:?} claims to be steady");
    }

    /// The free-time step derivatives in a field that varies in time: knot
    /// `k` at `t = k dt` moves with `dt`.
    #[test]
    fn euler_dt_derivatives_match_in_time(
        (cur, pos, t) in time_case(),
        m in motion(),
        k in 1usize..200,
    ) {
        let p = BoatParams::default();
        let (x, u, _) = state_input(pos, m);
        let dt = t / k as f64;
        let h = 1e-6 * dt;
        let fe = |d: f64| euler_step(&p, &cur, &x, &u, k as f64 * d, d);
        let fd = (fe(dt + h) - fe(dt - h)) / (2.0 * h);
        let an = euler_step_dt_derivative(&p, &cur, &x, &u, k, dt);
        prop_assert!((an - fd).amax() <= ABS_TOL + REL_TOL * fd.amax(), "euler d/ddt {an:?} vs {fd:?}");
        // the backward residual evaluates at knot k + 1: (k + 1) dt must stay in t's interval
        let x1 = x + dynamics(&p, &cur, &x, &u, t) * 0.3;
        let kb = k - 1;
        let be = |d: f64| backward_euler_residual(&p, &cur, &x, &x1, &u, kb as f64 * d, d);
        let fd = (be(dt + h) - be(dt - h)) / (2.0 * h);
        let an = backward_euler_residual_dt_derivative(&p, &cur, &x1, &u, kb, dt);
        prop_assert!((an - fd).amax() <= ABS_TOL + REL_TOL * fd.amax(), "backward d/ddt {an:?} vs {fd:?}");
    }

    /// The step-length derivatives of the Euler transcriptions on the grid
    /// `t = k dt` (free final time) against central differences in `dt`.
    #[test]
    fn euler_dt_derivatives_match(
        (cur, pos) in any_case(),
        m in motion(),
        dt in 0.05f64..1.0,
        k in 0usize..200,
    ) {
        let p = BoatParams::default();
        let (x, u, _) = state_input(pos, m);
        let x1 = x + dynamics(&p, &cur, &x, &u, 0.0) * 0.3;
        let h = 1e-6 * dt;
        let fe = |d: f64| euler_step(&p, &cur, &x, &u, k as f64 * d, d);
        let fd = (fe(dt + h) - fe(dt - h)) / (2.0 * h);
        let an = euler_step_dt_derivative(&p, &cur, &x, &u, k, dt);
        prop_assert!((an - fd).amax() <= ABS_TOL + REL_TOL * fd.amax(), "euler d/ddt {an:?} vs {fd:?}");
        let be = |d: f64| backward_euler_residual(&p, &cur, &x, &x1, &u, k as f64 * d, d);
        let fd = (be(dt + h) - be(dt - h)) / (2.0 * h);
        let an = backward_euler_residual_dt_derivative(&p, &cur, &x1, &u, k, dt);
        prop_assert!((an - fd).amax() <= ABS_TOL + REL_TOL * fd.amax(), "backward d/ddt {an:?} vs {fd:?}");
    }

    #[test]
    fn current_jacobians((cur, pos) in any_case(), t in 0.0f64..100.0) {
        check_current(&cur, pos, t)?;
    }

    #[test]
    fn euler_step_jacobians_match((cur, pos) in any_case(), m in motion(), dt in 0.01f64..1.0) {
        let p = BoatParams::default();
        let (x, u, t) = state_input(pos, m);
        let (xn, jx, ju) = euler_step_jacobians(&p, &cur, &x, &u, t, dt);
        prop_assert!((xn - euler_step(&p, &cur, &x, &u, t, dt)).norm() <= 1e-13 * (1.0 + xn.norm()));
        let fd_x = central_diff(|xx: &State| euler_step(&p, &cur, xx, &u, t, dt), &x, &STATE_TYP);
        let fd_u = central_diff(|uu: &Control| euler_step(&p, &cur, &x, uu, t, dt), &u, &INPUT_TYP);
        check("euler dx+/dx", &jx, &fd_x, &STATE_TYP)?;
        check("euler dx+/du", &ju, &fd_u, &INPUT_TYP)?;
    }

    #[test]
    fn backward_euler_jacobians_match(
        (cur, pos) in any_case(),
        m in motion(),
        x0v in prop::array::uniform6(-5.0f64..5.0),
        dt in 0.01f64..1.0,
    ) {
        let p = BoatParams::default();
        let (x1, u, t) = state_input(pos, m);
        let x0 = State::from(x0v);
        let (r, j0, j1, ju) = backward_euler_residual_jacobians(&p, &cur, &x0, &x1, &u, t, dt);
        let r_plain = backward_euler_residual(&p, &cur, &x0, &x1, &u, t, dt);
        prop_assert!((r - r_plain).norm() <= 1e-13 * (1.0 + r.norm()));
        let fd0 = central_diff(|xx: &State| backward_euler_residual(&p, &cur, xx, &x1, &u, t, dt), &x0, &STATE_TYP);
        let fd1 = central_diff(|xx: &State| backward_euler_residual(&p, &cur, &x0, xx, &u, t, dt), &x1, &STATE_TYP);
        let fdu = central_diff(|uu: &Control| backward_euler_residual(&p, &cur, &x0, &x1, uu, t, dt), &u, &INPUT_TYP);
        check("backward euler dr/dx0", &j0, &fd0, &STATE_TYP)?;
        check("backward euler dr/dx1", &j1, &fd1, &STATE_TYP)?;
        check("backward euler dr/du", &ju, &fdu, &INPUT_TYP)?;
    }

    #[test]
    fn rk4_step_jacobians_match((cur, pos) in rk4_case(), m in motion(), dt in 0.01f64..1.0) {
        let p = BoatParams::default();
        let (x, u, t) = state_input(pos, m);
        let (xn, jx, ju) = rk4_step_jacobians(&p, &cur, &x, &u, t, dt);
        prop_assert!((xn - rk4_step(&p, &cur, &x, &u, t, dt)).norm() <= 1e-13 * (1.0 + xn.norm()));
        let fd_x = central_diff(|xx: &State| rk4_step(&p, &cur, xx, &u, t, dt), &x, &STATE_TYP);
        let fd_u = central_diff(|uu: &Control| rk4_step(&p, &cur, &x, uu, t, dt), &u, &INPUT_TYP);
        check("rk4 dx+/dx", &jx, &fd_x, &STATE_TYP)?;
        check("rk4 dx+/du", &ju, &fd_u, &INPUT_TYP)?;
    }
}

// ---------------------------------------------------------------------------
// The tolerance is tight enough to catch wrong Jacobians.

fn sample_point() -> (BoatParams, CurrentField, State, Control) {
    (
        BoatParams::default(),
        CurrentField::Whirlpool {
            scale: 1.5,
            center: [2.0, -3.0],
        },
        State::from([-12.0, 7.0, 0.7, 1.3, -2.1, 0.25]),
        Control::from([6000.0, 0.4]),
    )
}

#[test]
fn comparison_rejects_any_single_perturbed_entry() {
    let (p, cur, x, u) = sample_point();
    let (_, a, b) = dynamics_and_jacobians(&p, &cur, &x, &u, 0.0);
    let fd_a = central_diff(|xx: &State| dynamics(&p, &cur, xx, &u, 0.0), &x, &STATE_TYP);
    let fd_b = central_diff(
        |uu: &Control| dynamics(&p, &cur, &x, uu, 0.0),
        &u,
        &INPUT_TYP,
    );
    assert_eq!(mismatch("A", &a, &fd_a, &STATE_TYP), None);
    assert_eq!(mismatch("B", &b, &fd_b, &INPUT_TYP), None);
    // An error of 1e-4 relative (or 1e-5 absolute, per typical input change) in any one entry is caught.
    for r in 0..6 {
        for c in 0..6 {
            let mut bad = a;
            bad[(r, c)] += 1e-4 * a[(r, c)].abs() + 1e-5 / STATE_TYP[c];
            assert!(
                mismatch("A", &bad, &fd_a, &STATE_TYP).is_some(),
                "A[{r}][{c}] perturbation missed"
            );
        }
        for c in 0..2 {
            let mut bad = b;
            bad[(r, c)] += 1e-4 * b[(r, c)].abs() + 1e-5 / INPUT_TYP[c];
            assert!(
                mismatch("B", &bad, &fd_b, &INPUT_TYP).is_some(),
                "B[{r}][{c}] perturbation missed"
            );
        }
    }
}

#[test]
fn comparison_rejects_slightly_wrong_parameters() {
    // A Jacobian derived with a parameter 1% off (a typical slip: wrong
    // smoothing, mass or arm in one formula) must be told apart.
    let (p, cur, x, u) = sample_point();
    let fd_a = central_diff(|xx: &State| dynamics(&p, &cur, xx, &u, 0.0), &x, &STATE_TYP);
    let fd_b = central_diff(
        |uu: &Control| dynamics(&p, &cur, &x, uu, 0.0),
        &u,
        &INPUT_TYP,
    );
    for wrong in [
        BoatParams {
            abs_smoothing: p.abs_smoothing * 1.01,
            ..p
        },
        BoatParams {
            drag_arm: p.drag_arm * 1.01,
            ..p
        },
        BoatParams {
            mass: p.mass * 1.01,
            ..p
        },
    ] {
        let (_, a, b) = dynamics_and_jacobians(&wrong, &cur, &x, &u, 0.0);
        assert!(
            mismatch("A", &a, &fd_a, &STATE_TYP).is_some()
                || mismatch("B", &b, &fd_b, &INPUT_TYP).is_some(),
            "1% parameter error not detected: {wrong:?}"
        );
    }
}

#[test]
fn comparison_rejects_transposed_current_jacobian() {
    let (_, cur, x, _) = sample_point();
    let (_, jac) = cur.velocity_and_jacobian(x[0], x[1], 0.0);
    let p = Vector2::new(x[0], x[1]);
    let fd = central_diff(
        |q: &Vector2<f64>| cur.velocity(q[0], q[1], 0.0),
        &p,
        &POS_TYP,
    );
    assert_eq!(mismatch("J", &jac, &fd, &POS_TYP), None);
    let transposed: Matrix2<f64> = jac.transpose();
    assert!(mismatch("J", &transposed, &fd, &POS_TYP).is_some());
}

#[test]
fn rk4_jacobian_differs_from_euler_jacobian() {
    // The comparison distinguishes an RK4 Jacobian from the cruder I + dt A.
    let (p, cur, x, u) = sample_point();
    let dt = 0.5;
    let (_, jx_e, _) = euler_step_jacobians(&p, &cur, &x, &u, 0.0, dt);
    let fd_x = central_diff(
        |xx: &State| rk4_step(&p, &cur, xx, &u, 0.0, dt),
        &x,
        &STATE_TYP,
    );
    assert!(mismatch("rk4 vs euler", &jx_e, &fd_x, &STATE_TYP).is_some());
}
