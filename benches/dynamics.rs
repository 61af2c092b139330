//! Time per call of `dynamics` and `dynamics_and_jacobians` for each current kind.

use std::hint::black_box;
use std::time::Duration;

use boatsqp::dynamics::{
    dynamics, dynamics_and_jacobians, BoatParams, Control, CurrentField, GridField, Interpolation,
    State,
};
use criterion::{criterion_group, criterion_main, Criterion};

fn grid() -> CurrentField {
    let (nx, ny) = (21, 16);
    let (origin, spacing) = ([-100.0, -80.0], [10.0, 10.0]);
    let sample = |i: usize, j: usize| {
        let (x, y) = (
            origin[0] + i as f64 * spacing[0],
            origin[1] + j as f64 * spacing[1],
        );
        (
            (0.02 * x).sin() + 0.3 * (0.05 * y).cos(),
            -(0.03 * y).cos() * 0.8,
        )
    };
    CurrentField::Grid(GridField::steady(
        origin,
        spacing,
        (0..ny)
            .map(|j| (0..nx).map(|i| sample(i, j).0).collect())
            .collect(),
        (0..ny)
            .map(|j| (0..nx).map(|i| sample(i, j).1).collect())
            .collect(),
        Interpolation::Bicubic,
    ))
}

fn currents() -> Vec<(&'static str, CurrentField)> {
    vec![
        ("none", CurrentField::None {}),
        ("uniform", CurrentField::Uniform { vx: 0.3, vy: -1.0 }),
        (
            "whirlpool",
            CurrentField::Whirlpool {
                scale: 1.0,
                center: [0.0, 0.0],
            },
        ),
        (
            "vortex",
            CurrentField::Vortex {
                scale: 1.0,
                center: [0.0, 0.0],
            },
        ),
        (
            "river",
            CurrentField::River {
                vmax: 1.5,
                half_width: 40.0,
                center: [0.0, 0.0],
                angle: 0.3,
            },
        ),
        ("grid_bicubic", grid()),
    ]
}

fn bench(c: &mut Criterion) {
    let p = BoatParams::default();
    // Inside the river channel and the grid, away from the whirlpool centre.
    let x = State::from([-12.5, 7.3, 0.7, 1.2, -0.8, 0.05]);
    let u = Control::from([6000.0, 0.3]);
    let mut group = c.benchmark_group("dynamics");
    group
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for (name, cur) in currents() {
        group.bench_function(format!("f/{name}"), |b| {
            b.iter(|| {
                dynamics(
                    black_box(&p),
                    black_box(&cur),
                    black_box(&x),
                    black_box(&u),
                    black_box(1.0),
                )
            })
        });
        group.bench_function(format!("f_and_jacobians/{name}"), |b| {
            b.iter(|| {
                dynamics_and_jacobians(
                    black_box(&p),
                    black_box(&cur),
                    black_box(&x),
                    black_box(&u),
                    black_box(1.0),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
