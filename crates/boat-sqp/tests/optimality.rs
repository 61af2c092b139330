//! The optimality phase reports its first-order residual (issue 13): the
//! relative KKT residual of each candidate (`kkt`), which falls toward zero
//! as the plan converges.

use boat_sqp::{solve, InitialGuess, Scenario};

fn scenario(name: &str) -> Scenario {
    let path = format!("{}/../../scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(path).expect("scenario loads")
}

#[test]
fn the_kkt_residual_is_reported_and_falls_as_a_costed_plan_converges() {
    for name in ["harbor_polygons", "distance_obstacles"] {
        let mut sc = scenario(name);
        // one start, so that the history is one run's
        sc.solver.initial_guess = InitialGuess::ObstacleAware;
        sc.solver.time_limit = 600.0;
        let r = solve(&sc).expect("solve runs");
        assert!(r.success, "{name}: {}", r.message);
        let measured: Vec<f64> = r
            .history
            .iter()
            .filter(|h| h.accepted && !h.subproblem_status.contains("restoration"))
            .filter_map(|h| h.kkt)
            .collect();
        assert!(measured.len() >= 3, "{name}: {measured:?}");
        assert!(
            measured.iter().all(|s| s.is_finite() && *s >= 0.0),
            "{name}: {measured:?}"
        );
        let largest = measured.iter().copied().fold(0.0, f64::max);
        let last = *measured.last().expect("measured");
        assert!(
            last <= 0.1 * largest,
            "{name}: KKT residual {last} at the end, {largest} at most"
        );
        let returned = r.kkt.expect("a costed verified plan has one");
        assert!(returned <= 1e-2, "{name}: the returned plan's {returned}");
        // the feasibility phase does not measure it
        assert!(r.history[0].kkt.is_none(), "{name}");
    }
}
