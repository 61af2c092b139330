//! Criterion benchmarks of the planner: one SCP subproblem at N = 150, one
//! iteration and the whole solve as N grows and as obstacles are added, and
//! the full solve of every shipped scenario. `cargo bench --bench solve`.
//!
//! Every scene is solved once and judged by the independent checker of the
//! tests (`tests/check`) before it is timed: a scene that must solve and
//! does not, or whose plan the checker rejects, stops the benchmark with a
//! message; the shipped scenarios without a solution must end infeasible.

use std::time::Duration;

use boatsqp::sqp::{first_subproblem, solve, Scenario, SolveStatus};
use criterion::{criterion_group, criterion_main, Criterion};

#[path = "../tests/check/mod.rs"]
mod check;

/// Every shipped scenario; one that does not load stops the benchmark.
fn scenarios() -> Vec<Scenario> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    paths.sort();
    let all: Vec<Scenario> = paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| Scenario::from_file(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .collect();
    assert!(!all.is_empty(), "no scenarios in {}", dir.display());
    all
}

/// A shipped scenario by name; its absence stops the benchmark.
fn shipped(name: &str) -> Scenario {
    scenarios()
        .into_iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("benchmark scene {name}: no such shipped scenario"))
}

/// Solve a scene once and judge it before it is timed: a scene that must
/// solve is a checker-verified success (else panic, saying why); one
/// without a solution ends infeasible with a diagnosis.
fn verified(label: &str, sc: &Scenario, must_solve: bool) {
    let r = solve(sc).unwrap_or_else(|e| panic!("benchmark scene {label}: solve failed: {e}"));
    let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    let verdict = rep.verdict(check::Tol::default());
    if must_solve {
        assert!(
            r.success && verdict.ok(),
            "benchmark scene {label} must solve: {} ({}); checker: {verdict}",
            r.status.as_str(),
            r.message
        );
    } else {
        assert!(
            r.status == SolveStatus::Infeasible && !r.diagnosis.is_empty(),
            "benchmark scene {label} has no solution but ended {}: {}",
            r.status.as_str(),
            r.message
        );
    }
    eprintln!(
        "{label}: {} in {} iterations, checker: {verdict} ({})",
        r.status.as_str(),
        r.iterations,
        rep.summary()
    );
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
    for name in ["reference_default", "fig7_slip_docking", "harbor_polygons"] {
        let sc = shipped(name);
        verified(&format!("subproblem_n150/{name}"), &sc, true);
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
    let base = shipped("reference_default");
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
        verified(&format!("subproblem_obstacles/{count}"), &sc, true);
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
    let base = shipped("reference_default");
    let ns = [50usize, 100, 150, 300, 600];
    for n in ns {
        verified(&format!("scaling/{n}"), &with_steps(&base, n), true);
    }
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
    let base = shipped("reference_default");
    let scenes: Vec<(usize, Scenario)> = [0usize, 5, 20, 50]
        .into_iter()
        .map(|k| (k, with_obstacles(&base, k)))
        .collect();
    // what is being timed: each scene solves, verified
    for (k, sc) in &scenes {
        verified(&format!("scaling_obstacles/{k}"), sc, true);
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
        let name = sc.name.as_str();
        let must_solve = check::FEASIBLE.contains(&name)
            || check::FREE_TIME.contains(&name)
            || check::RATES.contains(&name)
            || check::TIDAL.contains(&name);
        assert!(
            must_solve || check::INFEASIBLE.contains(&sc.name.as_str()),
            "shipped scenario {} is in neither list of tests/check",
            sc.name
        );
        verified(&format!("solve/{}", sc.name), &sc, must_solve);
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
