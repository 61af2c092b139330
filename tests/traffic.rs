//! Moving obstacles and the guesses' timing (`crates/boat-sqp/src/timing.rs`):
//! where the obstacle-aware timing runs into a vessel that crosses the
//! route, the let-by guess waits for it along the same route, and `auto`
//! tries it, so that problems whose first starts ended at local minima of
//! the violation converge (docs/benchmarks.md, session 18).

#[path = "check/mod.rs"]
mod check;

#[allow(dead_code)]
#[path = "../examples/shared/random.rs"]
mod random;

use boatsqp::sqp::guess::{let_by_along, obstacle_aware, route_until};
use boatsqp::sqp::{solve, InitialGuess, Scenario, SolveStatus};
use common::load;

mod common;

/// The least gap (m) over the knots between the hull's bounding circle
/// (widened by the clearance) and any moving obstacle's.
fn least_gap(sc: &Scenario, states: &[boatsqp::dynamics::State]) -> f64 {
    let p = sc.resolve().expect("resolves");
    let mut least = f64::INFINITY;
    for (k, x) in states.iter().enumerate() {
        for o in p.obstacles.iter().filter(|o| o.is_moving()) {
            let c = o.pose_at(k as f64 * p.dt());
            let keep = o.radius + p.hull_radius + p.scenario.clearance;
            least = least.min((x[0] - c.x).hypot(x[1] - c.y) - keep);
        }
    }
    least
}

/// The distance of `q` from the polyline `route`, and how far along it
/// the nearest point lies.
fn on_route(route: &[(f64, f64)], q: (f64, f64)) -> (f64, f64) {
    let (mut best, mut start) = ((f64::INFINITY, 0.0), 0.0);
    for w in route.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let t = if len > 0.0 {
            (((q.0 - a.0) * (b.0 - a.0) + (q.1 - a.1) * (b.1 - a.1)) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let off = (a.0 + t * (b.0 - a.0) - q.0).hypot(a.1 + t * (b.1 - a.1) - q.1);
        if off < best.0 {
            best = (off, start + t * len);
        }
        start += len;
    }
    best
}

#[test]
fn the_let_by_guess_lets_the_crossing_vessel_by() {
    // moving_crossing: a circle of 8 m crosses the route at 1.6 m/s, and
    // the obstacle-aware guess's smooth timing meets it
    let (sc, _) = load("moving_crossing");
    let p = sc.resolve().expect("resolves");
    let smooth = obstacle_aware(&p);
    assert!(least_gap(&sc, &smooth.states) < 0.0);
    let route = route_until(&p, &|| false);
    let g = let_by_along(&p, &route).expect("the timing meets the vessel");
    let gap = least_gap(&sc, &g.states);
    assert!(
        gap > 0.0,
        "the let-by guess comes within {gap:.2} m of the vessel"
    );
    // the same route: every knot on the route's polyline, never going back
    let mut along = 0.0;
    for x in &g.states {
        let (off, at) = on_route(&route, (x[0], x[1]));
        assert!(off < 1e-6, "a knot {off:.2e} m off the route");
        assert!(
            at >= along - 1e-9,
            "back from {along} to {at} m along the route"
        );
        along = at;
    }
    // and no thrust jumping between the limits from one step to the next
    let lim = p.scenario.limits.thrust;
    let jump = g
        .inputs
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).abs())
        .fold(0.0, f64::max);
    assert!(jump < lim, "the thrust jumps by {jump:.0} N");
    // where nothing moves there is no let-by guess
    let still = load("distance_obstacles").0.resolve().expect("resolves");
    assert!(let_by_along(&still, &route_until(&still, &|| false)).is_none());
}

#[test]
fn problems_whose_first_starts_met_a_vessel_converge() {
    // seed 7's traffic_1 and seed 20261212's traffic_29 of
    // `examples/benchmark.rs` (cost-free): the obstacle-aware and the
    // straight-line starts end at local minima of the violation; `auto`
    // used to report an infeasible verdict on traffic_1 (a plan only from
    // the closest-plan phase) and needed two-phase on traffic_29
    let problems = [
        random::traffic_problems(7, 2).remove(1),
        random::traffic_problems(20261212, 30).remove(29),
    ];
    for mut sc in problems {
        sc.solver.time_limit = 600.0;
        // `auto` before the let-by start: 168 and 110 iterations
        for (start, most) in [(InitialGuess::LetBy, 20), (InitialGuess::Auto, 100)] {
            sc.solver.initial_guess = start;
            let r = solve(&sc).expect("solve runs");
            let what = format!("{} from {start:?}: {}", sc.name, r.message);
            assert_eq!(r.status, SolveStatus::Converged, "{what}");
            assert!(!r.message.contains("infeasible"), "{what}");
            assert!(r.iterations <= most, "{} iterations; {what}", r.iterations);
            check::assert_verified(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt);
        }
    }
}
