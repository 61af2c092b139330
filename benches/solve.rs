//! Criterion benchmarks of the planner: one SCP subproblem at N = 150 and the
//! full solve of every shipped scenario. `cargo bench --bench solve`.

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
        let mut state: u64 = 12345;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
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

criterion_group!(benches, subproblem, obstacle_scaling, scaling_n, full_solve);
criterion_main!(benches);
