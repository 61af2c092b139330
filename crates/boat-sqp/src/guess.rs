//! Initial trajectories for the SCP: the paper's straight line and an
//! obstacle-aware shortest path around the inflated static obstacles,
//! sailed bow first, stern first (astern), or retimed so that moving
//! obstacles go by (let-by, `timing.rs`).
//!
//! The obstacle-aware guess searches a grid (A*, 8-connected) around the
//! obstacles inflated by the hull's half width and the clearance, shortens
//! the path by line of sight, times it along the horizon with a smooth speed
//! profile, and estimates the inputs by inverting the dynamics (the thrust
//! that produces each step's acceleration against the drag).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::PI;

use boat_dynamics::{dynamics, Control, State};

use crate::geometry::{signed_distance, Collider, Pose, Shape};
use crate::scenario::{Problem, ResolvedObstacle};
use crate::timing;

/// A trajectory: `N + 1` states and `N` inputs, and the step length it is
/// timed for.
#[derive(Debug, Clone, PartialEq)]
pub struct Guess {
    /// States.
    pub states: Vec<State>,
    /// Inputs.
    pub inputs: Vec<Control>,
    /// The step length the trajectory is timed for. With free time the
    /// solve starts from it (clamped to the bounds); `None`, or a fixed
    /// duration: the scenario's `dt`.
    pub dt: Option<f64>,
}

fn wrap(a: f64) -> f64 {
    let mut a = (a + PI) % (2.0 * PI);
    if a < 0.0 {
        a += 2.0 * PI;
    }
    a - PI
}

/// The multiple of 2 pi to add to travel headings running from `first` to
/// `last` so that turning from the start heading onto them and off them onto
/// the goal heading (absolute, not wrapped) is least.
fn branch_shift(p: &Problem, first: f64, last: f64) -> f64 {
    let start = p.start[2];
    let Some(goal) = p.scenario.goal[2] else {
        return 0.0;
    };
    let turning = |k: f64| {
        let sh = 2.0 * PI * k;
        (first + sh - start).abs() + (goal - last - sh).abs()
    };
    let best = [-1.0, 0.0, 1.0]
        .into_iter()
        .min_by(|a, b| turning(*a).total_cmp(&turning(*b)))
        .unwrap_or(0.0);
    2.0 * PI * best
}

/// Knots needed to turn the heading by `angle` from rest and stop again,
/// with the stern thrust's largest yaw moment (bang-bang), plus a margin.
fn turn_knots(p: &Problem, angle: f64) -> usize {
    let t = turn_seconds(p, angle);
    // at least 10 knots, at most a third of the horizon (`clamp` would panic
    // for N < 30, where the cap is below the floor)
    ((t / p.dt()).ceil() as usize)
        .max(10)
        .min((p.steps() / 3).max(1))
}

/// Goal position, with free components taken from the start.
fn goal_xy(p: &Problem) -> (f64, f64) {
    let g = &p.scenario.goal;
    (g[0].unwrap_or(p.start[0]), g[1].unwrap_or(p.start[1]))
}

/// Heading that points from `a` to `b` (from +y toward +x).
fn heading(a: (f64, f64), b: (f64, f64)) -> f64 {
    (b.0 - a.0).atan2(b.1 - a.1)
}

/// The paper's guess (Sec. IV-A): straight line, constant heading toward the
/// goal, constant velocity, zero thrust, thrust angle turning over the first
/// and last 10 steps.
pub fn straight_line(p: &Problem) -> Guess {
    let n = p.steps();
    let dt = p.dt();
    let s = p.start;
    let g = goal_xy(p);
    let head = {
        let h = heading((s[0], s[1]), g);
        let h = s[2] + wrap(h - s[2]);
        h + branch_shift(p, h, h)
    };
    let t_total = n as f64 * dt;
    let (vx, vy) = ((g.0 - s[0]) / t_total, (g.1 - s[1]) / t_total);
    let mut states = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let a = k as f64 / n as f64;
        states.push(State::from([
            s[0] + a * (g.0 - s[0]),
            s[1] + a * (g.1 - s[1]),
            head,
            vx,
            vy,
            0.0,
        ]));
    }
    states[0] = s;
    apply_goal(p, &mut states[n]);
    let lim = p.scenario.limits.thrust_angle;
    let turn_in = (-(head - s[2])).clamp(-lim, lim);
    let goal_head = p.scenario.goal[2].unwrap_or(head);
    let turn_out = (-(goal_head - head)).clamp(-lim, lim);
    let inputs = (0..n)
        .map(|k| {
            let delta = if k < 10 {
                turn_in
            } else if k + 10 >= n {
                turn_out
            } else {
                0.0
            };
            Control::new(0.0, delta)
        })
        .collect();
    Guess {
        states,
        inputs,
        dt: Some(dt),
    }
}

fn apply_goal(p: &Problem, x: &mut State) {
    for i in 0..6 {
        if let Some(g) = p.scenario.goal[i] {
            x[i] = g;
        }
    }
}

#[derive(Copy, Clone, PartialEq)]
struct Node {
    f: f64,
    idx: usize,
}
impl Eq for Node {}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.partial_cmp(&self.f)
            .unwrap_or(Ordering::Equal)
            .then(o.idx.cmp(&self.idx))
    }
}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Occupancy grid of the inflated static obstacles.
struct Grid {
    x0: f64,
    y0: f64,
    h: f64,
    nx: usize,
    ny: usize,
    blocked: Vec<bool>,
}

impl Grid {
    fn cell(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.x0) / self.h)
            .round()
            .clamp(0.0, (self.nx - 1) as f64) as usize;
        let j = ((y - self.y0) / self.h)
            .round()
            .clamp(0.0, (self.ny - 1) as f64) as usize;
        (i, j)
    }
    fn center(&self, i: usize, j: usize) -> (f64, f64) {
        (self.x0 + i as f64 * self.h, self.y0 + j as f64 * self.h)
    }
    fn is_blocked(&self, x: f64, y: f64) -> bool {
        let (i, j) = self.cell(x, y);
        self.blocked[j * self.nx + i]
    }
    fn segment_clear(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        // at most 1e5 samples: a segment between points near f64::MAX (whose
        // length overflows, or is astronomically longer than a cell) must not
        // loop for ever; the grid itself is at most 251 cells across
        let m = (len / (0.5 * self.h)).ceil();
        let m = if m.is_finite() {
            m.clamp(1.0, 1e5)
        } else {
            1e5
        } as usize;
        (0..=m).all(|i| {
            let s = i as f64 / m as f64;
            !self.is_blocked(a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1))
        })
    }
}

/// Half the hull's width across the body (the clearance a bow-first boat needs sideways).
fn half_width(shape: &Shape) -> f64 {
    match shape {
        Shape::Disc { radius } => *radius,
        Shape::Rectangle { half_extents } => half_extents[0],
        Shape::Polygon { points } => {
            let lo = points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let hi = points
                .iter()
                .map(|p| p[0])
                .fold(f64::NEG_INFINITY, f64::max);
            0.5 * (hi - lo)
        }
    }
}

/// A shortest path around the inflated static obstacles (start to goal), or
/// `None` when there are none in the way or no path exists.
pub fn shortest_path(p: &Problem) -> Option<Vec<(f64, f64)>> {
    shortest_path_until(p, &|| false)
}

/// [`shortest_path`] that gives up (returns `None`) as soon as `stop()` says
/// so: the search on a fine grid around many obstacles must not outlast the
/// solve's time limit.
pub fn shortest_path_until(p: &Problem, stop: &dyn Fn() -> bool) -> Option<Vec<(f64, f64)>> {
    path_search(p, stop, false)
}

/// [`shortest_path_until`]; when no path reaches the goal and `nearest`,
/// the shortest path to the reachable cell nearest the goal instead.
fn path_search(p: &Problem, stop: &dyn Fn() -> bool, nearest: bool) -> Option<Vec<(f64, f64)>> {
    let s = (p.start[0], p.start[1]);
    let g = goal_xy(p);
    let inflate = half_width(&p.hull_shape) + p.scenario.clearance + 0.5;
    let (statics, bounds) = search_window(p, s, g, inflate)?;
    let mut grid = Grid::covering(bounds, inflate);
    grid.block(&statics, inflate, stop)?;
    if grid.segment_clear(s, g) {
        return None;
    }
    // The start may overlap an inflated obstacle (a boat leaving a berth): free its cell.
    let nx = grid.nx;
    let (si, sj) = grid.cell(s.0, s.1);
    let (gi, gj) = grid.cell(g.0, g.1);
    grid.blocked[sj * nx + si] = false;
    grid.blocked[gj * nx + gi] = false;
    let goal = gj * nx + gi;
    let cells = match grid.astar(sj * nx + si, goal, stop) {
        Some(cells) => cells,
        None if nearest && !stop() => {
            let end = grid.nearest_reachable(sj * nx + si, g);
            grid.astar(sj * nx + si, end, stop)?
        }
        None => return None,
    };
    let mut pts: Vec<(f64, f64)> = cells.iter().map(|&c| grid.center(c % nx, c / nx)).collect();
    pts[0] = s;
    if cells.last() == Some(&goal) {
        let last = pts.len() - 1;
        pts[last] = g;
    }
    grid.shorten(&pts, stop)
}

/// Bounds `(xmin, xmax, ymin, ymax)` of the area the search covers.
type Bounds = (f64, f64, f64, f64);

/// The static obstacles near the route from `s` to `g` and the area the
/// search covers, or `None` when no static obstacle is near.
///
/// Search near the route: the box of start and goal widened by half their
/// distance (at least 30 m), grown to hold the obstacles that reach into it
/// so that the path can go round them; obstacles far away do not coarsen
/// the grid.
fn search_window(
    p: &Problem,
    s: (f64, f64),
    g: (f64, f64),
    inflate: f64,
) -> Option<(Vec<&ResolvedObstacle>, Bounds)> {
    let statics: Vec<_> = p.obstacles.iter().filter(|o| !o.is_moving()).collect();
    if statics.is_empty() {
        return None;
    }
    let dist = ((g.0 - s.0).powi(2) + (g.1 - s.1).powi(2)).sqrt();
    let widen = (0.5 * dist).max(30.0);
    let (wx0, wx1) = (s.0.min(g.0) - widen, s.0.max(g.0) + widen);
    let (wy0, wy1) = (s.1.min(g.1) - widen, s.1.max(g.1) + widen);
    let overlaps = |o: &&ResolvedObstacle| {
        o.pose0.x + o.radius + inflate >= wx0
            && o.pose0.x - o.radius - inflate <= wx1
            && o.pose0.y + o.radius + inflate >= wy0
            && o.pose0.y - o.radius - inflate <= wy1
    };
    let statics: Vec<_> = statics.into_iter().filter(overlaps).collect();
    if statics.is_empty() {
        return None;
    }
    let (mut xmin, mut xmax) = (s.0.min(g.0), s.0.max(g.0));
    let (mut ymin, mut ymax) = (s.1.min(g.1), s.1.max(g.1));
    for o in &statics {
        xmin = xmin.min((o.pose0.x - o.radius).max(wx0 - widen));
        xmax = xmax.max((o.pose0.x + o.radius).min(wx1 + widen));
        ymin = ymin.min((o.pose0.y - o.radius).max(wy0 - widen));
        ymax = ymax.max((o.pose0.y + o.radius).min(wy1 + widen));
    }
    Some((statics, (xmin, xmax, ymin, ymax)))
}

impl Grid {
    /// A free grid over `bounds` padded by 20 m plus `inflate`, with at most
    /// about 250 cells along its longer side (cells at least 0.25 m).
    fn covering((xmin, xmax, ymin, ymax): Bounds, inflate: f64) -> Grid {
        let pad = 20.0 + inflate;
        let (x0, y0) = (xmin - pad, ymin - pad);
        let extent = (xmax - xmin + 2.0 * pad).max(ymax - ymin + 2.0 * pad);
        let h = (extent / 250.0).max(0.25);
        let nx = ((xmax - xmin + 2.0 * pad) / h).ceil() as usize + 1;
        let ny = ((ymax - ymin + 2.0 * pad) / h).ceil() as usize + 1;
        Grid {
            x0,
            y0,
            h,
            nx,
            ny,
            blocked: vec![false; nx * ny],
        }
    }

    /// Block every cell whose centre a disc of radius `inflate` cannot
    /// occupy; `None` when `stop()` says so.
    fn block(
        &mut self,
        statics: &[&ResolvedObstacle],
        inflate: f64,
        stop: &dyn Fn() -> bool,
    ) -> Option<()> {
        let probe = Collider::new(&Shape::Disc { radius: inflate }).ok()?;
        for o in statics {
            if stop() {
                return None;
            }
            let (ilo, jlo) = self.cell(
                o.pose0.x - o.radius - inflate,
                o.pose0.y - o.radius - inflate,
            );
            let (ihi, jhi) = self.cell(
                o.pose0.x + o.radius + inflate,
                o.pose0.y + o.radius + inflate,
            );
            for j in jlo..=jhi {
                for i in ilo..=ihi {
                    let c = self.center(i, j);
                    let pose = Pose {
                        x: c.0,
                        y: c.1,
                        theta: 0.0,
                    };
                    if signed_distance(&probe, pose, &o.collider, o.pose0).distance < 0.0 {
                        self.blocked[j * self.nx + i] = true;
                    }
                }
            }
        }
        Some(())
    }

    /// A* over the 8-connected free cells from `start` to `goal`: the cells
    /// of the path, start first; `None` without a path or when `stop()` says so.
    fn astar(&self, start: usize, goal: usize, stop: &dyn Fn() -> bool) -> Option<Vec<usize>> {
        let (nx, ny, h) = (self.nx, self.ny, self.h);
        let (gi, gj) = (goal % nx, goal / nx);
        let hdist = |idx: usize| {
            let (i, j) = (idx % nx, idx / nx);
            let (dx, dy) = ((i as f64 - gi as f64).abs(), (j as f64 - gj as f64).abs());
            h * (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy))
        };
        let mut cost = vec![f64::INFINITY; nx * ny];
        let mut parent = vec![usize::MAX; nx * ny];
        let mut open = BinaryHeap::new();
        cost[start] = 0.0;
        open.push(Node {
            f: hdist(start),
            idx: start,
        });
        let mut popped = 0usize;
        while let Some(Node { idx, .. }) = open.pop() {
            if idx == goal {
                break;
            }
            popped += 1;
            if popped & 0xfff == 0 && stop() {
                return None;
            }
            for (nidx, step) in self.neighbours(idx) {
                let c = cost[idx] + step;
                if c < cost[nidx] {
                    cost[nidx] = c;
                    parent[nidx] = idx;
                    open.push(Node {
                        f: c + hdist(nidx),
                        idx: nidx,
                    });
                }
            }
        }
        if parent[goal] == usize::MAX {
            return None;
        }
        let mut cells = vec![goal];
        while let Some(&last) = cells.last() {
            if last == start {
                break;
            }
            cells.push(parent[last]);
        }
        cells.reverse();
        Some(cells)
    }

    /// The free 8-neighbours of cell `idx` with the length of the step to each.
    fn neighbours(&self, idx: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (nx, ny, h) = (self.nx, self.ny, self.h);
        let (i, j) = ((idx % nx) as isize, (idx / nx) as isize);
        [
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (-1, 1),
            (1, -1),
            (1, 1),
        ]
        .into_iter()
        .filter_map(move |(di, dj): (isize, isize)| {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= nx as isize || nj >= ny as isize {
                return None;
            }
            let nidx = nj as usize * nx + ni as usize;
            if self.blocked[nidx] {
                return None;
            }
            let step = if di != 0 && dj != 0 {
                h * std::f64::consts::SQRT_2
            } else {
                h
            };
            Some((nidx, step))
        })
    }

    /// Line-of-sight shortening of the polyline `pts`: from each kept point,
    /// the farthest later point in clear sight.
    fn shorten(&self, pts: &[(f64, f64)], stop: &dyn Fn() -> bool) -> Option<Vec<(f64, f64)>> {
        let last = pts.len() - 1;
        let mut out = vec![pts[0]];
        let mut i = 0;
        while i < last {
            if stop() {
                return None;
            }
            let mut j = last;
            while j > i + 1 && !self.segment_clear(pts[i], pts[j]) {
                j -= 1;
            }
            out.push(pts[j]);
            i = j;
        }
        Some(out)
    }
}

/// The obstacle-aware guess: the shortest path timed along the horizon, or
/// the straight line with estimated inputs when nothing is in the way.
pub fn obstacle_aware(p: &Problem) -> Guess {
    obstacle_aware_until(p, &|| false)
}

/// [`obstacle_aware`] whose path search stops when `stop()` says so (then
/// the straight line is timed instead).
pub fn obstacle_aware_until(p: &Problem, stop: &dyn Fn() -> bool) -> Guess {
    timed_path(p, &route_until(p, stop))
}

/// The shortest path around the obstacles, or the straight segment from
/// start to goal when there is none in the way (or the search was stopped).
/// When the obstacles shut the goal in, the path ends at the reachable
/// point nearest it. It goes around the static obstacles only, so it does
/// not depend on `dt`.
pub fn route_until(p: &Problem, stop: &dyn Fn() -> bool) -> Vec<(f64, f64)> {
    let s = (p.start[0], p.start[1]);
    path_search(p, stop, true).unwrap_or_else(|| vec![s, goal_xy(p)])
}

/// [`route_until`], `None` when the search was stopped.
pub fn reachable_route_until(p: &Problem, stop: &dyn Fn() -> bool) -> Option<Vec<(f64, f64)>> {
    let route = route_until(p, stop);
    (!stop()).then_some(route)
}

impl Grid {
    /// The free cell reachable from `start` (8-connected) nearest the point `g`.
    fn nearest_reachable(&self, start: usize, g: (f64, f64)) -> usize {
        let mut seen = vec![false; self.blocked.len()];
        let mut todo = vec![start];
        seen[start] = true;
        let mut best = (f64::INFINITY, start);
        while let Some(idx) = todo.pop() {
            let c = self.center(idx % self.nx, idx / self.nx);
            let d = (c.0 - g.0).hypot(c.1 - g.1);
            if d < best.0 {
                best = (d, idx);
            }
            for (n, _) in self.neighbours(idx) {
                if !seen[n] {
                    seen[n] = true;
                    todo.push(n);
                }
            }
        }
        best.1
    }
}

/// The astern guess: the obstacle-aware path with the bow kept pointing
/// away from the direction of travel, so that the boat backs along it
/// (inputs by inverse dynamics, reverse thrust). When the goal lies behind
/// the bow this avoids turning around, which can cost more than the trip.
pub fn astern_until(p: &Problem, stop: &dyn Fn() -> bool) -> Guess {
    astern_along(p, &route_until(p, stop))
}

/// [`astern_until`] along a route already found ([`route_until`]).
pub fn astern_along(p: &Problem, route: &[(f64, f64)]) -> Guess {
    timed_path_facing(p, route, Facing::Stern, Pace::Smooth).0
}

/// The let-by guess: the obstacle-aware route (`route`) retimed so that
/// the moving obstacles go by (`timing.rs`), bow first; `None` where the
/// smooth timing of [`timed_path`] meets none of them (the guess would be
/// that one).
pub fn let_by_along(p: &Problem, route: &[(f64, f64)]) -> Option<Guess> {
    let (g, retimed) = timed_path_facing(p, route, Facing::Bow, Pace::LetBy);
    retimed.then_some(g)
}

/// The step length a free-time solve starts from: the scenario's `dt`,
/// lengthened (within the bounds) to a duration the boat can make along
/// the obstacle-aware `route` ([`route_until`], [`makeable_duration`]);
/// with a time cost, that duration itself, so that a minimum-time solve
/// starts near its answer rather than wherever the scenario's `dt` put it.
/// Without free time: the scenario's `dt`.
pub fn free_time_start(p: &Problem, route: &[(f64, f64)]) -> f64 {
    let Some((lo, hi)) = p.free_time() else {
        return p.dt();
    };
    let makeable = makeable_duration(p, route) / p.steps() as f64;
    let dt = if p.scenario.costs.time > 0.0 {
        makeable
    } else {
        p.dt().max(makeable)
    };
    dt.clamp(lo, hi)
}

/// A duration in which the boat can sail `path` from rest to rest with the
/// cubic speed profile of [`timed_path`], with margin: its peak speed `1.5
/// L / T` within 80 % of the full-thrust speed through the water (bow on)
/// plus the mean current along the path, its peak acceleration `6 L / T^2`
/// within half the thrust's, and the turns onto and off the route added.
pub fn makeable_duration(p: &Problem, path: &[(f64, f64)]) -> f64 {
    let sc = &p.scenario;
    let b = &sc.boat;
    let length: f64 = path
        .windows(2)
        .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
        .sum();
    let v_max = (2.0 * sc.limits.thrust / (b.water_density * b.c_front * b.width * b.draft)).sqrt();
    let along = mean_current_along(p, path, length);
    let ground = (0.8 * v_max + along).max(0.1 * v_max);
    let cruise = 1.5 * length / ground;
    let accel = (12.0 * length * b.mass / sc.limits.thrust).sqrt();
    let (first, last) = (path_heading(path, true), path_heading(path, false));
    let turn_in = turn_time(p, first - p.start[2]);
    let turn_out = sc.goal[2].map_or(0.0, |g| turn_time(p, g - last));
    cruise.max(accel) + turn_in + turn_out
}

/// The mean component along `path` of the current at its start time, over
/// 32 points evenly spaced along it.
fn mean_current_along(p: &Problem, path: &[(f64, f64)], length: f64) -> f64 {
    if length <= 0.0 {
        return 0.0;
    }
    let mut sum = 0.0;
    let mut count = 0;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let d = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        if d <= 0.0 {
            continue;
        }
        let samples = ((32.0 * d / length).ceil() as usize).max(1);
        for i in 0..samples {
            let u = (i as f64 + 0.5) / samples as f64;
            let c = p
                .scenario
                .current
                .velocity(a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1), 0.0);
            sum += (c.x * (b.0 - a.0) + c.y * (b.1 - a.1)) / d;
            count += 1;
        }
    }
    sum / count.max(1) as f64
}

/// The travel heading of the first (or last) leg of `path` of nonzero length.
fn path_heading(path: &[(f64, f64)], first: bool) -> f64 {
    let legs: Vec<_> = path.windows(2).filter(|w| w[0] != w[1]).collect();
    let leg = if first { legs.first() } else { legs.last() };
    leg.map_or(0.0, |w| heading(w[0], w[1]))
}

/// Seconds to turn the heading by `angle` (wrapped) from rest and stop
/// again, as [`turn_knots`] has it.
fn turn_time(p: &Problem, angle: f64) -> f64 {
    turn_seconds(p, wrap(angle))
}

/// Seconds to turn the heading by `angle` from rest and stop again with
/// the stern thrust's largest yaw moment (bang-bang), with a margin of half.
fn turn_seconds(p: &Problem, angle: f64) -> f64 {
    let sc = &p.scenario;
    let torque =
        sc.limits.thrust * sc.boat.half_length * sc.limits.thrust_angle.min(PI / 2.0).sin();
    let alpha = torque / sc.boat.inertia();
    2.0 * (angle.abs() / alpha).sqrt() * 1.5
}

/// Whether the goal lies behind the bow at the start: the direction from
/// the start to the goal more than a right angle off the start heading.
pub fn goal_behind(p: &Problem) -> bool {
    let s = (p.start[0], p.start[1]);
    let g = goal_xy(p);
    if ((g.0 - s.0).powi(2) + (g.1 - s.1).powi(2)).sqrt() < 1e-9 {
        return false;
    }
    wrap(heading(s, g) - p.start[2]).abs() > PI / 2.0
}

/// Time a polyline along the horizon: a cubic speed profile from the start's
/// speed to rest, headings along the path, inputs by inverse dynamics.
pub fn timed_path(p: &Problem, path: &[(f64, f64)]) -> Guess {
    timed_path_facing(p, path, Facing::Bow, Pace::Smooth).0
}

/// Which end of the boat leads along a route.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Facing {
    /// Bow first.
    Bow,
    /// Stern first (the astern guess).
    Stern,
}

/// How a route is timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pace {
    /// A cubic speed profile from the start's speed to rest.
    Smooth,
    /// The smooth profile, retimed round the moving obstacles where it
    /// meets one (the let-by guess, [`timing::clear_of_traffic`]).
    LetBy,
}

/// [`timed_path`] with the boat `facing` along the route and the route
/// timed by `pace`; whether the let-by timing retimed it.
fn timed_path_facing(
    p: &Problem,
    path: &[(f64, f64)],
    facing: Facing,
    pace: Pace,
) -> (Guess, bool) {
    let n = p.steps();
    let dt = p.dt();
    let (mut states, retimed) = along_path(p, path, facing, pace);
    // the branch of the travel headings that needs the least turning
    let shift = branch_shift(p, states[0][2], states[n][2]);
    for x in states.iter_mut() {
        x[2] += shift;
    }
    blend_headings(p, &mut states);
    // velocities by differences of the positions
    for k in 0..n {
        let (a, b) = (states[k], states[k + 1]);
        states[k][3] = (b[0] - a[0]) / dt;
        states[k][4] = (b[1] - a[1]) / dt;
        states[k][5] = (b[2] - a[2]) / dt;
    }
    states[0] = p.start;
    apply_goal(p, &mut states[n]);
    if let Some(&end) = path.last() {
        // a route that stops short of a shut-in goal: the guess stops there too
        let g = goal_xy(p);
        if (end.0 - g.0).hypot(end.1 - g.1) > 0.0 {
            states[n][0] = end.0;
            states[n][1] = end.1;
        }
    }
    let inputs = inverse_inputs(p, &states);
    let g = Guess {
        states,
        inputs,
        dt: Some(dt),
    };
    (g, retimed)
}

/// Positions and travel headings (unwrapped, turned by pi when the stern
/// leads) of the knots along `path`, timed by a cubic speed profile (or,
/// with [`Pace::LetBy`], retimed round the moving obstacles where that
/// profile meets one: then the flag); velocities zero.
fn along_path(p: &Problem, path: &[(f64, f64)], facing: Facing, pace: Pace) -> (Vec<State>, bool) {
    let n = p.steps();
    let t_total = n as f64 * p.dt();
    let mut cum = vec![0.0];
    for w in path.windows(2) {
        let d = ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt();
        cum.push(cum.last().copied().unwrap_or(0.0) + d);
    }
    let length = cum.last().copied().unwrap_or(0.0);
    let at = |d: f64| -> ((f64, f64), f64) {
        if path.len() < 2 || length <= 0.0 {
            return (path[0], p.start[2]);
        }
        let d = d.clamp(0.0, length);
        let mut seg = 0;
        while seg + 2 < cum.len() && cum[seg + 1] < d {
            seg += 1;
        }
        let (a, b) = (path[seg], path[seg + 1]);
        let span = (cum[seg + 1] - cum[seg]).max(1e-12);
        let u = (d - cum[seg]) / span;
        (
            (a.0 + u * (b.0 - a.0), a.1 + u * (b.1 - a.1)),
            heading(a, b),
        )
    };
    // speed along the path: start speed projected on the first leg, rest at the end
    let first_head = at(0.0).1;
    let v0 = (p.start[3] * first_head.sin() + p.start[4] * first_head.cos()).max(0.0);
    // (the start's velocity components are in the world frame: the speed
    // along the first leg is the same bow or stern first)
    // cubic Hermite s(tau) with s(0)=0, s(1)=L, s'(0)=v0 T, s'(1)=0, made monotone
    let profile = |tau: f64| -> f64 {
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let h10 = t3 - 2.0 * t2 + tau;
        let h01 = -2.0 * t3 + 3.0 * t2;
        (h01 * length + h10 * v0 * t_total).clamp(0.0, length)
    };
    let mut prev_d: f64 = 0.0;
    let smooth: Vec<f64> = (0..=n)
        .map(|k| {
            prev_d = profile(k as f64 / n as f64).max(prev_d);
            prev_d
        })
        .collect();
    // the moving obstacles let by, where the smooth timing runs into one
    let retimed = (pace == Pace::LetBy)
        .then(|| timing::clear_of_traffic(p, &smooth, length, &|d| at(d).0))
        .flatten();
    let was_retimed = retimed.is_some();
    let dists = retimed.unwrap_or(smooth);
    let mut states = Vec::with_capacity(n + 1);
    let mut prev_head = p.start[2];
    for &d in &dists {
        let (pos, h) = at(d);
        let h = if facing == Facing::Stern { h + PI } else { h };
        let h = prev_head + wrap(h - prev_head);
        prev_head = h;
        states.push(State::from([pos.0, pos.1, h, 0.0, 0.0, 0.0]));
    }
    (states, was_retimed)
}

/// Blend the heading from the start's and into the goal's, over as many
/// knots as the stern thrust needs for the turn.
fn blend_headings(p: &Problem, states: &mut [State]) {
    let n = states.len() - 1;
    let first = states[0][2];
    let blend_in = turn_knots(p, first - p.start[2]);
    // the goal heading is absolute (no wrapping): the guess must end on it
    let goal_head = p.scenario.goal[2];
    let blend_out = goal_head.map_or(1, |g| turn_knots(p, g - states[n][2]));
    for k in 0..=n {
        let mut th = states[k][2];
        if k < blend_in {
            let a = k as f64 / blend_in as f64;
            th = p.start[2] + a * (th - p.start[2]);
        }
        if let Some(gh) = goal_head {
            if k + blend_out > n {
                let a = (k + blend_out - n) as f64 / blend_out as f64;
                th = th + a * (gh - th);
            }
        }
        states[k][2] = th;
    }
}

/// Inputs that best produce each step's velocity change against the drag,
/// clipped to the limits.
pub fn inverse_inputs(p: &Problem, states: &[State]) -> Vec<Control> {
    let sc = &p.scenario;
    let dt = p.dt();
    let lim = sc.limits;
    (0..states.len() - 1)
        .map(|k| {
            let x = &states[k];
            let drift = dynamics(&sc.boat, &sc.current, x, &Control::zeros(), k as f64 * dt);
            let ax = (states[k + 1][3] - x[3]) / dt - drift[3];
            let ay = (states[k + 1][4] - x[4]) / dt - drift[4];
            let (fx, fy) = (sc.boat.mass * ax, sc.boat.mass * ay);
            let mut force = (fx * fx + fy * fy).sqrt();
            if force < 1e-9 {
                return Control::zeros();
            }
            let mut delta = wrap(fx.atan2(fy) - x[2]);
            if delta.abs() > PI / 2.0 {
                force = -force;
                delta = wrap(delta + PI);
            }
            Control::new(
                force.clamp(-lim.astern(), lim.thrust),
                delta.clamp(-lim.thrust_angle, lim.thrust_angle),
            )
        })
        .collect()
}
