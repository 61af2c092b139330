//! Time to an infeasible verdict against time to a solution, on problems
//! without one: the three infeasible shipped scenarios and one of each kind
//! built infeasible (a goal velocity against a current the boat cannot
//! hold, a goal in a closed box, a goal behind a wall across the way, a
//! horizon too short). For each, the verdict (with its closest plan, the
//! checker's judgement of that plan for everything but the goal, and the
//! diagnosis), then the scenario relaxed by what the diagnosis reports
//! solved from scratch (and, with a horizon suggested, the scenario with
//! that horizon). Times are the median of `REPEAT` solves (default 3).
//! `RANDOM` (default 0) random walled problems follow, one solve each:
//! closed boxes of random place, size, wall thickness and angle around the
//! goal, and walls across the way of random place, angle and thickness,
//! some in a uniform current; each counts as handled when its verdict is
//! infeasible, its plan verifies for everything but the goal and keeps
//! clear, and its relaxed scenario solves and verifies.
//!
//! `cargo run --release --example verdict -- [REPEAT] [OUT.md] [RANDOM] [SEED]`
//! (default `benches/results/verdict.md`, seed 17).

use std::fmt::Write as _;

use boatsqp::sqp::{solve, Scenario, SolveResult, ViolationKind};

#[path = "../tests/check/mod.rs"]
mod check;

// only its generator is used here
#[allow(dead_code)]
#[path = "shared/random.rs"]
mod random;
use random::Rng;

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
    out.push(built(
        "velocity_against_current",
        "[0, 40, 0, 0, 3, 0]",
        60,
        current,
    ));
    let closed = format!(r#", "obstacles": [{}]"#, walls.join(", "));
    out.push(built(
        "goal_in_closed_box",
        "[0, 40, 0, 0, 0, 0]",
        60,
        &closed,
    ));
    let across = format!(
        r#", "obstacles": [{}]"#,
        wall([0.0, 25.0], [400.0, 1.0], 0.1)
    );
    out.push(built(
        "goal_behind_wall",
        "[10, 50, 0, 0, 0, 0]",
        60,
        &across,
    ));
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
            ViolationKind::Rate => format!("rate {} {:.4}", v.index, v.size),
        })
        .collect();
    entries.join("; ")
}

/// A rectangle obstacle rotated by `a` about `(cx, cy)`, centred at `d`
/// from it before the rotation (the scenario's convention: from +y toward
/// +x, `Pose::transform_point`).
fn wall_at(cx: f64, cy: f64, d: [f64; 2], he: [f64; 2], a: f64) -> String {
    let (s, c) = a.sin_cos();
    let (x, y) = (cx + c * d[0] + s * d[1], cy - s * d[0] + c * d[1]);
    format!(
        r#"{{"shape": "rectangle", "center": [{x}, {y}], "half_extents": [{}, {}], "angle": {a}}}"#,
        he[0], he[1]
    )
}

/// Random walled problem `i`: a closed box around the goal (even `i`) or a
/// wall across the way (odd), a current in every third.
fn random_walled(rng: &mut Rng, i: usize) -> Scenario {
    let (gx, gy) = (rng.range(-30.0, 30.0), rng.range(35.0, 60.0));
    let (t, a) = (rng.range(0.3, 3.0), rng.range(-0.5, 0.5));
    let walls = if i.is_multiple_of(2) {
        let (w, h) = (rng.range(8.0, 30.0), rng.range(8.0, 30.0));
        let (hw, hh) = (0.5 * w + 0.5 * t, 0.5 * h + 0.5 * t);
        vec![
            wall_at(gx, gy, [0.0, -hh], [hw + 0.5 * t, 0.5 * t], a),
            wall_at(gx, gy, [0.0, hh], [hw + 0.5 * t, 0.5 * t], a),
            wall_at(gx, gy, [-hw, 0.0], [0.5 * t, hh + 0.5 * t], a),
            wall_at(gx, gy, [hw, 0.0], [0.5 * t, hh + 0.5 * t], a),
        ]
    } else {
        let y = rng.range(12.0, gy - 8.0);
        vec![wall_at(0.0, y, [0.0, 0.0], [500.0, 0.5 * t], a)]
    };
    let current = if i % 3 == 2 {
        let (v, d) = (rng.range(0.2, 0.8), rng.range(0.0, std::f64::consts::TAU));
        format!(
            r#", "current": {{"kind": "uniform", "vx": {}, "vy": {}}}"#,
            v * d.cos(),
            v * d.sin()
        )
    } else {
        String::new()
    };
    let extra = format!(r#"{current}, "obstacles": [{}]"#, walls.join(", "));
    let steps = 60 + 10 * (i % 5);
    built(
        &format!("walled_{i}"),
        &format!("[{gx}, {gy}, 0, 0, 0, 0]"),
        steps,
        &extra,
    )
}

/// Solve `count` random walled problems from `seed`: one table line each
/// and the number handled.
fn random_table(count: usize, seed: u64, md: &mut String) -> usize {
    let mut rng = Rng(seed);
    let mut handled = 0;
    let _ = writeln!(
        md,
        "\n## Random walled problems (seed {seed})\n\n| problem | verdict | s | iterations | plan (checker, goal excluded) | keeps clear | diagnosis | relaxed | s | checker |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for i in 0..count {
        let sc = random_walled(&mut rng, i);
        if sc.validate().is_err() {
            continue;
        }
        let r = solve(&sc).expect("solve runs");
        let plan = checked(&sc, &r, true);
        let clear = r
            .diagnosis
            .iter()
            .all(|v| v.kind != ViolationKind::Obstacle);
        let relaxed = r.relaxed_scenario(&sc).expect("the result's own scenario");
        let rr = solve(&relaxed).expect("solve runs");
        let rcheck = checked(&relaxed, &rr, false);
        let ok = r.status.as_str() == "infeasible"
            && plan == "verified"
            && clear
            && rcheck == "verified";
        handled += usize::from(ok);
        let line = format!(
            "| {} | {} | {:.3} | {} | {plan} | {clear} | {} | {} | {:.3} | {rcheck} |",
            sc.name,
            r.status.as_str(),
            r.solve_time,
            r.iterations,
            diagnosis(&r),
            rr.status.as_str(),
            rr.solve_time,
        );
        println!("{line}");
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(md, "\n{handled} of {count} handled.");
    handled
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
        "# Time to verdict against time to solve\n\n`cargo run --release --example verdict -- {}`: \
         median of {repeat} solves each (the random problems: one), on one machine; iterations are \
         the last solve's. Verdict times include the closest plan and any horizon search.\n",
        args.join(" ")
    );
    let _ = writeln!(
        md,
        "| problem | verdict | s | iterations | plan (checker, goal excluded) | max defect | diagnosis | relaxed: status | s | iterations | checker | longer horizon: status | s |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for sc in problems() {
        let (t, r) = timed(&sc, repeat);
        let plan = checked(&sc, &r, true);
        let relaxed = r.relaxed_scenario(&sc).expect("the result's own scenario");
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
    let count: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0);
    let seed: u64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(17);
    if count > 0 {
        let handled = random_table(count, seed, &mut md);
        println!("{handled} of {count} random walled problems handled");
    }
    if let Err(e) = std::fs::write(&out, md) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
    println!("wrote {out}");
}
