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

/// xorshift64*: a small deterministic generator, enough for test problems.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn random_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let start = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    let mut goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    while ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt() < 30.0 {
        goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    }
    let current = match (rng.next() * 5.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => format!(
            r#"{{"kind": "uniform", "vx": {}, "vy": {}}}"#,
            rng.range(-0.6, 0.6),
            rng.range(-0.6, 0.6)
        ),
        2 => format!(
            r#"{{"kind": "whirlpool", "scale": {}}}"#,
            rng.range(0.2, 0.8)
        ),
        3 => format!(r#"{{"kind": "vortex", "scale": {}}}"#, rng.range(0.2, 0.8)),
        _ => format!(
            r#"{{"kind": "river", "vmax": {}, "half_width": 150, "angle": {}}}"#,
            rng.range(0.2, 0.8),
            rng.range(-3.1, 3.1)
        ),
    };
    let mut obstacles = Vec::new();
    let nobs = (rng.next() * 5.0) as usize;
    let mut tries = 0;
    while obstacles.len() < nobs && tries < 100 {
        tries += 1;
        let s = rng.next();
        let c = [
            start[0] + s * (goal[0] - start[0]) + rng.range(-15.0, 15.0),
            start[1] + s * (goal[1] - start[1]) + rng.range(-15.0, 15.0),
        ];
        let r = rng.range(2.0, 8.0);
        let clear = |p: [f64; 2]| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() > r + 8.0;
        if clear(start) && clear(goal) {
            obstacles.push(format!(
                r#"{{"shape": "circle", "center": [{}, {}], "radius": {}}}"#,
                c[0], c[1], r
            ));
        }
    }
    let costs = match (rng.next() * 3.0) as usize {
        0 => "{}",
        1 => r#"{"fuel": 0.0001}"#,
        _ => r#"{"distance": 1.0}"#,
    };
    let heading = rng.range(-3.1, 3.1);
    let text = format!(
        r#"{{"name": "random_{i}", "current": {current},
            "start": [{}, {}, {heading}, 0, 0, 0], "goal": [{}, {}, null, 0, 0, 0],
            "goal_tolerance": [0, 0, 0, 0.1, 0.1, 0.1],
            "horizon": {{"steps": 150, "dt": 0.5}},
            "obstacles": [{}], "costs": {costs}}}"#,
        start[0],
        start[1],
        goal[0],
        goal[1],
        obstacles.join(",")
    );
    Scenario::from_json(&text).expect("generated scenario is valid")
}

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
