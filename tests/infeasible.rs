//! Problems infeasible by construction return `infeasible` with the right
//! diagnosis, and (issue 17) the closest plan the boat can sail: the
//! checker verifies its dynamics, limits and clearances, the diagnosis
//! names only what a user can change (goal components, obstacles, the
//! horizon), and the scenario relaxed by the reported amounts solves.

#[path = "check/mod.rs"]
mod check;
mod common;
#[allow(dead_code)]
#[path = "../examples/shared/random.rs"]
mod random;

use boatsqp::sqp::{
    solve, InitialGuess, Scenario, SolveResult, SolveStatus, Violation, ViolationKind,
};
use common::{
    assert_claims, assert_converged, assert_verified, json_of, load, report, with_outboard_rates,
};

/// `r` is an infeasible verdict whose plan can be sailed: everything but
/// the goal verifies independently (clearances included), no diagnosis
/// entry names the dynamics or the limits, and `sc` relaxed by the
/// reported amounts solves.
fn sailable_and_relaxable(sc: &Scenario, r: &SolveResult) {
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    let rep = report(&json_of(sc), r);
    let but_goal = check::Tol {
        goal: f64::INFINITY,
        ..check::Tol::default()
    };
    let verdict = rep.verdict(but_goal);
    assert!(
        verdict.ok(),
        "{}: not sailable: {verdict}\n{}",
        sc.name,
        rep.summary()
    );
    assert_claims(&rep, r);
    assert!(!r.diagnosis.is_empty(), "{}: no diagnosis", sc.name);
    only_what_a_user_can_change(&sc.name, &r.diagnosis);
    let mut relaxed = r.relaxed_scenario(sc).expect("the result's own scenario");
    relaxed.solver.time_limit = 600.0;
    assert_ne!(&relaxed, sc, "{}: nothing relaxed", sc.name);
    let again = solve(&relaxed).expect("solve runs");
    assert_converged(&json_of(&relaxed), &again);
}

/// Every entry is a goal component, an obstacle, the horizon or a rate
/// limit that binds, with a finite positive amount; none names the
/// dynamics or the thrust limits.
fn only_what_a_user_can_change(name: &str, diagnosis: &[Violation]) {
    for v in diagnosis {
        assert!(
            matches!(
                v.kind,
                ViolationKind::Goal
                    | ViolationKind::Obstacle
                    | ViolationKind::Horizon
                    | ViolationKind::Rate
            ),
            "{name}: the diagnosis names what cannot be relaxed: {v:?}"
        );
        assert!(v.size.is_finite() && v.size > 0.0, "{name}: {v:?}");
    }
}

/// The goal entry of component `i`, if the diagnosis has one.
fn goal_miss(r: &SolveResult, i: usize) -> Option<f64> {
    r.diagnosis
        .iter()
        .find(|v| v.kind == ViolationKind::Goal && v.index == i)
        .map(|v| v.size)
}

fn solved(sc: &Scenario) -> SolveResult {
    solve(sc).expect("solve runs")
}

/// The shipped infeasible scenarios: the verdict comes after every start
/// ran once (without rate limits there is no second round with a wider
/// region), and the plan returned can be sailed.
#[test]
fn infeasible_shipped_scenarios_return_sailable_plans() {
    for name in check::INFEASIBLE {
        let (mut sc, _) = load(name);
        sc.solver.time_limit = 600.0;
        let r = solved(&sc);
        assert!(
            r.message.contains("starts ended infeasible;") && !r.message.contains("run again"),
            "{name}: {}",
            r.message
        );
        sailable_and_relaxable(&sc, &r);
    }
}

/// Under rate limits an infeasible verdict comes only after the starts
/// ran again with a wider trust region (crossing_uniform, infeasible
/// without rates too), and the plan returned keeps the rates.
#[test]
fn under_rate_limits_the_starts_run_again_before_a_verdict() {
    let (mut sc, _) = load("crossing_uniform");
    sc.solver.time_limit = 600.0;
    with_outboard_rates(&mut sc);
    let r = solved(&sc);
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(
        r.message
            .contains("and so did the starts run again with the trust weight at 1/100"),
        "{}",
        r.message
    );
    sailable_and_relaxable(&sc, &r);
}

/// From rest at the origin to `goal` in `steps` of 0.5 s, with `extra`
/// JSON members (obstacles, current).
fn scenario(goal: [f64; 6], steps: usize, extra: &str) -> Scenario {
    let g: Vec<String> = goal.iter().map(|v| v.to_string()).collect();
    let text = format!(
        r#"{{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [{}],
            "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1],
            "horizon": {{"steps": {steps}, "dt": 0.5}}{extra},
            "solver": {{"time_limit": 600}}}}"#,
        g.join(", ")
    );
    Scenario::from_json(&text).expect("valid")
}

#[test]
fn goal_out_of_reach_in_the_horizon() {
    // 400 m in 30 s needs 13 m/s; the boat's top speed is about 6 m/s
    let sc = scenario([0.0, 400.0, 0.0, 0.0, 0.0, 0.0], 60, "");
    let r = solved(&sc);
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(!r.success);
    // it falls short by a hundred metres or more, not by a rounding error
    let y = goal_miss(&r, 1).unwrap_or_else(|| panic!("no goal-y entry in {:?}", r.diagnosis));
    assert!(y > 100.0, "{:?}", r.diagnosis);
    // reported in a time comparable to a solve: a bounded number of iterations
    assert!(r.iterations < 500, "{} iterations", r.iterations);
    sailable_and_relaxable(&sc, &r);
    let rep = report(&json_of(&sc), &r);
    assert!(
        rep.goal_excess[1].is_some_and(|e| e > 100.0),
        "{}",
        rep.summary()
    );
}

/// A fixed horizon too short: the diagnosis says how long would do, and
/// the scenario with that horizon solves.
#[test]
fn horizon_too_short_names_the_horizon_that_solves() {
    for (y, steps) in [(150.0, 60), (90.0, 30)] {
        let sc = scenario([0.0, y, 0.0, 0.0, 0.0, 0.0], steps, "");
        let r = solved(&sc);
        sailable_and_relaxable(&sc, &r);
        let have = steps as f64 * 0.5;
        let need = r
            .feasible_horizon()
            .unwrap_or_else(|| panic!("{y} m in {have} s: no horizon in {:?}", r.diagnosis));
        assert!(need > have, "{need} <= {have}");
        assert!(r.message.contains("instead of"), "{}", r.message);
        let mut longer = sc.clone();
        longer.horizon.dt = need / steps as f64;
        let again = solved(&longer);
        assert_verified(&json_of(&longer), &again);
    }
}

/// A start that ends in a local minimum of the violation on a problem
/// that solves (the astern start alone, goal ahead): the horizon search
/// finds the scenario's own duration feasible, so the verdict is
/// overturned and the plan solved from the search's is returned,
/// verified. It was an "infeasible" verdict whose diagnosis read
/// "feasible with 20.0 s instead of 20.0 s"; at dt 2 s its closest plan
/// turned at 8780 rad/s.
#[test]
fn a_verdict_the_horizon_search_finds_wrong_is_overturned() {
    for (steps, dt) in [(40, 0.5), (10, 2.0)] {
        let text = format!(
            r#"{{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [5, 20, 0, 0, 0, 0],
                "goal_tolerance": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
                "horizon": {{"steps": {steps}, "dt": {dt}}},
                "obstacles": [{{"shape": "circle", "center": [-3, 10], "radius": 2}}],
                "solver": {{"time_limit": 600, "initial_guess": "astern"}}}}"#
        );
        let sc = Scenario::from_json(&text).expect("valid");
        let r = solved(&sc);
        assert_converged(&json_of(&sc), &r);
        assert!(r.message.contains("horizon search"), "{}", r.message);
        assert!(r.feasible_horizon().is_none(), "{:?}", r.diagnosis);
        assert_eq!(r.iterations, r.history.len(), "{}", r.message);
    }
}

/// The same problem at 2 s steps with too few iterations for the horizon
/// search: the verdict stands, and its closest plan is one a boat can
/// sail. The start's inputs sailed by forward Euler blew up (8780 rad/s)
/// and were returned as "sailable", and the relaxed scenario then asked
/// for a turn-rate tolerance of 8787 rad/s.
#[test]
fn a_closest_plan_never_blows_up() {
    let text = r#"{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [5, 20, 0, 0, 0, 0],
        "goal_tolerance": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
        "horizon": {"steps": 10, "dt": 2.0},
        "obstacles": [{"shape": "circle", "center": [-3, 10], "radius": 2}],
        "solver": {"time_limit": 600, "initial_guess": "astern", "max_iterations": 80}}"#;
    let sc = Scenario::from_json(text).expect("valid");
    let r = solved(&sc);
    sailable_and_relaxable(&sc, &r);
    let turn = r.states.iter().map(|x| x[5].abs()).fold(0.0, f64::max);
    assert!(turn < 10.0, "turns at {turn} rad/s");
}

/// Rate limits too tight to turn away from an obstacle on the way to the
/// goal: every plan toward the goal went 0.15 m into it ("no plan found
/// keeps clear"), though holding the start's inputs keeps clear. The
/// closest plan keeps clear, verified, and the relaxed scenario solves.
#[test]
fn under_tight_rates_the_closest_plan_keeps_clear_where_holding_still_does() {
    let text = r#"{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [5, 20, 0, 0, 0, 0],
        "goal_tolerance": [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
        "horizon": {"steps": 15, "dt": 1.5},
        "limits": {"thrust_rate": 300, "thrust_angle_rate": 0.02}, "start_inputs": [0, 0],
        "obstacles": [{"shape": "circle", "center": [-3, 10], "radius": 2}],
        "solver": {"time_limit": 600}}"#;
    let sc = Scenario::from_json(text).expect("valid");
    let r = solved(&sc);
    sailable_and_relaxable(&sc, &r);
    assert!(
        !r.diagnosis
            .iter()
            .any(|v| v.kind == ViolationKind::Obstacle),
        "{:?}",
        r.diagnosis
    );
}

/// A goal velocity the boat cannot hold against the current: no horizon
/// helps, only the velocity is given up.
#[test]
fn goal_velocity_against_a_current_the_boat_cannot_hold() {
    // 3 m/s up against 4 m/s down: 7 m/s through the water, above top speed
    let current = r#", "current": {"kind": "uniform", "vx": 0, "vy": -4}"#;
    let sc = scenario([0.0, 40.0, 0.0, 0.0, 3.0, 0.0], 60, current);
    let r = solved(&sc);
    sailable_and_relaxable(&sc, &r);
    assert!(goal_miss(&r, 4).is_some(), "{:?}", r.diagnosis);
    assert_eq!(r.feasible_horizon(), None, "{:?}", r.diagnosis);
}

/// A rectangle obstacle as JSON.
fn rect(c: [f64; 2], he: [f64; 2], angle: f64) -> String {
    format!(
        r#"{{"shape": "rectangle", "center": [{}, {}], "half_extents": [{}, {}], "angle": {angle}}}"#,
        c[0], c[1], he[0], he[1]
    )
}

/// A closed box of four walls `t` thick around `(cx, cy)`, `w x h` inside.
fn closed_box(cx: f64, cy: f64, w: f64, h: f64, t: f64) -> String {
    let (a, b) = (0.5 * w + 0.5 * t, 0.5 * h + 0.5 * t);
    let walls = [
        rect([cx, cy - b], [a + 0.5 * t, 0.5 * t], 0.0),
        rect([cx, cy + b], [a + 0.5 * t, 0.5 * t], 0.0),
        rect([cx - a, cy], [0.5 * t, b + 0.5 * t], 0.0),
        rect([cx + a, cy], [0.5 * t, b + 0.5 * t], 0.0),
    ];
    format!(r#", "obstacles": [{}]"#, walls.join(", "))
}

/// `r` keeps clear of every obstacle and gives up goal position instead.
fn clear_and_short_of_the_goal(sc: &Scenario, r: &SolveResult) {
    sailable_and_relaxable(sc, r);
    assert!(
        r.diagnosis
            .iter()
            .all(|v| v.kind != ViolationKind::Obstacle),
        "{}: {:?}",
        sc.name,
        r.diagnosis
    );
    assert!(
        goal_miss(r, 0).is_some() || goal_miss(r, 1).is_some(),
        "{}: {:?}",
        sc.name,
        r.diagnosis
    );
}

#[test]
fn goal_behind_a_closed_wall() {
    // boxes of different places, sizes and wall thicknesses around the goal
    for (cx, cy, w, h, t) in [
        (0.0, 40.0, 20.0, 18.0, 2.0),
        (15.0, 35.0, 14.0, 16.0, 0.5),
        (-25.0, 45.0, 26.0, 12.0, 3.0),
    ] {
        let mut sc = scenario(
            [cx, cy, 0.0, 0.0, 0.0, 0.0],
            60,
            &closed_box(cx, cy, w, h, t),
        );
        sc.name = format!("box_{cx}_{cy}_{w}x{h}_{t}");
        sc.validate().expect("the goal itself is free");
        let r = solved(&sc);
        clear_and_short_of_the_goal(&sc, &r);
        // it gets as near as the box lets it: within a hull's reach of
        // the wall, not stopped somewhere on the way
        let miss = goal_miss(&r, 0)
            .unwrap_or(0.0)
            .hypot(goal_miss(&r, 1).unwrap_or(0.0));
        let reach = 0.5 * w.max(h) + t + 2.5 + 3.0;
        assert!(
            miss < reach,
            "{}: missed by {miss} m: {:?}",
            sc.name,
            r.diagnosis
        );
    }
}

#[test]
fn goal_behind_a_wall_across_the_way() {
    // walls far longer than the boat can go round in the horizon, at
    // different places, angles and thicknesses
    for (y, angle, thick) in [(25.0, 0.1, 2.0), (15.0, -0.3, 0.2), (32.0, 0.0, 6.0)] {
        let wall = format!(
            r#", "obstacles": [{}]"#,
            rect([0.0, y], [400.0, 0.5 * thick], angle)
        );
        let mut sc = scenario([10.0, 50.0, 0.0, 0.0, 0.0, 0.0], 60, &wall);
        sc.name = format!("wall_{y}_{angle}_{thick}");
        let r = solved(&sc);
        clear_and_short_of_the_goal(&sc, &r);
    }
}

#[test]
fn goal_in_a_pocket_of_polygons() {
    let pocket = r#", "obstacles": [
        {"shape": "polygon", "points": [[8, 28], [52, 30], [50, 33], [10, 32]]},
        {"shape": "polygon", "points": [[10, 58], [50, 57], [52, 62], [8, 61]]},
        {"shape": "polygon", "points": [[8, 26], [12, 27], [13, 63], [9, 63]]},
        {"shape": "polygon", "points": [[48, 28], [53, 27], [54, 63], [49, 63]]}]"#;
    let sc = scenario([30.0, 45.0, 0.0, 0.0, 0.0, 0.0], 80, pocket);
    let r = solved(&sc);
    clear_and_short_of_the_goal(&sc, &r);
}

/// A current stronger than the boat sweeps it onto a wall: no plan keeps
/// clear, so the plan can still be sailed but goes into the wall, and the
/// diagnosis says which obstacle, at which knots and how deep.
#[test]
fn no_plan_clears_the_obstacle_the_diagnosis_says_which_and_where() {
    let extra = format!(
        r#", "current": {{"kind": "uniform", "vx": 0, "vy": -8}}, "obstacles": [{}]"#,
        rect([0.0, -30.0], [200.0, 2.0], 0.0)
    );
    let sc = scenario([0.0, 40.0, 0.0, 0.0, 0.0, 0.0], 60, &extra);
    let r = solved(&sc);
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    only_what_a_user_can_change(&sc.name, &r.diagnosis);
    let rep = report(&json_of(&sc), &r);
    let sailable = check::Tol {
        goal: f64::INFINITY,
        clearance: f64::INFINITY,
        between: f64::INFINITY,
        ..check::Tol::default()
    };
    assert!(rep.verdict(sailable).ok(), "{}", rep.summary());
    assert_claims(&rep, &r);
    let wall = r
        .diagnosis
        .iter()
        .find(|v| v.kind == ViolationKind::Obstacle)
        .unwrap_or_else(|| panic!("no obstacle entry: {:?}", r.diagnosis));
    assert_eq!(wall.index, 0);
    assert!(
        wall.knots[0] <= wall.knots[1] && wall.knots[1] <= 60,
        "{wall:?}"
    );
    // the depth it reports is the checker's, at the knots it names
    let depth = -rep.min_distance().expect("an obstacle");
    assert!(
        wall.size >= depth - 1e-6,
        "{wall:?} vs checker depth {depth}"
    );
    assert!(wall.message.contains("obstacles[0]"), "{}", wall.message);
}

/// The goal weights decide what is given up: weighing velocity far above
/// position gives up more position and less velocity than the default.
#[test]
fn goal_weights_decide_what_is_given_up() {
    let mut sc = scenario([0.0, 150.0, 0.0, 0.0, 0.0, 0.0], 60, "");
    let default = solved(&sc);
    sc.solver.goal_weights = [1.0, 1.0, 1.0, 100.0, 100.0, 100.0];
    let velocity_first = solved(&sc);
    sailable_and_relaxable(&sc, &velocity_first);
    let (pd, pv) = (
        goal_miss(&default, 1).unwrap_or(0.0),
        goal_miss(&velocity_first, 1).unwrap_or(0.0),
    );
    let (vd, vv) = (
        goal_miss(&default, 4).unwrap_or(0.0),
        goal_miss(&velocity_first, 4).unwrap_or(0.0),
    );
    assert!(
        pv > pd && vv < vd,
        "position {pd} -> {pv}, velocity {vd} -> {vv}"
    );
}

#[test]
fn goal_weights_are_validated() {
    for (i, bad) in [(0, -1.0), (3, 0.0), (5, f64::NAN)] {
        let mut sc = scenario([0.0, 40.0, 0.0, 0.0, 0.0, 0.0], 60, "");
        sc.solver.goal_weights[i] = bad;
        let err = solve(&sc).expect_err("bad weight").to_string();
        assert!(err.contains(&format!("solver.goal_weights[{i}]")), "{err}");
        let shown = if bad.is_nan() {
            "NaN".to_string()
        } else {
            format!("{bad}")
        };
        assert!(err.contains(&shown), "{err}");
    }
}

/// Infeasible by a hair: fuel_whirlpool with its goal vy tolerance widened
/// from 0.1 to 0.65 m/s, which the boat still misses by a few centimetres
/// a second. A costed run enters the optimality phase within 0.1 of
/// feasible (`OPTIMALITY_FROM`); there the cost settles while the miss
/// stays, and without the fall back to the feasibility phase every start
/// ran to its share of the iteration limit (tried: max_iterations after
/// 500). The verdict is infeasible, with the miss named and a plan that
/// can be sailed.
#[test]
fn a_goal_missed_by_a_hair_is_still_an_infeasible_verdict() {
    let (mut sc, _) = load("fuel_whirlpool");
    sc.goal_tolerance[4] = 0.65;
    sc.solver.time_limit = 600.0;
    let r = solved(&sc);
    sailable_and_relaxable(&sc, &r);
    let miss = goal_miss(&r, 4).expect("the vy miss is named");
    assert!(miss > 0.0 && miss < 0.1, "vy missed by {miss}");
}

/// A costed search that a limit cut short still returns a plan the boat
/// can sail. harbour_5 of seed 7 (`examples/benchmark.rs`' harbour family:
/// a pointed hull among piers and islands) raced from the obstacle-aware
/// and straight-line starts within 150 iterations: the obstacle-aware
/// start ends on an infeasible verdict, the straight line spends its
/// share, and the astern start is not tried. The result says
/// `max_iterations`; its plan was the verdict's minimum-violation point
/// (defects of 1e-4, inside an island) and is now the closest plan the
/// boat can sail: only the goal is given up.
#[test]
fn a_costed_search_cut_short_returns_a_sailable_plan() {
    let mut sc = random::harbour_problems(7, 6).pop().expect("drawn");
    assert!(sc.costs.any(), "{:?}", sc.costs);
    sc.solver.costed_starts = vec![InitialGuess::ObstacleAware, InitialGuess::StraightLine];
    sc.solver.max_iterations = 150;
    let r = solved(&sc);
    assert_eq!(r.status, SolveStatus::MaxIterations, "{}", r.message);
    let rep = report(&json_of(&sc), &r);
    let but_goal = check::Tol {
        goal: f64::INFINITY,
        ..check::Tol::default()
    };
    let verdict = rep.verdict(but_goal);
    assert!(verdict.ok(), "not sailable: {verdict}\n{}", rep.summary());
    assert_claims(&rep, &r);
    assert!(!r.diagnosis.is_empty(), "{}", r.message);
    only_what_a_user_can_change(&sc.name, &r.diagnosis);
}

/// A current the boat cannot stem at a step forward Euler cannot follow
/// (15 m/s across reference_default at dt 0.5 s): the closest plan's
/// sailed candidates leave the finite numbers, and the plan returned is
/// the finite minimum-violation one with a diagnosis, not NaN states
/// (which no result file could hold).
#[test]
fn a_closest_plan_is_never_made_of_non_finite_numbers() {
    let mut v = check::json(&check::scenario_text("reference_default"));
    v["current"] = serde_json::json!({"kind": "uniform", "vx": 15.0, "vy": 0.0});
    let sc = Scenario::from_json(&v.to_string()).expect("loads");
    let r = solve(&sc).expect("solve runs");
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(
        r.states.iter().flatten().all(|x| x.is_finite()),
        "{}",
        r.message
    );
    assert!(r.inputs.iter().flatten().all(|x| x.is_finite()));
    assert!(r.max_defect.is_finite() && !r.diagnosis.is_empty());
    assert!(
        r.diagnosis.iter().all(|d| d.size.is_finite()),
        "{:?}",
        r.diagnosis
    );
}
