//! The measure the planner sizes its cost units by (`scp/units.rs`): the
//! cost of the straight-line guess with the inputs that best follow it,
//! for every costed benchmark problem (shipped, costed random of ten
//! seeds, long, harbour and traffic of seeds 20261212 and 7), smallest
//! first, then how many lie outside the band the planner solves as
//! stated: `cargo run --release --example cost_units`.

use boatsqp::sqp::{guess, verify, Scenario};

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

fn main() {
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
