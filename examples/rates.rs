//! Rate limits, measured (issue 18): `cargo run --release --example rates -- [COUNT] [SEED]`.
//!
//! 1. Every feasible shipped scenario (fixed and free time, not the
//!    `*_rates` variants) and COUNT random problems (examples/shared, seed
//!    SEED) solved as they are and with an outboard's rates (thrust 4000
//!    N/s, thrust angle 0.5 rad/s, from rest): status, checker verdict
//!    (rates included), iterations, wall time, and how fast the rate-free
//!    plan swings its inputs.
//! 2. The plans of fig7_slip_docking and harbor_polygons, planned with and
//!    without the rates, sent to an actuator that has those rates (each
//!    command reached as fast as the rate allows, held over its step) and
//!    sailed by RK4 (20 substeps) in the same water: where the boat ends and
//!    how close it comes to the obstacles. Open loop, no noise: it isolates
//!    what ignoring the actuator costs.
//! 3. The same, closed loop: a time-varying LQR (discrete Riccati recursion
//!    on the forward-Euler Jacobians along the plan) adds feedback on the
//!    measured state to the planned inputs, saturated at the bounds and
//!    then at the actuator's rates; in the nominal water and in a current
//!    10 % weaker and stronger. A run succeeds when it ends without contact
//!    and within 0.5 m, 0.1 rad, 0.2 m/s and 0.1 rad/s of the goal (or the
//!    scenario's tolerance, if wider).
//!
//! `-- COUNT SEED sailing` runs parts 2 and 3 only. `-- 0 0 grid` instead
//! solves every feasible fixed-time shipped scenario under a grid of
//! rates (thrust 2000, 3000, 4000 and 6000 N/s by thrust angle 0.25, 0.5
//! and 1 rad/s, from rest): status, checker verdict, iterations, and the
//! starts the result names. `-- COUNT SEED tight` solves COUNT random
//! problems of SEED under the tight pairs [`TIGHT`] (from rest), with the
//! grid's columns and the cost, then the count of each status. Output:
//! markdown on stdout.

use std::time::Instant;

use boatsqp::dynamics::{
    simulate::{simulate, Integrator},
    Control, CurrentField, State,
};
use boatsqp::sqp::tracking::{deviation, lqr_gains};
use boatsqp::sqp::verify::evaluate;
use boatsqp::sqp::{solve, Scenario, SolveResult, SolveStatus, Transcription};

#[path = "../tests/check/mod.rs"]
mod check;

#[path = "shared/random.rs"]
mod random;
use random::{random_scenario, Rng};

const THRUST_RATE: f64 = 4000.0;
const ANGLE_RATE: f64 = 0.5;

/// `sc` with the outboard's rates, from rest.
fn with_rates(sc: &Scenario) -> Scenario {
    rated(sc, THRUST_RATE, ANGLE_RATE)
}

/// `sc` with rates `thrust` (N/s) and `angle` (rad/s), from rest.
fn rated(sc: &Scenario, thrust: f64, angle: f64) -> Scenario {
    let mut s = sc.clone();
    s.limits.thrust_rate = Some(thrust);
    s.limits.thrust_angle_rate = Some(angle);
    s.start_inputs = Some([0.0, 0.0]);
    s
}

/// The rate pairs of `tight`: the grid's slowest throttle with its
/// slowest steering, and the next pair up.
const TIGHT: [(f64, f64); 2] = [(2000.0, 0.25), (3000.0, 0.5)];

/// `-- COUNT SEED tight`: COUNT random problems of SEED under each pair
/// of [`TIGHT`], one row each, then the counts by status. The problems
/// are those of part 1 (`examples/shared/random.rs`); no setting was
/// chosen on them under these rates.
fn tight(count: usize, seed: u64) {
    println!("## Random problems (seed {seed}) under tight rates (from rest)\n");
    println!("| problem | thrust rate N/s | angle rate rad/s | status | iters | time s | cost | message |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut rng = Rng(seed.max(1));
    let problems: Vec<Scenario> = (0..count).map(|i| random_scenario(&mut rng, i)).collect();
    let mut col = Column::default();
    let mut statuses: std::collections::BTreeMap<&'static str, usize> = Default::default();
    for sc in &problems {
        for (thrust, angle) in TIGHT {
            let (r, ok, wall) = run(&rated(sc, thrust, angle));
            println!(
                "| {} | {thrust} | {angle} | {} | {} | {wall:.2} | {:.4} | {} |",
                sc.name,
                status_word(&r, ok),
                r.iterations,
                r.cost,
                short_message(&r)
            );
            col.add(&r, ok, wall);
            *statuses.entry(r.status.as_str()).or_default() += 1;
        }
    }
    let n = problems.len() * TIGHT.len();
    let by: Vec<String> = statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!(
        "\n- {} of {n} verified, {} of them converged; by status: {}; median {} iterations, median {:.3} s, total {:.1} s",
        col.verified,
        col.converged,
        by.join(", "),
        median(col.iters.clone()),
        median(col.times.clone()),
        col.times.iter().sum::<f64>()
    );
}

/// The grid: every feasible fixed-time shipped scenario under each pair
/// of rates, one row each, then the counts.
fn grid() {
    println!("## Shipped scenarios under a grid of rates (from rest)\n");
    println!(
        "| scenario | thrust rate N/s | angle rate rad/s | status | iters | time s | message |"
    );
    println!("|---|---|---|---|---|---|---|");
    let (mut solved, mut all) = (0, 0);
    for name in check::FEASIBLE {
        let sc = Scenario::from_json(&check::scenario_text(name)).expect("loads");
        for thrust in [2000.0, 3000.0, 4000.0, 6000.0] {
            for angle in [0.25, 0.5, 1.0] {
                let (r, ok, wall) = run(&rated(&sc, thrust, angle));
                println!(
                    "| {name} | {thrust} | {angle} | {} | {} | {wall:.2} | {} |",
                    status_word(&r, ok),
                    r.iterations,
                    short_message(&r)
                );
                solved += usize::from(ok);
                all += 1;
            }
        }
    }
    println!("\n- {solved} of {all} verified");
}

/// A result's status, and "(verified)" when the checker verifies its plan.
fn status_word(r: &SolveResult, ok: bool) -> String {
    format!(
        "{}{}",
        r.status.as_str(),
        if ok { " (verified)" } else { "" }
    )
}

/// The first 160 characters of a result's message, for a table cell.
fn short_message(r: &SolveResult) -> String {
    r.message.chars().take(160).collect()
}

/// One solve: the result, whether the checker verifies it, the wall time.
fn run(sc: &Scenario) -> (SolveResult, bool, f64) {
    let t = Instant::now();
    let r = solve(sc).expect("solve runs");
    let wall = t.elapsed().as_secs_f64();
    let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    let ok = r.success && rep.verdict(check::Tol::default()).ok();
    (r, ok, wall)
}

/// The fastest change of thrust and angle in a plan (from rest), per second.
fn fastest(inputs: &[[f64; 2]], dt: f64) -> [f64; 2] {
    let mut prev = [0.0, 0.0];
    let mut m: [f64; 2] = [0.0, 0.0];
    for u in inputs {
        for c in 0..2 {
            m[c] = m[c].max((u[c] - prev[c]).abs() / dt);
        }
        prev = *u;
    }
    m
}

/// Median of a list (0 when empty).
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Totals of one column of the table.
#[derive(Default)]
struct Column {
    verified: usize,
    converged: usize,
    iters: Vec<f64>,
    times: Vec<f64>,
}

impl Column {
    fn add(&mut self, r: &SolveResult, ok: bool, wall: f64) {
        self.verified += usize::from(ok);
        self.converged += usize::from(ok && r.status == SolveStatus::Converged);
        self.iters.push(r.iterations as f64);
        self.times.push(wall);
    }

    fn words(&self, n: usize) -> String {
        format!(
            "{} of {n} verified ({} converged, the others feasible at the iteration limit), median {} iterations, median {:.3} s, total {:.1} s",
            self.verified,
            self.converged,
            median(self.iters.clone()),
            median(self.times.clone()),
            self.times.iter().sum::<f64>()
        )
    }
}

/// Part 1: every problem with and without rates.
fn with_and_without(problems: &[Scenario]) -> (Column, Column) {
    println!("| problem | without rates | iters | time s | fastest dF/dt N/s | fastest ddelta/dt rad/s | with rates | iters | time s | cost with rates |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let (mut plain, mut rated) = (Column::default(), Column::default());
    for sc in problems {
        let (r0, ok0, w0) = run(sc);
        let (r1, ok1, w1) = run(&with_rates(sc));
        let f = fastest(&r0.inputs, r0.dt);
        println!(
            "| {} | {} | {} | {:.3} | {:.0} | {:.2} | {} | {} | {:.3} | {:.4} |",
            sc.name,
            status_word(&r0, ok0),
            r0.iterations,
            w0,
            f[0],
            f[1],
            status_word(&r1, ok1),
            r1.iterations,
            w1,
            r1.cost
        );
        plain.add(&r0, ok0, w0);
        rated.add(&r1, ok1, w1);
    }
    (plain, rated)
}

/// One step of an actuator with the rates: each input moves from `prev`
/// toward `target`, no further than its rate allows in `dt`.
fn actuator_step(prev: &mut [f64; 2], target: [f64; 2], dt: f64) -> Control {
    let rates = [THRUST_RATE, ANGLE_RATE];
    for c in 0..2 {
        prev[c] = target[c].clamp(prev[c] - rates[c] * dt, prev[c] + rates[c] * dt);
    }
    Control::new(prev[0], prev[1])
}

/// `commands` as an actuator with the rates follows them (from rest).
fn actuated(commands: &[[f64; 2]], dt: f64) -> Vec<Control> {
    let mut prev = [0.0, 0.0];
    commands
        .iter()
        .map(|u| actuator_step(&mut prev, *u, dt))
        .collect()
}

/// A shipped scenario and its two plans, each with its label.
type Plans = (Scenario, [(&'static str, SolveResult); 2]);

/// The plans of `name`, without and with the rates: the scenario as
/// shipped, and each plan with its label.
fn plans(name: &str) -> Plans {
    let sc = Scenario::from_json(&check::scenario_text(name)).expect("loads");
    let plain = solve(&sc).expect("solve runs");
    let rated = solve(&with_rates(&sc)).expect("solve runs");
    (
        sc,
        [
            ("planned without rates", plain),
            ("planned with rates", rated),
        ],
    )
}

/// Part 2: sail the plans through the rate-limited actuator.
fn rollouts(all: &[Plans]) {
    println!("\n| scenario | plan | goal position error m | heading error rad | speed at the end m/s | min clearance m (plan's) |");
    println!("|---|---|---|---|---|---|");
    for (sc, plans) in all {
        let name = &sc.name;
        for (label, r) in plans {
            let sailed = actuated(&r.inputs, r.dt);
            let start = State::from(sc.start);
            let tr = simulate(
                &sc.boat,
                &sc.current,
                &start,
                &sailed,
                r.dt,
                Integrator::Rk4 { substeps: 20 },
            )
            .expect("simulates");
            let p = sc.resolve().expect("resolves");
            let e = evaluate(
                &p,
                &tr.states,
                &sailed,
                r.dt,
                Transcription::ForwardEuler,
                3.0,
                true,
            );
            let last = tr.states.last().expect("states");
            let (gx, gy) = (sc.goal[0].unwrap_or(last[0]), sc.goal[1].unwrap_or(last[1]));
            let pos = ((last[0] - gx).powi(2) + (last[1] - gy).powi(2)).sqrt();
            let head = (last[2] - sc.goal[2].unwrap_or(last[2])).abs();
            let speed = (last[3].powi(2) + last[4].powi(2)).sqrt();
            println!(
                "| {name} | {label} ({}) | {pos:.3} | {head:.3} | {speed:.3} | {} ({}) |",
                r.status.as_str(),
                e.min_swept_clearance
                    .map_or("-".into(), |c| format!("{c:.3}")),
                r.min_clearance.map_or("-".into(), |c| format!("{c:.3}")),
            );
        }
    }
}

/// `current` scaled by `f` (uniform and river fields; others as they are).
fn scaled(current: &CurrentField, f: f64) -> CurrentField {
    let mut c = current.clone();
    match &mut c {
        CurrentField::Uniform { vx, vy } => {
            *vx *= f;
            *vy *= f;
        }
        CurrentField::River { vmax, .. } => *vmax *= f,
        _ => {}
    }
    c
}

/// Sail the plan `r` with LQR feedback through the rate-limited actuator in
/// `water`; returns the sailed states and actuator values.
fn closed_loop(sc: &Scenario, r: &SolveResult, water: &CurrentField) -> (Vec<State>, Vec<Control>) {
    let gains = lqr_gains(sc, r);
    let (lim, dt) = (&sc.limits, r.dt);
    let mut x = State::from(sc.start);
    let mut prev = [0.0, 0.0];
    let (mut xs, mut us) = (vec![x], Vec::new());
    for (k, gain) in gains.iter().enumerate() {
        let dx = deviation(&x, &State::from(r.states[k]));
        let cmd = Control::from(r.inputs[k]) - gain * dx;
        let bounds = [
            (-lim.astern(), lim.thrust),
            (-lim.thrust_angle, lim.thrust_angle),
        ];
        let target = [0, 1].map(|c| cmd[c].clamp(bounds[c].0, bounds[c].1));
        let u = actuator_step(&mut prev, target, dt);
        let tr = simulate(
            &sc.boat,
            water,
            &x,
            &[u],
            dt,
            Integrator::Rk4 { substeps: 20 },
        )
        .expect("simulates");
        x = tr.states[1];
        xs.push(x);
        us.push(u);
    }
    (xs, us)
}

/// Whether a sailed run succeeds: no contact, and within the arrival
/// tolerance of every goal component. Returns the verdict and a note.
fn arrived(sc: &Scenario, xs: &[State], us: &[Control], dt: f64) -> (bool, String) {
    let p = sc.resolve().expect("resolves");
    let e = evaluate(&p, xs, us, dt, Transcription::ForwardEuler, 3.0, true);
    let floor = [0.5, 0.5, 0.1, 0.2, 0.2, 0.1];
    let last = xs.last().expect("states");
    let mut worst: f64 = 0.0;
    let mut ok = e.min_swept_clearance.is_none_or(|c| c >= 0.0);
    for i in 0..6 {
        if let Some(g) = sc.goal[i] {
            let tol = sc.goal_tolerance[i].max(floor[i]);
            let err = (last[i] - g).abs();
            ok &= err <= tol;
            worst = worst.max(err / tol);
        }
    }
    let clear = e
        .min_swept_clearance
        .map_or("-".into(), |c| format!("{c:.2}"));
    (
        ok,
        format!(
            "{} (goal error {worst:.2}x arrival, clearance {clear})",
            if ok { "success" } else { "FAIL" }
        ),
    )
}

/// Part 3: closed loop, nominal and perturbed water.
fn tracking(all: &[Plans]) {
    println!("\n| scenario | plan | current x0.9 | nominal | current x1.1 |");
    println!("|---|---|---|---|---|");
    for (sc, plans) in all {
        let name = &sc.name;
        for (label, r) in plans {
            let cells: Vec<String> = [0.9, 1.0, 1.1]
                .iter()
                .map(|&f| {
                    let (xs, us) = closed_loop(sc, r, &scaled(&sc.current, f));
                    arrived(sc, &xs, &us, r.dt).1
                })
                .collect();
            println!("| {name} | {label} | {} |", cells.join(" | "));
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(20261212);
    if args.get(2).is_some_and(|a| a == "sailing") {
        sailing();
        return;
    }
    if args.get(2).is_some_and(|a| a == "grid") {
        grid();
        return;
    }
    if args.get(2).is_some_and(|a| a == "tight") {
        tight(count, seed);
        return;
    }
    let shipped: Vec<Scenario> = check::FEASIBLE
        .iter()
        .chain(check::FREE_TIME.iter())
        .map(|n| Scenario::from_json(&check::scenario_text(n)).expect("loads"))
        .collect();
    let mut rng = Rng(seed.max(1));
    let random: Vec<Scenario> = (0..count).map(|i| random_scenario(&mut rng, i)).collect();
    println!("## With and without rates (thrust {THRUST_RATE} N/s, angle {ANGLE_RATE} rad/s, from rest)\n");
    println!("### Shipped feasible scenarios\n");
    let (p0, r0) = with_and_without(&shipped);
    println!("\n### Random problems (seed {seed})\n");
    let (p1, r1) = with_and_without(&random);
    let (n0, n1) = (shipped.len(), random.len());
    println!("\n- shipped, without rates: {}", p0.words(n0));
    println!("- shipped, with rates: {}", r0.words(n0));
    println!("- random, without rates: {}", p1.words(n1));
    println!("- random, with rates: {}", r1.words(n1));
    sailing();
}

/// Parts 2 and 3: the plans sailed through the rate-limited actuator.
fn sailing() {
    println!("\n## A rate-limited actuator sails the plans (RK4, open loop, same water)");
    let all: Vec<_> = ["fig7_slip_docking", "harbor_polygons"]
        .iter()
        .map(|n| plans(n))
        .collect();
    rollouts(&all);
    println!("\n## The same with LQR tracking through the rate-limited actuator");
    tracking(&all);
}
