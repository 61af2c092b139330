//! Monte Carlo campaigns, measured (issue 16):
//! `cargo run --release --example montecarlo -- SCENARIO CONTROLLER RUNS SIGMA [SEED] [THREADS]`
//! prints one markdown line: the summary, the replanning figures, wall
//! time and peak RSS; `-- sweep SCENARIO RUNS SIGMA...` runs open loop at each sigma;
//! `-- probe SCENARIO K` plans and replans once from the plan's own knot K
//! (warm-started as the MPC controller does);
//! `-- tracking SCENARIO` prints the campaign plan's defects in the sailed
//! model (RK4, 10 substeps, from each knot) and where open loop, the plain
//! forward-Euler LQR (`tracking::lqr_gains`) and the rollouts' tracker end
//! in nominal water.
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
    if args[0] == "tracking" {
        tracking_report(&load(&args[1]));
        return;
    }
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
    let g = boatsqp::sqp::rollout::warm_start(
        &rest,
        &Guess {
            states: plan.states[k..].iter().map(|s| State::from(*s)).collect(),
            inputs: plan.inputs[k..].iter().map(|u| Control::from(*u)).collect(),
            dt: None,
        },
    );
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

/// The campaign plan of `sc` against the sailed model, and the nominal
/// ends of open loop, the plain forward-Euler LQR and the tracker.
fn tracking_report(sc: &Scenario) {
    use boatsqp::dynamics::simulate::{simulate, Integrator};
    use boatsqp::dynamics::{Control, State};
    use boatsqp::sqp::montecarlo::nominal_plan;
    use boatsqp::sqp::rollout::Helm;
    use boatsqp::sqp::tracking::{deviation, lqr_gains};
    let c = tuned(Campaign {
        controller: Controller::Lqr,
        ..Campaign::default()
    });
    let p = c.planning_scenario(sc);
    let plan = nominal_plan(sc, &c).expect("plans");
    let (n, dt) = (plan.inputs.len(), plan.dt);
    let tol = c.tolerance(sc);
    let rk4 = Integrator::Rk4 { substeps: 10 };
    // the plan's one-step defects in the sailed model
    let mut worst = [0.0f64; 6];
    let mut last = [0.0f64; 6];
    for k in 0..n {
        let x = State::from(plan.states[k]);
        let u = Control::from(plan.inputs[k]);
        let y = simulate(&p.boat, &p.current, &x, &[u], dt, rk4)
            .expect("simulates")
            .states[1];
        let d = deviation(&y, &State::from(plan.states[k + 1]));
        for i in 0..6 {
            worst[i] = worst[i].max(d[i].abs());
            if k + 10 >= n {
                last[i] = last[i].max(d[i].abs());
            }
        }
    }
    let round = |v: [f64; 6]| v.map(|e| (e * 1e4).round() / 1e4);
    println!(
        "{}: plan {} in {} iterations, N = {n}, dt = {dt}",
        sc.name,
        plan.status.as_str(),
        plan.iterations
    );
    println!("arrival tolerance {tol:?}");
    println!(
        "plan end off the goal {:?}",
        round(std::array::from_fn(
            |i| sc.goal[i].map_or(0.0, |g| (plan.states[n][i] - g).abs())
        ))
    );
    println!(
        "largest one-step defect of the plan in the sailed model {:?}",
        round(worst)
    );
    println!("  over the last 10 steps {:?}", round(last));
    let end_errors = |x: &State| {
        round(std::array::from_fn(|i| {
            sc.goal[i].map_or(0.0, |g| (x[i] - g).abs())
        }))
    };
    let inputs: Vec<Control> = plan.inputs.iter().map(|u| Control::from(*u)).collect();
    let open =
        simulate(&p.boat, &p.current, &State::from(p.start), &inputs, dt, rk4).expect("simulates");
    println!(
        "open loop ends off the goal {:?}",
        end_errors(&open.states[n])
    );
    let gains = lqr_gains(&p, &plan);
    let lim = &p.limits;
    let mut x = State::from(p.start);
    for (k, g) in gains.iter().enumerate() {
        let mut u = inputs[k] - g * deviation(&x, &State::from(plan.states[k]));
        u[0] = u[0].clamp(-lim.astern(), lim.thrust);
        u[1] = u[1].clamp(-lim.thrust_angle, lim.thrust_angle);
        x = simulate(&p.boat, &p.current, &x, &[u], dt, rk4)
            .expect("simulates")
            .states[1];
    }
    println!("forward-Euler LQR ends off the goal {:?}", end_errors(&x));
    let helm = Helm::new(&p, &plan, &Controller::Lqr, 10, &tol).expect("helm");
    let t = helm.tracker().expect("tracker");
    let dev = t
        .states
        .iter()
        .zip(&plan.states)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    let held = t
        .inputs
        .iter()
        .filter(|u| {
            u[0] >= lim.thrust - 1e-6
                || u[0] <= -lim.astern() + 1e-6
                || u[1].abs() >= lim.thrust_angle - 1e-9
        })
        .count();
    println!("tracker reference ends off the goal {:?}; largest position gap to the plan {dev:.3} m; {held} of {n} inputs at a limit", end_errors(&t.states[n]));
}
