//! Criterion benchmarks of the planner: one SCP subproblem at N = 150, one
//! iteration and the whole solve as N grows and as obstacles are added, and
//! the full solve of every shipped scenario. `cargo bench --bench solve`.

use std::time::Duration;

use boatsqp::sqp::{first_subproblem, solve, Scenario};
use criterion::{criterion_group, criterion_main, Criterion};

fn scenarios() -> Vec<Scenario> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.sort();
    paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .filter_map(|p| Scenario::from_file(p).ok())
        .collect()
}

/// A reproducible stream of uniform numbers in [0, 1) (a 64-bit LCG): the
/// benchmark scenes are the same on every machine.
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn subproblem(c: &mut Criterion) {
    let mut g = c.benchmark_group("subproblem_n150");
    g.measurement_time(Duration::from_secs(3));
    for sc in scenarios().into_iter().filter(|s| {
        ["reference_default", "fig7_slip_docking", "harbor_polygons"].contains(&s.name.as_str())
    }) {
        g.bench_function(&sc.name, |b| {
            b.iter(|| first_subproblem(std::hint::black_box(&sc)))
        });
    }
    g.finish();
}

/// One iteration with 0, 10, 100 and 1000 circular obstacles scattered over a
/// 2 km square around reference_default's route: the broad phase should keep
/// the cost near that of the obstacles close to the boat.
fn obstacle_scaling(c: &mut Criterion) {
    let base = scenarios()
        .into_iter()
        .find(|s| s.name == "reference_default");
    let Some(base) = base else { return };
    let mut g = c.benchmark_group("subproblem_obstacles");
    g.measurement_time(Duration::from_secs(3));
    for count in [0usize, 10, 100, 1000] {
        let mut sc = base.clone();
        let mut next = uniform(12345);
        sc.obstacles.clear();
        while sc.obstacles.len() < count {
            let (x, y) = (next() * 2000.0 - 1000.0, next() * 2000.0 - 1000.0);
            // keep the route's corridor clear so that every scene is the same problem
            if x.abs() < 80.0 && y.abs() < 80.0 {
                continue;
            }
            sc.obstacles.push(
                serde_json::from_str(&format!(
                    r#"{{"shape": "circle", "center": [{x}, {y}], "radius": 3}}"#
                ))
                .expect("obstacle"),
            );
        }
        g.bench_function(format!("{count}"), |b| {
            b.iter(|| first_subproblem(std::hint::black_box(&sc)))
        });
    }
    g.finish();
}

/// reference_default with N steps over the same 75 s horizon.
fn with_steps(base: &Scenario, n: usize) -> Scenario {
    let mut sc = base.clone();
    sc.horizon.dt = base.horizon.steps as f64 * base.horizon.dt / n as f64;
    sc.horizon.steps = n;
    sc.solver.time_limit = 600.0;
    sc
}

/// One iteration and the whole solve as N grows (issue 6: linear growth per iteration).
fn scaling_n(c: &mut Criterion) {
    let Some(base) = scenarios()
        .into_iter()
        .find(|s| s.name == "reference_default")
    else {
        return;
    };
    let mut g = c.benchmark_group("scaling_iteration");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    for n in [50usize, 100, 150, 300, 600] {
        let sc = with_steps(&base, n);
        g.bench_function(format!("{n}"), |b| {
            b.iter(|| first_subproblem(std::hint::black_box(&sc)))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("scaling_solve");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    for n in [50usize, 100, 150, 300, 600] {
        let sc = with_steps(&base, n);
        g.bench_function(format!("{n}"), |b| {
            b.iter(|| solve(std::hint::black_box(&sc)))
        });
    }
    g.finish();
}

/// reference_default with `count` small circles (radius 1.5 m) scattered
/// over the box of its route, each leaving the boat room to pass (9 m from
/// the start and the goal, 8.5 m between centres): obstacles that the plan must deal with.
fn with_obstacles(base: &Scenario, count: usize) -> Scenario {
    let mut sc = base.clone();
    sc.obstacles.clear();
    sc.solver.time_limit = 600.0;
    let mut next = uniform(2026);
    let mut centers: Vec<(f64, f64)> = Vec::new();
    let far = |a: (f64, f64), b: (f64, f64), d: f64| (a.0 - b.0).hypot(a.1 - b.1) >= d;
    // a bounded number of draws: the box holds about 60 such circles
    for _ in 0..1_000_000 {
        if centers.len() == count {
            break;
        }
        let c = (next() * 80.0 - 55.0, next() * 80.0 - 55.0);
        if far(c, (5.0, 5.0), 9.0)
            && far(c, (-30.0, -30.0), 9.0)
            && centers.iter().all(|&o| far(c, o, 8.5))
        {
            centers.push(c);
        }
    }
    assert_eq!(
        centers.len(),
        count,
        "the box is too small for {count} circles"
    );
    for (x, y) in centers {
        sc.obstacles.push(
            serde_json::from_str(&format!(
                r#"{{"shape": "circle", "center": [{x}, {y}], "radius": 1.5}}"#
            ))
            .expect("obstacle"),
        );
    }
    sc
}

/// One iteration and the whole solve as obstacles are added near the route.
fn scaling_obstacles(c: &mut Criterion) {
    let Some(base) = scenarios()
        .into_iter()
        .find(|s| s.name == "reference_default")
    else {
        return;
    };
    let scenes: Vec<(usize, Scenario)> = [0usize, 5, 20, 50]
        .into_iter()
        .map(|k| (k, with_obstacles(&base, k)))
        .collect();
    // what is being timed: say whether each scene solves
    for (k, sc) in &scenes {
        if let Ok(r) = solve(sc) {
            eprintln!(
                "scaling_obstacles/{k}: {} ({} iterations, success {})",
                r.status.as_str(),
                r.iterations,
                r.success
            );
        }
    }
    let mut g = c.benchmark_group("scaling_obstacles_iteration");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    for (k, sc) in &scenes {
        g.bench_function(format!("{k}"), |b| {
            b.iter(|| first_subproblem(std::hint::black_box(sc)))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("scaling_obstacles_solve");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    for (k, sc) in &scenes {
        g.bench_function(format!("{k}"), |b| {
            b.iter(|| solve(std::hint::black_box(sc)))
        });
    }
    g.finish();
}

fn full_solve(c: &mut Criterion) {
    let mut g = c.benchmark_group("solve");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(100));
    for sc in scenarios() {
        g.bench_function(&sc.name, |b| b.iter(|| solve(std::hint::black_box(&sc))));
    }
    g.finish();
}

criterion_group!(
    benches,
    subproblem,
    obstacle_scaling,
    scaling_n,
    scaling_obstacles,
    full_solve
);
criterion_main!(benches);
