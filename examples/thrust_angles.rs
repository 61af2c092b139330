//! Thrust coordinates at other angle limits:
//! `cargo run --release --example thrust_angles -- ANGLE [SEEDS]`.
//!
//! The costed random problems of `examples/costed.rs` without a fuel cost
//! (the ones whose optimality phase switches to thrust coordinates), seeds
//! SEEDS (default `20261212,7`), with `limits.thrust_angle` set to ANGLE
//! (rad), each solved with `solver.thrust_coordinates` on and off. Prints
//! the problems where either plan failed, then the iterations in all, the
//! summed cost, and the plans cheaper or costlier by more than 0.1 % with
//! thrust coordinates.

use boatsqp::sqp::{solve, Scenario};
use rayon::prelude::*;

#[path = "shared/random.rs"]
mod random;

/// A solve's success, iterations and cost.
type Outcome = (bool, usize, f64);

/// `sc` at angle limit `angle`, solved with thrust coordinates on and off.
fn both(sc: &Scenario, angle: f64) -> [Outcome; 2] {
    [true, false].map(|on| {
        let mut s = sc.clone();
        s.limits.thrust_angle = angle;
        s.solver.thrust_coordinates = on;
        match solve(&s) {
            Ok(r) => (r.success, r.iterations, r.cost),
            Err(e) => {
                eprintln!("{}: {e}", s.name);
                (false, 0, f64::NAN)
            }
        }
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(angle) = args.first().and_then(|a| a.parse::<f64>().ok()) else {
        eprintln!("usage: thrust_angles ANGLE [SEEDS]");
        std::process::exit(2);
    };
    let seeds = random::seed_list(args.get(1), "20261212,7");
    let problems: Vec<Scenario> = random::costed_random(&seeds, 30)
        .into_iter()
        .filter(|s| s.costs.fuel == 0.0)
        .collect();
    let rows: Vec<(String, [Outcome; 2])> = problems
        .par_iter()
        .map(|sc| (sc.name.clone(), both(sc, angle)))
        .collect();
    let (mut iters, mut cost) = ([0usize; 2], [0.0f64; 2]);
    let (mut cheaper, mut costlier) = (Vec::new(), Vec::new());
    for (name, [on, off]) in &rows {
        if !(on.0 && off.0) {
            println!(
                "{name}: verified with thrust coordinates {}, without {}",
                on.0, off.0
            );
            continue;
        }
        iters = [iters[0] + on.1, iters[1] + off.1];
        cost = [cost[0] + on.2, cost[1] + off.2];
        let change = 100.0 * (on.2 / off.2 - 1.0);
        if change > 0.1 {
            costlier.push(format!("{name} {change:+.2} %"));
        } else if change < -0.1 {
            cheaper.push(format!("{name} {change:+.2} %"));
        }
    }
    println!(
        "angle limit {angle} rad, {} problems: iterations {} without -> {} with thrust coordinates; summed cost {:.2} -> {:.2}; cheaper {cheaper:?}; costlier {costlier:?}",
        rows.len(),
        iters[1],
        iters[0],
        cost[1],
        cost[0]
    );
}
