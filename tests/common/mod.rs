//! An independent checker for planner results: residuals and clearances
//! recomputed from the returned trajectory, never the solver's own figures.

#![allow(dead_code)]

use boatsqp::dynamics::{dynamics, Control, State};
use boatsqp::sqp::geometry::{signed_distance, Collider, Pose};
use boatsqp::sqp::{Scenario, SolveResult};

/// Directory of the shared scenarios, or the repository's copies.
pub fn scenario_dir() -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared = root.join("../shared/scenarios");
    if shared.is_dir() {
        shared
    } else {
        root.join("scenarios")
    }
}

/// Load a shipped scenario by name.
pub fn load(name: &str) -> Scenario {
    Scenario::from_file(scenario_dir().join(format!("{name}.json"))).expect("scenario loads")
}

/// What the checker measured.
#[derive(Debug)]
pub struct Check {
    pub max_defect: f64,
    pub goal_excess: f64,
    pub bound_excess: f64,
    /// Smallest `distance - clearance` over knots and obstacles.
    pub min_margin: f64,
    /// Smallest `distance - clearance` over densely sampled motion between knots.
    pub min_margin_between: f64,
}

/// Recompute every constraint of `sc` from the trajectory in `r`.
pub fn check(sc: &Scenario, r: &SolveResult) -> Check {
    let n = sc.horizon.steps;
    let dt = sc.horizon.dt;
    assert_eq!(r.states.len(), n + 1, "N + 1 states");
    assert_eq!(r.inputs.len(), n, "N inputs");
    let xs: Vec<State> = r.states.iter().map(|s| State::from(*s)).collect();
    let us: Vec<Control> = r.inputs.iter().map(|u| Control::from(*u)).collect();
    let mut max_defect = (xs[0] - State::from(sc.start)).amax();
    for k in 0..n {
        let f = dynamics(&sc.boat, &sc.current, &xs[k], &us[k], k as f64 * dt);
        let d = xs[k + 1] - xs[k] - f * dt;
        max_defect = max_defect.max(d.amax());
    }
    let mut goal_excess: f64 = 0.0;
    for i in 0..6 {
        if let Some(g) = sc.goal[i] {
            goal_excess = goal_excess.max((xs[n][i] - g).abs() - sc.goal_tolerance[i]);
        }
    }
    let mut bound_excess: f64 = 0.0;
    for u in &us {
        bound_excess = bound_excess
            .max(u[0].abs() - sc.limits.thrust)
            .max(u[1].abs() - sc.limits.thrust_angle);
    }
    let problem = sc.resolve().expect("valid");
    let mut min_margin = f64::INFINITY;
    let mut min_between = f64::INFINITY;
    for o in &problem.obstacles {
        for k in 0..=n {
            let t = k as f64 * dt;
            let d = distance(
                &problem.hull,
                &problem.hull_shape,
                &xs[k],
                &o.collider,
                &o.shape,
                o.pose_at(t),
            );
            min_margin = min_margin.min(d - sc.clearance);
            if k < n {
                // 20 samples between knots: a plain check, independent of the solver's sweep
                for j in 1..20 {
                    let s = j as f64 / 20.0;
                    let x = xs[k] + (xs[k + 1] - xs[k]) * s;
                    let d = distance(
                        &problem.hull,
                        &problem.hull_shape,
                        &x,
                        &o.collider,
                        &o.shape,
                        o.pose_at(t + s * dt),
                    );
                    min_between = min_between.min(d - sc.clearance);
                }
            }
        }
    }
    Check {
        max_defect,
        goal_excess,
        bound_excess,
        min_margin,
        min_margin_between: min_between,
    }
}

/// Disc against circle in closed form; anything else through parry.
fn distance(
    hull: &Collider,
    hull_shape: &boatsqp::sqp::geometry::Shape,
    x: &State,
    obs: &Collider,
    obs_shape: &boatsqp::sqp::geometry::Shape,
    obs_pose: Pose,
) -> f64 {
    use boatsqp::sqp::geometry::Shape;
    match (hull_shape, obs_shape) {
        (Shape::Disc { radius: r1 }, Shape::Disc { radius: r2 }) => {
            ((x[0] - obs_pose.x).powi(2) + (x[1] - obs_pose.y).powi(2)).sqrt() - r1 - r2
        }
        _ => {
            signed_distance(
                hull,
                Pose {
                    x: x[0],
                    y: x[1],
                    theta: x[2],
                },
                obs,
                obs_pose,
            )
            .distance
        }
    }
}

/// Assert that a result is a verified solution of `sc`.
pub fn assert_verified(sc: &Scenario, r: &SolveResult) {
    assert!(r.success, "{}: {:?} {}", sc.name, r.status, r.message);
    let c = check(sc, r);
    assert!(
        c.max_defect <= 1e-6,
        "{}: defect {:e}",
        sc.name,
        c.max_defect
    );
    assert!(
        c.goal_excess <= 1e-6,
        "{}: goal excess {:e}",
        sc.name,
        c.goal_excess
    );
    assert!(
        c.bound_excess <= 1e-9,
        "{}: bound excess {:e}",
        sc.name,
        c.bound_excess
    );
    assert!(
        c.min_margin >= -1e-6,
        "{}: knot clearance {:e}",
        sc.name,
        c.min_margin
    );
    assert!(
        c.min_margin_between >= -1e-3,
        "{}: clearance between knots {:e}",
        sc.name,
        c.min_margin_between
    );
    // the solver's own figures agree with ours
    assert!((r.max_defect - c.max_defect).abs() <= 1e-9 + 1e-6 * c.max_defect.abs());
}
