//! Clearance geometry: signed distance with gradient per hull-obstacle pair
//! (disc / rectangle / polygon hull x circle / rectangle / polygon obstacle)
//! and swept clearance over one segment.

use boatsqp::sqp::geometry::{signed_distance, swept_clearance, Collider, Pose, Shape};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::Duration;

fn hulls() -> Vec<(&'static str, Collider)> {
    vec![
        ("disc", Collider::new(&Shape::Disc { radius: 2.5 }).unwrap()),
        (
            "rectangle",
            Collider::new(&Shape::Rectangle {
                half_extents: [2.5, 8.0],
            })
            .unwrap(),
        ),
        (
            "polygon",
            Collider::new(&Shape::Polygon {
                points: vec![
                    [0.0, 8.0],
                    [2.0, 5.0],
                    [2.5, -6.0],
                    [1.5, -8.0],
                    [-1.5, -8.0],
                    [-2.5, -6.0],
                    [-2.0, 5.0],
                ],
            })
            .unwrap(),
        ),
    ]
}

fn obstacles() -> Vec<(&'static str, Collider)> {
    vec![
        (
            "circle",
            Collider::new(&Shape::Disc { radius: 1.5 }).unwrap(),
        ),
        (
            "rectangle",
            Collider::new(&Shape::Rectangle {
                half_extents: [3.0, 1.0],
            })
            .unwrap(),
        ),
        (
            "polygon",
            Collider::new(&Shape::Polygon {
                points: vec![
                    [-2.0, -1.0],
                    [2.0, -1.5],
                    [3.0, 1.0],
                    [0.0, 2.5],
                    [-2.5, 1.0],
                ],
            })
            .unwrap(),
        ),
    ]
}

fn bench_signed_distance(c: &mut Criterion) {
    let hull_pose = Pose::new(1.0, -2.0, 0.4);
    // Apart (about 3 m gap) and overlapping (about 1 m deep).
    let cases = [
        ("apart", Pose::new(9.0, 4.0, -0.3)),
        ("overlap", Pose::new(3.5, 3.0, 0.7)),
    ];
    let mut group = c.benchmark_group("signed_distance");
    for (hn, hull) in hulls() {
        for (on, obs) in obstacles() {
            for (cn, op) in cases {
                group.bench_function(format!("{hn}_vs_{on}/{cn}"), |b| {
                    b.iter(|| {
                        signed_distance(
                            black_box(&hull),
                            black_box(hull_pose),
                            black_box(&obs),
                            black_box(op),
                        )
                    })
                });
            }
        }
    }
    group.finish();
}

fn bench_swept(c: &mut Criterion) {
    let mut group = c.benchmark_group("swept_clearance");
    let hull = Collider::new(&Shape::Rectangle {
        half_extents: [2.5, 8.0],
    })
    .unwrap();
    let obs = Collider::new(&Shape::Disc { radius: 1.5 }).unwrap();
    let op = Pose::new(6.0, 3.0, 0.0);
    // One planner-sized step (2.5 m, 0.05 rad) passing 1-2 m from a buoy.
    let (from, to) = (Pose::new(0.0, 0.0, 0.1), Pose::new(0.4, 2.5, 0.15));
    group.bench_function("rectangle_vs_circle/near_pass", |b| {
        b.iter(|| {
            swept_clearance(
                black_box(&hull),
                black_box(from),
                black_box(to),
                black_box(&obs),
                op,
                op,
            )
        })
    });
    // Far away: settled from the endpoints.
    let far = Pose::new(60.0, 40.0, 0.0);
    group.bench_function("rectangle_vs_circle/far", |b| {
        b.iter(|| {
            swept_clearance(
                black_box(&hull),
                black_box(from),
                black_box(to),
                black_box(&obs),
                far,
                far,
            )
        })
    });
    // Tunnelling case: a disc hull crossing a 0.2 m wall between knots 10 m apart.
    let disc = Collider::new(&Shape::Disc { radius: 2.5 }).unwrap();
    let wall = Collider::new(&Shape::Rectangle {
        half_extents: [5.0, 0.1],
    })
    .unwrap();
    let w = Pose::new(0.0, 0.0, 0.0);
    let (a, z) = (Pose::new(0.0, -5.0, 0.0), Pose::new(0.0, 5.0, 0.3));
    group.bench_function("disc_vs_wall/tunnel", |b| {
        b.iter(|| swept_clearance(black_box(&disc), black_box(a), black_box(z), &wall, w, w))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    targets = bench_signed_distance, bench_swept
}
criterion_main!(benches);
