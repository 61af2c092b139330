//! The tail of a costed solve (issue 13's diagnosis):
//! `cargo run --release --example tail -- SCENARIO [ITERATIONS]`.
//!
//! Solves SCENARIO with its settings, then continues from the converged
//! plan (a warm start) for ITERATIONS more iterations (default 60) with the
//! cost-settling test switched off (`optimality_tolerance` 1e-12), at three
//! trust weights, and prints the relative KKT residual (`kkt`) of
//! the last 14 iterations. A second-order tail would drive it to zero
//! superlinearly; a first-order one lowers it by a few per cent an iteration.

use boatsqp::dynamics::{Control, State};
use boatsqp::sqp::{solve, solve_with_guess, Guess, Scenario};

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: tail SCENARIO [ITERATIONS]");
        std::process::exit(2);
    };
    let extra: usize = match args.next().map(|a| a.parse::<usize>()) {
        None => 60,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("ITERATIONS must be a whole number >= 1");
            std::process::exit(2);
        }
    };
    let mut sc = match Scenario::from_file(&path) {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("{path}: {e}");
            std::process::exit(2);
        }
    };
    sc.solver.time_limit = 600.0;
    let r = solve(&sc).expect("solve runs");
    println!(
        "solve: {:?}, {} iterations, cost {:.6}",
        r.status, r.iterations, r.cost
    );
    for trust in [1.0, 1e-2, 1e-4] {
        let mut s2 = sc.clone();
        s2.solver.trust_weight = trust;
        s2.solver.optimality_tolerance = 1e-12;
        s2.solver.max_iterations = extra;
        let guess = Guess {
            states: r.states.iter().map(|x| State::from(*x)).collect(),
            inputs: r.inputs.iter().map(|u| Control::from(*u)).collect(),
            dt: Some(r.dt),
        };
        let r2 = solve_with_guess(&s2, Some(guess)).expect("solve runs");
        let tail: Vec<String> = r2
            .history
            .iter()
            .rev()
            .take(14)
            .rev()
            .map(|h| h.kkt.map_or("-".into(), |s| format!("{s:.1e}")))
            .collect();
        println!(
            "trust {trust:.0e}: {:?}, {} iterations, cost {:.6}; KKT residual {}",
            r2.status,
            r2.iterations,
            r2.cost,
            tail.join(" ")
        );
    }
}
