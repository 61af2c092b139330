//! Limits and extremes: the time limit and the iteration limit are honoured,
//! and extreme problems (a current the boat cannot beat, N = 1 and N = 2000,
//! dt of 0.01 s and 10 s, an obstacle over the start, far from the origin,
//! hundreds of obstacles) end cleanly: a verified success, a failure with a
//! diagnosis, or an error; never a panic, a hang, or a success whose
//! trajectory an independent check rejects.
//!
//! Time bounds here are correctness bounds (the solver stops when told),
//! generous enough for a loaded 2-core machine, not speed claims.

#[path = "../../../tests/check/mod.rs"]
mod check;
mod robustness_support;

use std::time::{Duration, Instant};

use boat_sqp::scenario::{Obstacle, ObstacleShape};
use boat_sqp::{InitialGuess, PlanError, Scenario, SolveResult, SolveStatus, ViolationKind};
use robustness_support::{
    assert_clean, assert_same_result, on_threads, shipped, watched_solve, Outcome,
};

/// Solve under the watchdog; a panic or a hang fails the test naming the scenario.
fn solve_watched(sc: &Scenario) -> (Result<SolveResult, PlanError>, f64) {
    let wait = Duration::from_secs_f64(sc.solver.time_limit + 120.0);
    match watched_solve(sc, wait) {
        Outcome::Returned(r, secs) => (*r, secs),
        Outcome::Panicked(msg) => panic!("solve panicked: {msg}\n{}", sc.to_json()),
        Outcome::Hung => panic!("solve hung for {wait:?}\n{}", sc.to_json()),
    }
}

/// Solve, expecting a result (not an error), and check that it is clean.
fn solve_clean(sc: &Scenario) -> (SolveResult, f64) {
    let (r, secs) = solve_watched(sc);
    let r = r.unwrap_or_else(|e| panic!("solve failed: {e}\n{}", sc.to_json()));
    assert_clean(sc, &r);
    (r, secs)
}

/// A shipped scenario whose only bound is `max_iterations` (a 600 s time
/// limit that these tests never reach), so that the outcome is deterministic.
fn iteration_bound(name: &str, max_iterations: usize) -> Scenario {
    let mut sc = shipped(name);
    sc.solver.time_limit = 600.0;
    sc.solver.max_iterations = max_iterations;
    sc
}

fn straight(sc: &mut Scenario) {
    sc.solver.initial_guess = InitialGuess::StraightLine;
}

fn circle(center: [f64; 2], radius: f64) -> Obstacle {
    Obstacle {
        shape: ObstacleShape::Circle,
        center: Some(center),
        radius: Some(radius),
        half_extents: None,
        angle: None,
        points: None,
        velocity: None,
        path: None,
    }
}

/// A short, cost-free move north that converges in a few iterations.
fn short_move() -> Scenario {
    Scenario::from_json(
        r#"{"name": "short_move", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 30, 0, 0, 0, 0],
            "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1],
            "horizon": {"steps": 60, "dt": 0.5}}"#,
    )
    .expect("valid")
}

// ------------------------------------------------------------ limits

#[test]
fn time_limit_is_honoured() {
    // harbor_polygons needs ~140 iterations (~3 s); give it 0.25 s (from the
    // straight line it gives up as infeasible after 27 iterations, ~0.4 s)
    for guess in [
        InitialGuess::Auto,
        InitialGuess::StraightLine,
        InitialGuess::ObstacleAware,
        InitialGuess::TwoPhase,
    ] {
        let mut sc = shipped("harbor_polygons");
        sc.solver.time_limit = 0.25;
        sc.solver.max_iterations = 100_000;
        sc.solver.initial_guess = guess;
        let t0 = Instant::now();
        let (r, _) = solve_clean(&sc);
        let wall = t0.elapsed().as_secs_f64();
        let slowest = r
            .history
            .iter()
            .map(|h| h.subproblem_time)
            .fold(0.0, f64::max);
        eprintln!(
            "time_limit 0.25 s, {guess:?}: status {:?}, wall {wall:.3} s (overrun {:.3} s), \
             solve_time {:.3} s, {} iterations, slowest subproblem {slowest:.3} s",
            r.status,
            wall - 0.25,
            r.solve_time,
            r.iterations
        );
        assert_eq!(r.status, SolveStatus::TimeLimit, "{guess:?}: {}", r.message);
        assert!(wall < 0.25 + 2.0, "{guess:?}: {wall} s for a 0.25 s limit");
        assert!(r.solve_time <= wall + 1e-3);
        assert!(r.iterations >= 1, "{guess:?}: no iteration in 0.25 s");
    }
}

/// A limit too small for even the first start: no panic, no hang, and no
/// success.
#[test]
fn tiny_time_limit_ends_cleanly() {
    let mut sc = shipped("harbor_polygons");
    sc.solver.time_limit = 1e-6;
    let t0 = Instant::now();
    let (r, _) = solve_watched(&sc);
    let wall = t0.elapsed().as_secs_f64();
    assert!(wall < 2.0, "{wall} s for a 1 us limit");
    match r {
        Ok(r) => {
            assert_clean(&sc, &r);
            assert!(!r.success);
        }
        Err(e) => panic!("expected a time_limit result, got {e:?}"),
    }
}

#[test]
fn tiny_time_limit_returns_a_time_limit_result() {
    let mut sc = shipped("harbor_polygons");
    sc.solver.time_limit = 1e-6;
    let (r, _) = solve_clean(&sc);
    assert_eq!(r.status, SolveStatus::TimeLimit, "{}", r.message);
    assert!(!r.success);
    assert_eq!(r.states.len(), sc.horizon.steps + 1);
}

/// `max_iterations` bounds the subproblems of the whole solve: restoration
/// steps, the still-water phase of `two_phase` and every start of `auto`.
#[test]
fn max_iterations_is_honoured_exactly() {
    for (guess, limit) in [
        (InitialGuess::StraightLine, 1),
        (InitialGuess::StraightLine, 7),
        (InitialGuess::ObstacleAware, 7),
        (InitialGuess::ObstacleAware, 12),
        (InitialGuess::TwoPhase, 1),
        (InitialGuess::TwoPhase, 7),
        (InitialGuess::TwoPhase, 30),
    ] {
        let mut sc = iteration_bound("harbor_polygons", limit);
        sc.solver.initial_guess = guess;
        let (r, _) = solve_clean(&sc);
        assert_eq!(
            r.status,
            SolveStatus::MaxIterations,
            "{guess:?}: {}",
            r.message
        );
        assert_eq!(r.iterations, limit, "{guess:?}");
        // every subproblem is in the history, restoration and phase 1 included
        assert_eq!(r.history.len(), limit, "{guess:?}");
        assert!(
            r.message
                .contains(&format!("iteration limit of {limit} reached")),
            "{}",
            r.message
        );
    }
    // auto on a costed problem: its three first starts share the limit
    // (3 + 2 + 2), and the two-phase start is reported as not tried
    let sc = iteration_bound("harbor_polygons", 7);
    let (r, _) = solve_clean(&sc);
    assert_eq!(r.iterations, 7, "{}", r.message);
    // the returned start is the first (obstacle-aware), which had 7 / 3 + 1
    assert_eq!(r.history.len(), 3, "{}", r.message);
    assert_eq!(r.status, SolveStatus::MaxIterations, "{}", r.message);
    assert!(
        r.message
            .contains("the two_phase start was not tried: the iteration limit was spent"),
        "{}",
        r.message
    );
    // auto on a cost-free problem that its first start cannot solve in 5
    let sc = iteration_bound("fig4_whirlpool", 5);
    let (r, _) = solve_clean(&sc);
    assert_eq!(r.iterations, 5, "{}", r.message);
    assert!(!r.success);
    assert!(
        r.message.contains(
            "the straight_line and two_phase starts were not tried: the iteration limit was spent"
        ),
        "{}",
        r.message
    );
}

/// The iterations the planner keeps back for a feasibility restoration
/// near its limit (`RESTORE_STEPS`).
const RESTORE_RESERVE: usize = 8;

/// Feasibility-restoration steps count against `max_iterations` and are in
/// the history: harbor_polygons from the obstacle-aware guess converges
/// with one restoration step.
#[test]
fn restoration_steps_count_against_the_limit() {
    let mut sc = shipped("harbor_polygons");
    sc.solver.time_limit = 600.0;
    sc.solver.initial_guess = InitialGuess::ObstacleAware;
    let (full, _) = solve_clean(&sc);
    let restored = full
        .history
        .iter()
        .filter(|h| h.subproblem_status.contains("restoration"))
        .count();
    assert!(full.success, "{}", full.message);
    assert!(restored >= 1, "no restoration step: {}", full.message);
    assert_eq!(full.iterations, full.history.len());
    // with that many iterations or fewer, never more than the limit, each
    // in the history; with the limit it needs and the restoration's reserve
    // on top, the same plan (at the limit it needs the reserve bites
    // earlier: since session 23 the run goes on once from a plan restored
    // at its stopping test, 8 iterations before its end)
    let ample = full.iterations + RESTORE_RESERVE;
    for limit in [
        ample,
        full.iterations,
        full.iterations - 1,
        full.iterations / 2,
    ] {
        sc.solver.max_iterations = limit;
        let (r, _) = solve_clean(&sc);
        eprintln!(
            "limit {limit}: {:?} success {} in {} iterations: {}",
            r.status, r.success, r.iterations, r.message
        );
        assert!(r.iterations <= limit, "{} > {limit}", r.iterations);
        assert_eq!(r.iterations, r.history.len());
        if limit == ample {
            assert!(r.success, "limit {limit}: {}", r.message);
            assert_eq!(r.states, full.states);
        }
    }
}

/// An infeasible verdict from one chosen start says that it is one start's:
/// crossing_uniform has no solution (its goal velocity cannot be met), so
/// from the paper's straight line alone it ends infeasible, and says that
/// only this start was tried.
#[test]
fn a_single_start_verdict_says_so() {
    let mut sc = shipped("crossing_uniform");
    sc.solver.time_limit = 600.0;
    sc.solver.initial_guess = InitialGuess::StraightLine;
    let (r, _) = solve_clean(&sc);
    assert_eq!(r.status, SolveStatus::Infeasible, "{}", r.message);
    assert!(
        r.message.contains("only this start was tried"),
        "{}",
        r.message
    );
    // a solved problem under auto says nothing of the kind
    let mut sc = shipped("fig4_uniform");
    sc.solver.initial_guess = InitialGuess::Auto;
    let (r, _) = solve_clean(&sc);
    assert!(r.success, "{}", r.message);
    assert!(!r.message.contains("only this start"), "{}", r.message);
}

/// Without a solution, a limit that cut the search short is the status, not
/// the verdict of an earlier start: crossing_uniform has no solution, so its
/// obstacle-aware start ends infeasible, and a limit just above its
/// iterations cuts the next start short.
#[test]
fn auto_reports_the_limit_that_cut_its_starts_short() {
    let mut sc = shipped("crossing_uniform");
    sc.solver.time_limit = 600.0;
    sc.solver.initial_guess = InitialGuess::ObstacleAware;
    let (first, _) = solve_clean(&sc);
    assert_eq!(first.status, SolveStatus::Infeasible, "{}", first.message);
    // the start's own iterations, without the closest plan the verdict then gets
    let after = first
        .history
        .iter()
        .filter(|h| h.subproblem_status.contains("closest plan"))
        .count();
    assert!(after > 0, "no closest-plan steps in the history");
    let own = first.iterations - after;
    sc.solver.initial_guess = InitialGuess::Auto;
    sc.solver.max_iterations = own + 3;
    let (r, _) = solve_clean(&sc);
    assert!(!r.success, "{}", r.message);
    assert_eq!(r.iterations, own + 3, "{}", r.message);
    assert_eq!(r.status, SolveStatus::MaxIterations, "{}", r.message);
    assert!(
        r.message
            .contains("the two_phase start was not tried: the iteration limit was spent"),
        "{}",
        r.message
    );
    // the first start's diagnosis is kept (the verdict alone goes on to
    // the closest plan, which may give up a little of other components
    // instead): both name the goal vy
    let names_vy = |d: &[boat_sqp::Violation]| {
        d.iter()
            .any(|v| v.kind == ViolationKind::Goal && v.index == 4)
    };
    assert!(names_vy(&r.diagnosis), "{:?}", r.diagnosis);
    assert!(names_vy(&first.diagnosis), "{:?}", first.diagnosis);
}

/// Costed `auto` runs its starts side by side: one thread or two, the same
/// result, bit for bit, also when the iteration limit cuts them short
/// (each start has a fixed share of the iterations; tests/race.rs checks
/// the same for the dropped starts).
#[test]
fn costed_auto_is_the_same_on_one_thread_and_two() {
    let sc = iteration_bound("distance_obstacles", 60);
    let on = |threads: usize| on_threads(threads, || solve_clean(&sc).0);
    assert_same_result(&on(1), &on(2));
}

/// A cancelled token stops the solve within one subproblem, whichever the guess.
#[test]
fn cancel_token_stops_a_solve() {
    use boat_sqp::{solve_cancellable, CancelToken};
    for guess in [
        InitialGuess::Auto,
        InitialGuess::ObstacleAware,
        InitialGuess::TwoPhase,
    ] {
        // already cancelled: nothing is solved
        let mut sc = shipped("harbor_polygons");
        sc.solver.initial_guess = guess;
        let token = CancelToken::new();
        token.cancel();
        let r = solve_cancellable(&sc, None, &token).expect("valid scenario");
        assert_eq!(r.status, SolveStatus::Cancelled, "{guess:?}: {}", r.message);
        assert_eq!(r.iterations, 0, "{guess:?}");
        assert!(!r.success);
        assert_eq!(r.states.len(), sc.horizon.steps + 1);
        // cancelled from another thread while solving: the wait doubles
        // where a loaded machine had not finished the first iteration yet
        // (the race builds its starts first), in steps small against the
        // solve (about a second now), so that the first wait that sees an
        // iteration comes before the solve ends
        sc.solver.time_limit = 600.0;
        sc.solver.max_iterations = 100_000;
        let (r, after) = [50, 100, 200, 400, 800, 1600, 3200]
            .into_iter()
            .map(|ms| cancelled_after(&sc, Duration::from_millis(ms)))
            .find(|(r, _)| r.iterations >= 1 || r.status != SolveStatus::Cancelled)
            .expect("some wait lets an iteration finish");
        let slowest = r
            .history
            .iter()
            .map(|h| h.subproblem_time)
            .fold(0.0, f64::max);
        eprintln!(
            "{guess:?}: cancelled after {} iterations, returned {after:.3} s after the flag (slowest subproblem {slowest:.3} s): {}",
            r.iterations, r.message
        );
        // harbor_polygons takes about a second: the cancel came first
        assert_eq!(r.status, SolveStatus::Cancelled, "{guess:?}: {}", r.message);
        assert!(r.iterations >= 1, "{guess:?}");
        assert!(r.message.contains("cancelled"), "{}", r.message);
        // a correctness bound (the flag is honoured), not a speed claim
        assert!(after < 5.0, "{guess:?}: {after} s after the flag");
    }
}

/// `sc` solved on another thread and cancelled after `wait`: the result
/// and the seconds from the flag to the return.
fn cancelled_after(sc: &Scenario, wait: Duration) -> (SolveResult, f64) {
    use boat_sqp::{solve_cancellable, CancelToken};
    let token = CancelToken::new();
    let remote = token.clone();
    let sc = sc.clone();
    let solver = std::thread::spawn(move || solve_cancellable(&sc, None, &remote));
    std::thread::sleep(wait);
    let t_cancel = Instant::now();
    token.cancel();
    let r = solver.join().expect("no panic").expect("valid scenario");
    (r, t_cancel.elapsed().as_secs_f64())
}

/// The time limit bounds the construction of the obstacle-aware guess: a
/// grid search around a thousand static obstacles in the way.
#[test]
fn time_limit_covers_the_guess() {
    let mut sc = short_move();
    sc.goal[1] = Some(400.0);
    sc.horizon.steps = 100;
    sc.horizon.dt = 4.0;
    // large discs over the route's box (a fine grid, each disc covering
    // thousands of cells), clear of the start and the goal
    let mut state: u64 = 99;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    while sc.obstacles.len() < 6000 {
        let (x, y) = (next() * 600.0 - 300.0, next() * 500.0 - 50.0);
        let r = 20.0 + 60.0 * next();
        if x.hypot(y) < r + 10.0 || x.hypot(y - 400.0) < r + 10.0 {
            continue;
        }
        sc.obstacles.push(circle([x, y], r));
    }
    sc.validate().expect("valid");
    let problem = sc.resolve().expect("valid");
    let t0 = Instant::now();
    let _ = boat_sqp::guess::obstacle_aware(&problem);
    let unbounded = t0.elapsed().as_secs_f64();
    sc.solver.time_limit = 0.01;
    let (r, wall) = solve_clean(&sc);
    eprintln!(
        "obstacle-aware guess alone {unbounded:.3} s; a 0.01 s solve returned in {wall:.3} s: {}",
        r.message
    );
    assert_eq!(r.status, SolveStatus::TimeLimit, "{}", r.message);
    assert!(!r.success);
    // the search was cut short: the limit, not the guess, set the wall time
    // (a correctness bound with a wide margin, not a speed claim)
    assert!(
        unbounded > 0.5,
        "the guess took {unbounded} s: too light a test"
    );
    assert!(wall < 0.25 * unbounded, "{wall} s for a 0.01 s limit");
}

#[test]
fn a_converging_problem_stops_before_the_limit() {
    let mut sc = short_move();
    sc.solver.max_iterations = 200;
    let (r, _) = solve_clean(&sc);
    assert_eq!(r.status, SolveStatus::Converged, "{}", r.message);
    assert!(r.iterations < 200);
}

// ------------------------------------------------------------ extremes

#[test]
fn current_stronger_than_the_boat() {
    // Top speed bow first: 10 kN = 0.5 rho c_front (w h) v^2 gives 6.3 m/s
    // through the water (Table I). Against 8 m/s the boat is swept back.
    let mut sc = short_move();
    sc.current = boat_dynamics::CurrentField::Uniform { vx: 0.0, vy: -8.0 };
    sc.solver.time_limit = 60.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!(
        "8 m/s against: {:?} in {secs:.2} s, {} iterations: {}",
        r.status, r.iterations, r.message
    );
    assert!(!r.success, "beat an 8 m/s current: {}", r.message);
    assert!(
        r.diagnosis
            .iter()
            .any(|v| v.kind == ViolationKind::Goal && v.index == 1),
        "{:?}",
        r.diagnosis
    );
    // 8 m/s across: holding the goal's x is out of reach too
    let mut sc = short_move();
    sc.current = boat_dynamics::CurrentField::Uniform { vx: 8.0, vy: 0.0 };
    sc.solver.time_limit = 60.0;
    let (r, _) = solve_clean(&sc);
    assert!(
        !r.success,
        "held station in an 8 m/s cross current: {}",
        r.message
    );
    // 5 m/s against is below the top speed: the boat makes 1.3 m/s over
    // ground, enough for 30 m in 30 s; whatever the outcome, it is clean
    let mut sc = short_move();
    sc.current = boat_dynamics::CurrentField::Uniform { vx: 0.0, vy: -5.0 };
    sc.solver.time_limit = 60.0;
    let (r, _) = solve_clean(&sc);
    eprintln!("5 m/s against: {:?}: {}", r.status, r.message);
    assert!(r.success, "5 m/s against: {:?}: {}", r.status, r.message);
}

#[test]
fn one_step_horizon() {
    // staying put at rest is one step of zero thrust
    let mut sc = short_move();
    sc.horizon.steps = 1;
    sc.goal = [
        Some(0.0),
        Some(0.0),
        Some(0.0),
        Some(0.0),
        Some(0.0),
        Some(0.0),
    ];
    for guess in [
        InitialGuess::Auto,
        InitialGuess::StraightLine,
        InitialGuess::ObstacleAware,
        InitialGuess::TwoPhase,
    ] {
        sc.solver.initial_guess = guess;
        let (r, _) = solve_clean(&sc);
        assert!(r.success, "{guess:?}: {}", r.message);
        assert_eq!(r.states.len(), 2);
        assert_eq!(r.inputs.len(), 1);
    }
    // 30 m in one step of 0.5 s is out of reach
    let mut sc = short_move();
    sc.horizon.steps = 1;
    let (r, _) = solve_clean(&sc);
    assert!(!r.success, "{}", r.message);
    assert!(r.diagnosis.iter().any(|v| v.kind == ViolationKind::Goal));
}

#[test]
fn two_thousand_steps() {
    let mut sc = shipped("reference_default");
    // the same 75 s, in 2000 steps
    sc.horizon.steps = 2000;
    sc.horizon.dt = 75.0 / 2000.0;
    sc.solver.max_iterations = 3;
    sc.solver.time_limit = 5.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!(
        "N = 2000: {:?} in {secs:.2} s, {} iterations: {}",
        r.status, r.iterations, r.message
    );
    assert_eq!(r.states.len(), 2001);
    assert!(secs < 5.0 + 5.0, "{secs} s for a 5 s limit");
}

/// N = 2000 without a tight limit: the problem has a solution (the same as
/// at N = 150, finer), and the solve finds it.
#[test]
fn two_thousand_steps_solve() {
    let mut sc = shipped("reference_default");
    sc.horizon.steps = 2000;
    sc.horizon.dt = 75.0 / 2000.0;
    sc.solver.time_limit = 600.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!(
        "N = 2000, no tight limit: {:?} in {secs:.2} s, {} iterations: {}",
        r.status, r.iterations, r.message
    );
    assert!(r.success, "{:?}: {}", r.status, r.message);
}

#[test]
fn very_short_and_very_long_steps() {
    // dt = 0.01 s: 1000 steps of 10 s in all for a 10 m move
    let mut sc = short_move();
    sc.goal[1] = Some(10.0);
    sc.horizon.steps = 1000;
    sc.horizon.dt = 0.01;
    sc.solver.time_limit = 10.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!("dt = 0.01: {:?} in {secs:.2} s: {}", r.status, r.message);
    assert!(r.success, "dt = 0.01: {:?}: {}", r.status, r.message);
    // dt = 10 s: forward Euler far beyond the drag's time scale
    let mut sc = short_move();
    sc.goal[1] = Some(100.0);
    sc.horizon.steps = 15;
    sc.horizon.dt = 10.0;
    sc.solver.time_limit = 10.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!("dt = 10: {:?} in {secs:.2} s: {}", r.status, r.message);
    assert!(r.success, "dt = 10: {:?}: {}", r.status, r.message);
    // both, with obstacles in the way
    for (steps, dt) in [(1000, 0.01), (15, 10.0)] {
        let mut sc = shipped("reference_default");
        sc.horizon.steps = steps;
        sc.horizon.dt = dt;
        sc.solver.time_limit = 5.0;
        let (r, secs) = solve_clean(&sc);
        eprintln!(
            "reference_default, N {steps}, dt {dt}: {:?} in {secs:.2} s: {}",
            r.status, r.message
        );
        assert!(secs < 5.0 + 5.0);
        // 150 s of 10 s steps is ample time; 10 s (1000 x 0.01) is not
        // enough for the 49 m at the boat's top speed, so no claim there
        if steps == 15 {
            assert!(
                r.success,
                "N {steps}, dt {dt}: {:?}: {}",
                r.status, r.message
            );
        }
    }
}

#[test]
fn obstacle_over_the_start() {
    // the start (0, 0) lies inside a rock: knot 0 is fixed, so no plan is clear
    let mut sc = short_move();
    sc.obstacles = vec![circle([1.0, 0.0], 4.0)];
    sc.solver.time_limit = 30.0;
    let (r, _) = solve_clean(&sc);
    assert!(!r.success, "{}", r.message);
    let hit = r
        .diagnosis
        .iter()
        .find(|v| v.kind == ViolationKind::Obstacle && v.index == 0)
        .unwrap_or_else(|| panic!("no obstacle entry in {:?}", r.diagnosis));
    assert_eq!(hit.knots[0], 0, "{hit:?}");
    // a rock that only grazes the hull at the start: also reported, at knot 0
    let mut sc = short_move();
    sc.obstacles = vec![circle([4.0, 0.0], 2.0)];
    sc.solver.time_limit = 30.0;
    let (r, _) = solve_clean(&sc);
    assert!(!r.success, "{}", r.message);
    // and every guess kind ends cleanly
    for guess in [
        InitialGuess::StraightLine,
        InitialGuess::ObstacleAware,
        InitialGuess::TwoPhase,
    ] {
        sc.solver.initial_guess = guess;
        let (r, _) = solve_clean(&sc);
        assert!(!r.success, "{guess:?}: {}", r.message);
    }
}

#[test]
fn far_from_the_origin() {
    // reference_default moved by a kilometre and by a thousand kilometres
    let base = shipped("reference_default");
    for shift in [1e3, 1e6] {
        let mut sc = base.clone();
        sc.start[0] += shift;
        sc.start[1] -= shift;
        for i in 0..2 {
            let s = if i == 0 { shift } else { -shift };
            sc.goal[i] = sc.goal[i].map(|g| g + s);
        }
        for o in &mut sc.obstacles {
            let c = o.center.as_mut().unwrap();
            c[0] += shift;
            c[1] -= shift;
        }
        sc.solver.time_limit = 60.0;
        let (r, _) = solve_clean(&sc);
        eprintln!("shift {shift}: {:?}: {}", r.status, r.message);
        assert!(r.success, "shift {shift}: {}", r.message);
    }
}

#[test]
fn hundreds_of_obstacles_respect_the_time_limit() {
    let mut sc = shipped("reference_default");
    // a field of rocks 2.7 m apart across the way from (5, 5) to (-30, -30):
    // too tight for the 5 m hull, so the solve works until the limit stops it
    sc.obstacles = (0..400)
        .map(|i| {
            let (a, b) = ((i % 20) as f64, (i / 20) as f64);
            circle([-26.0 + 3.0 * a, -26.0 + 3.0 * b], 0.15)
        })
        .collect();
    sc.validate().expect("valid");
    sc.solver.time_limit = 1.0;
    let t0 = Instant::now();
    let (r, _) = solve_clean(&sc);
    let wall = t0.elapsed().as_secs_f64();
    eprintln!("400 obstacles, 1 s limit: {:?} in {wall:.2} s", r.status);
    assert!(wall < 1.0 + 2.0, "{wall} s for a 1 s limit");
}

#[test]
fn start_equals_goal() {
    let mut sc = short_move();
    sc.goal[1] = Some(0.0);
    straight(&mut sc);
    let (r, _) = solve_clean(&sc);
    assert!(r.success, "{}", r.message);
    assert_eq!(r.status, SolveStatus::Converged);
}

#[test]
fn extreme_coordinates_are_rejected_and_the_guess_does_not_hang() {
    // coordinates beyond scenario::MAX_COORDINATE are rejected, naming the field
    let mut sc = short_move();
    sc.start[0] = -1e308;
    let msg = sc.validate().unwrap_err().to_string();
    assert!(msg.contains("start[0]"), "{msg}");
    // The guess itself, on a problem with start and goal near f64::MAX apart
    // and a rock between them: its line-of-sight test once sampled the
    // overflowing (infinite) segment length in half cells, a loop of 2^64 steps.
    let mut sc = short_move();
    sc.obstacles = vec![circle([0.0, 15.0], 5.0)];
    let mut problem = sc.resolve().expect("valid");
    problem.start[0] = -1e308;
    problem.scenario.goal[0] = Some(1e308);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let g = boat_sqp::guess::obstacle_aware(&problem);
        let _ = tx.send(g.states.len());
    });
    let knots = rx
        .recv_timeout(Duration::from_secs(30))
        .expect("obstacle_aware returns within 30 s");
    assert_eq!(knots, sc.horizon.steps + 1);
    // a horizon that would carry a moving rock beyond 1e300 m is rejected ...
    let mut sc = short_move();
    let mut rock = circle([0.0, 15.0], 1.0);
    rock.velocity = Some([1e7, 0.0]);
    sc.obstacles = vec![rock];
    sc.horizon.steps = 15;
    sc.horizon.dt = 1e295;
    match sc.validate() {
        Err(PlanError::Scenario(e)) => assert_eq!(e.field(), "horizon.dt", "{e}"),
        other => panic!("dt = 1e295 must be rejected: {other:?}"),
    }
    // ... and the longest allowed one carries it 1.3e13 m away: a clean end
    // (solve_clean checks a success independently)
    sc.horizon.dt = 86_400.0;
    sc.solver.max_iterations = 3;
    sc.solver.time_limit = 2.0;
    let (r, secs) = solve_clean(&sc);
    eprintln!(
        "dt = 86400 s, rock at 1e7 m/s: {:?}: {}",
        r.status, r.message
    );
    assert!(secs < 2.0 + 10.0, "{secs} s");
}

#[test]
fn far_away_shapes_are_far_away() {
    use boat_sqp::geometry::{signed_distance, Collider, Pose, Shape};
    // GJK squares distances: beyond ~1e154 m they overflowed, and parry
    // reported a rectangle 1e300 m away as overlapping the hull by 2.5 m
    let shapes = [
        Shape::Disc { radius: 2.5 },
        Shape::Rectangle {
            half_extents: [0.2, 0.3],
        },
        Shape::Polygon {
            points: vec![
                [-2.5, -8.0],
                [2.5, -8.0],
                [2.5, 5.5],
                [0.0, 8.0],
                [-2.5, 5.5],
            ],
        },
    ];
    let colliders: Vec<Collider> = shapes.iter().map(|s| Collider::new(s).unwrap()).collect();
    for h in &colliders {
        for o in &colliders {
            for sep in [1e3, 1e15, 1e17, 1e100, 1e155, 1e200, 1e300, 1e308] {
                for (ux, uy) in [(0.0, 1.0), (1.0, 0.0), (-0.6, 0.8), (0.8, -0.6)] {
                    let hp = Pose::new(15.0, -3.0, -1.44);
                    let op = Pose::new(ux * sep, uy * sep, 0.3);
                    let c = signed_distance(h, hp, o, op);
                    assert!(
                        c.distance.is_finite() && c.distance > 0.99 * sep - 20.0,
                        "{h:?} vs {o:?} at {sep:e} along ({ux}, {uy}): {c:?}"
                    );
                    let n = c.normal[0].hypot(c.normal[1]);
                    assert!((n - 1.0).abs() < 1e-9, "{c:?}");
                    // the normal points from the hull toward the obstacle
                    assert!(c.normal[0] * ux + c.normal[1] * uy > 0.99, "{c:?}");
                }
            }
        }
    }
    // a rock 1e300 m away is now rejected up front (scenario::MAX_COORDINATE);
    // one carried there by its velocity is measured correctly (see above)
    let mut sc = short_move();
    sc.obstacles = vec![circle([0.0, 1e300], 1.0)];
    let msg = sc.validate().unwrap_err().to_string();
    assert!(msg.contains("obstacles[0].center[1]"), "{msg}");
}
