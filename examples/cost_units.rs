//! The measure the planner sizes its cost units by (`scp/units.rs`): the
//! cost of the straight-line guess with the inputs that best follow it,
//! for every costed benchmark problem (shipped, costed random of ten
//! seeds, long, harbour and traffic of seeds 20261212 and 7), smallest
//! first, then how many lie outside the band the planner solves as
//! stated: `cargo run --release --example cost_units`.
//!
//! `-- solve FACTOR...` solves every costed shipped scenario with all its
//! cost weights multiplied by each factor and prints one markdown row per
//! scenario: status, iterations and cost over the factor at each.

use boatsqp::sqp::{guess, solve, verify, Scenario};

#[allow(dead_code)]
#[path = "shared/random.rs"]
mod random;
use random::{costed_random, harbour_problems, random_long_scenario, traffic_problems, Rng};

/// The band of `scp::units::BAND`.
const BAND: (f64, f64) = (1.0, 256.0);

/// The straight-line guess's cost, as `scp::units::cost_unit` measures it.
fn first_cost(sc: &Scenario) -> f64 {
    let p = sc.resolve().expect("a benchmark problem resolves");
    let g = guess::straight_line(&p);
    let inputs = guess::inverse_inputs(&p, &g.states);
    verify::cost(&p, &g.states, &inputs, p.dt())
}

/// Every costed benchmark problem, with its family.
fn problems() -> Vec<(&'static str, Scenario)> {
    let mut all = Vec::new();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    for e in std::fs::read_dir(dir).expect("scenarios/") {
        let p = e.expect("a directory entry").path();
        if p.extension().is_some_and(|x| x == "json") {
            all.push(("shipped", Scenario::from_file(&p).expect("loads")));
        }
    }
    let seeds = [20261212, 7, 99, 2027, 13, 2031, 11, 2029, 5, 2030];
    all.extend(costed_random(&seeds, 30).into_iter().map(|s| ("costed", s)));
    for seed in [20261212u64, 7] {
        let mut rng = Rng(seed ^ 0x5eed_1009);
        all.extend((0..10).map(|i| ("long", random_long_scenario(&mut rng, i))));
        all.extend(
            harbour_problems(seed, 30)
                .into_iter()
                .map(|s| ("harbour", s)),
        );
        all.extend(
            traffic_problems(seed, 30)
                .into_iter()
                .map(|s| ("traffic", s)),
        );
    }
    all.retain(|(_, s)| s.costs.any());
    all
}

/// The costed shipped scenarios at each factor, one row each.
fn solve_scaled(factors: &[f64]) {
    let head: Vec<String> = factors.iter().map(|f| format!("x{f}")).collect();
    println!("| scenario | {} |", head.join(" | "));
    println!("|---|{}", "---|".repeat(factors.len()));
    let mut shipped: Vec<Scenario> = problems()
        .into_iter()
        .filter(|(f, _)| *f == "shipped")
        .map(|(_, s)| s)
        .collect();
    shipped.sort_by(|a, b| a.name.cmp(&b.name));
    for sc in shipped {
        let cells: Vec<String> = factors
            .iter()
            .map(|&k| {
                let mut s = sc.clone();
                let c = &mut s.costs;
                (c.fuel, c.distance, c.time, c.smoothness) =
                    (c.fuel * k, c.distance * k, c.time * k, c.smoothness * k);
                match solve(&s) {
                    Ok(r) => format!("{} {} {:.4}", r.status.as_str(), r.iterations, r.cost / k),
                    Err(e) => format!("error: {e}"),
                }
            })
            .collect();
        println!("| {} | {} |", sc.name, cells.join(" | "));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().is_some_and(|a| a == "solve") {
        let factors: Vec<f64> = args[1..]
            .iter()
            .map(|a| a.parse().expect("a factor is a number"))
            .collect();
        solve_scaled(&factors);
        return;
    }
    let mut v: Vec<(f64, String)> = problems()
        .iter()
        .map(|(f, s)| (first_cost(s), format!("{f} {}", s.name)))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (c, n) in &v {
        println!("{c:12.4} {n}");
    }
    let out = v.iter().filter(|(c, _)| *c < BAND.0 || *c > BAND.1).count();
    println!(
        "{} costed problems, first cost {:.2} to {:.2}; {out} outside [{}, {}]",
        v.len(),
        v.first().map_or(0.0, |x| x.0),
        v.last().map_or(0.0, |x| x.0),
        BAND.0,
        BAND.1
    );
}
