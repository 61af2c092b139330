//! Analytic current fields give the velocities of MODEL.md's table (direction conventions, profiles, centres, scales).

use approx::assert_abs_diff_eq;
use boat_dynamics::current::CurrentField;
use nalgebra::{Matrix2, Vector2};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

fn v(c: &CurrentField, x: f64, y: f64) -> Vector2<f64> {
    c.velocity(x, y, 3.0)
}

#[test]
fn none_and_uniform() {
    let (vel, jac) = CurrentField::None {}.velocity_and_jacobian(12.0, -7.0, 1.0);
    assert_abs_diff_eq!(vel, Vector2::zeros(), epsilon = 1e-300);
    assert_abs_diff_eq!(jac, Matrix2::zeros(), epsilon = 1e-300);
    let u = CurrentField::Uniform { vx: 0.4, vy: -1.3 };
    for (x, y) in [(0.0, 0.0), (1e3, -5e2), (-3.0, 8.0)] {
        let (vel, jac) = u.velocity_and_jacobian(x, y, 0.0);
        assert_abs_diff_eq!(vel, Vector2::new(0.4, -1.3), epsilon = 1e-15);
        assert_abs_diff_eq!(jac, Matrix2::zeros(), epsilon = 1e-300);
    }
    assert_eq!(CurrentField::default(), CurrentField::None {});
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/current.txt",
        ))),
        ..ProptestConfig::default()
    })]
    #[test]
    fn whirlpool_and_vortex_match_model_md(
        scale in -3.0f64..3.0,
        x0 in -20.0f64..20.0,
        y0 in -20.0f64..20.0,
        x in -60.0f64..60.0,
        y in -60.0f64..60.0,
    ) {
        let (xx, yy) = (x - x0, y - y0);
        let r1 = (xx * xx + yy * yy).sqrt() + 1.0;
        let w = v(&CurrentField::Whirlpool { scale, center: [x0, y0] }, x, y);
        let vo = v(&CurrentField::Vortex { scale, center: [x0, y0] }, x, y);
        let tol = 1e-13 * (1.0 + scale.abs() * 60.0);
        prop_assert!((w.x - scale * -yy / r1).abs() < tol && (w.y - scale * (-xx - yy) / r1).abs() < tol, "whirlpool {w:?}");
        prop_assert!((vo.x - scale * -yy / r1).abs() < tol && (vo.y - scale * xx / r1).abs() < tol, "vortex {vo:?}");
    }

    /// River along `angle` (a heading): velocity `vmax (1 - (n/hw)^2)` times
    /// `(sin angle, cos angle)` inside the banks, zero outside.
    #[test]
    fn river_matches_model_md(
        vmax in -3.0f64..3.0,
        hw in 1.0f64..50.0,
        x0 in -20.0f64..20.0,
        y0 in -20.0f64..20.0,
        angle in -7.0f64..7.0,
        s in -100.0f64..100.0,
        q in -2.0f64..2.0,
    ) {
        let c = CurrentField::River { vmax, half_width: hw, center: [x0, y0], angle };
        let along = Vector2::new(angle.sin(), angle.cos());
        let normal = Vector2::new(along.y, -along.x);
        let p = Vector2::new(x0, y0) + along * s + normal * (q * hw);
        let got = v(&c, p.x, p.y);
        let speed = if q.abs() < 1.0 { vmax * (1.0 - q * q) } else { 0.0 };
        prop_assert!((got - along * speed).norm() < 1e-12 * (1.0 + vmax.abs()), "{got:?} vs {:?}", along * speed);
        // The profile is symmetric across the channel.
        let mirror = Vector2::new(x0, y0) + along * s - normal * (q * hw);
        prop_assert!((v(&c, mirror.x, mirror.y) - got).norm() < 1e-12 * (1.0 + vmax.abs()));
    }
}

#[test]
fn river_directions_follow_the_heading_convention() {
    let river = |angle: f64| CurrentField::River {
        vmax: 2.0,
        half_width: 10.0,
        center: [5.0, -5.0],
        angle,
    };
    // angle 0 flows north (+y), pi/2 east (+x), pi south.
    assert_abs_diff_eq!(
        v(&river(0.0), 5.0, 100.0),
        Vector2::new(0.0, 2.0),
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(
        v(&river(std::f64::consts::FRAC_PI_2), -50.0, -5.0),
        Vector2::new(2.0, 0.0),
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(
        v(&river(std::f64::consts::PI), 5.0, 0.0),
        Vector2::new(0.0, -2.0),
        epsilon = 1e-12
    );
    // Half-way to the bank: 3/4 of vmax. At and beyond the bank: still water.
    assert_abs_diff_eq!(
        v(&river(0.0), 10.0, 3.0),
        Vector2::new(0.0, 1.5),
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(
        v(&river(0.0), 0.0, 3.0),
        Vector2::new(0.0, 1.5),
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(v(&river(0.0), 15.0, 3.0), Vector2::zeros(), epsilon = 1e-12);
    assert_abs_diff_eq!(
        v(&river(0.0), -40.0, 3.0),
        Vector2::zeros(),
        epsilon = 1e-300
    );
    // Gradient: d cy / dx = -2 vmax n / hw^2 across a north-flowing channel.
    let (_, jac) = river(0.0).velocity_and_jacobian(10.0, 3.0, 0.0);
    assert_abs_diff_eq!(
        jac,
        Matrix2::new(0.0, 0.0, -2.0 * 2.0 * 5.0 / 100.0, 0.0),
        epsilon = 1e-12
    );
}

#[test]
fn whirlpool_spirals_and_vortex_rotates_counterclockwise() {
    let w = CurrentField::Whirlpool {
        scale: 1.0,
        center: [0.0, 0.0],
    };
    // East of the centre the whirlpool flows south; north of it, west and south.
    assert_abs_diff_eq!(v(&w, 3.0, 0.0), Vector2::new(0.0, -0.75), epsilon = 1e-12);
    assert_abs_diff_eq!(v(&w, 0.0, 3.0), Vector2::new(-0.75, -0.75), epsilon = 1e-12);
    let vo = CurrentField::Vortex {
        scale: 2.0,
        center: [1.0, 1.0],
    };
    assert_abs_diff_eq!(v(&vo, 4.0, 1.0), Vector2::new(0.0, 1.5), epsilon = 1e-12);
    assert_abs_diff_eq!(v(&vo, 1.0, -2.0), Vector2::new(1.5, 0.0), epsilon = 1e-12);
    // Still at the centre, with the one-sided Jacobian there finite.
    let (vel, jac) = vo.velocity_and_jacobian(1.0, 1.0, 0.0);
    assert_abs_diff_eq!(vel, Vector2::zeros(), epsilon = 1e-300);
    assert!(jac.iter().all(|e| e.is_finite()));
}

#[test]
fn fields_do_not_depend_on_time() {
    let fields = [
        CurrentField::Uniform { vx: 1.0, vy: 2.0 },
        CurrentField::Whirlpool {
            scale: 1.0,
            center: [0.0, 0.0],
        },
        CurrentField::River {
            vmax: 1.0,
            half_width: 30.0,
            center: [0.0, 0.0],
            angle: 1.0,
        },
    ];
    for f in fields {
        let (a, ja) = f.velocity_and_jacobian(3.0, -4.0, 0.0);
        let (b, jb) = f.velocity_and_jacobian(3.0, -4.0, 1e4);
        assert_abs_diff_eq!(a, b, epsilon = 1e-300);
        assert_abs_diff_eq!(ja, jb, epsilon = 1e-300);
    }
}
