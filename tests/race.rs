//! Costed `auto`'s race on problems no setting was chosen on (issue 13):
//! whatever it drops, the plan it returns is one of its starts' own plans,
//! bit for bit, verified by the independent checker, and no start that it
//! let finish would have been cheaper; the iterations it reports are at
//! most those of every start run to its end.

#[path = "check/mod.rs"]
mod check;

#[path = "../examples/shared/random.rs"]
mod random;

use boatsqp::sqp::{solve, InitialGuess, Scenario, SolveResult};

/// Start `i` of the three alone, with the share of the iterations `auto`
/// gives it.
fn alone(sc: &Scenario, i: usize) -> SolveResult {
    let kinds = [
        InitialGuess::ObstacleAware,
        InitialGuess::StraightLine,
        InitialGuess::Astern,
    ];
    let mut one = sc.clone();
    let max = sc.solver.max_iterations;
    one.solver.initial_guess = kinds[i];
    one.solver.max_iterations = max / 3 + usize::from(i < max % 3);
    solve(&one).expect("solve runs")
}

/// The snake_case names `auto`'s message uses.
const NAMES: [&str; 3] = ["obstacle_aware", "straight_line", "astern"];

#[test]
fn the_race_returns_the_best_finished_start_on_unseen_problems() {
    // seed 4242 was not used for any choice of the planner
    let problems = random::costed_random(&[4242], 8);
    assert!(
        problems.len() >= 3,
        "only {} costed problems",
        problems.len()
    );
    let mut with_drops = 0;
    for mut sc in problems {
        sc.solver.time_limit = 600.0;
        let r = solve(&sc).expect("solve runs");
        assert!(r.success, "{}: {}", sc.name, r.message);
        let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
        assert!(
            rep.verdict(check::Tol::default()).ok(),
            "{}: the checker rejects the plan",
            sc.name
        );
        let each: Vec<SolveResult> = (0..3).map(|i| alone(&sc, i)).collect();
        let dropped: Vec<bool> = NAMES
            .iter()
            .map(|n| r.message.contains(&format!("the {n} start stopped after")))
            .collect();
        // the plan is one start's own, and that start was not dropped
        let own = (0..3)
            .find(|&i| each[i].states == r.states && each[i].inputs == r.inputs)
            .unwrap_or_else(|| panic!("{}: the plan is no start's own", sc.name));
        assert!(!dropped[own], "{}: {}", sc.name, r.message);
        // no start that ran to its end is cheaper
        for (i, e) in each.iter().enumerate() {
            if !dropped[i] && e.success {
                assert!(
                    r.cost <= e.cost,
                    "{}: {} ends at {} against {}",
                    sc.name,
                    NAMES[i],
                    e.cost,
                    r.cost
                );
            }
        }
        // dropping only saves iterations
        let full: usize = each.iter().map(|e| e.iterations).sum();
        assert!(
            r.iterations <= full,
            "{}: {} against {full}",
            sc.name,
            r.iterations
        );
        if dropped.iter().any(|d| *d) {
            with_drops += 1;
            assert!(r.iterations < full, "{}: {}", sc.name, r.message);
        }
    }
    // the sample exercises the drops, not only starts run to their end
    assert!(
        with_drops >= 2,
        "{with_drops} problems with a dropped start"
    );
}

/// What a start the race stops leaves of its share of the iterations goes
/// to the starts still running (`race/schedule.rs`). On harbour_20 of the
/// harbour problems of seed 11 within 90 iterations, two starts settle in
/// costlier basins after 12 and 16 of their 30; the astern start, cut at
/// its own 30, had no feasible plan yet and the solve failed (90
/// iterations over four starts); given the 32 they left, it returns a plan
/// the checker verifies.
#[test]
fn a_start_left_alone_gets_the_iterations_the_stopped_ones_left() {
    let mut sc = random::harbour_problems(11, 30)
        .into_iter()
        .find(|s| s.name == "harbour_20")
        .expect("harbour_20");
    sc.solver.max_iterations = 90;
    let r = solve(&sc).expect("solve runs");
    assert!(r.success, "{}", r.message);
    assert!(
        r.message.contains("this start's share (62)") && r.iterations <= 90,
        "{} iterations: {}",
        r.iterations,
        r.message
    );
    // the race's settled rule, which no shipped scenario triggers
    assert_eq!(
        r.message.matches("(settled in a costlier basin)").count(),
        2,
        "{}",
        r.message
    );
    let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    assert!(
        rep.verdict(check::Tol::default()).ok(),
        "the checker refuses the plan: {rep:?}"
    );
}

/// Once a start has finished with a verified plan, a start still looking
/// for a feasible point outside the optimality phase stops:
/// seed20261212/random_21 of `examples/costed.rs` stops its straight-line
/// start so after 30 iterations; alone, with its share, that start runs
/// longer and ends no cheaper than the plan returned (the rule that
/// harbor_polygons exercised until session 23).
#[test]
fn a_start_without_a_feasible_point_stops_once_a_plan_is_verified() {
    let sc = random::costed_random(&[20261212], 30)
        .into_iter()
        .find(|s| s.name.ends_with("/random_21"))
        .expect("random_21");
    let r = solve(&sc).expect("solve runs");
    assert!(r.success, "{}", r.message);
    let stop = "the straight_line start stopped after 30 iterations, without a feasible point when another start had a verified plan";
    assert!(r.message.contains(stop), "{}", r.message);
    let sl = alone(&sc, 1);
    assert!(
        sl.iterations > 30 && (!sl.success || sl.cost >= r.cost),
        "alone: {} iterations, cost {}: {}",
        sl.iterations,
        sl.cost,
        sl.message
    );
    let rep = check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
    assert!(
        rep.verdict(check::Tol::default()).ok(),
        "the checker refuses the plan: {rep:?}"
    );
}
