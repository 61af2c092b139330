//! The random problems of the benchmark and hash examples: start and goal at
//! rest in a 120 m box, a random current (none, uniform, whirlpool, vortex,
//! river) of up to 0.8 m/s, up to four circular obstacles kept clear of start
//! and goal, a random cost (none, fuel, distance), 150 steps of 0.5 s.
//! The long family (issue 13): costed trips of 300-700 m over 300-400 steps
//! of 1-2 s, with up to six circles along the route.
//! Included by `#[path]` from the examples; it owns nothing else.

use boatsqp::sqp::{InitialGuess, Scenario};

/// xorshift64*: a small deterministic generator, enough for test problems.
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// How circles are scattered along a route.
struct Circles {
    /// Up to `most` (exclusive) circles.
    most: f64,
    /// Draws before giving up on the count.
    tries: usize,
    /// Where along the route (fractions) their centres fall ...
    along: (f64, f64),
    /// ... and how far off it (m).
    spread: f64,
    /// Radii (m).
    radius: (f64, f64),
    /// Clearance from start and goal beyond the radius (m).
    keep: f64,
}

impl Circles {
    /// The circles as scenario JSON objects.
    fn draw(&self, rng: &mut Rng, start: [f64; 2], goal: [f64; 2]) -> Vec<String> {
        let mut obstacles = Vec::new();
        let count = (rng.next() * self.most) as usize;
        let mut tries = 0;
        while obstacles.len() < count && tries < self.tries {
            tries += 1;
            let s = rng.range(self.along.0, self.along.1);
            let c = [
                start[0] + s * (goal[0] - start[0]) + rng.range(-self.spread, self.spread),
                start[1] + s * (goal[1] - start[1]) + rng.range(-self.spread, self.spread),
            ];
            let r = rng.range(self.radius.0, self.radius.1);
            let clear = |p: [f64; 2]| {
                ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() > r + self.keep
            };
            if clear(start) && clear(goal) {
                obstacles.push(format!(
                    r#"{{"shape": "circle", "center": [{}, {}], "radius": {}}}"#,
                    c[0], c[1], r
                ));
            }
        }
        obstacles
    }
}

/// The `i`-th random problem drawn from `rng`.
pub fn random_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let start = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    let mut goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    while ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt() < 30.0 {
        goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    }
    let current = match (rng.next() * 5.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => format!(
            r#"{{"kind": "uniform", "vx": {}, "vy": {}}}"#,
            rng.range(-0.6, 0.6),
            rng.range(-0.6, 0.6)
        ),
        2 => format!(
            r#"{{"kind": "whirlpool", "scale": {}}}"#,
            rng.range(0.2, 0.8)
        ),
        3 => format!(r#"{{"kind": "vortex", "scale": {}}}"#, rng.range(0.2, 0.8)),
        _ => format!(
            r#"{{"kind": "river", "vmax": {}, "half_width": 150, "angle": {}}}"#,
            rng.range(0.2, 0.8),
            rng.range(-3.1, 3.1)
        ),
    };
    let circles = Circles {
        most: 5.0,
        tries: 100,
        along: (0.0, 1.0),
        spread: 15.0,
        radius: (2.0, 8.0),
        keep: 8.0,
    };
    let obstacles = circles.draw(rng, start, goal);
    let costs = match (rng.next() * 3.0) as usize {
        0 => "{}",
        1 => r#"{"fuel": 0.0001}"#,
        _ => r#"{"distance": 1.0}"#,
    };
    let heading = rng.range(-3.1, 3.1);
    let text = format!(
        r#"{{"name": "random_{i}", "current": {current},
            "start": [{}, {}, {heading}, 0, 0, 0], "goal": [{}, {}, null, 0, 0, 0],
            "goal_tolerance": [0, 0, 0, 0.1, 0.1, 0.1],
            "horizon": {{"steps": 150, "dt": 0.5}},
            "obstacles": [{}], "costs": {costs}}}"#,
        start[0],
        start[1],
        goal[0],
        goal[1],
        obstacles.join(",")
    );
    Scenario::from_json(&text).expect("generated scenario is valid")
}

/// The `i`-th long random problem drawn from `rng`: start at rest, goal at
/// rest 300-700 m away in a random direction, a random current (none,
/// uniform, whirlpool, vortex or river of up to 0.8 m/s, whirlpool and
/// vortex centred on the route), up to six circles of 3-12 m kept clear of
/// start and goal, a fuel or distance cost, `N` in 300..400, `dt` in 1..2 s.
#[allow(dead_code)]
pub fn random_long_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let start = [rng.range(-100.0, 100.0), rng.range(-100.0, 100.0)];
    let (dist, dir) = (rng.range(300.0, 700.0), rng.range(-3.1, 3.1));
    let goal = [start[0] + dist * dir.sin(), start[1] + dist * dir.cos()];
    let mid = [0.5 * (start[0] + goal[0]), 0.5 * (start[1] + goal[1])];
    let speed = rng.range(0.2, 0.8);
    let current = match (rng.next() * 5.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => {
            let a = rng.range(-3.1, 3.1);
            format!(
                r#"{{"kind": "uniform", "vx": {}, "vy": {}}}"#,
                speed * a.sin(),
                speed * a.cos()
            )
        }
        2 => format!(
            r#"{{"kind": "whirlpool", "scale": {speed}, "center": [{}, {}]}}"#,
            mid[0], mid[1]
        ),
        3 => format!(
            r#"{{"kind": "vortex", "scale": {speed}, "center": [{}, {}]}}"#,
            mid[0], mid[1]
        ),
        _ => format!(
            r#"{{"kind": "river", "vmax": {speed}, "half_width": 400, "center": [{}, {}], "angle": {}}}"#,
            mid[0],
            mid[1],
            rng.range(-3.1, 3.1)
        ),
    };
    let circles = Circles {
        most: 7.0,
        tries: 200,
        along: (0.1, 0.9),
        spread: 40.0,
        radius: (3.0, 12.0),
        keep: 15.0,
    };
    let obstacles = circles.draw(rng, start, goal);
    let costs = if rng.next() < 0.5 {
        r#"{"fuel": 0.0001}"#
    } else {
        r#"{"distance": 1.0}"#
    };
    let steps = 300 + (rng.next() * 100.0) as usize;
    let dt = rng.range(1.0, 2.0);
    let heading = rng.range(-3.1, 3.1);
    let text = format!(
        r#"{{"name": "long_{i}", "current": {current},
            "start": [{}, {}, {heading}, 0, 0, 0], "goal": [{}, {}, null, 0, 0, 0],
            "goal_tolerance": [0, 0, 0, 0.1, 0.1, 0.1],
            "horizon": {{"steps": {steps}, "dt": {dt}}},
            "obstacles": [{}], "costs": {costs}}}"#,
        start[0],
        start[1],
        goal[0],
        goal[1],
        obstacles.join(",")
    );
    Scenario::from_json(&text).expect("generated scenario is valid")
}

/// The random seeds of a command-line argument, `"A,B,..."` (entries that
/// do not parse are skipped), or `default` without one.
#[allow(dead_code)]
pub fn seed_list(arg: Option<&String>, default: &str) -> Vec<u64> {
    arg.map_or(default, String::as_str)
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect()
}

/// The `solver.costed_starts` a command-line argument names,
/// comma-separated (`obstacle_aware,astern`), or `None` without one; a name
/// that is not a start ends the program with a message.
#[allow(dead_code)]
pub fn costed_starts_arg(arg: Option<&String>) -> Option<Vec<InitialGuess>> {
    let list = arg?;
    let text = format!("{:?}", list.split(',').map(str::trim).collect::<Vec<_>>());
    match serde_json::from_str(&text) {
        Ok(starts) => Some(starts),
        Err(e) => {
            eprintln!("starts {list:?}: {e}");
            std::process::exit(2);
        }
    }
}

/// The costed ones among the first `count` random problems of each seed,
/// named `seed{SEED}/random_{i}` (the costed examples' sets).
#[allow(dead_code)]
pub fn costed_random(seeds: &[u64], count: usize) -> Vec<Scenario> {
    let mut problems = Vec::new();
    for &seed in seeds {
        let mut rng = Rng(seed);
        for i in 0..count {
            let mut sc = random_scenario(&mut rng, i);
            if sc.costs.any() {
                sc.name = format!("seed{seed}/{}", sc.name);
                problems.push(sc);
            }
        }
    }
    problems
}
