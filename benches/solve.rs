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

criterion_group!(benches, subproblem, full_solve);
criterion_main!(benches);
