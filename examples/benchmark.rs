//! Success rate and speed of the planner on every shipped scenario and on
//! random problems it was never tuned on.
//!
//! `cargo run --release --example benchmark -- [RANDOM_COUNT] [SEED] [LONG_COUNT] [FREE_COUNT] [STARTS] [HARBOUR_COUNT] [TRAFFIC_COUNT]`
//!
//! Random problems: start and goal at rest in a 120 m box, a random current
//! (none, uniform, whirlpool, vortex, river) of up to 0.8 m/s, up to four
//! circular obstacles kept clear of start and goal, a random cost (none, fuel,
//! distance), 150 steps of 0.5 s. `LONG_COUNT` (default 0) long problems
//! follow, drawn from the same seed: costed trips of 300-700 m over 300-400
//! steps of 1-2 s among up to six circles. `FREE_COUNT` (default 0) free
//! final time problems follow: the shipped feasible fixed-time scenarios,
//! then `FREE_COUNT` random ones of the first family (drawn from the same
//! seed), each with `free_time` {0.2 dt, 2 dt} and `costs.time` = 1 added.
//! `STARTS` sets `solver.costed_starts` of every problem, comma-separated
//! (`obstacle_aware,astern`; `""` or absent: the setting's default).
//! `HARBOUR_COUNT` (default 0) harbour problems follow, drawn from the
//! same seed: a rectangular or pointed polygon hull among piers and convex
//! islands (`random_harbour_scenario`). `TRAFFIC_COUNT` (default 0)
//! traffic problems follow, drawn from the same seed: vessels crossing the
//! route at up to 2.5 m/s (`random_traffic_scenario`).
//!
//! Every result is judged by the independent checker of the tests
//! (`tests/check`: its own model, obstacle motion and geometry, sharing only
//! the file format with the planner): the `checker` column is its verdict,
//! the cost, max defect and min clearance columns are its recomputed
//! figures (for failed results too), and a problem counts as solved only
//! when the planner claims success and the checker verifies it.

use std::time::Instant;

use boatsqp::sqp::{solve, FreeTime, Scenario, SolveResult};

#[path = "../tests/check/mod.rs"]
mod check;

#[path = "shared/random.rs"]
mod random;
use random::{harbour_problems, random_long_scenario, random_scenario, traffic_problems, Rng};

/// The first `count` problems of a random family for a seed.
type Family = fn(u64, usize) -> Vec<Scenario>;

/// Tally of claimed and verified successes.
#[derive(Default)]
struct Tally {
    claimed: usize,
    verified: usize,
    /// Claimed success that the checker rejects.
    false_claims: usize,
    /// Results whose own figures disagree with the recomputed ones.
    wrong_figures: usize,
}

impl Tally {
    /// Judge one result, print its line; true when solved (claimed and verified).
    fn judge(&mut self, scenario: &serde_json::Value, r: &SolveResult, wall: f64) -> bool {
        let rep = check::check(scenario, &r.states, &r.inputs, r.dt);
        let verdict = rep.verdict(check::Tol::default());
        let solved = r.success && verdict.ok();
        self.claimed += usize::from(r.success);
        self.verified += usize::from(solved);
        self.false_claims += usize::from(r.success && !verdict.ok());
        let claims = rep.compare_claims(r.max_defect, r.min_clearance, r.cost);
        self.wrong_figures += usize::from(claims.is_err());
        if std::env::var("BENCH_QUIET").is_err() {
            println!(
                "| {:24} | {:14} | {:7} | {:11} | {:4} | {:8.3} | {:9.3} | {:9.1e} | {:>9} |",
                r.name,
                r.status.as_str(),
                r.success,
                verdict.word(),
                r.iterations,
                wall,
                rep.cost,
                rep.max_defect,
                rep.min_distance().map_or("-".into(), |c| format!("{c:.3}"))
            );
        }
        if r.success && !verdict.ok() {
            eprintln!("{}: claimed success, checker: {verdict}", r.name);
        }
        if let Err(e) = claims {
            eprintln!("{}: the result's own figures disagree: {e}", r.name);
        }
        solved
    }

    fn words(&self) -> String {
        format!(
            "{} claimed, {} verified by the checker, {} claims rejected, {} results with wrong figures",
            self.claimed, self.verified, self.false_claims, self.wrong_figures
        )
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(20261212);
    let long: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0);
    let free: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(0);
    let starts = random::costed_starts_arg(args.get(4));
    let harbour: usize = args.get(5).and_then(|a| a.parse().ok()).unwrap_or(0);
    let traffic: usize = args.get(6).and_then(|a| a.parse().ok()).unwrap_or(0);
    let with_starts = |mut sc: Scenario| {
        if let Some(s) = &starts {
            sc.solver.costed_starts = s.clone();
        }
        sc
    };
    println!(
        "| scenario | status | success | checker | iters | time s | cost | max defect | min clearance |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut shipped = Tally::default();
    let mut shipped_time = 0.0f64;
    let mut fixed_shipped = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .expect("scenarios/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    paths.sort();
    for p in paths
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
    {
        let text = std::fs::read_to_string(p).expect("shipped scenario reads");
        let sc = with_starts(Scenario::from_json(&text).expect("shipped scenario loads"));
        let t = Instant::now();
        let r = solve(&sc).expect("solve runs");
        let wall = t.elapsed().as_secs_f64();
        shipped_time += wall;
        if shipped.judge(&check::json(&text), &r, wall) && sc.horizon.free_time.is_none() {
            fixed_shipped.push(sc);
        }
    }
    let mut summary = vec![format!(
        "shipped: {} of {} solved (checker-verified; {}), total time {shipped_time:.1} s",
        shipped.verified,
        paths.len(),
        shipped.words()
    )];
    let mut rng = Rng(seed.max(1));
    let problems: Vec<Scenario> = (0..count)
        .map(|i| with_starts(random_scenario(&mut rng, i)))
        .collect();
    summary.push(format!(
        "random problems (seed {seed}): {}",
        random_suite(&problems)
    ));
    if long > 0 {
        let mut rng = Rng(seed.max(1) ^ 0x5eed_1009);
        let problems: Vec<Scenario> = (0..long)
            .map(|i| with_starts(random_long_scenario(&mut rng, i)))
            .collect();
        summary.push(format!(
            "long problems (seed {seed}): {}",
            random_suite(&problems)
        ));
    }
    if free > 0 {
        let mut rng = Rng(seed.max(1) ^ 0x0f4e_e71e);
        let problems: Vec<Scenario> = fixed_shipped
            .into_iter()
            .chain((0..free).map(|i| random_scenario(&mut rng, i)))
            .map(|sc| with_starts(timed(sc)))
            .collect();
        summary.push(format!(
            "free-time problems (shipped, then random of seed {seed}): {}",
            random_suite(&problems)
        ));
    }
    let families: [(&str, usize, Family); 2] = [
        ("harbour", harbour, harbour_problems),
        ("traffic", traffic, traffic_problems),
    ];
    for (family, n, problems_of) in families {
        if n > 0 {
            let problems: Vec<Scenario> =
                problems_of(seed, n).into_iter().map(with_starts).collect();
            summary.push(format!(
                "{family} problems (seed {seed}): {}",
                random_suite(&problems)
            ));
        }
    }
    println!();
    for line in summary {
        println!("{line}");
    }
}

/// `sc` with free final time {0.2 dt, 2 dt} and a time cost of 1 added.
fn timed(mut sc: Scenario) -> Scenario {
    let dt = sc.horizon.dt;
    sc.horizon.free_time = Some(FreeTime {
        min_dt: 0.2 * dt,
        max_dt: 2.0 * dt,
    });
    sc.costs.time = 1.0;
    sc.name = format!("free/{}", sc.name);
    sc
}

/// Solve and judge every problem of a random suite, printing a row each;
/// returns the summary line.
fn random_suite(problems: &[Scenario]) -> String {
    let mut random = Tally::default();
    let mut times = Vec::new();
    let mut total = 0.0;
    let (mut iters, mut cost_sum) = (0usize, 0.0f64);
    let mut durations = Vec::new();
    let mut statuses = std::collections::BTreeMap::new();
    for sc in problems {
        let t = Instant::now();
        let r = solve(sc).expect("solve runs");
        let wall = t.elapsed().as_secs_f64();
        let v = check::json(&sc.to_json());
        *statuses.entry(r.status.as_str()).or_insert(0) += 1;
        if random.judge(&v, &r, wall) {
            times.push(wall);
            cost_sum += check::check(&v, &r.states, &r.inputs, r.dt).cost;
            durations.push(r.dt * r.inputs.len() as f64);
        }
        total += wall;
        iters += r.iterations;
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
    let planned: f64 = durations.iter().sum();
    format!(
        "{}/{} solved (checker-verified; {}), median time of solved {median:.3} s, total {total:.1} s, {iters} iterations, summed recomputed cost of solved {cost_sum:.2}, summed planned duration of solved {planned:.1} s, statuses {statuses:?}",
        random.verified,
        problems.len(),
        random.words()
    )
}
