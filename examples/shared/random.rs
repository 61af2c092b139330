//! The random problems of the benchmark and hash examples: start and goal at
//! rest in a 120 m box, a random current (none, uniform, whirlpool, vortex,
//! river) of up to 0.8 m/s, up to four circular obstacles kept clear of start
//! and goal, a random cost (none, fuel, distance), 150 steps of 0.5 s.
//! The long family (issue 13): costed trips of 300-700 m over 300-400 steps
//! of 1-2 s, with up to six circles along the route. The harbour family:
//! a rectangular or pointed polygon hull among piers (long thin rectangles
//! at any angle) and convex islands. The traffic family: the first
//! family's trips with vessels (moving circles and rectangles) crossing
//! the route.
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
        let count = (rng.next() * self.most) as usize;
        up_to(count, self.tries, || {
            let s = rng.range(self.along.0, self.along.1);
            let c = [
                start[0] + s * (goal[0] - start[0]) + rng.range(-self.spread, self.spread),
                start[1] + s * (goal[1] - start[1]) + rng.range(-self.spread, self.spread),
            ];
            let r = rng.range(self.radius.0, self.radius.1);
            let clear = |p: [f64; 2]| {
                ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() > r + self.keep
            };
            (clear(start) && clear(goal)).then(|| {
                format!(
                    r#"{{"shape": "circle", "center": [{}, {}], "radius": {}}}"#,
                    c[0], c[1], r
                )
            })
        })
    }
}

/// Up to `count` objects that `one` draws (`None`: the draw was refused),
/// giving up after `tries` draws.
fn up_to(count: usize, tries: usize, mut one: impl FnMut() -> Option<String>) -> Vec<String> {
    let mut out = Vec::new();
    let mut tried = 0;
    while out.len() < count && tried < tries {
        tried += 1;
        out.extend(one());
    }
    out
}

/// Start and goal of a short trip: in a 120 m box, at least 30 m apart.
fn short_trip(rng: &mut Rng) -> ([f64; 2], [f64; 2]) {
    let start = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    let mut goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    while ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt() < 30.0 {
        goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)];
    }
    (start, goal)
}

/// A uniform current of up to `most` m/s in each component, as JSON.
fn uniform_current(rng: &mut Rng, most: f64) -> String {
    let vx = rng.range(-most, most);
    let vy = rng.range(-most, most);
    format!(r#"{{"kind": "uniform", "vx": {vx}, "vy": {vy}}}"#)
}

/// A river 300 m wide through the origin, its top speed drawn in
/// `vmax`, at any angle, as JSON.
fn river_current(rng: &mut Rng, vmax: (f64, f64)) -> String {
    let v = rng.range(vmax.0, vmax.1);
    let angle = rng.range(-3.1, 3.1);
    format!(r#"{{"kind": "river", "vmax": {v}, "half_width": 150, "angle": {angle}}}"#)
}

/// No cost, a fuel cost or a distance cost, as scenario JSON.
fn random_costs(rng: &mut Rng) -> &'static str {
    match (rng.next() * 3.0) as usize {
        0 => "{}",
        1 => r#"{"fuel": 0.0001}"#,
        _ => r#"{"distance": 1.0}"#,
    }
}

/// Knots and step length of a short trip ([`Trip`]).
const TRIP_STEPS: usize = 150;
const TRIP_DT: f64 = 0.5;

/// A short trip from rest to rest, the goal's heading free, over
/// [`TRIP_STEPS`] steps of [`TRIP_DT`] s, with its cost.
struct Trip {
    start: [f64; 2],
    heading: f64,
    goal: [f64; 2],
    costs: &'static str,
}

impl Trip {
    /// From `start` to `goal`, the cost and then the start's heading drawn.
    fn drawn(rng: &mut Rng, start: [f64; 2], goal: [f64; 2]) -> Trip {
        let costs = random_costs(rng);
        let heading = rng.range(-3.1, 3.1);
        Trip {
            start,
            heading,
            goal,
            costs,
        }
    }

    /// The scenario with the JSON `members` (name, hull, current) and the
    /// `obstacles`.
    fn scenario(&self, members: &str, obstacles: &[String]) -> Scenario {
        let (s, g, heading, costs) = (self.start, self.goal, self.heading, self.costs);
        let text = format!(
            r#"{{{members},
                "start": [{}, {}, {heading}, 0, 0, 0], "goal": [{}, {}, null, 0, 0, 0],
                "goal_tolerance": [0, 0, 0, 0.1, 0.1, 0.1],
                "horizon": {{"steps": {TRIP_STEPS}, "dt": {TRIP_DT}}},
                "obstacles": [{}], "costs": {costs}}}"#,
            s[0],
            s[1],
            g[0],
            g[1],
            obstacles.join(",")
        );
        Scenario::from_json(&text).expect("generated scenario is valid")
    }
}

/// The `i`-th random problem drawn from `rng`.
pub fn random_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let (start, goal) = short_trip(rng);
    let current = match (rng.next() * 5.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => uniform_current(rng, 0.6),
        2 => format!(
            r#"{{"kind": "whirlpool", "scale": {}}}"#,
            rng.range(0.2, 0.8)
        ),
        3 => format!(r#"{{"kind": "vortex", "scale": {}}}"#, rng.range(0.2, 0.8)),
        _ => river_current(rng, (0.2, 0.8)),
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
    let members = format!(r#""name": "random_{i}", "current": {current}"#);
    Trip::drawn(rng, start, goal).scenario(&members, &obstacles)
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
/// The obstacles of a harbour problem: piers (rectangles) and islands
/// (convex polygons) along a route.
struct Harbour {
    /// The hull's bounding radius (m).
    hull: f64,
    /// Clearance from start and goal beyond the hull's and the obstacle's
    /// extent (m).
    keep: f64,
}

impl Harbour {
    /// Up to four obstacles as scenario JSON objects, each clear of
    /// `start` and `goal`.
    fn draw(&self, rng: &mut Rng, start: [f64; 2], goal: [f64; 2]) -> Vec<String> {
        let count = 1 + (rng.next() * 4.0) as usize;
        up_to(count, 100, || {
            let s = rng.range(0.2, 0.8);
            let c = [
                start[0] + s * (goal[0] - start[0]) + rng.range(-15.0, 15.0),
                start[1] + s * (goal[1] - start[1]) + rng.range(-15.0, 15.0),
            ];
            let (text, gaps) = if rng.next() < 0.6 {
                let (a, b, angle) = (
                    rng.range(0.75, 2.0),
                    rng.range(5.0, 20.0),
                    rng.range(-3.1, 3.1),
                );
                let text = format!(
                    r#"{{"shape": "rectangle", "center": [{}, {}], "half_extents": [{a}, {b}], "angle": {angle}}}"#,
                    c[0], c[1]
                );
                let gap = |p| rectangle_gap(p, c, [a, b], angle);
                (text, [gap(start), gap(goal)])
            } else {
                let r = rng.range(3.0, 9.0);
                let n = 5 + (rng.next() * 4.0) as usize;
                let mut angles: Vec<f64> = (0..n)
                    .map(|k| (k as f64 + rng.range(0.1, 0.9)) * std::f64::consts::TAU / n as f64)
                    .collect();
                angles.sort_by(f64::total_cmp);
                let points: Vec<String> = angles
                    .iter()
                    .map(|t| format!("[{}, {}]", c[0] + r * t.cos(), c[1] + r * t.sin()))
                    .collect();
                let text = format!(
                    r#"{{"shape": "polygon", "points": [{}]}}"#,
                    points.join(", ")
                );
                let gap = |p: [f64; 2]| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sqrt() - r;
                (text, [gap(start), gap(goal)])
            };
            gaps.iter()
                .all(|g| *g > self.hull + self.keep)
                .then_some(text)
        })
    }
}

/// Distance from `p` to the rectangle at `c` with `half_extents` turned by
/// `angle` (SCENARIO.md: its local frame is a hull's body frame at heading
/// `angle`), 0 inside.
fn rectangle_gap(p: [f64; 2], c: [f64; 2], half: [f64; 2], angle: f64) -> f64 {
    let (s, co) = angle.sin_cos();
    let d = [p[0] - c[0], p[1] - c[1]];
    let local = [co * d[0] - s * d[1], s * d[0] + co * d[1]];
    let out = [
        (local[0].abs() - half[0]).max(0.0),
        (local[1].abs() - half[1]).max(0.0),
    ];
    out[0].hypot(out[1])
}

/// The `i`-th harbour problem drawn from `rng`: a hull 5-10 m long and
/// 2-4 m wide, a rectangle or a polygon with a pointed bow; start and goal
/// at rest 30-85 m apart in a 120 m box, the goal's heading free; no
/// current, a uniform one or a river of up to 0.5 m/s; 1-4 piers
/// (rectangles 1.5-4 m wide, 10-40 m long, at any angle) and convex islands
/// (5-8 vertices on a circle of 3-9 m) along the route, kept 3 m clear of
/// start and goal beyond the hull; a random cost (none, fuel, distance);
/// 150 steps of 0.5 s.
#[allow(dead_code)]
pub fn random_harbour_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let (start, goal) = short_trip(rng);
    let (a, b) = (rng.range(1.0, 2.0), rng.range(2.5, 5.0));
    let hull = if rng.next() < 0.5 {
        format!(r#"{{"shape": "rectangle", "half_extents": [{a}, {b}]}}"#)
    } else {
        format!(
            r#"{{"shape": "polygon", "points": [[{}, {}], [{a}, {}], [{a}, {}], [0, {b}], [{}, {}]]}}"#,
            -a,
            -b,
            -b,
            0.4 * b,
            -a,
            0.4 * b
        )
    };
    let current = match (rng.next() * 3.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => uniform_current(rng, 0.35),
        _ => river_current(rng, (0.1, 0.5)),
    };
    let obstacles = Harbour {
        hull: a.hypot(b),
        keep: 3.0,
    }
    .draw(rng, start, goal);
    let members = format!(r#""name": "harbour_{i}", "hull": {hull}, "current": {current}"#);
    Trip::drawn(rng, start, goal).scenario(&members, &obstacles)
}

/// One vessel of a traffic problem: where it crosses the route and when.
struct Vessel {
    /// Its JSON object (a circle or a rectangle along its course, moving).
    text: String,
    /// Its centre at time 0.
    at: [f64; 2],
    velocity: [f64; 2],
    /// Its bounding radius (m).
    radius: f64,
}

impl Vessel {
    /// A vessel that crosses the route `start` -> `goal` at a fraction of
    /// its length drawn in 0.25..0.75, at a time drawn in 0.2..0.8 of the
    /// horizon `total` (s), at 0.5-2.5 m/s on a course at any angle.
    fn drawn(rng: &mut Rng, start: [f64; 2], goal: [f64; 2], total: f64) -> Vessel {
        let s = rng.range(0.25, 0.75);
        let p = [
            start[0] + s * (goal[0] - start[0]),
            start[1] + s * (goal[1] - start[1]),
        ];
        let tc = rng.range(0.2, 0.8) * total;
        let (speed, course) = (rng.range(0.5, 2.5), rng.range(-3.1, 3.1));
        let velocity = [speed * course.sin(), speed * course.cos()];
        let at = [p[0] - velocity[0] * tc, p[1] - velocity[1] * tc];
        let (text, radius) = if rng.next() < 0.5 {
            let r = rng.range(3.0, 8.0);
            let text = format!(
                r#"{{"shape": "circle", "center": [{}, {}], "radius": {r}, "velocity": [{}, {}]}}"#,
                at[0], at[1], velocity[0], velocity[1]
            );
            (text, r)
        } else {
            let (a, b) = (rng.range(2.0, 4.0), rng.range(6.0, 15.0));
            let text = format!(
                r#"{{"shape": "rectangle", "center": [{}, {}], "half_extents": [{a}, {b}], "angle": {course}, "velocity": [{}, {}]}}"#,
                at[0], at[1], velocity[0], velocity[1]
            );
            (text, a.hypot(b))
        };
        Vessel {
            text,
            at,
            velocity,
            radius,
        }
    }

    /// The least distance from `p` to its bounding circle over times `t0..t1`.
    fn gap(&self, p: [f64; 2], t0: f64, t1: f64) -> f64 {
        (0..=20)
            .map(|k| {
                let t = t0 + (t1 - t0) * k as f64 / 20.0;
                let c = [
                    self.at[0] + self.velocity[0] * t,
                    self.at[1] + self.velocity[1] * t,
                ];
                (c[0] - p[0]).hypot(c[1] - p[1]) - self.radius
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// The `i`-th traffic problem drawn from `rng`: the first family's short
/// trip (rest to rest, 150 steps of 0.5 s, a random cost) with the default
/// disc hull or a rectangular one, no current, a uniform one of up to 0.5
/// m/s or a river of up to 0.8 m/s, and 1-3 vessels (circles of 3-8 m, or
/// rectangles 4-8 m wide and 12-30 m long along their course) crossing the
/// route at 0.5-2.5 m/s at any angle, kept 5 m clear (beyond the hull) of
/// the start over the first 10 s and of the goal over the last 10 s; half
/// of them draw up to one static circle as well.
#[allow(dead_code)]
pub fn random_traffic_scenario(rng: &mut Rng, i: usize) -> Scenario {
    let (start, goal) = short_trip(rng);
    let total = TRIP_STEPS as f64 * TRIP_DT;
    let (hull, reach) = if rng.next() < 0.5 {
        (r#"{"shape": "disc", "radius": 2.5}"#.to_string(), 2.5)
    } else {
        let (a, b) = (rng.range(1.0, 2.5), rng.range(3.0, 8.0));
        (
            format!(r#"{{"shape": "rectangle", "half_extents": [{a}, {b}]}}"#),
            f64::hypot(a, b),
        )
    };
    let current = match (rng.next() * 3.0) as usize {
        0 => r#"{"kind": "none"}"#.to_string(),
        1 => uniform_current(rng, 0.5),
        _ => river_current(rng, (0.2, 0.8)),
    };
    let count = 1 + (rng.next() * 3.0) as usize;
    let keep = reach + 5.0;
    let mut obstacles = up_to(count, 100, || {
        let v = Vessel::drawn(rng, start, goal, total);
        (v.gap(start, 0.0, 10.0) > keep && v.gap(goal, total - 10.0, total) > keep)
            .then_some(v.text)
    });
    if rng.next() < 0.5 {
        let circles = Circles {
            most: 2.0,
            tries: 100,
            along: (0.2, 0.8),
            spread: 15.0,
            radius: (2.0, 6.0),
            keep: 8.0 + reach,
        };
        obstacles.extend(circles.draw(rng, start, goal));
    }
    let members = format!(r#""name": "traffic_{i}", "hull": {hull}, "current": {current}"#);
    Trip::drawn(rng, start, goal).scenario(&members, &obstacles)
}

/// The first `count` traffic problems of `seed` (`examples/benchmark.rs`'
/// traffic family), named `traffic_{i}`.
#[allow(dead_code)]
pub fn traffic_problems(seed: u64, count: usize) -> Vec<Scenario> {
    first_of_seed(seed.max(1) ^ 0x7a4f_f1c5, count, random_traffic_scenario)
}

/// The first `count` problems `draw` makes from a generator seeded with
/// `seed` (at least 1).
fn first_of_seed(seed: u64, count: usize, draw: fn(&mut Rng, usize) -> Scenario) -> Vec<Scenario> {
    let mut rng = Rng(seed.max(1));
    (0..count).map(|i| draw(&mut rng, i)).collect()
}

/// The first `count` harbour problems of `seed` (`examples/benchmark.rs`'
/// harbour family), named `harbour_{i}`.
#[allow(dead_code)]
pub fn harbour_problems(seed: u64, count: usize) -> Vec<Scenario> {
    first_of_seed(seed.max(1) ^ 0x4a7b_0e12, count, random_harbour_scenario)
}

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
    let list = arg.filter(|a| !a.trim().is_empty())?;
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
