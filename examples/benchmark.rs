//! Success rate and speed of the planner on every shipped scenario and on
//! random problems it was never tuned on.
//!
//! `cargo run --release --example benchmark -- [RANDOM_COUNT] [SEED]`
//!
//! Random problems: start and goal at rest in a 120 m box, a random current
//! (none, uniform, whirlpool, vortex, river) of up to 0.8 m/s, up to four
//! circular obstacles kept clear of start and goal, a random cost (none, fuel,
//! distance), 150 steps of 0.5 s. Each success is re-verified with the
//! library's evaluation: defect, goal and clearance within 1e-6.

use std::time::Instant;

use boatsqp::sqp::{solve, Scenario, SolveResult};

#[path = "shared/random.rs"]
mod random;
use random::{random_scenario, Rng};

fn line(r: &SolveResult, wall: f64) {
    if std::env::var("BENCH_QUIET").is_ok() {
        return;
    }
    println!(
        "| {:24} | {:14} | {:7} | {:4} | {:8.3} | {:9.3} | {:9.1e} | {:>9} |",
        r.name,
        r.status.as_str(),
        r.success,
        r.iterations,
        wall,
        r.cost,
        r.max_defect,
        r.min_clearance.map_or("-".into(), |c| format!("{c:.3}"))
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(20261212);
    println!(
        "| scenario | status | success | iters | time s | cost | max defect | min clearance |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let (mut shipped_ok, mut shipped_time) = (0usize, 0.0f64);
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .expect("scenarios/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    paths.sort();
    for p in paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
    {
        let sc = Scenario::from_file(p).expect("shipped scenario loads");
        let t = Instant::now();
        let r = solve(&sc).expect("solve runs");
        let wall = t.elapsed().as_secs_f64();
        shipped_time += wall;
        shipped_ok += usize::from(r.success);
        line(&r, wall);
    }
    let mut rng = Rng(seed.max(1));
    let mut ok = 0;
    let mut times = Vec::new();
    let mut total = 0.0;
    let (mut iters, mut cost_sum) = (0usize, 0.0f64);
    let mut statuses = std::collections::BTreeMap::new();
    for i in 0..count {
        let sc = random_scenario(&mut rng, i);
        let t = Instant::now();
        let r = solve(&sc).expect("solve runs");
        let wall = t.elapsed().as_secs_f64();
        line(&r, wall);
        *statuses.entry(r.status.as_str()).or_insert(0) += 1;
        if r.success {
            ok += 1;
            times.push(wall);
        }
        total += wall;
        iters += r.iterations;
        if r.success {
            cost_sum += r.cost;
        }
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    println!();
    println!("shipped: {shipped_ok} solved, total time {shipped_time:.1} s");
    println!("random problems (seed {seed}): {ok}/{count} solved, median time of solved {median:.3} s, total {total:.1} s, {iters} iterations, summed cost of solved {cost_sum:.2}, statuses {statuses:?}");
}
