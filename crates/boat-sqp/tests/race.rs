//! Costed `auto` runs its three starts round by round and drops those far behind
//! the best or too slow to reach a finished plan (issue 13): the plan is
//! the one the best start gives alone,
//! the dropped starts are named, fewer iterations are spent, and the
//! result does not depend on the number of threads.

#[path = "../../../tests/check/mod.rs"]
mod check;
mod robustness_support;

use boat_sqp::{solve, FreeTime, InitialGuess, Scenario, SolveResult};
use robustness_support::{assert_same_result, on_threads, shipped as scenario};

/// `sc` from one start alone, with the share of the iterations that
/// `auto` gives start `i` of `n`.
fn alone(sc: &Scenario, kind: InitialGuess, i: usize, n: usize) -> SolveResult {
    let mut one = sc.clone();
    let max = sc.solver.max_iterations;
    one.solver.initial_guess = kind;
    one.solver.max_iterations = max / n + usize::from(i < max % n);
    solve(&one).expect("solve runs")
}

/// `sc` solved by `auto`, which must succeed.
fn raced(sc: &Scenario) -> SolveResult {
    let r = solve(sc).expect("solve runs");
    assert!(r.success, "{}", r.message);
    r
}

/// Each of the three costed starts of `sc` alone, with its share.
fn each_alone(sc: &Scenario) -> Vec<SolveResult> {
    let kinds = [
        InitialGuess::ObstacleAware,
        InitialGuess::StraightLine,
        InitialGuess::Astern,
    ];
    (0..3).map(|i| alone(sc, kinds[i], i, 3)).collect()
}

/// The cheapest of the starts that succeeded.
fn cheapest(each: &[SolveResult]) -> &SolveResult {
    each.iter()
        .filter(|o| o.success)
        .min_by(|a, b| a.cost.total_cmp(&b.cost))
        .expect("a start succeeds")
}

/// `r`'s plan is the start `own`'s, bit for bit (states and cost).
fn assert_plan_of(r: &SolveResult, own: &SolveResult) {
    assert_eq!(r.states, own.states);
    assert_eq!(r.cost.to_bits(), own.cost.to_bits());
}

/// The iterations of every start run to its end.
fn in_full(each: &[SolveResult]) -> usize {
    each.iter().map(|o| o.iterations).sum()
}

/// The figures of a too-slow drop in `message` after `prefix` ("the
/// astern start stopped after 20 iterations, "): its cost, the finished
/// plan's, its descent per accepted step and the iterations it had left,
/// from "without a feasible point, its cost C above the finished plan B
/// and falling D per accepted step: too slow to reach it in the L
/// iterations it had left".
fn slow_figures(message: &str, prefix: &str) -> (f64, f64, f64, f64) {
    let at = message
        .find(prefix)
        .unwrap_or_else(|| panic!("{prefix}: {message}"));
    let tail = &message[at + prefix.len()..];
    let words: Vec<&str> = tail.split(' ').collect();
    assert_eq!(
        words[..6],
        ["without", "a", "feasible", "point,", "its", "cost"],
        "{message}"
    );
    assert_eq!(
        words[7..11],
        ["above", "the", "finished", "plan"],
        "{message}"
    );
    assert_eq!(words[12..14], ["and", "falling"], "{message}");
    assert_eq!(words[18..21], ["too", "slow", "to"], "{message}");
    let num = |i: usize| words[i].trim_end_matches(':').parse::<f64>().unwrap();
    (num(6), num(11), num(14), num(25))
}

#[test]
fn the_starts_far_behind_are_dropped_and_the_best_plan_kept() {
    // the goal lies behind the bow: astern is far cheaper than turning
    // around (about 40 against 67 and more)
    let sc = scenario("distance_obstacles");
    let r = raced(&sc);
    let each = each_alone(&sc);
    let astern = &each[2];
    // the plan is the astern start's own, bit for bit
    assert_plan_of(&r, astern);
    assert_eq!(r.inputs, astern.inputs);
    assert!(
        each[..2].iter().all(|o| o.cost > 1.5 * astern.cost),
        "the other starts are not far behind: {:?}",
        each.iter().map(|o| o.cost).collect::<Vec<_>>()
    );
    // the others stopped early and are named, with their cost and the best
    for name in ["obstacle_aware", "straight_line"] {
        assert!(
            r.message
                .contains(&format!("the {name} start stopped after")),
            "{}",
            r.message
        );
    }
    assert!(
        r.message.contains("more than 50 % above the best"),
        "{}",
        r.message
    );
    assert!(r.message.contains("over 3 starts"), "{}", r.message);
    // fewer iterations than running every start to its end, more than the
    // best start alone
    let full = in_full(&each);
    assert!(
        r.iterations < full && r.iterations > astern.iterations,
        "{} against {full} in full and {} for astern",
        r.iterations,
        astern.iterations
    );
}

#[test]
fn starts_too_slow_to_reach_the_finished_plan_are_dropped() {
    // the estuary: the three starts stay within the margin of each other;
    // once the first has finished, the other two stand 12-18 % above its
    // plan and fall too slowly to reach it in the iterations they have
    // left. Both stop, the finished plan is returned bit for bit, and each
    // of them alone ends costlier.
    let sc = scenario("estuary");
    let r = raced(&sc);
    let each = each_alone(&sc);
    let best = cheapest(&each);
    assert_plan_of(&r, best);
    assert_eq!(r.inputs, best.inputs);
    for name in ["obstacle_aware", "astern"] {
        assert!(
            r.message
                .contains(&format!("the {name} start stopped after")),
            "{}",
            r.message
        );
    }
    assert_eq!(
        r.message.matches("too slow to reach it").count(),
        2,
        "{}",
        r.message
    );
    for name in ["obstacle_aware", "astern"] {
        let (cost, plan, descent, left) = slow_figures(
            &r.message,
            &format!("the {name} start stopped after 43 iterations, "),
        );
        assert_eq!(format!("{plan:.4}"), format!("{:.4}", best.cost));
        assert!(
            descent > 0.0 && (cost - plan) / descent > left,
            "{}",
            r.message
        );
    }
    let full = in_full(&each);
    assert!(r.iterations < full, "{} against {full}", r.iterations);
}

/// The starts run without a barrier between rounds (`race/schedule.rs`),
/// each deciding round read from every start's state after it: on one
/// thread (the lock-step order), two and three, and again on two, the
/// same result bit for bit, with starts dropped for two of the four
/// reasons (distance_obstacles: behind; harbor_polygons: settled in a
/// costlier basin; too slow fires on the estuary and
/// fig7_slip_docking_hull below, no feasible point on random problems:
/// the root `tests/race.rs`).
#[test]
fn dropping_does_not_depend_on_the_threads() {
    for name in ["distance_obstacles", "harbor_polygons"] {
        let sc = scenario(name);
        let on = |threads: usize| on_threads(threads, || solve(&sc).expect("solve runs"));
        let one = on(1);
        assert!(
            one.message.contains("stopped after"),
            "{name}: {}",
            one.message
        );
        for threads in [2, 3, 2] {
            assert_same_result(&one, &on(threads));
        }
    }
}

#[test]
fn a_start_settled_in_a_costlier_basin_stops() {
    // harbor_polygons: the astern start, nearly stationary (relative KKT
    // residual at most 0.03), stands more than 10 % above the best and
    // stops; the plan is the obstacle-aware start's own, and the astern
    // start alone ends costlier (before session 23's re-aimed coasting
    // steps this scenario dropped its starts as too slow and without a
    // feasible point instead)
    let sc = scenario("harbor_polygons");
    let r = raced(&sc);
    let each = each_alone(&sc);
    let (oa, astern) = (&each[0], &each[2]);
    assert_plan_of(&r, oa);
    assert!(
        r.message
            .contains("the astern start stopped after 21 iterations, its cost ")
            && r.message.contains("more than 10 % above the best")
            && r.message.contains("(settled in a costlier basin)"),
        "{}",
        r.message
    );
    assert!(
        astern.success && astern.iterations > 21 && astern.cost > oa.cost,
        "{}",
        astern.message
    );
    assert!(r.iterations < in_full(&each));
}

#[test]
fn under_rate_limits_settled_starts_run_on() {
    // with rates a nearly stationary start can still fall far, and one
    // that falls slowly can still end cheapest (random problems of
    // examples/rates.rs): harbor_polygons_rates' astern start settles more
    // than 10 % above the best and falls slowly, and runs on
    let sc = scenario("harbor_polygons_rates");
    let r = raced(&sc);
    assert!(r.kkt.is_some(), "no KKT residual with rates: {}", r.message);
    assert!(
        !r.message.contains("settled in a costlier basin")
            && !r.message.contains("above the finished plan"),
        "{}",
        r.message
    );
    // alone, the astern start ends more than 10 % above the plan kept:
    // the race ran it to its end all the same
    let astern = &each_alone(&sc)[2];
    assert!(astern.success, "{}", astern.message);
    assert!(
        astern.cost > 1.1 * r.cost,
        "astern {} against {}",
        astern.cost,
        r.cost
    );
    assert!(r.message.contains("over 3 starts"), "{}", r.message);
}

#[test]
fn with_free_time_a_start_too_slow_to_reach_the_finished_plan_stops() {
    // distance_obstacles with free final time ({0.2 dt, 2 dt} and a time
    // cost, as examples/benchmark.rs's free-time family): the settled rule
    // is off, the too-slow one is not; the plan is the cheapest start's
    // own, and the stopped one alone ends costlier
    let mut sc = scenario("distance_obstacles");
    let dt = sc.horizon.dt;
    sc.horizon.free_time = Some(FreeTime {
        min_dt: 0.2 * dt,
        max_dt: 2.0 * dt,
    });
    sc.costs.time = 1.0;
    let r = raced(&sc);
    assert!(r.message.contains("too slow to reach it"), "{}", r.message);
    assert!(
        !r.message.contains("settled in a costlier basin"),
        "{}",
        r.message
    );
    let each = each_alone(&sc);
    let best = cheapest(&each);
    assert_plan_of(&r, best);
    assert_eq!(r.dt.to_bits(), best.dt.to_bits());
    let full = in_full(&each);
    assert!(r.iterations < full, "{} against {full}", r.iterations);
}

#[test]
fn a_start_whose_cost_stopped_falling_below_reach_of_the_plan_stops() {
    // fig7_slip_docking_hull: once the obstacle-aware start has finished,
    // the straight line, not yet feasible, stands above its plan with a
    // cost no lower than three accepted steps before; it stops, and alone
    // it would have ended costlier
    let sc = scenario("fig7_slip_docking_hull");
    let r = raced(&sc);
    let each = each_alone(&sc);
    let (oa, sl) = (&each[0], &each[1]);
    assert_plan_of(&r, oa);
    let flat =
        "the straight_line start stopped after 49 iterations, without a feasible point, its cost ";
    let at = r
        .message
        .find(flat)
        .unwrap_or_else(|| panic!("{}", r.message));
    let tail = &r.message[at + flat.len()..];
    assert!(
        tail.contains(&format!(
            "above the finished plan {:.4} and not lower than 3 accepted steps before",
            oa.cost
        )),
        "{}",
        r.message
    );
    assert!(sl.success && sl.cost > oa.cost, "{}", sl.message);
    assert!(r.iterations < in_full(&each));
}

/// `solver.costed_starts` chooses the starts raced: on distance_obstacles
/// the obstacle-aware and astern starts give the astern start's plan, as
/// the three do (the straight line never led there), over two starts and
/// in fewer iterations; one start solves alone, as that guess does.
#[test]
fn the_costed_starts_are_a_setting() {
    let sc = scenario("distance_obstacles");
    let three = solve(&sc).expect("solve runs");
    let mut two = sc.clone();
    two.solver.costed_starts = vec![InitialGuess::ObstacleAware, InitialGuess::Astern];
    let r = solve(&two).expect("solve runs");
    assert!(r.success, "{}", r.message);
    check::assert_verified(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    assert!(r.message.contains("over 2 starts"), "{}", r.message);
    assert!(
        r.message.contains("the obstacle_aware start stopped after"),
        "{}",
        r.message
    );
    assert_plan_of(&r, &three);
    assert!(
        r.iterations < three.iterations,
        "{} iterations over two starts against {} over three",
        r.iterations,
        three.iterations
    );
    let mut one = sc.clone();
    one.solver.costed_starts = vec![InitialGuess::Astern];
    let r = solve(&one).expect("solve runs");
    let astern = alone(&sc, InitialGuess::Astern, 0, 1);
    assert!(r.success, "{}", r.message);
    assert_eq!(r.states, astern.states);
    assert_eq!(r.iterations, astern.iterations);
}
