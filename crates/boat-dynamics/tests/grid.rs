//! Grid current fields: samples reproduced at nodes, bicubic gradient continuity, edge values held outside, linear (and biquadratic) fields reproduced.

use approx::assert_abs_diff_eq;
use boat_dynamics::current::CurrentField;
use boat_dynamics::{GridField, Interpolation};
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

const NX: usize = 7;
const NY: usize = 6;
const ORIGIN: [f64; 2] = [-13.0, 4.0];
const SPACING: [f64; 2] = [3.0, 2.5];

fn grid_from(
    interpolation: Interpolation,
    f: impl Fn(f64, f64, usize, usize) -> (f64, f64),
) -> CurrentField {
    grid_with(interpolation, [NX, NY], SPACING, ORIGIN, f)
}

fn grid_with(
    interpolation: Interpolation,
    shape: [usize; 2],
    spacing: [f64; 2],
    origin: [f64; 2],
    f: impl Fn(f64, f64, usize, usize) -> (f64, f64),
) -> CurrentField {
    let [nx, ny] = shape;
    let mut vx = vec![vec![0.0; nx]; ny];
    let mut vy = vec![vec![0.0; nx]; ny];
    for j in 0..ny {
        for i in 0..nx {
            let (a, b) = f(
                origin[0] + i as f64 * spacing[0],
                origin[1] + j as f64 * spacing[1],
                i,
                j,
            );
            vx[j][i] = a;
            vy[j][i] = b;
        }
    }
    CurrentField::Grid(GridField::steady(origin, spacing, vx, vy, interpolation))
}

/// Irregular samples in [-1, 1] (no structure for an interpolator to exploit).
fn rough(i: usize, j: usize) -> (f64, f64) {
    let k = (i * 7919 + j * 104_729) as f64;
    ((k * 0.618_034).sin(), (k * 0.414_214 + 1.0).cos())
}

fn rough_grid(interpolation: Interpolation) -> CurrentField {
    grid_from(interpolation, |_, _, i, j| rough(i, j))
}

fn node(i: usize, j: usize) -> (f64, f64) {
    (
        ORIGIN[0] + i as f64 * SPACING[0],
        ORIGIN[1] + j as f64 * SPACING[1],
    )
}

fn eval(cur: &CurrentField, x: f64, y: f64) -> (Vector2<f64>, Matrix2<f64>) {
    cur.velocity_and_jacobian(x, y, 0.0)
}

const BOTH: [Interpolation; 2] = [Interpolation::Bicubic, Interpolation::Bilinear];

#[test]
fn nodes_reproduce_samples() {
    for interp in BOTH {
        let g = rough_grid(interp);
        for j in 0..NY {
            for i in 0..NX {
                let (x, y) = node(i, j);
                let (v, _) = eval(&g, x, y);
                let (a, b) = rough(i, j);
                assert_abs_diff_eq!(v.x, a, epsilon = 1e-12);
                assert_abs_diff_eq!(v.y, b, epsilon = 1e-12);
            }
        }
    }
}

/// Largest difference of the Jacobians (and values) just left and right of
/// every interior vertical edge, and just below and above every interior
/// horizontal edge, at several points along each edge.
fn max_jumps_across_edges(g: &CurrentField) -> (f64, f64) {
    let h = 1e-9;
    let mut jac_jump: f64 = 0.0;
    let mut val_jump: f64 = 0.0;
    for i in 1..NX - 1 {
        for s in [0.1, 0.37, 0.5, 0.81] {
            for j in 0..NY - 1 {
                let x = node(i, 0).0;
                let y = node(0, j).1 + s * SPACING[1];
                let (vl, jl) = eval(g, x - h, y);
                let (vr, jr) = eval(g, x + h, y);
                jac_jump = jac_jump.max((jl - jr).abs().max());
                val_jump = val_jump.max((vl - vr).abs().max());
            }
        }
    }
    for j in 1..NY - 1 {
        for s in [0.1, 0.37, 0.5, 0.81] {
            for i in 0..NX - 1 {
                let x = node(i, 0).0 + s * SPACING[0];
                let y = node(0, j).1;
                let (vb, jb) = eval(g, x, y - h);
                let (va, ja) = eval(g, x, y + h);
                jac_jump = jac_jump.max((jb - ja).abs().max());
                val_jump = val_jump.max((vb - va).abs().max());
            }
        }
    }
    (jac_jump, val_jump)
}

#[test]
fn bicubic_gradient_continuous_across_interior_edges() {
    let (jac_jump, val_jump) = max_jumps_across_edges(&rough_grid(Interpolation::Bicubic));
    assert!(
        jac_jump < 1e-6,
        "bicubic Jacobian jumps by {jac_jump} across a cell edge"
    );
    assert!(
        val_jump < 1e-8,
        "bicubic value jumps by {val_jump} across a cell edge"
    );
}

#[test]
fn bilinear_value_continuous_but_gradient_jumps() {
    // The same check on bilinear data must see the gradient jump: it is what
    // makes the bicubic test above meaningful.
    let (jac_jump, val_jump) = max_jumps_across_edges(&rough_grid(Interpolation::Bilinear));
    assert!(
        val_jump < 1e-8,
        "bilinear value jumps by {val_jump} across a cell edge"
    );
    assert!(
        jac_jump > 1e-2,
        "bilinear gradient should jump at cell edges, max jump {jac_jump}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/grid.txt",
        ))),
        ..ProptestConfig::default()
    })]
    /// Gradient continuity on random grids at a random point of a random interior edge.
    #[test]
    fn bicubic_gradient_continuity_random(
        shape in (3usize..9, 3usize..9),
        spacing in (0.5f64..30.0, 0.5f64..30.0),
        origin in (-100.0f64..100.0, -100.0f64..100.0),
        seed in 0usize..1000,
        edge in 0usize..64,
        along in 0usize..64,
        frac in 0.0f64..1.0,
        vertical in any::<bool>(),
    ) {
        let (nx, ny) = shape;
        let g = grid_with(
            Interpolation::Bicubic,
            [nx, ny],
            [spacing.0, spacing.1],
            [origin.0, origin.1],
            |_, _, i, j| rough(i + seed, j + 3 * seed),
        );
        // Relative step: the coordinates reach 300 m.
        let (x, y, dx, dy) = if vertical {
            let i = 1 + edge % (nx - 2);
            let j = along % (ny - 1);
            let h = 1e-12 * 300.0;
            (origin.0 + i as f64 * spacing.0, origin.1 + (j as f64 + frac) * spacing.1, h, 0.0)
        } else {
            let j = 1 + edge % (ny - 2);
            let i = along % (nx - 1);
            let h = 1e-12 * 300.0;
            (origin.0 + (i as f64 + frac) * spacing.0, origin.1 + j as f64 * spacing.1, 0.0, h)
        };
        let (_, j1) = eval(&g, x - dx, y - dy);
        let (_, j2) = eval(&g, x + dx, y + dy);
        // Gradient entries are O(1/spacing); the jump from the second derivative over 2h is ~1e-9.
        let scale = 1.0 + j1.abs().max();
        prop_assert!((j1 - j2).abs().max() < 1e-6 * scale, "jump {} at ({x}, {y})", (j1 - j2).abs().max());
    }
}

#[test]
fn bicubic_is_catmull_rom() {
    // Samples varying along x only: the midpoint of an interior cell is
    // (-p0 + 9 p1 + 9 p2 - p3) / 16, and the derivative at an interior node is
    // the central difference of its neighbours.
    let p = |i: usize| rough(i, 0).0;
    let g = grid_from(Interpolation::Bicubic, |_, _, i, _| (p(i), -2.0 * p(i)));
    let y = node(0, 2).1 + 0.3 * SPACING[1];
    for i in 1..NX - 2 {
        let x = node(i, 0).0 + 0.5 * SPACING[0];
        let expect = (-p(i - 1) + 9.0 * p(i) + 9.0 * p(i + 1) - p(i + 2)) / 16.0;
        let (v, _) = eval(&g, x, y);
        assert_abs_diff_eq!(v.x, expect, epsilon = 1e-12);
        assert_abs_diff_eq!(v.y, -2.0 * expect, epsilon = 1e-12);
    }
    for i in 1..NX - 1 {
        let (v, jac) = eval(&g, node(i, 0).0 + 1e-12, y);
        let slope = (p(i + 1) - p(i - 1)) / (2.0 * SPACING[0]);
        assert_abs_diff_eq!(v.x, p(i), epsilon = 1e-9);
        assert_abs_diff_eq!(jac[(0, 0)], slope, epsilon = 1e-9);
        assert_abs_diff_eq!(jac[(1, 0)], -2.0 * slope, epsilon = 1e-9);
        assert_abs_diff_eq!(jac[(0, 1)], 0.0, epsilon = 1e-12);
    }
}

#[test]
fn bilinear_cell_centre_is_corner_average() {
    let g = rough_grid(Interpolation::Bilinear);
    for j in 0..NY - 1 {
        for i in 0..NX - 1 {
            let (x, y) = node(i, j);
            let (v, jac) = eval(&g, x + 0.5 * SPACING[0], y + 0.5 * SPACING[1]);
            let c = [
                rough(i, j),
                rough(i + 1, j),
                rough(i, j + 1),
                rough(i + 1, j + 1),
            ];
            assert_abs_diff_eq!(
                v.x,
                c.iter().map(|s| s.0).sum::<f64>() / 4.0,
                epsilon = 1e-12
            );
            assert_abs_diff_eq!(
                v.y,
                c.iter().map(|s| s.1).sum::<f64>() / 4.0,
                epsilon = 1e-12
            );
            // d cx / dx at the centre: mean of the two horizontal differences.
            let dcx_dx = ((c[1].0 - c[0].0) + (c[3].0 - c[2].0)) / (2.0 * SPACING[0]);
            let dcy_dy = ((c[2].1 - c[0].1) + (c[3].1 - c[1].1)) / (2.0 * SPACING[1]);
            assert_abs_diff_eq!(jac[(0, 0)], dcx_dx, epsilon = 1e-12);
            assert_abs_diff_eq!(jac[(1, 1)], dcy_dy, epsilon = 1e-12);
        }
    }
}

#[test]
fn edge_values_held_outside() {
    let (x_lo, y_lo) = node(0, 0);
    let (x_hi, y_hi) = node(NX - 1, NY - 1);
    for interp in BOTH {
        let g = rough_grid(interp);
        for off in [1e-6, 0.3, 2.9, 17.0, 500.0] {
            for s in [0.0, 0.13, 0.5, 0.77, 1.0] {
                let y = y_lo + s * (y_hi - y_lo);
                let x = x_lo + s * (x_hi - x_lo);
                // Beyond the west and east edges: value of the edge, no x-gradient,
                // y-gradient of the edge.
                for (xo, xe) in [(x_lo - off, x_lo), (x_hi + off, x_hi)] {
                    let (v, jac) = eval(&g, xo, y);
                    let (ve, je) = eval(&g, xe, y);
                    assert_abs_diff_eq!(v, ve, epsilon = 1e-12);
                    assert_abs_diff_eq!(jac[(0, 0)], 0.0, epsilon = 1e-300);
                    assert_abs_diff_eq!(jac[(1, 0)], 0.0, epsilon = 1e-300);
                    assert_abs_diff_eq!(jac.column(1), je.column(1), epsilon = 1e-12);
                }
                // Beyond the south and north edges.
                for (yo, ye) in [(y_lo - off, y_lo), (y_hi + off, y_hi)] {
                    let (v, jac) = eval(&g, x, yo);
                    let (ve, je) = eval(&g, x, ye);
                    assert_abs_diff_eq!(v, ve, epsilon = 1e-12);
                    assert_abs_diff_eq!(jac[(0, 1)], 0.0, epsilon = 1e-300);
                    assert_abs_diff_eq!(jac[(1, 1)], 0.0, epsilon = 1e-300);
                    assert_abs_diff_eq!(jac.column(0), je.column(0), epsilon = 1e-12);
                }
            }
            // Beyond a corner: the corner sample, no gradient at all.
            for (xo, yo, i, j) in [
                (x_lo - off, y_lo - off, 0, 0),
                (x_hi + off, y_lo - off, NX - 1, 0),
                (x_lo - off, y_hi + off, 0, NY - 1),
                (x_hi + off, y_hi + off, NX - 1, NY - 1),
            ] {
                let (v, jac) = eval(&g, xo, yo);
                let (a, b) = rough(i, j);
                assert_abs_diff_eq!(v.x, a, epsilon = 1e-12);
                assert_abs_diff_eq!(v.y, b, epsilon = 1e-12);
                assert_abs_diff_eq!(jac, Matrix2::zeros(), epsilon = 1e-300);
            }
        }
    }
}

/// `(cx, cy) = (0.3 x + 0.7 y + 0.2, -0.2 x + 0.5 y - 1.1)`: distinct entries
/// so that a transposed or mis-scaled Jacobian shows.
fn linear(x: f64, y: f64) -> (f64, f64) {
    (0.3 * x + 0.7 * y + 0.2, -0.2 * x + 0.5 * y - 1.1)
}
const LINEAR_JAC: [[f64; 2]; 2] = [[0.3, 0.7], [-0.2, 0.5]];

/// Check `cur` against `exact` on a lattice of points covering cells
/// `i0..i1` x `j0..j1` (cell edges included).
fn check_reproduces(
    cur: &CurrentField,
    cells: ([usize; 2], [usize; 2]),
    exact: impl Fn(f64, f64) -> ((f64, f64), [[f64; 2]; 2]),
) {
    let ([i0, i1], [j0, j1]) = cells;
    let steps = 13;
    for a in 0..=steps * (i1 - i0) {
        for b in 0..=steps * (j1 - j0) {
            let x = node(i0, 0).0 + a as f64 / steps as f64 * SPACING[0];
            let y = node(0, j0).1 + b as f64 / steps as f64 * SPACING[1];
            let (v, jac) = eval(cur, x, y);
            let ((ex, ey), ej) = exact(x, y);
            assert_abs_diff_eq!(v.x, ex, epsilon = 1e-10);
            assert_abs_diff_eq!(v.y, ey, epsilon = 1e-10);
            // The Jacobian is one-sided on the grid's outer edges; check it strictly inside.
            let strictly_inside_x = x > node(0, 0).0 + 1e-9 && x < node(NX - 1, 0).0 - 1e-9;
            let strictly_inside_y = y > node(0, 0).1 + 1e-9 && y < node(0, NY - 1).1 - 1e-9;
            if strictly_inside_x && strictly_inside_y {
                for r in 0..2 {
                    for c in 0..2 {
                        assert!(
                            (jac[(r, c)] - ej[r][c]).abs() < 1e-10,
                            "J[{r}][{c}] = {} at ({x}, {y}), exact {}",
                            jac[(r, c)],
                            ej[r][c]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn bilinear_reproduces_linear_field_everywhere_inside() {
    let g = grid_from(Interpolation::Bilinear, |x, y, _, _| linear(x, y));
    check_reproduces(&g, ([0, NX - 1], [0, NY - 1]), |x, y| {
        (linear(x, y), LINEAR_JAC)
    });
}

#[test]
fn bicubic_reproduces_linear_field_in_interior_cells() {
    let g = grid_from(Interpolation::Bicubic, |x, y, _, _| linear(x, y));
    check_reproduces(&g, ([1, NX - 2], [1, NY - 2]), |x, y| {
        (linear(x, y), LINEAR_JAC)
    });
}

#[test]
fn bicubic_reproduces_linear_field_in_boundary_cells() {
    let g = grid_from(Interpolation::Bicubic, |x, y, _, _| linear(x, y));
    check_reproduces(&g, ([0, NX - 1], [0, NY - 1]), |x, y| {
        (linear(x, y), LINEAR_JAC)
    });
}

#[test]
fn bicubic_reproduces_biquadratic_field_in_interior_cells() {
    // Catmull-Rom is exact for quadratics (its node slopes are central
    // differences), and the tensor product for products of them.
    let q = |x: f64, y: f64| {
        let (px, py) = (0.01 * x * x - 0.2 * x + 0.5, 0.02 * y * y + 0.1 * y - 0.3);
        let (dpx, dpy) = (0.02 * x - 0.2, 0.04 * y + 0.1);
        ((px * py, px + py), [[dpx * py, px * dpy], [dpx, dpy]])
    };
    let g = grid_from(Interpolation::Bicubic, |x, y, _, _| q(x, y).0);
    check_reproduces(&g, ([1, NX - 2], [1, NY - 2]), q);
}

/// A grid built in code and never validated (ragged rows, one sample, no
/// shape) panicked with an index out of bounds inside `velocity`; it now
/// answers NaN, which `validate` (and every solve) refuses first.
#[test]
fn an_unvalidated_grid_answers_nan_not_a_panic() {
    let ragged = GridField::steady(
        [0.0, 0.0],
        [1.0, 1.0],
        vec![vec![0.1, 0.2, 0.3], vec![0.1]],
        vec![vec![0.0; 3], vec![0.0]],
        Interpolation::Bicubic,
    );
    let one = GridField::steady(
        [0.0, 0.0],
        [1.0, 1.0],
        vec![vec![0.1]],
        vec![vec![0.0]],
        Interpolation::Bilinear,
    );
    let mut shapeless = one.clone();
    shapeless.shape = vec![];
    for g in [ragged, one, shapeless] {
        assert!(g.validate().is_err());
        let v = CurrentField::Grid(g).velocity(1.5, 0.5, 0.0);
        assert!(v.x.is_nan() || v.y.is_nan(), "{v:?}");
    }
}
