//! When a guess passes along its route: a timing that lets the moving
//! obstacles go by.
//!
//! The guesses' routes go round the static obstacles only; their timing
//! (a smooth speed profile along the route) can run the boat into a vessel
//! that crosses the route. Where it does, [`clear_of_traffic`] retimes the
//! route (a path-velocity decomposition, Kant and Zucker 1986): a dynamic
//! program over the knots and distances along the route, forward only,
//! that minimises the squared overlap of the hull's bounding circle with
//! the moving obstacles' (weighted [`OVERLAP`]) plus the squared distance
//! from the smooth timing, then averages the result over a few knots.
//!
//! Owns: [`clear_of_traffic`] and its grid. Knows nothing of the guesses'
//! headings or inputs.

use crate::scenario::{Problem, ResolvedObstacle};

/// Distances along the route the program can stop at.
const SAMPLES: usize = 200;

/// Extra room (m) between the bounding circles, beyond the clearance.
const MARGIN: f64 = 1.0;

/// The fastest retimed step, as a multiple of the smooth timing's
/// fastest step.
const PACE: f64 = 2.0;

/// The weight of the squared overlap (m^2) against the squared distance
/// from the smooth timing (m^2). A weighted sum: on a long route a
/// timing far from the smooth one can cost more than a little overlap.
const OVERLAP: f64 = 1e4;

/// Knots either side that the program's distances are averaged over.
const SMOOTH: usize = 6;

/// A moving obstacle and how far (m) the hull's centre must keep from its
/// reference point.
struct Mover<'p> {
    obstacle: &'p ResolvedObstacle,
    keep: f64,
}

/// Distances along the route (`length` long; `pos` the point at a
/// distance) for knots `0..=N`, from 0 to `length`, that minimise the
/// squared overlap of the hull's bounding circle with the moving
/// obstacles' (weighted [`OVERLAP`]) plus the squared distance from the
/// smooth timing `smooth`, averaged over a few knots ([`smoothed`]);
/// `None` where `smooth` keeps clear already or nothing moves.
pub(crate) fn clear_of_traffic(
    p: &Problem,
    smooth: &[f64],
    length: f64,
    pos: &dyn Fn(f64) -> (f64, f64),
) -> Option<Vec<f64>> {
    let movers: Vec<Mover> = p
        .obstacles
        .iter()
        .filter(|o| o.is_moving())
        .map(|o| Mover {
            obstacle: o,
            keep: o.radius + p.hull_radius + p.scenario.clearance + MARGIN,
        })
        .collect();
    let dt = p.dt();
    // the movers' centres at knot `k`
    let centres = |k: usize| -> Vec<(f64, f64)> {
        movers
            .iter()
            .map(|m| {
                let c = m.obstacle.pose_at(k as f64 * dt);
                (c.x, c.y)
            })
            .collect()
    };
    // how far (m) the hull's bounding circle at `q` reaches into the
    // movers' about `at` (summed over the movers)
    let overlap = |at: &[(f64, f64)], q: (f64, f64)| -> f64 {
        movers
            .iter()
            .zip(at)
            .map(|(m, c)| (m.keep - (q.0 - c.0).hypot(q.1 - c.1)).max(0.0))
            .sum()
    };
    let n = smooth.len().checked_sub(1)?;
    if movers.is_empty() || !length.is_finite() || length <= 0.0 || n == 0 {
        return None;
    }
    if smooth
        .iter()
        .enumerate()
        .all(|(k, &d)| overlap(&centres(k), pos(d)) == 0.0)
    {
        return None;
    }
    let h = length / (SAMPLES - 1) as f64;
    let fastest = smooth.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let reach = ((PACE * fastest / h).ceil() as usize).clamp(1, SAMPLES - 1);
    let points: Vec<(f64, f64)> = (0..SAMPLES).map(|j| pos(j as f64 * h)).collect();
    let cost: Vec<Vec<f64>> = (0..=n)
        .map(|k| {
            let at = centres(k);
            points
                .iter()
                .enumerate()
                .map(|(j, &q)| {
                    (j as f64 * h - smooth[k]).powi(2) + OVERLAP * overlap(&at, q).powi(2)
                })
                .collect()
        })
        .collect();
    // within a sample of the smooth timing the program meant to follow it
    let mut last: f64 = 0.0;
    let d: Vec<f64> = program(&cost, reach)
        .into_iter()
        .enumerate()
        .map(|(k, j)| {
            let d = j as f64 * h;
            let d = if (d - smooth[k]).abs() <= h {
                smooth[k]
            } else {
                d
            };
            last = last.max(d);
            last
        })
        .collect();
    Some(smoothed(&d))
}

/// Knots averaged over [`SMOOTH`] neighbours either side (fewer near the
/// ends, which stay where they are): the program's distances move in
/// whole samples, and their differences would make the guess's inputs,
/// by inverse dynamics, jump between the thrust limits. The average of a
/// non-decreasing sequence does not decrease.
fn smoothed(d: &[f64]) -> Vec<f64> {
    let n = d.len() - 1;
    (0..=n)
        .map(|k| {
            let w = SMOOTH.min(k).min(n - k);
            d[k - w..=k + w].iter().sum::<f64>() / (2 * w + 1) as f64
        })
        .collect()
}

/// The cheapest sequence of samples `j_0 = 0, ..., j_N = last` with
/// `j_k <= j_{k+1} <= j_k + reach`, by the sum of `cost[k][j_k]`.
fn program(cost: &[Vec<f64>], reach: usize) -> Vec<usize> {
    let (n, m) = (cost.len() - 1, cost[0].len());
    let mut best = vec![vec![f64::INFINITY; m]; n + 1];
    let mut back = vec![vec![0usize; m]; n + 1];
    best[0][0] = cost[0][0];
    for k in 0..n {
        for j in 0..m {
            let b = best[k][j];
            if !b.is_finite() {
                continue;
            }
            for jj in j..(j + reach + 1).min(m) {
                let c = b + cost[k + 1][jj];
                if c < best[k + 1][jj] {
                    best[k + 1][jj] = c;
                    back[k + 1][jj] = j;
                }
            }
        }
    }
    debug_assert!(best[n][m - 1].is_finite(), "the end is out of reach");
    let mut path = vec![m - 1];
    for k in (1..=n).rev() {
        path.push(back[k][path[path.len() - 1]]);
    }
    path.reverse();
    path
}

#[cfg(test)]
mod tests {
    use super::{clear_of_traffic, program};
    use crate::scenario::{Problem, Scenario};

    /// A 100 m straight route along x in 100 steps of 0.5 s, with a circle
    /// of radius 3 m crossing it at x = 50 with velocity `(0, vy)` from
    /// `(50, y0)` (none when `vy` is `None`).
    fn crossing(y0: f64, vy: Option<f64>) -> Problem {
        let obstacles = vy.map_or(String::new(), |vy| {
            format!(
                r#", "obstacles": [{{"shape": "circle", "center": [50, {y0}], "radius": 3, "velocity": [0, {vy}]}}]"#
            )
        });
        let text = format!(
            r#"{{"name": "t", "start": [0, 0, 0, 0, 0, 0], "goal": [100, 0, 0, 0, 0, 0],
                "horizon": {{"steps": 100, "dt": 0.5}}{obstacles}}}"#
        );
        Scenario::from_json(&text)
            .expect("valid")
            .resolve()
            .expect("resolves")
    }

    /// The closest the hull's centre comes to the mover's centre when it is
    /// at distance `d[k]` along the route at knot `k`.
    fn closest(p: &Problem, d: &[f64]) -> f64 {
        let o = p.obstacles.iter().find(|o| o.is_moving()).expect("a mover");
        d.iter()
            .enumerate()
            .map(|(k, &x)| {
                let c = o.pose_at(k as f64 * p.dt());
                (x - c.x).hypot(-c.y)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_crossing_vessel_is_let_by_along_the_same_route() {
        // the even timing reaches x = 50 at t = 25 s, where the vessel crosses
        let smooth: Vec<f64> = (0..=100).map(|k| k as f64).collect();
        let pos = |d: f64| (d, 0.0);
        let p = crossing(-25.0, Some(1.0));
        let keep = 3.0 + p.hull_radius;
        assert!(closest(&p, &smooth) < keep, "the even timing must meet it");
        let d = clear_of_traffic(&p, &smooth, 100.0, &pos).expect("retimed");
        assert_eq!(d.len(), smooth.len());
        assert_eq!((d[0], d[100]), (0.0, 100.0));
        assert!(d.windows(2).all(|w| w[0] <= w[1]), "goes back: {d:?}");
        // no step longer than PACE times the fastest even step, rounded
        // up to whole samples of the route, plus the one sample by which a
        // knot may be snapped to the even timing
        let h = 100.0 / (super::SAMPLES - 1) as f64;
        let most = ((super::PACE / h).ceil() + 1.0) * h;
        assert!(d.windows(2).all(|w| w[1] - w[0] <= most + 1e-9), "{d:?}");
        let gap = closest(&p, &d);
        assert!(gap > keep, "still in contact: {gap} against {keep}");
        // a vessel that crosses long before the boat comes is left alone,
        // and so is a route with nothing moving
        assert!(clear_of_traffic(&crossing(-5.0, Some(1.0)), &smooth, 100.0, &pos).is_none());
        assert!(clear_of_traffic(&crossing(0.0, None), &smooth, 100.0, &pos).is_none());
    }

    #[test]
    fn the_program_waits_where_the_way_is_dear() {
        // 4 samples, 4 knots; sample 2 is dear at knots 1 and 2
        let mut cost = vec![vec![0.0; 4]; 4];
        cost[1][2] = 1e6;
        cost[2][2] = 1e6;
        let path = program(&cost, 2);
        assert_eq!((path.len(), path[0], path[3]), (4, 0, 3));
        assert!(
            path.iter().enumerate().all(|(k, &j)| cost[k][j] == 0.0),
            "{path:?}"
        );
        assert!(path.windows(2).all(|w| w[0] <= w[1] && w[1] <= w[0] + 2));
    }

    #[test]
    fn smoothing_keeps_the_ends_and_the_order() {
        let d: Vec<f64> = (0..40).map(|k| 0.5 * (k / 3) as f64).collect();
        let s = super::smoothed(&d);
        assert_eq!((s[0], s[39]), (d[0], d[39]));
        assert!(s.windows(2).all(|w| w[0] <= w[1]), "{s:?}");
        // in the middle, the mean of the 2 SMOOTH + 1 knots around
        let w = super::SMOOTH;
        let mean = d[20 - w..=20 + w].iter().sum::<f64>() / (2 * w + 1) as f64;
        assert!((s[20] - mean).abs() < 1e-12);
        // near an end, of fewer
        assert!((s[1] - d[0..=2].iter().sum::<f64>() / 3.0).abs() < 1e-12);
    }

    #[test]
    fn the_program_stays_nearest_the_wanted_samples() {
        let want = [0.0, 1.0, 2.0, 3.0, 4.0];
        let cost: Vec<Vec<f64>> = want
            .iter()
            .map(|w| (0..5).map(|j| (j as f64 - w).powi(2)).collect())
            .collect();
        assert_eq!(program(&cost, 4), vec![0, 1, 2, 3, 4]);
    }
}
