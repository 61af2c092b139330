//! scratch (not committed): `cont SCENARIO OUT.json` solves and writes the plan;
//! `cont SCENARIO PLAN.json ITER` continues from PLAN with the settling test off.
use boatsqp::dynamics::{Control, State};
use boatsqp::sqp::{solve, solve_with_guess, Guess, Scenario};
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let mut sc = Scenario::from_file(&a[0]).expect("scenario loads");
    sc.solver.time_limit = 600.0;
    if a.len() == 2 {
        let r = solve(&sc).expect("solve");
        let v = serde_json::json!({"states": r.states, "inputs": r.inputs, "dt": r.dt});
        std::fs::write(&a[1], v.to_string()).unwrap();
        println!(
            "solve: {:?} {} iterations cost {:.6}",
            r.status, r.iterations, r.cost
        );
        return;
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a[1]).unwrap()).unwrap();
    let states: Vec<[f64; 6]> = serde_json::from_value(v["states"].clone()).unwrap();
    let inputs: Vec<[f64; 2]> = serde_json::from_value(v["inputs"].clone()).unwrap();
    let dt: f64 = v["dt"].as_f64().unwrap_or(sc.horizon.dt);
    if a.len() > 3 {
        sc.solver.optimality_tolerance = 1e-12;
    }
    sc.solver.max_iterations = a[2].parse().unwrap();
    let g = Guess {
        states: states.iter().map(|x| State::from(*x)).collect(),
        inputs: inputs.iter().map(|u| Control::from(*u)).collect(),
        dt: Some(dt),
    };
    let r = solve_with_guess(&sc, Some(g)).expect("solve");
    let best = r
        .history
        .iter()
        .filter(|h| h.accepted && h.violation <= 1e-7)
        .map(|h| h.cost)
        .fold(f64::INFINITY, f64::min);
    println!(
        "continue: {:?} {} iterations cost {:.6} (feasible accepted min {:.6}) {}",
        r.status, r.iterations, r.cost, best, r.message
    );
}
