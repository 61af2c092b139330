//! Rollouts and Monte Carlo campaigns in noisy water (issue 16): the
//! seeded water, the open-loop rollout against the plain simulator, the
//! controllers against each other, determinism across thread counts, the
//! replanning scenario's moving obstacles and tide, and the errors of bad fields.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::dynamics::simulate::{simulate, Integrator};
use boatsqp::dynamics::{Control, State};
use boatsqp::sqp::montecarlo::{
    monte_carlo, nominal_plan, run_many, run_once, summarize, wilson, Campaign, RunOutcome,
};
use boatsqp::sqp::noise::{Draws, NoiseSpec};
use boatsqp::sqp::rollout::{remaining_scenario, rollout, warm_start, Controller, Helm};
use boatsqp::sqp::tracking::{deviation, lqr_gains};
use boatsqp::sqp::verify::evaluate;
use boatsqp::sqp::{solve, solve_with_guess, Guess, Scenario, Transcription};

/// A short crossing (40 steps of 0.5 s, 20 m) in a 0.4 m/s cross current past a
/// pile and a boat that moves across the route.
fn crossing() -> Scenario {
    Scenario::from_json(
        r#"{
        "name": "short_crossing",
        "current": {"kind": "uniform", "vx": 0.4, "vy": 0.0},
        "start": [0, 0, 0, 0, 0, 0],
        "goal": [0, 20, 0, 0, 0, 0],
        "goal_tolerance": [0.2, 0.2, 0.1, 0.1, 0.1, 0.1],
        "horizon": {"steps": 40, "dt": 0.5},
        "limits": {"thrust": 10000.0, "thrust_angle": 1.2566370614359172},
        "obstacles": [
            {"shape": "circle", "center": [-5, 10], "radius": 2.0},
            {"shape": "circle", "center": [22, 14], "radius": 1.5, "velocity": [-1.0, 0.0]}
        ]
    }"#,
    )
    .expect("the test scenario is valid")
}

fn campaign(controller: Controller, runs: usize, sigma: f64) -> Campaign {
    Campaign {
        controller,
        runs,
        noise: NoiseSpec::with_sigma(sigma),
        seed: 3,
        ..Campaign::default()
    }
}

/// The outcomes without the wall times of the replans (which differ from
/// run to run).
fn timeless(outcomes: &[RunOutcome]) -> Vec<RunOutcome> {
    outcomes
        .iter()
        .cloned()
        .map(|mut o| {
            for r in &mut o.replans {
                r.millis = 0.0;
            }
            o
        })
        .collect()
}

/// With sigma = 0 and the open-loop controller, a rollout is exactly the
/// plain RK4 simulation of the plan's inputs; it departs from the
/// forward-Euler plan by the transcription's error, measured here.
#[test]
fn open_loop_without_noise_is_the_rk4_simulation_of_the_plan() {
    let sc = crossing();
    let plan = solve(&sc).expect("solves");
    assert!(plan.success, "{}", plan.message);
    let n = plan.inputs.len();
    let draws = Draws::new(&sc.current, &NoiseSpec::with_sigma(0.0), 0, 0, n, plan.dt);
    let r = rollout(&sc, &plan, &draws, &Controller::OpenLoop, 10, &[0.5; 6]).expect("rolls out");
    let inputs: Vec<Control> = plan.inputs.iter().map(|u| Control::from(*u)).collect();
    let sim = simulate(
        &sc.boat,
        &sc.current,
        &State::from(sc.start),
        &inputs,
        plan.dt,
        Integrator::Rk4 { substeps: 10 },
    )
    .expect("simulates");
    assert_eq!(r.states, sim.states);
    assert_eq!(r.inputs, inputs);
    // RK4 against forward Euler at dt = 0.5 s: the largest position gap
    // over the crossing (measured 1.80 m: docs/robustness.md)
    let gap = r
        .states
        .iter()
        .zip(&plan.states)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    eprintln!("open loop, sigma 0: largest RK4-vs-Euler position gap {gap:.3} m");
    assert!(gap > 0.1 && gap < 2.0, "gap {gap}");
}

#[test]
fn same_seed_same_statistics_on_one_and_two_threads() {
    let sc = crossing();
    let c = campaign(Controller::Mpc { replan_every: 2.0 }, 6, 0.1);
    let problem = sc.resolve().expect("resolves");
    let plan = boatsqp::sqp::montecarlo::nominal_plan(&sc, &c).expect("plans");
    let runs: Vec<u64> = (0..6).collect();
    let one = run_many(&problem, &plan, &c, &runs, Some(1), &|_| {}).expect("runs");
    let two = run_many(&problem, &plan, &c, &runs, Some(2), &|_| {}).expect("runs");
    assert_eq!(timeless(&one), timeless(&two));
    // and in chunks, in any order, as a cluster would run them
    let mut chunks = run_many(&problem, &plan, &c, &[4, 5, 0], Some(2), &|_| {}).expect("runs");
    chunks.extend(run_many(&problem, &plan, &c, &[1, 2, 3], Some(1), &|_| {}).expect("runs"));
    chunks.sort_by_key(|o| o.run);
    assert_eq!(timeless(&chunks), timeless(&one));
    let (s1, s2) = (summarize(&timeless(&one)), summarize(&timeless(&chunks)));
    assert_eq!(s1, s2);
    // another seed is other water
    let other = Campaign {
        seed: 4,
        ..c.clone()
    };
    let three = run_many(&problem, &plan, &other, &runs, Some(2), &|_| {}).expect("runs");
    assert_ne!(timeless(&three), timeless(&one));
}

#[test]
fn mpc_beats_lqr_beats_open_loop_in_noisy_water() {
    let sc = crossing();
    let rate = |controller| {
        let mc = monte_carlo(&sc, &campaign(controller, 12, 0.1), Some(2)).expect("runs");
        eprintln!("{:?}: {:?}", controller, mc.summary);
        mc.summary
    };
    let open = rate(Controller::OpenLoop);
    let lqr = rate(Controller::Lqr);
    let mpc = rate(Controller::Mpc { replan_every: 2.0 });
    assert!(mpc.successes > open.successes, "{mpc:?} {open:?}");
    assert!(mpc.goal_error[0] < open.goal_error[0]);
    assert!(lqr.goal_error[0] < open.goal_error[0]);
    assert!(mpc.replans > 0 && open.replans == 0 && lqr.replans == 0);
    assert_eq!(mpc.replans, 12 * 9, "replans at 2, 4, ..., 18 s");
    assert!(mpc.replan_iterations[0] >= 1.0);
}

/// The replanning scenario at `t0` sees each moving obstacle where the
/// original has it at `t0 + s`.
#[test]
fn replans_see_moving_obstacles_where_they_then_are() {
    let mut sc = crossing();
    sc.obstacles.push(
        serde_json::from_str(
            r#"{"shape": "circle", "center": [10, 10], "radius": 1.0, "path": [[0, 10, 10], [10, 0, 10], [20, 0, 0]]}"#,
        )
        .expect("obstacle"),
    );
    let x = State::from(sc.start);
    let t0 = 6.5;
    let rest = remaining_scenario(&sc, &x, t0, 17, 0.5, None);
    assert_eq!(rest.horizon.steps, 17);
    let (a, b) = (sc.resolve().expect("ok"), rest.resolve().expect("ok"));
    for (oa, ob) in a.obstacles.iter().zip(&b.obstacles) {
        for s in [0.0, 1.0, 4.5, 20.0] {
            let (pa, pb) = (oa.pose_at(t0 + s), ob.pose_at(s));
            assert!((pa.x - pb.x).abs() < 1e-12 && (pa.y - pb.y).abs() < 1e-12);
        }
    }
}

/// A replan `t0` seconds in sees the tide `t0` seconds on (the shipped
/// estuary: a tide over a grid with hourly frames).
#[test]
fn replans_see_the_tide_later() {
    let sc = Scenario::from_json(&check::scenario_text("estuary")).expect("loads");
    assert!(!sc.current.is_steady());
    let x = State::from(sc.start);
    for t0 in [90.0, 1800.0] {
        let rest = remaining_scenario(&sc, &x, t0, 50, sc.horizon.dt, None);
        for s in [0.0, 15.0, 60.0] {
            let (a, b) = (
                sc.current.velocity(sc.start[0], sc.start[1], t0 + s),
                rest.current.velocity(sc.start[0], sc.start[1], s),
            );
            assert!((a - b).norm() < 1e-9, "t0 {t0}, s {s}: {a:?} against {b:?}");
        }
        // and the water really changes over that time
        let (now, later) = (
            sc.current.velocity(sc.start[0], sc.start[1], 0.0),
            sc.current.velocity(sc.start[0], sc.start[1], t0),
        );
        assert!(
            (now - later).norm() > 1e-4,
            "t0 {t0}: the tide does not move"
        );
    }
}

/// The actuator keeps the scenario's rates, from `start_inputs`.
#[test]
fn the_actuator_keeps_the_rates() {
    let mut sc = crossing();
    common::with_outboard_rates(&mut sc);
    let plan = solve(&sc).expect("solves");
    let n = plan.inputs.len();
    let draws = Draws::new(&sc.current, &NoiseSpec::with_sigma(0.2), 1, 0, n, plan.dt);
    let r = rollout(&sc, &plan, &draws, &Controller::Lqr, 4, &[0.5; 6]).expect("rolls out");
    let mut prev = [0.0, 0.0];
    for u in &r.inputs {
        assert!((u[0] - prev[0]).abs() <= 4000.0 * plan.dt + 1e-9);
        assert!((u[1] - prev[1]).abs() <= 0.5 * plan.dt + 1e-12);
        prev = [u[0], u[1]];
    }
}

#[test]
fn wilson_interval() {
    let [lo, hi] = wilson(95, 100);
    assert!(
        (lo - 0.8883).abs() < 1e-4 && (hi - 0.9785).abs() < 1e-4,
        "{lo} {hi}"
    );
    assert!(wilson(0, 10)[0].abs() < 1e-12);
    assert!(wilson(10, 10)[1] > 0.9999);
}

#[test]
fn bad_fields_are_named() {
    let sc = crossing();
    let err = |c: Campaign| monte_carlo(&sc, &c, Some(1)).unwrap_err().to_string();
    let e = err(Campaign {
        runs: 0,
        ..Campaign::default()
    });
    assert!(e.contains("runs") && e.contains('0'), "{e}");
    let e = err(Campaign {
        noise: NoiseSpec::with_sigma(-0.1),
        ..Campaign::default()
    });
    assert!(e.contains("noise.sigma") && e.contains("-0.1"), "{e}");
    let e = err(Campaign {
        controller: Controller::Mpc { replan_every: 0.0 },
        ..Campaign::default()
    });
    assert!(e.contains("replan_every"), "{e}");
    let e = Controller::parse("pid", 2.0).unwrap_err().to_string();
    assert!(e.contains("controller") && e.contains("pid"), "{e}");
    let e = err(Campaign {
        aim: [0.0; 6],
        ..Campaign::default()
    });
    assert!(e.contains("aim[0]"), "{e}");
    let e = run_many(
        &sc.resolve().expect("ok"),
        &solve(&sc).expect("solves"),
        &Campaign::default(),
        &[0],
        Some(0),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("threads"), "{e}");
}

/// The public sailing functions check what the campaign's validation
/// checks for them (a Rust-API probe): substeps of usize::MAX sailed for
/// ever, a plan of dt 0 sailed nowhere without an error, a plan of
/// another step count was accepted, and run_once skipped the campaign's
/// validation (noise.modes 0 divided by zero).
#[test]
fn the_sailing_functions_name_bad_arguments() {
    let sc = crossing();
    let plan = solve(&sc).expect("solves");
    let draws = Draws::new(&sc.current, &NoiseSpec::default(), 0, 0, 40, 0.5);
    let sail = |plan: &boatsqp::sqp::SolveResult, substeps: usize| {
        rollout(
            &sc,
            plan,
            &draws,
            &Controller::OpenLoop,
            substeps,
            &[0.5; 6],
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    let e = sail(&plan, usize::MAX);
    assert!(e.contains("substeps") && e.contains("10000"), "{e}");
    let mut still = plan.clone();
    still.dt = 0.0;
    assert!(sail(&still, 10).contains("plan.dt"));
    let mut short = plan.clone();
    short.states.truncate(11);
    short.inputs.truncate(10);
    short.times.truncate(11);
    let e = sail(&short, 10);
    assert!(e.contains("plan.inputs") && e.contains("40 steps"), "{e}");
    let bad = Campaign {
        noise: NoiseSpec {
            modes: 0,
            ..NoiseSpec::default()
        },
        ..Campaign::default()
    };
    let e = run_once(&sc.resolve().expect("ok"), &plan, &bad, 0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("noise.modes"), "{e}");
}

fn shipped(name: &str) -> Scenario {
    Scenario::from_json(&check::scenario_text(name)).expect("loads")
}

/// A campaign of `runs` runs of `controller` at `sigma` with seed 0 (the
/// campaigns of docs/robustness.md).
fn shipped_campaign(controller: Controller, runs: usize, sigma: f64) -> Campaign {
    Campaign {
        controller,
        runs,
        noise: NoiseSpec::with_sigma(sigma),
        seed: 0,
        ..Campaign::default()
    }
}

/// Sail `plan` of `sc` with the plain forward-Euler LQR of
/// `tracking::lqr_gains` in nominal water (RK4, 10 substeps, saturated):
/// the end state.
fn euler_lqr_end(sc: &Scenario, plan: &boatsqp::sqp::SolveResult) -> State {
    let gains = lqr_gains(sc, plan);
    let lim = &sc.limits;
    let mut x = State::from(sc.start);
    for (k, g) in gains.iter().enumerate() {
        let mut u = Control::from(plan.inputs[k]) - g * deviation(&x, &State::from(plan.states[k]));
        u[0] = u[0].clamp(-lim.astern(), lim.thrust);
        u[1] = u[1].clamp(-lim.thrust_angle, lim.thrust_angle);
        let tr = simulate(
            &sc.boat,
            &sc.current,
            &x,
            &[u],
            plan.dt,
            Integrator::Rk4 { substeps: 10 },
        )
        .expect("simulates");
        x = tr.states[1];
    }
    x
}

/// In nominal water the LQR tracker arrives within the arrival tolerance
/// and without contact on the docking and the slalom; the plain
/// forward-Euler LQR on the same plan (what the rollouts used before)
/// ends outside it on the docking (lateral speed 0.23 m/s against 0.2).
#[test]
fn lqr_arrives_in_nominal_water() {
    for name in ["fig7_slip_docking", "fig6_upstream_slalom"] {
        let sc = shipped(name);
        let c = shipped_campaign(Controller::Lqr, 1, 0.0);
        let problem = sc.resolve().expect("resolves");
        let plan = nominal_plan(&sc, &c).expect("plans");
        assert!(plan.success, "{name}: {}", plan.message);
        let o = run_once(&problem, &plan, &c, 0).expect("runs");
        let tol = c.tolerance(&sc);
        eprintln!(
            "{name}: LQR goal errors {:?}, clearance {:?}",
            o.goal_errors, o.min_clearance
        );
        assert!(
            o.success,
            "{name}: {:?} against {tol:?}, clearance {:?}",
            o.goal_errors, o.min_clearance
        );
        if name == "fig7_slip_docking" {
            let end = euler_lqr_end(&c.planning_scenario(&sc), &plan);
            let miss = (0..6).any(|i| sc.goal[i].is_some_and(|g| (end[i] - g).abs() > tol[i]));
            assert!(miss, "{name}: the forward-Euler LQR arrives too: {end:?}");
        }
    }
}

/// The tracker's reference is a motion of the sailed model: its inputs,
/// within the limits, sailed by RK4 with the rollout's substeps in the
/// nominal water give its states exactly; and a rollout at sigma 0 under
/// LQR follows it (the commands are its inputs).
#[test]
fn the_trackers_reference_is_a_sailed_motion() {
    let sc = shipped("fig7_slip_docking");
    let c = shipped_campaign(Controller::Lqr, 1, 0.0);
    let planning = c.planning_scenario(&sc);
    let plan = nominal_plan(&sc, &c).expect("plans");
    let helm = Helm::new(&planning, &plan, &Controller::Lqr, 10, &c.tolerance(&sc)).expect("helm");
    let t = helm.tracker().expect("an LQR helm has a tracker");
    let lim = &planning.limits;
    for u in &t.inputs {
        assert!(
            u[0] >= -lim.astern() && u[0] <= lim.thrust && u[1].abs() <= lim.thrust_angle,
            "{u:?}"
        );
    }
    let sim = simulate(
        &sc.boat,
        &sc.current,
        &State::from(sc.start),
        &t.inputs,
        plan.dt,
        Integrator::Rk4 { substeps: 10 },
    )
    .expect("simulates");
    assert_eq!(sim.states, t.states);
    let n = plan.inputs.len();
    let draws = Draws::new(&sc.current, &NoiseSpec::with_sigma(0.0), 0, 0, n, plan.dt);
    let r = helm.sail(&draws).expect("sails");
    let gap = r
        .states
        .iter()
        .zip(&t.states)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(gap < 1e-9, "gap {gap}");
    // and it is not the plan: the plan is no motion of the sailed model
    let off = t
        .states
        .iter()
        .zip(&plan.states)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .fold(0.0, f64::max);
    assert!(off > 0.05, "reference off the plan by {off} m");
}

/// The runs of a campaign share one helm (one tracker): each outcome is
/// the one `run_once` gives alone.
#[test]
fn shared_helm_runs_as_run_once() {
    let sc = crossing();
    let c = campaign(Controller::Lqr, 3, 0.1);
    let problem = sc.resolve().expect("resolves");
    let plan = nominal_plan(&sc, &c).expect("plans");
    let many = run_many(&problem, &plan, &c, &[0, 1, 2], Some(2), &|_| {}).expect("runs");
    for o in &many {
        assert_eq!(o, &run_once(&problem, &plan, &c, o.run).expect("runs"));
    }
}

/// A campaign's plan and replans weigh each goal component's miss by one
/// over its arrival tolerance: the last replans of the slalom, which
/// cannot make the aimed tolerance, give up a little of everything rather
/// than 0.3 m/s of speed (with the solver's default goal weights none of
/// runs 0-9 arrived). One MPC run at sigma 0.01 arrives.
#[test]
fn mpc_replans_give_up_the_goal_by_the_arrival_tolerance() {
    let sc = shipped("fig6_upstream_slalom");
    let c = shipped_campaign(Controller::Mpc { replan_every: 2.0 }, 1, 0.01);
    let tol = c.tolerance(&sc);
    let w = c.planning_scenario(&sc).solver.goal_weights;
    for i in 0..6 {
        assert!((w[i] * tol[i] - 1.0).abs() < 1e-12, "{w:?} {tol:?}");
    }
    let problem = sc.resolve().expect("resolves");
    let plan = nominal_plan(&sc, &c).expect("plans");
    let o = run_once(&problem, &plan, &c, 0).expect("runs");
    eprintln!("fig6 MPC run 0: {:?}", o.goal_errors);
    assert!(o.success, "{:?} against {tol:?}", o.goal_errors);
}

/// A replan's warm start (`rollout::warm_start`): the shifted plan with
/// feedback from the measured state, a forward-Euler motion (defects zero
/// to rounding, where the shifted plan has the measured state's jump)
/// within the limits; the replan from it converges and the independent
/// checker verifies it. In backward-Euler scenarios the shifted plan is
/// used as it is.
#[test]
fn warm_started_replans_verify() {
    let sc = shipped("fig7_slip_docking");
    let plan = solve(&sc).expect("plans");
    assert!(plan.success, "{}", plan.message);
    let (n, dt) = (plan.inputs.len(), plan.dt);
    let (k0, between) = (n - 54, 4);
    // sail 4 steps from the plan's knot k0 through noisy water
    let mut short = plan.clone();
    short.states = plan.states[k0..=k0 + between].to_vec();
    short.inputs = plan.inputs[k0..k0 + between].to_vec();
    short.times = plan.times[k0..=k0 + between].to_vec();
    let sub = remaining_scenario(
        &sc,
        &State::from(plan.states[k0]),
        k0 as f64 * dt,
        between,
        dt,
        None,
    );
    let draws = Draws::new(
        &sub.current,
        &NoiseSpec::with_sigma(0.05),
        7,
        0,
        between,
        dt,
    );
    let sailed =
        rollout(&sub, &short, &draws, &Controller::OpenLoop, 10, &[0.5; 6]).expect("sails");
    let x = sailed.states[between];
    let k = k0 + between;
    let rest = remaining_scenario(&sc, &x, k as f64 * dt, n - k, dt, None);
    let shifted = Guess {
        states: plan.states[k..].iter().map(|s| State::from(*s)).collect(),
        inputs: plan.inputs[k..].iter().map(|u| Control::from(*u)).collect(),
        dt: None,
    };
    let g = warm_start(&rest, &shifted);
    let problem = rest.resolve().expect("resolves");
    let defect = |g: &Guess| {
        let mut states = g.states.clone();
        states[0] = x;
        evaluate(
            &problem,
            &states,
            &g.inputs,
            dt,
            Transcription::ForwardEuler,
            3.0,
            true,
        )
        .max_defect
    };
    assert_eq!(g.states[0], x);
    assert!(defect(&g) < 1e-9, "warm start defect {}", defect(&g));
    assert!(defect(&shifted) > 1e-4, "the jump: {}", defect(&shifted));
    let lim = &rest.limits;
    assert!(g
        .inputs
        .iter()
        .all(|u| u[0].abs() <= lim.thrust && u[1].abs() <= lim.thrust_angle));
    let r = solve_with_guess(&rest, Some(g)).expect("replans");
    assert!(r.success, "{}", r.message);
    let v = check::json(&serde_json::to_string(&rest).expect("serializes"));
    check::assert_verified(&v, &r.states, &r.inputs, r.dt);
    // another transcription: the shifted plan from the measured state
    let mut backward = rest.clone();
    backward.solver.transcription = Transcription::BackwardEuler;
    let b = warm_start(&backward, &shifted);
    assert_eq!(b.states[0], x);
    assert_eq!(b.states[1..], shifted.states[1..]);
    assert_eq!(b.inputs, shifted.inputs);
}

/// In the estuary's tidal water (200 steps of 1.5 s), nominal water: MPC
/// sails its last replan open loop for its final steps and misses by more
/// than a metre (the forward-Euler model's error over them); `mpc_lqr`
/// follows each replan with its LQR tracker and arrives, with the same
/// replans.
#[test]
fn mpc_tracked_by_lqr_arrives_where_open_loop_replans_miss() {
    let sc = shipped("estuary");
    let c = shipped_campaign(Controller::Mpc { replan_every: 2.0 }, 1, 0.0);
    let problem = sc.resolve().expect("resolves");
    let plan = nominal_plan(&sc, &c).expect("plans");
    assert!(plan.success, "{}", plan.message);
    let tol = c.tolerance(&sc);
    let tracked = Campaign {
        controller: Controller::MpcLqr { replan_every: 2.0 },
        ..c.clone()
    };
    // the two rollouts side by side (110 s one after the other, 84 s so)
    let (mpc, both) = rayon::join(
        || run_once(&problem, &plan, &c, 0).expect("runs"),
        || run_once(&problem, &plan, &tracked, 0).expect("runs"),
    );
    eprintln!(
        "mpc goal errors {:?}, mpc_lqr {:?} against {tol:?}",
        mpc.goal_errors, both.goal_errors
    );
    assert!(
        !mpc.success && mpc.goal_errors[0] > 1.0,
        "{:?}",
        mpc.goal_errors
    );
    assert!(both.success, "{:?} against {tol:?}", both.goal_errors);
    assert_eq!(both.replans.len(), mpc.replans.len());
    assert!(!both.replans.is_empty());
    assert_eq!(
        Controller::parse("mpc_lqr", 2.0).expect("parses"),
        tracked.controller
    );
    assert_eq!(tracked.controller.name(), "mpc_lqr");
    let e = Controller::parse("mpc_lqr", -1.0).unwrap_err().to_string();
    assert!(e.contains("replan_every"), "{e}");
}

/// Water far too wild for the RK4 substeps (sigma 100 m/s): the campaign
/// is an error that names the substeps, not NaN goal errors (which the
/// Python module read back as a parse error of `outcomes[0].goal_error`).
#[test]
fn a_motion_the_substeps_cannot_follow_is_an_error_naming_them() {
    let sc = crossing();
    let c = campaign(Controller::OpenLoop, 2, 100.0);
    let problem = sc.resolve().expect("resolves");
    let plan = nominal_plan(&sc, &c).expect("plans");
    let err = run_many(&problem, &plan, &c, &[0, 1], Some(1), &|_| {}).expect_err("diverges");
    let text = err.to_string();
    assert!(
        text.contains("substeps") && text.contains("finite"),
        "{text}"
    );
    // in calm water the same campaign runs
    let calm = campaign(Controller::OpenLoop, 2, 0.1);
    let plan = nominal_plan(&sc, &calm).expect("plans");
    let outcomes = run_many(&problem, &plan, &calm, &[0, 1], Some(1), &|_| {}).expect("runs");
    assert!(outcomes.iter().all(|o| o.goal_error.is_finite()));
}
