//! Fingerprints of the planner's results, for refactors that must not change
//! a single bit: every shipped scenario and the random problems of the
//! benchmark example (30 of seed 20261212 and 30 of seed 7 by default).
//!
//! `cargo run --release --example result_hash -- [COUNT] [SEED...]`
//!
//! Each line hashes (FNV-1a, 64 bit) the status, success flag, iteration
//! count and the exact bits of every state and input of one solve, and
//! then the same without the iteration count (the plan alone); the last
//! lines hash all of them in order. Run it before and after a change and
//! compare the last lines: a change that only saves iterations keeps the
//! plans' line.

use boatsqp::sqp::{solve, Scenario, SolveResult};

#[path = "shared/random.rs"]
mod random;
use random::{random_scenario, Rng};

/// FNV-1a over bytes, 64 bit.
struct Fnv(u64);
impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for x in b {
            self.0 ^= u64::from(*x);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
}

/// The result's hash, with the iteration count or without it.
fn fingerprint(r: &SolveResult, with_iterations: bool) -> u64 {
    let mut h = Fnv::new();
    h.bytes(r.status.as_str().as_bytes());
    h.bytes(&[u8::from(r.success)]);
    if with_iterations {
        h.bytes(&(r.iterations as u64).to_le_bytes());
    }
    for x in &r.states {
        h.f64s(x);
    }
    for u in &r.inputs {
        h.f64s(u);
    }
    h.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let count: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seeds: Vec<u64> = if args.len() > 1 {
        args[1..].iter().filter_map(|a| a.parse().ok()).collect()
    } else {
        vec![20261212, 7]
    };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .expect("scenarios/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    paths.sort();
    let mut problems: Vec<(String, Scenario)> = paths
        .iter()
        .map(|p| {
            let sc = Scenario::from_file(p).expect("shipped scenario loads");
            (sc.name.clone(), sc)
        })
        .collect();
    for seed in seeds {
        let mut rng = Rng(seed.max(1));
        for i in 0..count {
            problems.push((
                format!("seed{seed}/random_{i}"),
                random_scenario(&mut rng, i),
            ));
        }
    }
    let (mut all, mut plans) = (Fnv::new(), Fnv::new());
    for (name, sc) in &problems {
        let r = solve(sc).expect("solve runs");
        let (h, plan) = (fingerprint(&r, true), fingerprint(&r, false));
        all.bytes(&h.to_le_bytes());
        plans.bytes(&plan.to_le_bytes());
        println!(
            "{name:32} {:16} {:4} {h:016x} plan {plan:016x}",
            r.status.as_str(),
            r.iterations
        );
    }
    println!("all {} results: {:016x}", problems.len(), all.0);
    println!("plans of all {} results: {:016x}", problems.len(), plans.0);
}
