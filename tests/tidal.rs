//! Plans across a tidal turn (issue 15): the current reverses during the
//! horizon, the planner evaluates it at each knot's time `t_k = k dt`, and
//! the independent checker (`tests/check`, its own tidal and time-grid
//! fields) verifies the plan with the field at those times; an RK4
//! simulation of the plan's inputs in the same field stays near the plan.

#[path = "check/mod.rs"]
mod check;
mod common;

use boatsqp::dynamics::simulate::{simulate, Integrator};
use boatsqp::dynamics::{Constituent, Control, CurrentField, GridField, Interpolation, State};
use boatsqp::sqp::{solve, FreeTime, Scenario, SolveResult};
use check::Tol;
use common::{assert_converged, json_of, load, report};

/// Period of the synthetic tide, s: short enough that it turns within a
/// 75 s horizon (a real M2 tide takes 12.42 h; the planner only sees `s(t)`).
const PERIOD: f64 = 100.0;

/// How far the RK4 simulation of a plan's inputs may end up from the
/// plan's positions, m: the forward-Euler transcription at dt = 0.5 s
/// against a 10-substep RK4 over 75 s of open-loop sailing.
const SIMULATION_BOUND: f64 = 5.0;

/// A river flowing east at up to 1 m/s at t = 0, slack at t = 25 s, west at
/// t = 50 s: `s(t) = cos(2 pi t / PERIOD)` over a 160 m wide channel.
fn tide() -> CurrentField {
    CurrentField::Tidal {
        base: Box::new(river()),
        mean: 0.0,
        constituents: vec![Constituent {
            amplitude: 1.0,
            period: PERIOD,
            phase: 0.0,
        }],
    }
}

fn river() -> CurrentField {
    CurrentField::River {
        vmax: 1.0,
        half_width: 80.0,
        center: [0.0, 0.0],
        angle: std::f64::consts::FRAC_PI_2,
    }
}

/// Crossing the channel from the south bank to the north, past a buoy,
/// stopping at the goal, 150 steps of 0.5 s.
fn crossing(current: CurrentField) -> Scenario {
    let text = r#"{
        "name": "tidal_turn",
        "start": [0, -60, 0, 0, 0, 0],
        "goal": [0, 60, 0, 0, 0, 0],
        "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1],
        "horizon": {"steps": 150, "dt": 0.5},
        "obstacles": [{"shape": "circle", "center": [-8, 0], "radius": 4}],
        "costs": {"fuel": 0.0001},
        "solver": {"time_limit": 600}
    }"#;
    let mut sc = Scenario::from_json(text).expect("scenario loads");
    sc.current = current;
    sc
}

fn solved(sc: &Scenario) -> SolveResult {
    let r = solve(sc).expect("solve runs");
    assert_converged(&json_of(sc), &r);
    r
}

/// The east component of the current at the plan's knots, each at its time.
fn current_along(field: &CurrentField, r: &SolveResult) -> Vec<f64> {
    r.states
        .iter()
        .enumerate()
        .map(|(k, x)| field.velocity(x[0], x[1], k as f64 * r.dt).x)
        .collect()
}

/// Largest distance between the plan's positions and those of an RK4
/// simulation of its inputs in `field`.
fn simulated_gap(sc: &Scenario, field: &CurrentField, r: &SolveResult) -> f64 {
    let inputs: Vec<Control> = r.inputs.iter().map(|u| Control::from(*u)).collect();
    let start = State::from(r.states[0]);
    let sim = simulate(
        &sc.boat,
        field,
        &start,
        &inputs,
        r.dt,
        Integrator::Rk4 { substeps: 10 },
    )
    .expect("simulation runs");
    sim.states
        .iter()
        .zip(&r.states)
        .map(|(s, p)| ((s[0] - p[0]).powi(2) + (s[1] - p[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

#[test]
fn a_plan_across_a_tidal_turn_verifies_and_simulates_close() {
    check::self_test();
    let sc = crossing(tide());
    let r = solved(&sc);
    // the tide does turn under the boat: east early, west late
    let along = current_along(&sc.current, &r);
    let (lo, hi) = along
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    assert!(
        hi > 0.3 && lo < -0.3,
        "current along the plan from {lo} to {hi} m/s"
    );
    assert!(along[0] > 0.3, "flood at the start: {}", along[0]);

    // an RK4 simulation of the inputs in the same field stays near the plan
    let gap = simulated_gap(&sc, &sc.current, &r);
    eprintln!(
        "tidal turn: current along the plan {lo:.3} .. {hi:.3} m/s, RK4 {gap:.3} m from the plan"
    );
    assert!(gap <= SIMULATION_BOUND, "RK4 ends {gap:.2} m from the plan");
    // and the field's time matters: frozen at its t = 0 strength, the same
    // inputs sail elsewhere, and the checker finds the plan's dynamics wrong
    let frozen = CurrentField::Tidal {
        base: Box::new(river()),
        mean: 1.0,
        constituents: vec![],
    };
    let frozen_gap = simulated_gap(&sc, &frozen, &r);
    eprintln!("tidal turn: RK4 in the tide frozen at t = 0 ends {frozen_gap:.3} m from the plan");
    assert!(
        frozen_gap > 4.0 * SIMULATION_BOUND,
        "a frozen tide moves the simulation only {frozen_gap:.2} m"
    );
    let mut wrong = sc.clone();
    wrong.current = frozen;
    let rep = report(&json_of(&wrong), &r);
    assert!(
        !rep.verdict(Tol::default()).ok(),
        "the plan also verifies in a frozen tide:\n{}",
        rep.summary()
    );
}

/// Free final time in a tidal field: the knots move in time with `dt`, so
/// the linearization needs `d(current)/dt`; the plan verifies at the chosen `dt`.
#[test]
fn free_time_across_a_tidal_turn_verifies() {
    let mut sc = crossing(tide());
    sc.name = "tidal_turn_free_time".into();
    sc.horizon.free_time = Some(FreeTime {
        min_dt: 0.3,
        max_dt: 0.8,
    });
    sc.costs.time = 1.0;
    let r = solved(&sc);
    assert!(r.dt >= 0.3 && r.dt <= 0.8, "dt {}", r.dt);
    let gap = simulated_gap(&sc, &sc.current, &r);
    eprintln!(
        "tidal turn, free time: dt {:.4} s, RK4 {gap:.3} m from the plan",
        r.dt
    );
    // the Euler error grows with the step: the bound scales with dt / 0.5 s
    assert!(
        gap <= SIMULATION_BOUND * (r.dt / 0.5).max(1.0),
        "RK4 ends {gap:.2} m from the plan at dt {}",
        r.dt
    );
}

/// The same tide as a grid with frames every 5 s (Catmull-Rom in space and
/// time): the checker's own time-grid interpolation verifies the plan and
/// agrees with the planner's figures.
#[test]
fn a_plan_in_a_grid_with_frames_verifies() {
    let field = tide();
    let (origin, spacing, nx, ny) = ([-100.0, -100.0], [10.0, 10.0], 21, 21);
    let (time_step, nt) = (5.0, 17);
    let frames = |comp: usize| -> Vec<Vec<Vec<f64>>> {
        (0..nt)
            .map(|n| {
                (0..ny)
                    .map(|j| {
                        (0..nx)
                            .map(|i| {
                                let v = field.velocity(
                                    origin[0] + i as f64 * spacing[0],
                                    origin[1] + j as f64 * spacing[1],
                                    n as f64 * time_step,
                                );
                                v[comp]
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect()
    };
    let grid = CurrentField::Grid(GridField::in_time(
        origin,
        spacing,
        0.0,
        time_step,
        frames(0),
        frames(1),
        Interpolation::Bicubic,
    ));
    let mut sc = crossing(grid);
    sc.name = "tidal_turn_grid".into();
    let r = solved(&sc);
    let along = current_along(&sc.current, &r);
    let lo = along.iter().copied().fold(f64::MAX, f64::min);
    assert!(
        along[0] > 0.3 && lo < -0.3,
        "the gridded tide turns too: {} .. {lo}",
        along[0]
    );
}

/// The shipped estuary scenario (made by scripts/make_estuary.py from the
/// NetCDF sample in data/): a grid with hourly frames; solves and verifies.
#[test]
fn the_estuary_scenario_solves() {
    for name in check::TIDAL {
        let (mut sc, v) = load(name);
        assert!(
            !sc.current.is_steady(),
            "{name}: the current varies in time"
        );
        sc.solver.time_limit = 600.0;
        let r = solve(&sc).expect("solve runs");
        assert_converged(&v, &r);
    }
}
