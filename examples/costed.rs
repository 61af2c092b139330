//! Costed problems, iterations and cost (issue 13's measurement):
//! `cargo run --release --example costed -- [COUNT] [THREADS] [FILTER] [SEEDS] [TRANSCRIPTION] [STARTS]`.
//!
//! The costed feasible shipped scenarios and the costed random problems of
//! seeds 20261212 and 7 (COUNT each, default 30), solved with default
//! settings on a pool of THREADS threads (default 1: timings are per
//! solve and only meaningful on a quiet machine, and each race's starts
//! then share that one thread, where a default solve spreads them over
//! the machine's cores: `examples/benchmark.rs` times that; iterations and
//! costs do not depend on it). Each result is judged by the independent checker; prints one line
//! per problem and the medians, the maximum and the summed cost, with the
//! iterations over all starts and those of the start whose plan was
//! returned (its history's length). The
//! `residual` column is the solver's relative KKT residual of the returned
//! plan (`kkt` of the result) and `ratios` how the residual (`kkt` in the
//! returned start's history) fell over its last five accepted steps (each
//! over the one before): a superlinear tail has ratios falling towards 0. The `KKT`
//! columns are the checker's own recomputation of first-order optimality
//! (`tests/check/kkt.rs`: the projected reduced gradient of the Lagrangian
//! with least-squares multipliers, relative and in cost per full input
//! range) and the knot and input where it is largest. A third argument
//! keeps only the problems whose name contains it (`""` keeps all); a
//! fourth lists the random seeds (default `20261212,7`; others are
//! problems that no setting was chosen on); a fifth, `backward_euler`,
//! solves every problem with that transcription instead of forward Euler
//! (`forward_euler` keeps the default); a sixth sets `costed_starts`, the
//! starts raced, as a comma-separated list (`obstacle_aware,astern`).

use std::time::Instant;

use boatsqp::sqp::{solve, Scenario, Transcription};
use rayon::prelude::*;

#[path = "../tests/check/mod.rs"]
mod check;

#[path = "shared/random.rs"]
mod random;
use random::costed_random;

/// One solved problem.
struct Line {
    name: String,
    verified: bool,
    iterations: usize,
    /// Iterations of the start whose plan was returned (its history).
    start: usize,
    cost: f64,
    wall: f64,
    /// The result's `kkt` (NaN without one).
    residual: f64,
    /// Its ratios over the last five accepted steps.
    ratios: Vec<f64>,
    /// The checker's KKT recomputation, where it supports the scenario.
    kkt: Option<check::Kkt>,
}

/// The ratios of the last six accepted residuals in the history.
fn tail_ratios(r: &boatsqp::sqp::SolveResult) -> Vec<f64> {
    let s: Vec<f64> = r
        .history
        .iter()
        .filter(|h| h.accepted)
        .filter_map(|h| h.kkt)
        .collect();
    let from = s.len().saturating_sub(6);
    s[from..].windows(2).map(|w| w[1] / w[0]).collect()
}

fn solve_one(sc: &Scenario) -> Line {
    // no time limit in play: the same iterations on a loaded machine
    let mut sc = sc.clone();
    sc.solver.time_limit = 600.0;
    let sc = &sc;
    let t = Instant::now();
    let r = solve(sc).expect("solve runs");
    let wall = t.elapsed().as_secs_f64();
    let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    let ok = r.success && rep.verdict(check::Tol::default()).ok();
    let starts = r
        .message
        .rsplit_once('(')
        .map_or(String::new(), |(_, m)| m.trim_end_matches(')').to_string());
    let ratios = tail_ratios(&r);
    let residual = r.kkt.unwrap_or(f64::NAN);
    let k = check::kkt(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    Line {
        name: format!("{} [{starts}]", sc.name),
        verified: ok,
        iterations: r.iterations,
        start: r.history.len(),
        cost: rep.cost,
        wall,
        residual,
        ratios,
        kkt: (k.unsupported.is_empty() && k.errors.is_empty()).then_some(k),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let threads: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let only = args.get(2).cloned().unwrap_or_default();
    let mut problems: Vec<Scenario> = check::FEASIBLE
        .iter()
        .map(|n| Scenario::from_json(&check::scenario_text(n)).expect("loads"))
        .filter(|s| s.costs.any())
        .collect();
    let seeds = random::seed_list(args.get(3), "20261212,7");
    problems.extend(costed_random(&seeds, count));
    problems.retain(|p| p.name.contains(&only));
    match args.get(4).map(String::as_str) {
        None | Some("forward_euler") => {}
        Some("backward_euler") => {
            for p in &mut problems {
                p.solver.transcription = Transcription::BackwardEuler;
            }
        }
        Some(other) => {
            eprintln!("transcription {other:?}: expected forward_euler or backward_euler");
            std::process::exit(2);
        }
    }
    if let Some(starts) = random::costed_starts_arg(args.get(5)) {
        for p in &mut problems {
            p.solver.costed_starts = starts.clone();
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .expect("thread pool");
    let lines: Vec<Line> = pool.install(|| problems.par_iter().map(solve_one).collect());
    report(&lines);
}

/// The table and the summary lines.
fn report(lines: &[Line]) {
    println!("| problem | verified | iterations | its start's | cost | time s | residual | ratios | KKT rel | KKT abs | KKT at |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for l in lines {
        let ratios: Vec<String> = l.ratios.iter().map(|q| format!("{q:.2}")).collect();
        let kkt = l.kkt.as_ref().map_or("- | - | -".to_string(), |k| {
            format!(
                "{:.1e} | {:.1e} | {} {}",
                k.relative,
                k.absolute,
                k.worst.0,
                ["thrust", "angle"][k.worst.1]
            )
        });
        println!(
            "| {} | {} | {} | {} | {:.4} | {:.3} | {:.1e} | {} | {kkt} |",
            l.name,
            l.verified,
            l.iterations,
            l.start,
            l.cost,
            l.wall,
            l.residual,
            ratios.join(" ")
        );
    }
    let iters: Vec<f64> = lines.iter().map(|l| l.iterations as f64).collect();
    let verified = lines.iter().filter(|l| l.verified).count();
    let cost: f64 = lines.iter().map(|l| l.cost).sum();
    println!(
        "\n{} costed problems: {verified} verified, median {} iterations, max {}, summed cost {cost:.2}, median time {:.3} s",
        lines.len(),
        median(iters.clone()),
        iters.iter().copied().fold(0.0, f64::max),
        median(lines.iter().map(|l| l.wall).collect()),
    );
    let starts: Vec<f64> = lines.iter().map(|l| l.start as f64).collect();
    println!(
        "the returned plan's start alone: median {} iterations, max {}, {} in all (against {} over all starts)",
        median(starts.clone()),
        starts.iter().copied().fold(0.0, f64::max),
        starts.iter().sum::<f64>(),
        iters.iter().sum::<f64>(),
    );
    let all: Vec<f64> = lines
        .iter()
        .flat_map(|l| l.ratios.iter().copied())
        .collect();
    println!(
        "residual: median {:.1e}, max {:.1e}; residual ratios over the last five steps: median {:.2}",
        median(lines.iter().map(|l| l.residual).collect()),
        lines.iter().map(|l| l.residual).fold(0.0, f64::max),
        median(all),
    );
    let rel: Vec<f64> = lines
        .iter()
        .filter_map(|l| l.kkt.as_ref().map(|k| k.relative))
        .collect();
    println!(
        "KKT (checker): {} of {} recomputed, relative residual median {:.1e}, max {:.1e}",
        rel.len(),
        lines.len(),
        median(rel.clone()),
        rel.iter().copied().fold(0.0, f64::max),
    );
}
