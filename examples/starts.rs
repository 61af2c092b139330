//! Every start of costed `auto`, each run alone to its end with the share
//! of the iterations that `auto` gives it, on the costed problems of
//! `examples/costed.rs`: one JSON line per problem with each start's
//! iterations, success, cost and history (per iteration: cost, violation,
//! accepted, 1 in the optimality phase, and the KKT residual or -1).
//! `benches/drop_replay.py` replays the round-by-round race of `scp/race.rs` on
//! these lines for other drop rules.
//!
//! `cargo run --release --example starts -- [COUNT] [SEEDS] > starts.jsonl`
use boatsqp::sqp::{solve, InitialGuess, Scenario};
use rayon::prelude::*;

#[path = "../tests/check/mod.rs"]
mod check;
#[path = "shared/random.rs"]
mod random;
use random::costed_random;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seeds = random::seed_list(args.get(1), "20261212,7");
    let mut problems: Vec<Scenario> = check::FEASIBLE
        .iter()
        .map(|n| Scenario::from_json(&check::scenario_text(n)).expect("loads"))
        .filter(|s| s.costs.any())
        .collect();
    problems.extend(costed_random(&seeds, count));
    let lines: Vec<String> = problems
        .par_iter()
        .map(|sc| {
            let mut sc = sc.clone();
            sc.solver.time_limit = 600.0;
            let auto = solve(&sc).unwrap();
            let nstarts = if auto.message.contains("over 3 starts") {
                3
            } else {
                2
            };
            let kinds = [
                InitialGuess::ObstacleAware,
                InitialGuess::StraightLine,
                InitialGuess::Astern,
            ];
            let max = sc.solver.max_iterations;
            let mut out = format!(
                "{{\"name\":\"{}\",\"auto_iters\":{},\"auto_cost\":{},\"starts\":[",
                sc.name, auto.iterations, auto.cost
            );
            for i in 0..nstarts {
                let mut s = sc.clone();
                s.solver.initial_guess = kinds[i];
                s.solver.max_iterations = max / nstarts + usize::from(i < max % nstarts);
                let r = solve(&s).unwrap();
                let h: Vec<String> = r
                    .history
                    .iter()
                    .map(|h| {
                        format!(
                            "[{},{},{},{},{}]",
                            if h.cost.is_finite() { h.cost } else { 1e300 },
                            if h.violation.is_finite() {
                                h.violation
                            } else {
                                1e300
                            },
                            h.accepted as u8,
                            h.kkt.is_some() as u8,
                            h.kkt.filter(|v| v.is_finite()).unwrap_or(-1.0)
                        )
                    })
                    .collect();
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&format!(
                    "{{\"iters\":{},\"success\":{},\"cost\":{},\"hist\":[{}]}}",
                    r.iterations,
                    r.success,
                    if r.cost.is_finite() { r.cost } else { 1e300 },
                    h.join(",")
                ));
            }
            out.push_str("]}");
            out
        })
        .collect();
    for l in lines {
        println!("{l}");
    }
}
