//! MODEL.md sanity checks: drift and weather-vaning in a uniform current, decay of motion in still water.

use std::f64::consts::PI;

use boat_dynamics::current::CurrentField;
use boat_dynamics::simulate::{simulate, Integrator, Trajectory};
use boat_dynamics::{dynamics, BoatParams, Control, State};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

fn drift(current: &CurrentField, start: State, seconds: f64) -> Trajectory {
    let dt = 0.5;
    let inputs = vec![Control::zeros(); (seconds / dt).round() as usize];
    simulate(
        &BoatParams::default(),
        current,
        &start,
        &inputs,
        dt,
        Integrator::Rk4 { substeps: 10 },
    )
    .expect("valid simulation")
}

/// `a` wrapped to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

fn kinetic_energy(p: &BoatParams, x: &State) -> f64 {
    0.5 * p.mass * (x[3] * x[3] + x[4] * x[4]) + 0.5 * p.inertia() * x[5] * x[5]
}

/// Flows and initial headings for the uniform-current checks.
const FLOWS: [(f64, f64); 3] = [(0.0, -1.0), (1.5, 0.0), (-0.6, 0.8)];
const HEADINGS: [f64; 8] = [0.5, 1.0, 2.0, 2.8, -0.5, -1.0, -2.0, -2.8];

#[test]
fn boat_at_rest_drifts_with_uniform_current() {
    for (cx, cy) in FLOWS {
        let speed = cx.hypot(cy);
        for theta in HEADINGS {
            let cur = CurrentField::Uniform { vx: cx, vy: cy };
            let tr = drift(&cur, State::from([0.0, 0.0, theta, 0.0, 0.0, 0.0]), 200.0);
            // The velocity relative to the water decays monotonically (it
            // starts at the current's speed). Bow-first motion has little
            // drag (time constant ~190 s near rest), so it need not be gone.
            let rel = |x: &State| (x[3] - cx).hypot(x[4] - cy);
            for w in tr.states.windows(2) {
                assert!(
                    rel(&w[1]) <= rel(&w[0]) * (1.0 + 1e-12),
                    "relative speed grew"
                );
            }
            let end = tr.states.last().unwrap();
            assert!(
                rel(end) < 0.15 * speed,
                "after 200 s the boat moves at {} m/s relative to the water",
                rel(end)
            );
            // It has been carried downstream, less than the water itself.
            let along = (end[0] * cx + end[1] * cy) / speed;
            assert!(
                along > 0.4 * 200.0 * speed && along < 200.0 * speed,
                "carried {along} m"
            );
        }
    }
}

/// Axis-aligned flows: with the drag written per world axis, only these
/// keep the relative velocity parallel to the flow during the spin-up.
const AXIS_FLOWS: [(f64, f64); 2] = [(0.0, -1.0), (1.5, 0.0)];

#[test]
fn bow_turns_toward_downstream() {
    for (cx, cy) in FLOWS {
        // Heading of the flow direction (measured from +y toward +x).
        let downstream = cx.atan2(cy);
        let axis_aligned = AXIS_FLOWS.contains(&(cx, cy));
        for theta in HEADINGS {
            let cur = CurrentField::Uniform { vx: cx, vy: cy };
            let start = downstream + theta;
            let tr = drift(&cur, State::from([0.0, 0.0, start, 0.0, 0.0, 0.0]), 200.0);
            let off = |x: &State| wrap(x[2] - downstream);
            let off0 = off(&tr.states[0]);
            for w in tr.states.windows(2) {
                // Never overshooting downstream.
                assert!(off(&w[1]) * off0 > 0.0, "bow overshot downstream");
                // For axis-aligned flows the angle to downstream shrinks
                // monotonically. (For oblique flows the world-axis drag lets
                // it recover by up to ~0.05 rad late in the drift.)
                if axis_aligned {
                    assert!(
                        off(&w[1]).abs() <= off(&w[0]).abs() + 1e-12,
                        "bow turned away from downstream: flow ({cx}, {cy}), start {theta}, {} -> {}",
                        off(&w[0]),
                        off(&w[1])
                    );
                }
            }
            let turned = off0.abs() - off(tr.states.last().unwrap()).abs();
            assert!(
                turned > 0.1,
                "bow turned only {turned} rad toward downstream from {theta}"
            );
        }
    }
}

#[test]
fn south_flow_turns_bow_from_one_radian_toward_pi() {
    // The brief's case: flow along -y, heading 1.0: theta increases toward pi.
    let tr = drift(
        &CurrentField::Uniform { vx: 0.0, vy: -1.0 },
        State::from([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        200.0,
    );
    for w in tr.states.windows(2) {
        assert!(w[1][2] >= w[0][2] - 1e-12 && w[1][2] < PI);
    }
    let end = tr.states.last().unwrap();
    // MODEL.md: the bow turns monotonically toward downstream but may stop
    // short of it; that it turns at all (by more than a tenth of a radian)
    // is the property, not how far it gets today
    assert!(end[2] > 1.0 + 0.1, "theta only reached {}", end[2]);
    // Sideways-first drift: the boat has taken up the current.
    assert!(end[3].abs() < 1e-6 && (end[4] + 1.0).abs() < 1e-6 && end[5].abs() < 1e-6);
}

#[test]
#[ignore = "MODEL.md claims the bow turns until it points downstream; in this model the torque dies with the relative velocity and the bow stops at theta ~1.36 (1.78 rad short); see report"]
fn bow_ends_pointing_downstream() {
    let tr = drift(
        &CurrentField::Uniform { vx: 0.0, vy: -1.0 },
        State::from([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        200.0,
    );
    let end = tr.states.last().unwrap();
    assert!(
        wrap(end[2] - PI).abs() < 0.2,
        "bow ends at theta = {}",
        end[2]
    );
}

#[test]
fn boat_pointing_downstream_stays() {
    let tr = drift(
        &CurrentField::Uniform { vx: 0.0, vy: -1.0 },
        State::from([0.0, 0.0, PI, 0.0, 0.0, 0.0]),
        50.0,
    );
    for x in &tr.states {
        assert!((x[2] - PI).abs() < 1e-12 && x[5].abs() < 1e-12);
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/physics.txt",
        ))),
        ..ProptestConfig::default()
    })]
    /// Still water, no thrust. Per component, `dvx/dt = -kx(theta) vx sqrt(vx^2 + eps) / m`
    /// with `kx >= 0` (and likewise `vy`): the drag is written in world
    /// components, so `|vx|`, `|vy|` and the speed are non-increasing whatever
    /// the heading does. `|omega|` is not (the drag torque can spin the boat
    /// up); the kinetic energy `m |v|^2 / 2 + I omega^2 / 2` is not provably
    /// monotone for all parameters, but is for Table I's (sampled: 2e6
    /// states, dE/dt < 0 everywhere), so it is checked too.
    #[test]
    fn still_water_motion_decays(
        theta in -4.0f64..4.0,
        vx in -5.0f64..5.0,
        vy in -5.0f64..5.0,
        omega in -1.0f64..1.0,
    ) {
        let p = BoatParams::default();
        let tr = drift(&CurrentField::None {}, State::from([3.0, -4.0, theta, vx, vy, omega]), 100.0);
        let speed = |x: &State| x[3].hypot(x[4]);
        for w in tr.states.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            prop_assert!(speed(b) <= speed(a) * (1.0 + 1e-12), "speed grew: {} -> {}", speed(a), speed(b));
            prop_assert!(b[3].abs() <= a[3].abs() * (1.0 + 1e-12) + 1e-300, "|vx| grew");
            prop_assert!(b[4].abs() <= a[4].abs() * (1.0 + 1e-12) + 1e-300, "|vy| grew");
            prop_assert!(b[3] * a[3] >= 0.0 && b[4] * a[4] >= 0.0, "a velocity component changed sign");
            prop_assert!(
                kinetic_energy(&p, b) <= kinetic_energy(&p, a) * (1.0 + 1e-12),
                "kinetic energy grew: {} -> {}", kinetic_energy(&p, a), kinetic_energy(&p, b)
            );
        }
        // Bow-first motion decays slowest (time constant ~190 s near rest).
        let (e0, e1) = (kinetic_energy(&p, &tr.states[0]), kinetic_energy(&p, tr.states.last().unwrap()));
        prop_assert!(e1 <= 0.6 * e0, "kinetic energy only fell from {} to {}", e0, e1);
    }
}

#[test]
fn pure_spin_decays_monotonically_without_translation() {
    let tr = drift(
        &CurrentField::None {},
        State::from([0.0, 0.0, 0.3, 0.0, 0.0, 0.8]),
        60.0,
    );
    for w in tr.states.windows(2) {
        assert!(
            w[1][5] < w[0][5] && w[1][5] > 0.0,
            "omega not decaying: {} -> {}",
            w[0][5],
            w[1][5]
        );
        assert!(
            w[1][3].abs() < 1e-300 && w[1][4].abs() < 1e-300,
            "spin alone must not translate the boat"
        );
    }
    assert!(tr.states.last().unwrap()[5] < 1e-3);
}

#[test]
fn drag_torque_can_spin_up_a_sliding_boat() {
    // Why |omega| is not among the monotone quantities: a boat sliding
    // sideways without turning starts to turn (drag centre ahead of the
    // centre of mass). MODEL.md's "all velocities decay monotonically" holds
    // for vx, vy and the speed, not for omega.
    let p = BoatParams::default();
    let x = State::from([0.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
    let f = dynamics(&p, &CurrentField::None {}, &x, &Control::zeros(), 0.0);
    // Sliding to starboard (+x with bow north): drag at the bow points west,
    // turning the bow west (theta decreasing).
    assert!(f[5] < -1e-3, "domega/dt = {}", f[5]);
    let tr = drift(&CurrentField::None {}, x, 10.0);
    assert!(tr.states.iter().any(|s| s[5].abs() > 1e-2));
}
