//! Monte Carlo campaigns, measured (issue 16):
//! `cargo run --release --example montecarlo -- SCENARIO CONTROLLER RUNS SIGMA [SEED] [THREADS]`
//! prints one markdown line: the summary, the replanning figures, wall
//! time and peak RSS; `-- sweep SCENARIO RUNS SIGMA...` runs open loop at each sigma;
//! `-- probe SCENARIO K` plans and replans once from the plan's own knot K.
//! SCENARIO is a shipped scenario's name or a path ending in `.json`.
//! Environment: `MC_EVERY` (seconds between replans, default 2),
//! `MC_MARGIN` and `MC_AIM` (the campaign's margin and position aim),
//! `MC_DUMP` (each run's goal errors, clearance and replans on stderr).

use std::time::Instant;

use boatsqp::sqp::montecarlo::{describe, monte_carlo, Campaign};
use boatsqp::sqp::noise::NoiseSpec;
use boatsqp::sqp::rollout::Controller;
use boatsqp::sqp::Scenario;

#[path = "../tests/check/mod.rs"]
mod check;

/// Peak resident set size of this process, MB (Linux `VmHWM`; 0 elsewhere).
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Seconds between replans: `MC_EVERY`, else 2.
fn every() -> f64 {
    std::env::var("MC_EVERY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2.0)
}

/// `MC_MARGIN` and `MC_AIM` override the campaign's margin and aim.
fn tuned(mut c: Campaign) -> Campaign {
    let var = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(m) = var("MC_MARGIN") {
        c.margin = m;
    }
    if let Some(a) = var("MC_AIM") {
        c.aim[0] = a;
        c.aim[1] = a;
    }
    c
}

fn campaign(
    sc: &Scenario,
    controller: &str,
    runs: usize,
    sigma: f64,
    seed: u64,
    threads: Option<usize>,
) {
    let c = tuned(Campaign {
        controller: Controller::parse(controller, every()).expect("controller"),
        runs,
        noise: NoiseSpec::with_sigma(sigma),
        seed,
        ..Campaign::default()
    });
    let clock = Instant::now();
    let mc = monte_carlo(sc, &c, threads).expect("campaign runs");
    let s = &mc.summary;
    if std::env::var_os("MC_DUMP").is_some() {
        for o in &mc.outcomes {
            eprintln!(
                "{} {:?} {:?} {:?}",
                o.run,
                o.goal_errors.map(|e| (e * 1e3).round() / 1e3),
                o.min_clearance,
                o.replans
                    .iter()
                    .map(|r| (r.iterations, r.accepted, r.millis.round()))
                    .collect::<Vec<_>>()
            );
        }
    }
    println!(
        "| {} | {controller} | {sigma} | {runs} | {} | {} | {:.0} / {:.0} | {:.1} / {:.1} | {:.1} | {:.0} |",
        sc.name,
        describe(s),
        s.replans,
        s.replan_iterations[0],
        s.replan_iterations[1],
        s.replan_millis[0],
        s.replan_millis[1],
        clock.elapsed().as_secs_f64(),
        peak_rss_mb()
    );
}

/// A shipped scenario by name, or a scenario file by path (`*.json`).
fn load(name: &str) -> Scenario {
    if name.ends_with(".json") {
        Scenario::from_file(name).expect("loads")
    } else {
        Scenario::from_json(&check::scenario_text(name)).expect("loads")
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args[0] == "probe" {
        let sc = load(&args[1]);
        replan_probe(&sc, args[2].parse().expect("k"));
        return;
    }
    let sweep = args.first().is_some_and(|a| a == "sweep");
    let args = if sweep { &args[1..] } else { &args[..] };
    let sc = load(&args[0]);
    println!("| scenario | controller | sigma m/s | runs | outcome | replans | replan iterations median / max | replan ms median / p95 | wall s | peak RSS MB |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    if sweep {
        let runs: usize = args[1].parse().expect("runs");
        for s in &args[2..] {
            campaign(&sc, "open_loop", runs, s.parse().expect("sigma"), 0, None);
        }
        return;
    }
    let runs: usize = args[2].parse().expect("runs");
    let sigma: f64 = args[3].parse().expect("sigma");
    let seed: u64 = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(0);
    let threads: Option<usize> = args.get(5).and_then(|a| a.parse().ok());
    campaign(&sc, &args[1], runs, sigma, seed, threads);
}

/// Debug: replan from the plan's own knot `k` (no noise).
#[allow(dead_code)]
pub fn replan_probe(sc: &Scenario, k: usize) {
    use boatsqp::dynamics::{Control, State};
    use boatsqp::sqp::{solve, solve_with_guess, Guess};
    let p = tuned(Campaign::default()).planning_scenario(sc);
    let plan = solve(&p).expect("plan");
    println!(
        "plan {} {} iters {}",
        plan.status.as_str(),
        plan.message,
        plan.iterations
    );
    let x = State::from(plan.states[k]);
    let rest = boatsqp::sqp::rollout::remaining_scenario(
        &p,
        &x,
        k as f64 * plan.dt,
        plan.inputs.len() - k,
        plan.dt,
        None,
    );
    let g = Guess {
        states: plan.states[k..].iter().map(|s| State::from(*s)).collect(),
        inputs: plan.inputs[k..].iter().map(|u| Control::from(*u)).collect(),
        dt: None,
    };
    let t = Instant::now();
    let r = solve_with_guess(&rest, Some(g)).expect("replan");
    println!(
        "replan {} {} iters {} {:.1} ms success {}",
        r.status.as_str(),
        r.message,
        r.iterations,
        t.elapsed().as_secs_f64() * 1e3,
        r.success
    );
}
