//! Criterion benchmark of warm-started replanning (issue 16): one MPC
//! replan over the last N = 50 steps, `cargo bench --bench replan`.
//!
//! For each cost-free feasible shipped scenario (and, for the costed
//! figure, harbor_polygons): its plan; the plan's knot
//! `N - 54` sailed open loop for 2 s (4 steps) through noisy water
//! (sigma 0.05 m/s), as between two replans; then the replan from there
//! over the remaining 50 steps, warm-started from the shifted plan
//! (`rollout::warm_start`, as the MPC controller does), is timed. Before
//! timing, the SCP iterations of that replan over 20 noise draws are
//! printed (median and largest) with its median wall time; every one of
//! the 20 must succeed and the independent checker (tests/check) must
//! verify it.

use std::time::{Duration, Instant};

use boatsqp::dynamics::State;
use boatsqp::sqp::noise::{Draws, NoiseSpec};
use boatsqp::sqp::rollout::{remaining_scenario, rollout, warm_start, Controller};
use boatsqp::sqp::{solve, solve_with_guess, Guess, Scenario, SolveResult};
use criterion::{criterion_group, criterion_main, Criterion};

#[path = "../tests/check/mod.rs"]
mod check;

const STEPS: usize = 50;
const BETWEEN: usize = 4;
const COST_FREE: [&str; 7] = [
    "fig4_uniform",
    "fig4_vortex",
    "fig4_whirlpool",
    "fig6_upstream_slalom",
    "fig7_slip_docking",
    "moving_crossing",
    "reference_default",
];
const COSTED: [&str; 1] = ["harbor_polygons"];

/// The replan of draw `run`: its scenario and warm start.
fn replan_case(planning: &Scenario, plan: &SolveResult, run: u64) -> (Scenario, Guess) {
    let n = plan.inputs.len();
    let k0 = n - STEPS - BETWEEN;
    let dt = plan.dt;
    let mut short = plan.clone();
    short.states = plan.states[k0..=k0 + BETWEEN].to_vec();
    short.inputs = plan.inputs[k0..k0 + BETWEEN].to_vec();
    let start = State::from(plan.states[k0]);
    let sub = remaining_scenario(planning, &start, k0 as f64 * dt, BETWEEN, dt, None);
    let draws = Draws::new(
        &sub.current,
        &NoiseSpec::with_sigma(0.05),
        7,
        run,
        BETWEEN,
        dt,
    );
    let sailed =
        rollout(&sub, &short, &draws, &Controller::OpenLoop, 10, &[0.0; 6]).expect("sails");
    let x = sailed.states[BETWEEN];
    let k = k0 + BETWEEN;
    let rest = remaining_scenario(planning, &x, k as f64 * dt, STEPS, dt, None);
    let shifted = Guess {
        states: plan.states[k..].iter().map(|s| State::from(*s)).collect(),
        inputs: plan.inputs[k..].iter().map(|u| (*u).into()).collect(),
        dt: None,
    };
    (rest.clone(), warm_start(&rest, &shifted))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_replans(c: &mut Criterion) {
    let mut group = c.benchmark_group("replan_n50");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for name in COST_FREE.iter().chain(COSTED.iter()) {
        let sc = Scenario::from_json(&check::scenario_text(name)).expect("loads");
        let plan = solve(&sc).expect("plans");
        assert!(plan.success, "{name}: the plan: {}", plan.message);
        let planning = sc.clone();
        let (mut iters, mut ms, mut failed) = (Vec::new(), Vec::new(), 0);
        for run in 0..20 {
            let (rest, guess) = replan_case(&planning, &plan, run);
            let t = Instant::now();
            let r = solve_with_guess(&rest, Some(guess)).expect("replans");
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            iters.push(r.iterations as f64);
            failed += usize::from(!r.success);
            assert!(r.success, "{name} draw {run}: {}", r.message);
            let text = serde_json::to_string(&rest).expect("serializes");
            let v = check::json(&text);
            check::assert_verified(&v, &r.states, &r.inputs, r.dt);
        }
        let worst = iters.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "replan N = {STEPS} {name}{}: iterations median {} max {worst}, median {:.1} ms, {failed} of 20 not successful",
            if COSTED.contains(name) { " (costed)" } else { "" },
            median(iters.clone()),
            median(ms.clone()),
        );
        let (rest, guess) = replan_case(&planning, &plan, 0);
        group.bench_function(*name, |b| {
            b.iter(|| solve_with_guess(&rest, Some(guess.clone())).expect("replans"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_replans);
criterion_main!(benches);
