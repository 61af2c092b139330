//! Time to an infeasible verdict against time to a solution, on problems
//! without one: the three infeasible shipped scenarios and one of each kind
//! built infeasible (a goal velocity against a current the boat cannot
//! hold, a goal in a closed box, a goal behind a wall across the way, a
//! horizon too short). For each, the verdict (with its closest plan, the
//! checker's judgement of that plan for everything but the goal, and the
//! diagnosis), then the scenario relaxed by what the diagnosis reports
//! solved from scratch (and, with a horizon suggested, the scenario with
//! that horizon). Times are the median of `REPEAT` solves (default 3).
//!
//! `cargo run --release --example verdict -- [REPEAT] [OUT.md]`
//! (default `benches/results/verdict.md`).

use std::fmt::Write as _;

use boatsqp::sqp::{solve, Scenario, SolveResult, ViolationKind};

#[path = "../tests/check/mod.rs"]
mod check;

/// From rest at the origin to `goal` in `steps` of 0.5 s, with `extra` JSON.
fn built(name: &str, goal: &str, steps: usize, extra: &str) -> Scenario {
    let text = format!(
        r#"{{"name": "{name}", "start": [0, 0, 0, 0, 0, 0], "goal": {goal},
            "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1],
            "horizon": {{"steps": {steps}, "dt": 0.5}}{extra}}}"#
    );
    Scenario::from_json(&text).expect("valid")
}

/// The problems, shipped ones first.
fn problems() -> Vec<Scenario> {
    let mut out: Vec<Scenario> = check::INFEASIBLE
        .iter()
        .map(|n| Scenario::from_json(&check::scenario_text(n)).expect("shipped"))
        .collect();
    let wall = |c: [f64; 2], he: [f64; 2], a: f64| {
        format!(
            r#"{{"shape": "rectangle", "center": [{}, {}], "half_extents": [{}, {}], "angle": {a}}}"#,
            c[0], c[1], he[0], he[1]
        )
    };
    let walls = [
        wall([0.0, 30.0], [12.0, 1.0], 0.0),
        wall([0.0, 50.0], [12.0, 1.0], 0.0),
        wall([-11.0, 40.0], [1.0, 10.0], 0.0),
        wall([11.0, 40.0], [1.0, 10.0], 0.0),
    ];
    let current = r#", "current": {"kind": "uniform", "vx": 0, "vy": -4}"#;
    out.push(built("velocity_against_current", "[0, 40, 0, 0, 3, 0]", 60, current));
    let closed = format!(r#", "obstacles": [{}]"#, walls.join(", "));
    out.push(built("goal_in_closed_box", "[0, 40, 0, 0, 0, 0]", 60, &closed));
    let across = format!(r#", "obstacles": [{}]"#, wall([0.0, 25.0], [400.0, 1.0], 0.1));
    out.push(built("goal_behind_wall", "[10, 50, 0, 0, 0, 0]", 60, &across));
    out.push(built("horizon_too_short", "[0, 150, 0, 0, 0, 0]", 60, ""));
    out
}

/// The median solve time of `repeat` solves, and the last result.
fn timed(sc: &Scenario, repeat: usize) -> (f64, SolveResult) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let r = solve(sc).expect("solve runs");
        times.push(r.solve_time);
        last = Some(r);
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], last.expect("one solve"))
}

/// The checker's verdict on `r` against `sc` (goal excluded when `but_goal`).
fn checked(sc: &Scenario, r: &SolveResult, but_goal: bool) -> String {
    let v = check::json(&sc.to_json());
    let rep = check::check(&v, &r.states, &r.inputs, r.dt);
    let mut tol = check::Tol::default();
    if but_goal {
        tol.goal = f64::INFINITY;
    }
    let verdict = rep.verdict(tol);
    if verdict.ok() {
        "verified".into()
    } else {
        format!("{verdict}")
    }
}

/// The diagnosis entries as `kind index size`, `; `-separated.
fn diagnosis(r: &SolveResult) -> String {
    let names = ["x", "y", "theta", "vx", "vy", "omega"];
    let entries: Vec<String> = r
        .diagnosis
        .iter()
        .map(|v| match v.kind {
            ViolationKind::Goal => format!("goal {} {:.4}", names[v.index % 6], v.size),
            ViolationKind::Obstacle => format!("obstacles[{}] {:.3} m", v.index, v.size),
            ViolationKind::Horizon => format!("horizon +{:.1} s", v.size),
            ViolationKind::Dynamics => format!("dynamics {}", names[v.index % 6]),
            ViolationKind::Limit => format!("limit {}", v.index),
        })
        .collect();
    entries.join("; ")
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let repeat: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(3);
    let out = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "benches/results/verdict.md".into());
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Time to verdict against time to solve\n\n`cargo run --release --example verdict -- {repeat}`: \
         median of {repeat} solves each, on one machine; iterations are the last solve's.\n"
    );
    let _ = writeln!(
        md,
        "| problem | verdict | s | iterations | plan (checker, goal excluded) | max defect | diagnosis | relaxed: status | s | iterations | checker | longer horizon: status | s |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for sc in problems() {
        let (t, r) = timed(&sc, repeat);
        let plan = checked(&sc, &r, true);
        let relaxed = r.relaxed_scenario(&sc);
        let (tr, rr) = timed(&relaxed, repeat);
        let longer = match r.feasible_horizon() {
            Some(total) => {
                let mut l = sc.clone();
                l.horizon.dt = total / l.horizon.steps as f64;
                let (tl, rl) = timed(&l, repeat);
                format!("{} ({:.1} s) | {tl:.3}", rl.status.as_str(), total)
            }
            None => "- | -".into(),
        };
        let line = format!(
            "| {} | {} | {t:.3} | {} | {plan} | {:.1e} | {} | {} | {tr:.3} | {} | {} | {longer} |",
            sc.name,
            r.status.as_str(),
            r.iterations,
            r.max_defect,
            diagnosis(&r),
            rr.status.as_str(),
            rr.iterations,
            checked(&relaxed, &rr, false),
        );
        println!("{line}");
        let _ = writeln!(md, "{line}");
    }
    if let Err(e) = std::fs::write(&out, md) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!("wrote {out}");
}
