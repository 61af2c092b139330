//! Tests of the clearance geometry: closed forms, gradients against finite
//! differences, feature switches, swept clearance (tunnelling), invalid shapes,
//! the vertex clearances of polygon pairs.

use approx::assert_abs_diff_eq;
use boat_sqp::geometry::{
    signed_distance, swept_clearance, swept_clearance_with_tolerance, vertex_clearances, Clearance,
    Collider, GeometryError, Pose, Shape, SWEEP_TOLERANCE,
};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::f64::consts::{FRAC_PI_2, PI};

fn disc(r: f64) -> Collider {
    Collider::new(&Shape::Disc { radius: r }).unwrap()
}

fn rect(a: f64, b: f64) -> Collider {
    Collider::new(&Shape::Rectangle {
        half_extents: [a, b],
    })
    .unwrap()
}

fn poly(points: &[[f64; 2]]) -> Collider {
    Collider::new(&Shape::Polygon {
        points: points.to_vec(),
    })
    .unwrap()
}

fn p(x: f64, y: f64, theta: f64) -> Pose {
    Pose::new(x, y, theta)
}

fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

/// Invariants every clearance must satisfy.
fn check_consistent(c: &Clearance) {
    assert!(c.distance.is_finite(), "{c:?}");
    assert!(
        (norm(c.normal) - 1.0).abs() < 1e-9,
        "normal not unit: {c:?}"
    );
    let d = [
        c.point_obstacle[0] - c.point_hull[0],
        c.point_obstacle[1] - c.point_hull[1],
    ];
    let along = d[0] * c.normal[0] + d[1] * c.normal[1];
    assert!(
        (along - c.distance).abs() < 1e-6 * (1.0 + c.distance.abs()),
        "distance != normal . (p_obs - p_hull): {c:?}"
    );
}

// ---------------------------------------------------------------- reference

/// World-frame core vertices (counter-clockwise; one point for a disc) and rounding radius.
fn core_of(shape: &Shape, pose: Pose) -> (Vec<[f64; 2]>, f64) {
    match shape {
        Shape::Disc { radius } => (vec![pose.transform_point([0.0, 0.0])], *radius),
        Shape::Rectangle {
            half_extents: [a, b],
        } => (
            [[-a, -b], [*a, -b], [*a, *b], [-a, *b]]
                .iter()
                .map(|q| pose.transform_point(*q))
                .collect(),
            0.0,
        ),
        Shape::Polygon { points } => {
            let mut v: Vec<[f64; 2]> = points.iter().map(|q| pose.transform_point(*q)).collect();
            let area: f64 = (0..v.len())
                .map(|i| {
                    let (a, b) = (v[i], v[(i + 1) % v.len()]);
                    a[0] * b[1] - a[1] * b[0]
                })
                .sum();
            if area < 0.0 {
                v.reverse();
            }
            (v, 0.0)
        }
    }
}

fn seg_dist(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm([q[0] - a[0] - t * ab[0], q[1] - a[1] - t * ab[1]])
}

/// Independent signed distance of rounded convex polygons: separating-axis
/// test over edge normals when overlapping, vertex-to-edge distances when apart.
fn reference(hull: &Shape, hp: Pose, obs: &Shape, op: Pose) -> f64 {
    let (a, ra) = core_of(hull, hp);
    let (b, rb) = core_of(obs, op);
    let mut axes = Vec::new();
    for poly in [&a, &b] {
        if poly.len() >= 3 {
            for i in 0..poly.len() {
                let (u, v) = (poly[i], poly[(i + 1) % poly.len()]);
                let e = [v[0] - u[0], v[1] - u[1]];
                let l = norm(e);
                axes.push([e[1] / l, -e[0] / l]);
            }
        }
    }
    // Largest separation over axes (either sign of each axis).
    let mut sat = f64::NEG_INFINITY;
    for n in &axes {
        for s in [1.0, -1.0] {
            let u = [s * n[0], s * n[1]];
            let pa = a
                .iter()
                .map(|q| u[0] * q[0] + u[1] * q[1])
                .fold(f64::NEG_INFINITY, f64::max);
            let pb = b
                .iter()
                .map(|q| u[0] * q[0] + u[1] * q[1])
                .fold(f64::INFINITY, f64::min);
            sat = sat.max(pb - pa);
        }
    }
    if axes.is_empty() {
        sat = f64::INFINITY; // two points: the distance branch
    }
    let core = if sat <= 0.0 {
        sat
    } else {
        let mut d = f64::INFINITY;
        for (x, y) in [(&a, &b), (&b, &a)] {
            for q in x.iter() {
                for j in 0..y.len() {
                    d = d.min(seg_dist(*q, y[j], y[(j + 1) % y.len()]));
                }
            }
        }
        d
    };
    core - ra - rb
}

// ---------------------------------------------------------------- closed forms

#[test]
fn disc_disc_closed_form() {
    let (h, o) = (disc(2.0), disc(1.5));
    // Apart: centres 5 apart along (3, 4)/5.
    let c = signed_distance(&h, p(1.0, 2.0, 0.7), &o, p(4.0, 6.0, -0.2));
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 5.0 - 3.5, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[0], 0.6, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], 0.8, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_hull[0], 1.0 + 2.0 * 0.6, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_hull[1], 2.0 + 2.0 * 0.8, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_obstacle[0], 4.0 - 1.5 * 0.6, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_obstacle[1], 6.0 - 1.5 * 0.8, epsilon = 1e-12);
    assert_abs_diff_eq!(c.gradient[0], -0.6, epsilon = 1e-12);
    assert_abs_diff_eq!(c.gradient[1], -0.8, epsilon = 1e-12);
    assert_abs_diff_eq!(c.gradient[2], 0.0, epsilon = 1e-12);
    // Overlapping: centres 1 apart along -x.
    let c = signed_distance(&h, p(0.0, 0.0, 0.0), &o, p(-1.0, 0.0, 0.0));
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 1.0 - 3.5, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[0], -1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.gradient[0], 1.0, epsilon = 1e-12);
}

#[test]
fn disc_rectangle_closed_form() {
    let h = disc(1.0);
    // Obstacle rectangle 4 wide (x) and 2 tall (y), centred at (10, 0), angle 0.
    let o = rect(2.0, 1.0);
    let op = p(10.0, 0.0, 0.0);
    // Face region, apart.
    let c = signed_distance(&h, p(10.5, 4.0, 0.3), &o, op);
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 4.0 - 1.0 - 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], -1.0, epsilon = 1e-12);
    // Corner region, apart: corner at (12, 1), centre at (15, 5).
    let c = signed_distance(&h, p(15.0, 5.0, 0.0), &o, op);
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 5.0 - 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[0], -0.6, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], -0.8, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_obstacle[0], 12.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.point_obstacle[1], 1.0, epsilon = 1e-12);
    // Overlapping through a face: centre 0.5 above the top face.
    let c = signed_distance(&h, p(9.0, 1.5, 0.0), &o, op);
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, -0.5, epsilon = 1e-12);
    // Centre inside the rectangle, 0.25 below the top face: depth 0.25 + 1.
    let c = signed_distance(&h, p(10.3, 0.75, 0.0), &o, op);
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, -1.25, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], -1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.gradient[1], 1.0, epsilon = 1e-12);
    // The same with the rectangle as hull and the disc as obstacle.
    let c = signed_distance(&o, op, &h, p(10.3, 0.75, 0.0));
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, -1.25, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], 1.0, epsilon = 1e-12);
    // Rotated obstacle: angle pi/2 turns the 4 m side along world y.
    let c = signed_distance(&h, p(10.0, 5.0, 0.0), &o, p(10.0, 0.0, FRAC_PI_2));
    assert_abs_diff_eq!(c.distance, 5.0 - 2.0 - 1.0, epsilon = 1e-12);
}

#[test]
fn rotated_rectangle_hull_convention() {
    // Hull 5 wide, 16 long; at theta = pi/2 its length lies along world x.
    let hull = rect(2.5, 8.0);
    let hp = p(0.0, 0.0, FRAC_PI_2);
    let bow = hp.transform_point([0.0, 8.0]);
    assert_abs_diff_eq!(bow[0], 8.0, epsilon = 1e-12);
    assert_abs_diff_eq!(bow[1], 0.0, epsilon = 1e-12);
    let starboard = hp.transform_point([2.5, 0.0]);
    assert_abs_diff_eq!(starboard[0], 0.0, epsilon = 1e-12);
    assert_abs_diff_eq!(starboard[1], -2.5, epsilon = 1e-12);
    let unit = rect(1.0, 1.0);
    // Ahead (east): 10 - 1 - 8.
    let c = signed_distance(&hull, hp, &unit, p(10.0, 0.0, 0.0));
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 1.0, epsilon = 1e-9);
    assert_abs_diff_eq!(c.normal[0], 1.0, epsilon = 1e-9);
    // Abeam (north): 5 - 1 - 2.5.
    let c = signed_distance(&hull, hp, &unit, p(0.0, 5.0, 0.0));
    assert_abs_diff_eq!(c.distance, 1.5, epsilon = 1e-9);
    // Obstacle [0.5, 3] at angle pi/2: 6 m along x, 1 m along y, at y = 10.
    let c = signed_distance(&hull, hp, &rect(0.5, 3.0), p(0.0, 10.0, FRAC_PI_2));
    assert_abs_diff_eq!(c.distance, 10.0 - 0.5 - 2.5, epsilon = 1e-9);
    // ...and 6 - 0.5 - 2.5 at theta = 0 of the hull would be wrong: the hull
    // at theta = 0 is 16 long along y, so the same obstacle overlaps it.
    let c = signed_distance(
        &hull,
        p(0.0, 0.0, 0.0),
        &rect(0.5, 3.0),
        p(0.0, 10.0, FRAC_PI_2),
    );
    assert_abs_diff_eq!(c.distance, 10.0 - 0.5 - 8.0, epsilon = 1e-9);
    // Overlap: obstacle centred at (7, 0): depth 2 along x (3.5 along y).
    let c = signed_distance(&hull, hp, &unit, p(7.0, 0.0, 0.0));
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, -2.0, epsilon = 1e-9);
    assert_abs_diff_eq!(c.normal[0], 1.0, epsilon = 1e-9);
    assert_abs_diff_eq!(c.gradient[0], -1.0, epsilon = 1e-9);
    // Rotated obstacle square by 45 degrees, vertex toward the hull's bow.
    let c = signed_distance(&hull, hp, &unit, p(10.0, 0.0, PI / 4.0));
    assert_abs_diff_eq!(c.distance, 10.0 - 2f64.sqrt() - 8.0, epsilon = 1e-9);
}

#[test]
fn overlapping_centres_are_well_defined() {
    let shapes = [
        disc(1.0),
        rect(2.0, 1.0),
        poly(&[[-1.0, -1.0], [1.0, -1.0], [0.0, 1.5]]),
    ];
    for h in &shapes {
        for o in &shapes {
            for theta in [0.0, 0.4, -2.0] {
                let hp = p(3.0, -2.0, theta);
                let op = p(3.0, -2.0, 0.0);
                let c1 = signed_distance(h, hp, o, op);
                let c2 = signed_distance(h, hp, o, op);
                check_consistent(&c1);
                assert!(c1.distance < 0.0);
                assert_eq!(format!("{c1:?}"), format!("{c2:?}"), "not deterministic");
                let r = reference(h.shape(), hp, o.shape(), op);
                assert_abs_diff_eq!(c1.distance, r, epsilon = 1e-7);
            }
        }
    }
    // Disc on disc, exactly concentric: depth = sum of radii.
    let c = signed_distance(&disc(1.0), p(0.0, 0.0, 0.4), &disc(2.0), p(0.0, 0.0, 0.0));
    assert_abs_diff_eq!(c.distance, -3.0, epsilon = 1e-12);
    // ...with the normal along the hull's body +x axis.
    assert_abs_diff_eq!(c.normal[0], 0.4f64.cos(), epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1], -(0.4f64.sin()), epsilon = 1e-12);
    // Disc centred on a rectangle: escapes through the nearer (long) face.
    let c = signed_distance(
        &disc(1.0),
        p(5.0, 5.0, 0.3),
        &rect(2.0, 1.0),
        p(5.0, 5.0, 0.0),
    );
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, -2.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.normal[1].abs(), 1.0, epsilon = 1e-12);
    // Touching exactly.
    let c = signed_distance(
        &rect(1.0, 1.0),
        p(0.0, 0.0, 0.0),
        &rect(1.0, 1.0),
        p(2.0, 0.5, 0.0),
    );
    check_consistent(&c);
    assert_abs_diff_eq!(c.distance, 0.0, epsilon = 1e-9);
}

#[test]
fn polygon_orientation_does_not_matter() {
    let ccw = [[0.0, 3.0], [-2.0, -1.0], [1.5, -2.0], [2.0, 0.5]];
    let mut cw = ccw;
    cw.reverse();
    let (a, b) = (poly(&ccw), poly(&cw));
    let o = rect(1.0, 2.0);
    for (x, y) in [(4.0, 1.0), (1.0, 0.5), (-3.0, -2.0)] {
        let ca = signed_distance(&a, p(0.0, 0.0, 0.3), &o, p(x, y, 0.1));
        let cb = signed_distance(&b, p(0.0, 0.0, 0.3), &o, p(x, y, 0.1));
        assert_abs_diff_eq!(ca.distance, cb.distance, epsilon = 1e-9);
        for k in 0..3 {
            assert_abs_diff_eq!(ca.gradient[k], cb.gradient[k], epsilon = 1e-7);
        }
    }
    assert_abs_diff_eq!(a.local_aabb_radius(), 3.0, epsilon = 1e-12);
    assert_abs_diff_eq!(
        rect(2.5, 8.0).local_aabb_radius(),
        2.5f64.hypot(8.0),
        epsilon = 1e-12
    );
    assert_abs_diff_eq!(disc(1.5).local_aabb_radius(), 1.5, epsilon = 1e-12);
}

// ---------------------------------------------------------------- gradients

/// Proptest settings (`PROPTEST_CASES` overrides the number of cases);
/// failing cases go to `proptest-regressions/geometry.txt`.
fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/geometry.txt",
        ))),
        ..ProptestConfig::default()
    }
}

/// A small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A random convex polygon: points on an ellipse at sorted angles, offset.
fn random_polygon(rng: &mut Rng) -> Shape {
    let n = 3 + (rng.next() * 6.0) as usize;
    let (ax, ay) = (rng.range(0.5, 4.0), rng.range(0.5, 4.0));
    let (cx, cy) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
    let mut angles: Vec<f64> = (0..n)
        .map(|i| (i as f64 + rng.range(0.1, 0.9)) * std::f64::consts::TAU / n as f64)
        .collect();
    angles.sort_by(f64::total_cmp);
    Shape::Polygon {
        points: angles
            .iter()
            .map(|t| [cx + ax * t.cos(), cy + ay * t.sin()])
            .collect(),
    }
}

fn random_shape(kind: usize, rng: &mut Rng) -> Shape {
    match kind {
        0 => Shape::Disc {
            radius: rng.range(0.3, 4.0),
        },
        1 => Shape::Rectangle {
            half_extents: [rng.range(0.3, 4.0), rng.range(0.3, 8.0)],
        },
        _ => random_polygon(rng),
    }
}

fn shifted(pose: Pose, k: usize, h: f64) -> Pose {
    let mut q = pose;
    match k {
        0 => q.x += h,
        1 => q.y += h,
        _ => q.theta += h,
    }
    q
}

enum GradCheck {
    Checked { overlapping: bool },
    NearSwitch,
}

/// Compares the gradient with central differences (step `h`), unless a
/// feature switch lies within `h` (the gradients at `pose +- h` disagree).
fn check_gradient(hull: &Collider, hp: Pose, obs: &Collider, op: Pose) -> GradCheck {
    let h = 1e-6;
    let c = signed_distance(hull, hp, obs, op);
    check_consistent(&c);
    for k in 0..3 {
        let plus = signed_distance(hull, shifted(hp, k, h), obs, op);
        let minus = signed_distance(hull, shifted(hp, k, -h), obs, op);
        for j in 0..3 {
            if (plus.gradient[j] - minus.gradient[j]).abs() > 1e-2 * (1.0 + c.gradient[j].abs()) {
                return GradCheck::NearSwitch;
            }
        }
    }
    for k in 0..3 {
        let plus = signed_distance(hull, shifted(hp, k, h), obs, op).distance;
        let minus = signed_distance(hull, shifted(hp, k, -h), obs, op).distance;
        let fd = (plus - minus) / (2.0 * h);
        assert!(
            (fd - c.gradient[k]).abs() < 1e-5 * (1.0 + c.gradient[k].abs()),
            "d/d{} analytic {} vs central difference {}\nhull {:?} at {:?}\nobstacle {:?} at {:?}\n{:?}",
            ["x", "y", "theta"][k],
            c.gradient[k],
            fd,
            hull.shape(),
            hp,
            obs.shape(),
            op,
            c
        );
    }
    GradCheck::Checked {
        overlapping: c.distance < 0.0,
    }
}

#[test]
fn gradient_matches_central_differences_every_combination() {
    let names = ["disc", "rectangle", "polygon"];
    let mut rng = Rng(0x5EED);
    for hk in 0..3 {
        for ok in 0..3 {
            let (mut apart, mut overlapping, mut skipped) = (0, 0, 0);
            for _ in 0..400 {
                let hs = random_shape(hk, &mut rng);
                let os = random_shape(ok, &mut rng);
                let (hull, obs) = (Collider::new(&hs).unwrap(), Collider::new(&os).unwrap());
                let hp = p(
                    rng.range(-50.0, 50.0),
                    rng.range(-50.0, 50.0),
                    rng.range(-PI, PI),
                );
                let reach = 1.3 * (hull.local_aabb_radius() + obs.local_aabb_radius());
                let (ang, rad) = (rng.range(-PI, PI), reach * rng.next().sqrt());
                let op = p(
                    hp.x + rad * ang.cos(),
                    hp.y + rad * ang.sin(),
                    rng.range(-PI, PI),
                );
                let c = signed_distance(&hull, hp, &obs, op);
                let r = reference(&hs, hp, &os, op);
                assert!(
                    (c.distance - r).abs() < 1e-7,
                    "distance {} vs reference {r}: {hs:?} at {hp:?}, {os:?} at {op:?}",
                    c.distance
                );
                match check_gradient(&hull, hp, &obs, op) {
                    GradCheck::Checked { overlapping: true } => overlapping += 1,
                    GradCheck::Checked { overlapping: false } => apart += 1,
                    GradCheck::NearSwitch => skipped += 1,
                }
            }
            println!(
                "{} hull vs {} obstacle: {apart} apart, {overlapping} overlapping, {skipped} near a switch",
                names[hk], names[ok]
            );
            assert!(apart >= 50 && overlapping >= 50, "{apart} / {overlapping}");
            assert!(skipped <= 20, "{skipped} skipped");
        }
    }
}

fn one_sided(hull: &Collider, hp: Pose, obs: &Collider, op: Pose, k: usize) -> (f64, f64) {
    let h = 1e-6;
    let f0 = signed_distance(hull, hp, obs, op).distance;
    let fwd = (signed_distance(hull, shifted(hp, k, h), obs, op).distance - f0) / h;
    let bwd = (f0 - signed_distance(hull, shifted(hp, k, -h), obs, op).distance) / h;
    (fwd, bwd)
}

/// On one side of a feature switch (1e-3 away), the gradient matches the
/// forward and backward differences taken on that side.
fn assert_side(hull: &Collider, hp: Pose, obs: &Collider, op: Pose) -> [f64; 3] {
    let c = signed_distance(hull, hp, obs, op);
    for k in 0..3 {
        let (fwd, bwd) = one_sided(hull, hp, obs, op, k);
        for d in [fwd, bwd] {
            assert!(
                (d - c.gradient[k]).abs() < 1e-4,
                "component {k}: gradient {} vs one-sided {d} at {hp:?} / {op:?}",
                c.gradient[k]
            );
        }
    }
    c.gradient
}

#[test]
fn face_to_vertex_switch() {
    let hull = rect(1.0, 2.0);
    let hp = p(0.0, 0.0, 0.0);
    // Outside: a disc slides past the hull's corner (1, 2): face then vertex.
    let d = disc(0.5);
    let g_face = assert_side(&hull, hp, &d, p(1.0 - 1e-3, 3.0, 0.0));
    let g_vertex = assert_side(&hull, hp, &d, p(1.0 + 1e-3, 3.0, 0.0));
    assert_abs_diff_eq!(g_face[0], 0.0, epsilon = 1e-12);
    assert_abs_diff_eq!(g_face[1], -1.0, epsilon = 1e-12);
    assert!(g_vertex[0] < 0.0);
    // Same with a polygon obstacle whose lowest vertex passes the corner.
    let tri = poly(&[[0.0, -0.5], [0.5, 0.5], [-0.5, 0.5]]);
    let g_face = assert_side(&hull, hp, &tri, p(1.0 - 1e-3, 3.0, 0.0));
    let g_vertex = assert_side(&hull, hp, &tri, p(1.0 + 1e-3, 3.0, 0.0));
    assert_abs_diff_eq!(g_face[0], 0.0, epsilon = 1e-9);
    assert!(g_vertex[0] < -1e-4, "{g_vertex:?}");
    // Inside: the deepest-penetration face switches on the diagonal of the
    // corner (x = 0.5 -> y = 1.5); the gradient jumps there.
    let g_right = assert_side(&hull, hp, &d, p(0.5, 1.5 - 1e-3, 0.0));
    let g_top = assert_side(&hull, hp, &d, p(0.5, 1.5 + 1e-3, 0.0));
    assert_abs_diff_eq!(g_right[0], -1.0, epsilon = 1e-9);
    assert_abs_diff_eq!(g_top[1], -1.0, epsilon = 1e-9);
    let c = signed_distance(&hull, hp, &d, p(0.5, 1.5 - 1e-3, 0.0));
    assert_abs_diff_eq!(c.distance, -1.0, epsilon = 1e-9);
    // Turning: the hull's bottom face is parallel to a wall at theta = 0, and
    // either bottom corner is nearest on either side:
    // distance = 5 - 2 cos(theta) - |sin(theta)|.
    let wall = rect(50.0, 1.0);
    let wp = p(0.0, -6.0, 0.0);
    for th in [1e-3, -1e-3] {
        let g = assert_side(&hull, p(0.0, 0.0, th), &wall, wp);
        let expect = 2.0 * th.sin() - th.signum() * th.cos();
        assert_abs_diff_eq!(g[2], expect, epsilon = 1e-9);
        let c = signed_distance(&hull, p(0.0, 0.0, th), &wall, wp);
        assert_abs_diff_eq!(
            c.distance,
            5.0 - 2.0 * th.cos() - th.sin().abs(),
            epsilon = 1e-9
        );
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// Random shapes and poses: distance against the reference, gradient
    /// against central differences (away from feature switches).
    #[test]
    fn prop_distance_and_gradient(seed in any::<u64>(), hk in 0usize..3, ok in 0usize..3) {
        let mut rng = Rng(seed);
        let hs = random_shape(hk, &mut rng);
        let os = random_shape(ok, &mut rng);
        let (hull, obs) = (Collider::new(&hs).unwrap(), Collider::new(&os).unwrap());
        let hp = p(rng.range(-100.0, 100.0), rng.range(-100.0, 100.0), rng.range(-10.0, 10.0));
        let reach = 1.5 * (hull.local_aabb_radius() + obs.local_aabb_radius());
        let op = p(hp.x + rng.range(-reach, reach), hp.y + rng.range(-reach, reach), rng.range(-10.0, 10.0));
        let c = signed_distance(&hull, hp, &obs, op);
        let r = reference(&hs, hp, &os, op);
        prop_assert!((c.distance - r).abs() < 1e-7, "{} vs {}", c.distance, r);
        let _ = check_gradient(&hull, hp, &obs, op);
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// Touching and barely touching (gap or depth down to 1e-12 m), far from
    /// the world origin too: finite, unit normal, matching the reference.
    #[test]
    fn prop_near_touching(seed in any::<u64>(), hk in 0usize..3, ok in 0usize..3, e in -12i32..-3, sign in prop::sample::select(vec![-1.0, 0.0, 1.0]), far in any::<bool>()) {
        let mut rng = Rng(seed);
        let hs = random_shape(hk, &mut rng);
        let os = random_shape(ok, &mut rng);
        let (hull, obs) = (Collider::new(&hs).unwrap(), Collider::new(&os).unwrap());
        let base = if far { 3000.0 } else { 10.0 };
        let hp = p(rng.range(-base, base), rng.range(-base, base), rng.range(-PI, PI));
        let reach = 1.5 * (hull.local_aabb_radius() + obs.local_aabb_radius());
        let op = p(hp.x + rng.range(-reach, reach), hp.y + rng.range(-reach, reach), rng.range(-PI, PI));
        let c = signed_distance(&hull, hp, &obs, op);
        // Move the obstacle along the normal until it (nearly) touches.
        let shift = -c.distance + sign * 10f64.powi(e);
        let op = p(op.x + shift * c.normal[0], op.y + shift * c.normal[1], op.theta);
        let c = signed_distance(&hull, hp, &obs, op);
        check_consistent(&c);
        let r = reference(&hs, hp, &os, op);
        prop_assert!((c.distance - r).abs() < 1e-7, "{} vs {}", c.distance, r);
    }
}

// ---------------------------------------------------------------- swept clearance

#[test]
fn swept_thin_wall_is_not_tunnelled() {
    // A wall 0.2 m thick and 10 m wide across the path.
    let wall = rect(5.0, 0.1);
    let wp = p(0.0, 0.0, 0.0);
    let hull = disc(1.0);
    let (from, to) = (p(0.0, -5.0, 0.0), p(0.0, 5.0, 0.0));
    let c0 = signed_distance(&hull, from, &wall, wp);
    let c1 = signed_distance(&hull, to, &wall, wp);
    assert!(c0.distance > 0.0 && c1.distance > 0.0);
    let (d, s, c) = swept_clearance(&hull, from, to, &wall, wp, wp);
    assert!(d < 0.0, "tunnelled: {d}");
    assert_abs_diff_eq!(d, -1.1, epsilon = SWEEP_TOLERANCE);
    assert!((0.0..=1.0).contains(&s));
    // The returned clearance is the one at s.
    let at_s = signed_distance(&hull, from.lerp(&to, s), &wall, wp);
    assert_abs_diff_eq!(at_s.distance, c.distance, epsilon = 1e-12);
    assert_abs_diff_eq!(d, c.distance, epsilon = 1e-12);

    // The boat-sized rectangle turning while it crosses, 10 m either side.
    let hull = rect(1.0, 2.0);
    let (from, to) = (p(-1.0, -5.0, -0.3), p(1.0, 5.0, 0.4));
    assert!(signed_distance(&hull, from, &wall, wp).distance > 0.0);
    assert!(signed_distance(&hull, to, &wall, wp).distance > 0.0);
    let (d, s, _) = swept_clearance(&hull, from, to, &wall, wp, wp);
    assert!(d < -1.0, "{d} at {s}");

    // A polygon hull, and a wall that moves through a stationary hull.
    let hull = poly(&[[0.0, 2.0], [1.0, -1.0], [-1.0, -1.0]]);
    let here = p(0.0, 0.0, 0.2);
    let (d, _, _) = swept_clearance(
        &hull,
        here,
        here,
        &wall,
        p(0.0, -6.0, 0.0),
        p(0.0, 6.0, 0.0),
    );
    assert!(d < -0.5, "{d}");
}

#[test]
fn swept_parallel_motion_returns_endpoint_minimum() {
    // Along a long wall at constant distance 3.
    let wall = rect(100.0, 1.0);
    let wp = p(0.0, 0.0, 0.0);
    let hull = disc(1.0);
    let (from, to) = (p(-20.0, 5.0, 0.0), p(20.0, 5.0, 0.0));
    let d0 = signed_distance(&hull, from, &wall, wp).distance;
    let d1 = signed_distance(&hull, to, &wall, wp).distance;
    let (d, _, _) = swept_clearance(&hull, from, to, &wall, wp, wp);
    assert_abs_diff_eq!(d, d0.min(d1), epsilon = 1e-9);
    assert_abs_diff_eq!(d, 3.0, epsilon = 1e-9);
    // A rectangle hull pulling away from a disc obstacle: minimum at s = 0.
    let hull = rect(2.5, 8.0);
    let obs = disc(2.0);
    let (from, to) = (p(0.0, 0.0, 0.0), p(0.0, -10.0, 0.0));
    let op = p(1.0, 15.0, 0.0);
    let d0 = signed_distance(&hull, from, &obs, op).distance;
    let (d, s, _) = swept_clearance(&hull, from, to, &obs, op, op);
    assert_abs_diff_eq!(d, d0, epsilon = 1e-12);
    assert_abs_diff_eq!(s, 0.0, epsilon = 1e-12);
    // Both moving together: constant.
    let (d, _, _) = swept_clearance(
        &hull,
        p(0.0, 0.0, 0.0),
        p(30.0, 5.0, 0.0),
        &obs,
        op,
        p(op.x + 30.0, op.y + 5.0, 0.0),
    );
    assert_abs_diff_eq!(d, d0, epsilon = 1e-9);
}

/// Dense sampling of a sweep, for comparison.
fn dense_min(
    hull: &Collider,
    f: Pose,
    t: Pose,
    obs: &Collider,
    of: Pose,
    ot: Pose,
    n: usize,
) -> f64 {
    (0..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            signed_distance(hull, f.lerp(&t, s), obs, of.lerp(&ot, s)).distance
        })
        .fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(config(96))]

    /// Random motions (turning, moving obstacles): the sweep is within the
    /// tolerance of the true minimum, and never above a dense sampling's.
    #[test]
    fn prop_swept_matches_dense_sampling(seed in any::<u64>(), hk in 0usize..3, ok in 0usize..3) {
        let mut rng = Rng(seed);
        let hs = random_shape(hk, &mut rng);
        let os = random_shape(ok, &mut rng);
        let (hull, obs) = (Collider::new(&hs).unwrap(), Collider::new(&os).unwrap());
        let from = p(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), rng.range(-PI, PI));
        let to = p(rng.range(-10.0, 10.0), rng.range(-10.0, 10.0), from.theta + rng.range(-1.0, 1.0));
        let of = p(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-PI, PI));
        let ot = p(of.x + rng.range(-3.0, 3.0), of.y + rng.range(-3.0, 3.0), of.theta + rng.range(-0.3, 0.3));
        let (d, s, c) = swept_clearance(&hull, from, to, &obs, of, ot);
        prop_assert!((0.0..=1.0).contains(&s));
        let at_s = signed_distance(&hull, from.lerp(&to, s), &obs, of.lerp(&ot, s));
        prop_assert!((at_s.distance - d).abs() < 1e-12 && (c.distance - d).abs() < 1e-12);
        let n = 4000;
        let dense = dense_min(&hull, from, to, &obs, of, ot, n);
        prop_assert!(d <= dense + SWEEP_TOLERANCE, "sweep {} above dense {}", d, dense);
        // d is an attained clearance, so it cannot be below the true minimum,
        // which dense sampling overestimates by at most L / (2 n).
        let lip = norm([(to.x - from.x) - (ot.x - of.x), (to.y - from.y) - (ot.y - of.y)])
            + hull.local_aabb_radius() * (to.theta - from.theta).abs()
            + obs.local_aabb_radius() * (ot.theta - of.theta).abs();
        prop_assert!(d >= dense - lip / (2.0 * n as f64) - 1e-9, "sweep {} below dense {}", d, dense);
        // A tighter tolerance gives a minimum no higher (within the looser one).
        let (fine, _, _) = swept_clearance_with_tolerance(&hull, from, to, &obs, of, ot, 1e-6);
        prop_assert!(fine <= d + 1e-12 && fine >= d - SWEEP_TOLERANCE);
    }
}

// ---------------------------------------------------------------- invalid shapes

#[test]
fn invalid_shapes_are_errors() {
    let err = |s: Shape| Collider::new(&s).unwrap_err();
    let e = err(Shape::Disc { radius: -1.0 });
    assert_eq!(e, GeometryError::InvalidRadius(-1.0));
    assert!(
        e.to_string().contains("radius") && e.to_string().contains("-1"),
        "{e}"
    );
    assert!(matches!(
        err(Shape::Disc { radius: 0.0 }),
        GeometryError::InvalidRadius(_)
    ));
    assert!(matches!(
        err(Shape::Disc { radius: f64::NAN }),
        GeometryError::InvalidRadius(_)
    ));
    assert!(matches!(
        err(Shape::Disc {
            radius: f64::INFINITY
        }),
        GeometryError::InvalidRadius(_)
    ));
    let e = err(Shape::Rectangle {
        half_extents: [2.0, -3.0],
    });
    assert!(
        e.to_string().contains("half_extents") && e.to_string().contains("-3"),
        "{e}"
    );
    assert!(matches!(
        err(Shape::Rectangle {
            half_extents: [f64::NAN, 1.0]
        }),
        GeometryError::InvalidHalfExtents(_)
    ));
    let e = err(Shape::Polygon {
        points: vec![[0.0, 0.0], [1.0, 0.0]],
    });
    assert_eq!(e, GeometryError::TooFewPoints(2));
    assert!(e.to_string().contains('2'), "{e}");
    let e = err(Shape::Polygon {
        points: vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]],
    });
    assert!(
        matches!(e, GeometryError::NonFinitePoint { index: 1, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("NaN"), "{e}");
    // An arrow head: (0.5, 0.3) is a reflex vertex.
    let e = err(Shape::Polygon {
        points: vec![[0.0, 0.0], [0.5, 0.3], [1.0, 0.0], [0.5, 1.0]],
    });
    assert_eq!(
        e,
        GeometryError::NonConvex {
            index: 1,
            point: [0.5, 0.3]
        }
    );
    assert!(
        e.to_string().contains("not convex") && e.to_string().contains("0.3"),
        "{e}"
    );
    // The same, clockwise.
    let e = err(Shape::Polygon {
        points: vec![[0.5, 1.0], [1.0, 0.0], [0.5, 0.3], [0.0, 0.0]],
    });
    assert_eq!(
        e,
        GeometryError::NonConvex {
            index: 2,
            point: [0.5, 0.3]
        }
    );
    // Collinear points: zero area.
    let e = err(Shape::Polygon {
        points: vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]],
    });
    assert!(matches!(e, GeometryError::Degenerate { .. }), "{e:?}");
    assert!(e.to_string().contains("degenerate"), "{e}");
    let e = err(Shape::Polygon {
        points: vec![[1.0, 1.0]; 4],
    });
    assert!(matches!(e, GeometryError::Degenerate { .. }), "{e:?}");
    // A pentagram turns the same way everywhere but winds twice.
    let star: Vec<[f64; 2]> = (0..5)
        .map(|i| {
            let t = i as f64 * 2.0 * std::f64::consts::TAU / 5.0;
            [t.sin(), t.cos()]
        })
        .collect();
    let e = err(Shape::Polygon { points: star });
    assert!(matches!(e, GeometryError::SelfIntersecting { .. }), "{e:?}");
    // Repeated and collinear vertices are accepted and dropped.
    let c = poly(&[
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
        [0.0, 1.0],
    ]);
    match c.shape() {
        Shape::Polygon { points } => assert_eq!(points.len(), 4),
        other => panic!("{other:?}"),
    }
}

#[test]
fn non_finite_poses_give_nan_not_panic() {
    let c = signed_distance(
        &disc(1.0),
        p(f64::NAN, 0.0, 0.0),
        &rect(1.0, 1.0),
        p(0.0, 0.0, 0.0),
    );
    assert!(c.distance.is_nan());
    let (d, _, _) = swept_clearance(
        &disc(1.0),
        p(0.0, 0.0, 0.0),
        p(f64::INFINITY, 0.0, 0.0),
        &rect(1.0, 1.0),
        p(0.0, 5.0, 0.0),
        p(0.0, 5.0, 0.0),
    );
    assert!(d.is_nan());
}

/// A random polygonal pair (rectangles or polygons) at random poses.
fn random_polygon_pair(rng: &mut Rng) -> (Collider, Pose, Collider, Pose) {
    let shape = |rng: &mut Rng| random_shape(1 + (rng.next() * 2.0) as usize, rng);
    let (hs, os) = (shape(rng), shape(rng));
    let hp = p(
        rng.range(-6.0, 6.0),
        rng.range(-6.0, 6.0),
        rng.range(-PI, PI),
    );
    let op = p(
        rng.range(-6.0, 6.0),
        rng.range(-6.0, 6.0),
        rng.range(-PI, PI),
    );
    let collider = |s: &Shape| Collider::new(s).expect("a valid shape");
    (collider(&hs), hp, collider(&os), op)
}

/// While two polygons are apart, the smallest vertex clearance is their
/// signed distance; every vertex clearance's gradient matches central
/// differences of its own distance (vertex `i` followed through the
/// motion), away from the places where its nearest edge switches.
#[test]
fn vertex_clearances_bound_the_distance_and_have_their_gradients() {
    let mut rng = Rng(0xFACE);
    let (mut apart, mut checked) = (0, 0);
    for _ in 0..2000 {
        let (hull, hp, obs, op) = random_polygon_pair(&mut rng);
        let vs = vertex_clearances(&hull, hp, &obs, op);
        let whole = signed_distance(&hull, hp, &obs, op);
        assert!(!vs.is_empty());
        let least = vs.iter().map(|v| v.distance).fold(f64::INFINITY, f64::min);
        if whole.distance > 1e-9 {
            apart += 1;
            assert_abs_diff_eq!(least, whole.distance, epsilon = 1e-9);
        }
        let h = 1e-6;
        for (i, v) in vs.iter().enumerate() {
            check_consistent(v);
            let at = |k: usize, sign: f64| {
                vertex_clearances(&hull, shifted(hp, k, sign * h), &obs, op)[i]
            };
            let switch = (0..3).any(|k| {
                (0..3).any(|j| (at(k, 1.0).gradient[j] - at(k, -1.0).gradient[j]).abs() > 1e-3)
            });
            if switch {
                continue;
            }
            checked += 1;
            for k in 0..3 {
                let fd = (at(k, 1.0).distance - at(k, -1.0).distance) / (2.0 * h);
                assert!(
                    (fd - v.gradient[k]).abs() < 1e-5 * (1.0 + v.gradient[k].abs()),
                    "vertex {i} d/d{k}: {} against {fd}; {v:?}",
                    v.gradient[k]
                );
            }
        }
    }
    assert!(
        apart > 500 && checked > 5000,
        "{apart} apart, {checked} checked"
    );
}

/// Discs get no vertex clearances (their distance is smooth in the pose).
#[test]
fn discs_have_no_vertex_clearances() {
    let at = p(5.0, 0.0, 0.3);
    assert!(vertex_clearances(&disc(1.0), p(0.0, 0.0, 0.0), &rect(1.0, 2.0), at).is_empty());
    assert!(vertex_clearances(&rect(1.0, 2.0), p(0.0, 0.0, 0.0), &disc(1.0), at).is_empty());
}

/// A rectangle hull parallel to a wall has two corners equally near it,
/// whose clearances turn opposite ways with the heading (the two sides of
/// the signed distance's kink there).
#[test]
fn a_hull_parallel_to_a_wall_has_two_corners_at_its_distance() {
    let (hull, wall) = (rect(1.0, 4.0), rect(0.5, 20.0));
    let (hp, wp) = (p(0.0, 0.0, 0.0), p(3.0, 0.0, 0.0));
    let vs = vertex_clearances(&hull, hp, &wall, wp);
    let near: Vec<&Clearance> = vs
        .iter()
        .filter(|v| (v.distance - 1.5).abs() < 1e-12)
        .collect();
    assert_eq!(near.len(), 2, "{vs:?}");
    let turn = [near[0].gradient[2], near[1].gradient[2]];
    assert!(turn[0] * turn[1] < 0.0, "{turn:?}");
    assert_abs_diff_eq!(turn[0].abs(), 4.0, epsilon = 1e-12);
    assert_abs_diff_eq!(
        signed_distance(&hull, hp, &wall, wp).distance,
        1.5,
        epsilon = 1e-9
    );
}
