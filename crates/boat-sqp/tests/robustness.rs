//! Bad input never gets past `Scenario::from_json` / `validate` unnamed, and
//! random scenarios (valid, extreme or mangled) never make the planner panic,
//! hang or claim a success that an independent check rejects.
//!
//! The first half is one test per kind of bad input (SCENARIO.md: "NaN,
//! infinities, negative or zero sizes, masses, steps or dt, a goal inside an
//! obstacle ... are rejected with a message that names the field and the
//! value"; unknown keys name the key), plus sweeps over every numeric field.
//! The second half is a property test over random scenario JSON.

#[path = "../../../tests/check/mod.rs"]
mod check;
mod robustness_support;

use std::time::Duration;

use boat_dynamics::{number, CurrentField, GridField, Interpolation, ModelError, Samples};
use boat_sqp::scenario::{Hull, HullShape, Obstacle, ObstacleShape};
use boat_sqp::{PlanError, Scenario, SolveResult};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use robustness_support::{verdict, watched_solve, Outcome};
use serde_json::{json, Value};

// ------------------------------------------------------------ helpers

/// A valid scenario that uses every kind of obstacle and motion.
fn base_json() -> Value {
    json!({
        "name": "base",
        "boat": {},
        "current": {"kind": "uniform", "vx": 0.3, "vy": -0.1},
        "start": [0, 0, 0, 0, 0, 0],
        "goal": [0, 60, 0, 0, 0, null],
        "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0],
        "horizon": {"steps": 60, "dt": 0.5},
        "limits": {"thrust": 10000, "thrust_angle": 1.2},
        "obstacles": [
            {"shape": "circle", "center": [10, 30], "radius": 3},
            {"shape": "rectangle", "center": [-15, 20], "half_extents": [2, 4], "angle": 0.3},
            {"shape": "polygon", "points": [[20, 40], [26, 40], [23, 45]], "velocity": [0.1, 0]},
            {"shape": "circle", "center": [-20, 50], "radius": 2,
             "path": [[0, -20, 50], [10, -18, 50], [30, -18, 52]]}
        ],
        "clearance": 0.5,
        "costs": {"fuel": 0.0, "distance": 0.0},
        "solver": {"max_iterations": 5, "time_limit": 2.0}
    })
}

fn base() -> Scenario {
    Scenario::from_json(&base_json().to_string()).expect("the base scenario is valid")
}

/// The `(field, value)` of a `PlanError::Scenario`, or a panic saying what came instead.
fn field_and_value(r: Result<(), PlanError>) -> (String, String) {
    match r {
        Err(PlanError::Scenario(ModelError::InvalidParameter { field, value, .. })) => {
            (field, value)
        }
        other => panic!("expected PlanError::Scenario, got {other:?}"),
    }
}

/// `validate()` rejects the scenario naming `field` and `value`, and the
/// message a person reads shows both.
fn assert_rejected(sc: &Scenario, field: &str, value: &str) {
    let err = sc.validate().expect_err("must be rejected");
    let text = err.to_string();
    let (f, v) = field_and_value(Err(err));
    assert_eq!(f, field, "{text}");
    assert_eq!(v, value, "{text}");
    assert!(text.contains(field) && text.contains(value), "{text}");
}

/// `from_json` rejects the text with a parse error whose message holds every word.
fn assert_parse_error(text: &str, words: &[&str]) {
    match Scenario::from_json(text) {
        Err(PlanError::Parse(msg)) => {
            for w in words {
                assert!(msg.contains(w), "{w:?} not in the parse error {msg:?}");
            }
        }
        other => panic!("expected PlanError::Parse for {text}, got {other:?}"),
    }
}

/// The base scenario's JSON with `pointer` (a JSON pointer) replaced by raw JSON text.
fn with_raw(pointer: &str, raw: &str) -> String {
    let mut v = base_json();
    *v.pointer_mut(pointer)
        .unwrap_or_else(|| panic!("no {pointer} in the base")) = json!("__RAW__");
    v.to_string().replace("\"__RAW__\"", raw)
}

/// Every numeric field of a scenario (hull and current given as arguments),
/// with a setter: the fields that `validate` must check for finiteness.
type Setter = Box<dyn Fn(&mut Scenario, f64)>;

fn numeric_fields() -> Vec<(String, Setter)> {
    let mut out: Vec<(String, Setter)> = Vec::new();
    macro_rules! field {
        ($name:expr, |$s:ident, $v:ident| $body:expr) => {
            out.push((
                $name.to_string(),
                Box::new(move |$s: &mut Scenario, $v: f64| $body),
            ))
        };
    }
    field!("boat.mass", |s, v| s.boat.mass = v);
    field!("boat.half_length", |s, v| s.boat.half_length = v);
    field!("boat.width", |s, v| s.boat.width = v);
    field!("boat.draft", |s, v| s.boat.draft = v);
    field!("boat.drag_arm", |s, v| s.boat.drag_arm = v);
    field!("boat.c_front", |s, v| s.boat.c_front = v);
    field!("boat.c_side", |s, v| s.boat.c_side = v);
    field!("boat.water_density", |s, v| s.boat.water_density = v);
    field!("boat.abs_smoothing", |s, v| s.boat.abs_smoothing = v);
    for i in 0..6 {
        field!(format!("start[{i}]"), |s, v| s.start[i] = v);
        field!(format!("goal[{i}]"), |s, v| s.goal[i] = Some(v));
        field!(format!("goal_tolerance[{i}]"), |s, v| s.goal_tolerance[i] =
            v);
    }
    field!("horizon.dt", |s, v| s.horizon.dt = v);
    field!("limits.thrust", |s, v| s.limits.thrust = v);
    field!("limits.thrust_angle", |s, v| s.limits.thrust_angle = v);
    field!("clearance", |s, v| s.clearance = v);
    field!("costs.fuel", |s, v| s.costs.fuel = v);
    field!("costs.distance", |s, v| s.costs.distance = v);
    field!("costs.time", |s, v| s.costs.time = v);
    field!("solver.time_limit", |s, v| s.solver.time_limit = v);
    field!("solver.feasibility_tolerance", |s, v| s
        .solver
        .feasibility_tolerance =
        v);
    field!("solver.optimality_tolerance", |s, v| s
        .solver
        .optimality_tolerance =
        v);
    field!("solver.trust_weight", |s, v| s.solver.trust_weight = v);
    field!("solver.penalty", |s, v| s.solver.penalty = v);
    for j in 0..2 {
        field!(format!("obstacles[0].center[{j}]"), |s, v| {
            s.obstacles[0].center.as_mut().unwrap()[j] = v
        });
        field!(format!("obstacles[1].half_extents[{j}]"), |s, v| {
            s.obstacles[1].half_extents.as_mut().unwrap()[j] = v
        });
        field!(format!("obstacles[2].points[1][{j}]"), |s, v| {
            s.obstacles[2].points.as_mut().unwrap()[1][j] = v
        });
        field!(format!("obstacles[2].velocity[{j}]"), |s, v| {
            s.obstacles[2].velocity.as_mut().unwrap()[j] = v
        });
    }
    field!("obstacles[0].radius", |s, v| s.obstacles[0].radius =
        Some(v));
    field!("obstacles[1].angle", |s, v| s.obstacles[1].angle = Some(v));
    for j in 0..3 {
        field!(format!("obstacles[3].path[1][{j}]"), |s, v| {
            s.obstacles[3].path.as_mut().unwrap()[1][j] = v
        });
    }
    out
}

/// Hulls and currents with a numeric field each, for the same sweeps.
fn hull_and_current_fields() -> Vec<(String, Setter)> {
    let mut out: Vec<(String, Setter)> = Vec::new();
    let hull = |shape: HullShape| Hull {
        shape,
        radius: None,
        half_extents: None,
        points: None,
    };
    out.push((
        "hull.radius".into(),
        Box::new(move |s, v| {
            s.hull = Some(Hull {
                radius: Some(v),
                ..hull(HullShape::Disc)
            })
        }),
    ));
    for j in 0..2 {
        out.push((
            format!("hull.half_extents[{j}]"),
            Box::new(move |s, v| {
                let mut he = [2.5, 8.0];
                he[j] = v;
                s.hull = Some(Hull {
                    half_extents: Some(he),
                    ..hull(HullShape::Rectangle)
                })
            }),
        ));
        out.push((
            format!("hull.points[2][{j}]"),
            Box::new(move |s, v| {
                let mut pts = vec![[-2.0, -6.0], [2.0, -6.0], [0.0, 8.0]];
                pts[2][j] = v;
                s.hull = Some(Hull {
                    points: Some(pts),
                    ..hull(HullShape::Polygon)
                })
            }),
        ));
    }
    type MakeCurrent = fn(f64) -> CurrentField;
    let currents: Vec<(&str, MakeCurrent)> = vec![
        ("current.vx", |v| CurrentField::Uniform { vx: v, vy: 0.0 }),
        ("current.vy", |v| CurrentField::Uniform { vx: 0.0, vy: v }),
        ("current.scale", |v| CurrentField::Whirlpool {
            scale: v,
            center: [0.0, 0.0],
        }),
        ("current.center[1]", |v| CurrentField::Vortex {
            scale: 1.0,
            center: [0.0, v],
        }),
        ("current.vmax", |v| CurrentField::River {
            vmax: v,
            half_width: 20.0,
            center: [0.0, 0.0],
            angle: 0.0,
        }),
        ("current.half_width", |v| CurrentField::River {
            vmax: 1.0,
            half_width: v,
            center: [0.0, 0.0],
            angle: 0.0,
        }),
        ("current.angle", |v| CurrentField::River {
            vmax: 1.0,
            half_width: 20.0,
            center: [0.0, 0.0],
            angle: v,
        }),
        ("current.origin[0]", |v| grid(v, 10.0, 0.5)),
        ("current.spacing[0]", |v| grid(0.0, v, 0.5)),
        ("current.vx[1][0]", |v| grid(0.0, 10.0, v)),
    ];
    for (name, make) in currents {
        out.push((name.into(), Box::new(move |s, v| s.current = make(v))));
    }
    out
}

fn grid(origin: f64, spacing: f64, sample: f64) -> CurrentField {
    CurrentField::Grid(GridField {
        origin: [origin, 0.0],
        spacing: [spacing, 10.0],
        shape: vec![2, 2],
        vx: Samples::Steady(vec![vec![0.0, 0.0], vec![sample, 0.0]]),
        vy: Samples::Steady(vec![vec![0.0, 0.0], vec![0.0, 0.0]]),
        interpolation: Interpolation::Bilinear,
        time_origin: None,
        time_step: None,
    })
}

fn all_numeric_fields() -> Vec<(String, Setter)> {
    let mut v = numeric_fields();
    v.extend(hull_and_current_fields());
    v
}

/// Fields that must be > 0 (sizes, masses, steps, tolerances of the solver).
fn positive_fields() -> Vec<&'static str> {
    vec![
        "boat.mass",
        "boat.half_length",
        "boat.width",
        "boat.draft",
        "boat.drag_arm",
        "boat.c_front",
        "boat.c_side",
        "boat.water_density",
        "boat.abs_smoothing",
        "horizon.dt",
        "limits.thrust",
        "limits.thrust_angle",
        "solver.time_limit",
        "solver.feasibility_tolerance",
        "solver.optimality_tolerance",
        "solver.trust_weight",
        "solver.penalty",
        "obstacles[0].radius",
        "obstacles[1].half_extents[0]",
        "obstacles[1].half_extents[1]",
        "hull.radius",
        "hull.half_extents[0]",
        "hull.half_extents[1]",
        "current.half_width",
        "current.spacing[0]",
    ]
}

/// Fields that must be >= 0.
fn nonnegative_fields() -> Vec<String> {
    let mut v: Vec<String> = (0..6).map(|i| format!("goal_tolerance[{i}]")).collect();
    v.extend(
        ["clearance", "costs.fuel", "costs.distance", "costs.time"]
            .iter()
            .map(|s| s.to_string()),
    );
    v
}

fn setter(name: &str) -> Setter {
    all_numeric_fields()
        .into_iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no setter for {name}"))
        .1
}

// ------------------------------------------------------------ one test per kind

#[test]
fn nan_is_rejected_naming_the_field() {
    // every numeric field, set from Rust (JSON cannot spell NaN)
    let fields = all_numeric_fields();
    assert!(fields.len() > 60, "{} fields", fields.len());
    for (name, set) in &fields {
        let mut sc = base();
        set(&mut sc, f64::NAN);
        assert_rejected(&sc, name, "NaN");
    }
    // in JSON text NaN is not a number: a parse error at that key
    assert_parse_error(&with_raw("/boat", r#"{"mass": NaN}"#), &["boat.mass"]);
}

#[test]
fn infinity_is_rejected_naming_the_field() {
    for (name, set) in &all_numeric_fields() {
        for (v, text) in [(f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf")] {
            let mut sc = base();
            set(&mut sc, v);
            assert_rejected(&sc, name, text);
        }
    }
    // JSON has no infinity: a number too large for f64 is a parse error naming the key
    assert_parse_error(
        &with_raw("/horizon/dt", "1e999"),
        &["horizon.dt", "out of range"],
    );
    assert_parse_error(
        &with_raw("/start/2", "-1e400"),
        &["start[2]", "out of range"],
    );
}

#[test]
fn negative_sizes_are_rejected() {
    for name in positive_fields() {
        let mut sc = base();
        setter(name)(&mut sc, -1.5);
        assert_rejected(&sc, name, "-1.5");
    }
    for name in nonnegative_fields() {
        let mut sc = base();
        setter(&name)(&mut sc, -0.25);
        assert_rejected(&sc, &name, "-0.25");
    }
}

#[test]
fn zero_sizes_are_rejected() {
    for name in positive_fields() {
        // masses and every size, tolerance, limit and step: 0 is not allowed
        let mut sc = base();
        setter(name)(&mut sc, 0.0);
        assert_rejected(&sc, name, "0");
    }
    // ... while a zero tolerance, clearance or cost is allowed
    for name in nonnegative_fields() {
        let mut sc = base();
        setter(&name)(&mut sc, 0.0);
        sc.validate()
            .unwrap_or_else(|e| panic!("{name} = 0 must be allowed: {e}"));
    }
}

#[test]
fn negative_or_zero_mass_is_rejected() {
    for (v, text) in [(0.0, "0"), (-15000.0, "-15000"), (-0.0, "-0")] {
        let mut sc = base();
        sc.boat.mass = v;
        assert_rejected(&sc, "boat.mass", text);
    }
    assert_parse_error(
        &with_raw("/boat", r#"{"mass": "heavy"}"#),
        &["boat.mass", "heavy"],
    );
}

#[test]
fn bad_steps_are_rejected() {
    let mut sc = base();
    sc.horizon.steps = 0;
    assert_rejected(&sc, "horizon.steps", "0");
    sc.horizon.steps = boat_sqp::scenario::MAX_STEPS + 1;
    assert_rejected(
        &sc,
        "horizon.steps",
        &(boat_sqp::scenario::MAX_STEPS + 1).to_string(),
    );
    // not a count: parse errors naming the key and the value
    assert_parse_error(&with_raw("/horizon/steps", "-3"), &["horizon.steps", "-3"]);
    assert_parse_error(
        &with_raw("/horizon/steps", "2.5"),
        &["horizon.steps", "2.5"],
    );
}

#[test]
fn bad_dt_is_rejected() {
    for (v, text) in [
        (0.0, "0"),
        (-0.5, "-0.5"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
    ] {
        let mut sc = base();
        sc.horizon.dt = v;
        assert_rejected(&sc, "horizon.dt", text);
    }
    // finite, but beyond a day per step, or a year over the horizon
    for (v, text) in [
        (f64::MAX / 2.0, "8.988465674311579e307"),
        (1e300, "1e300"),
        (86_401.0, "86401"),
        (1e-7, "1e-7"),
    ] {
        let mut sc = base();
        sc.horizon.dt = v;
        assert_rejected(&sc, "horizon.dt", text);
    }
    let mut sc = base();
    sc.horizon.steps = 1000;
    sc.horizon.dt = 40_000.0;
    assert_rejected(&sc, "horizon.dt", "40000");
    assert_parse_error(
        &with_raw("/horizon/dt", r#""fast""#),
        &["horizon.dt", "fast"],
    );
    assert_parse_error(&with_raw("/horizon/dt", "null"), &["horizon.dt", "null"]);
}

/// Boat parameters beyond any boat's (where the model's numbers overflow or
/// vanish) are errors naming the field, the value and the range; the ends
/// of the range are allowed.
#[test]
fn boat_parameters_out_of_physical_range_are_rejected() {
    for (name, lo, hi) in [
        ("boat.mass", 1e-3, 1e10),
        ("boat.half_length", 1e-3, 1e4),
        ("boat.width", 1e-3, 1e4),
        ("boat.draft", 1e-3, 1e4),
        ("boat.drag_arm", 1e-3, 1e4),
        ("boat.c_front", 1e-6, 1e3),
        ("boat.c_side", 1e-6, 1e3),
        ("boat.water_density", 1e-3, 1e5),
        ("boat.abs_smoothing", 1e-12, 1e6),
    ] {
        for v in [lo, hi] {
            let mut sc = base();
            setter(name)(&mut sc, v);
            sc.validate()
                .unwrap_or_else(|e| panic!("{name} = {v} must be allowed: {e}"));
        }
        for (v, text) in [(1e300, "1e300".to_string()), (lo / 10.0, number(lo / 10.0))] {
            let mut sc = base();
            setter(name)(&mut sc, v);
            assert_rejected(&sc, name, &text);
            let msg = sc.validate().unwrap_err().to_string();
            assert!(msg.contains("must be within ["), "{msg}");
        }
    }
}

/// A hull beyond the boat parameters' 10 km is an error naming the
/// dimension (a disc of 1e12 m ended in a numerical error); 10 km is
/// allowed, 1000 km is not.
#[test]
fn hulls_beyond_ten_kilometres_are_rejected() {
    for (hull, field) in [
        (r#"{"shape": "disc", "radius": RADIUS}"#, "hull.radius"),
        (
            r#"{"shape": "rectangle", "half_extents": [1, RADIUS]}"#,
            "hull.half_extents[1]",
        ),
        (
            r#"{"shape": "polygon", "points": [[-1, -1], [RADIUS, 0], [-1, 1]]}"#,
            "hull.points[1][0]",
        ),
    ] {
        let at = |r: &str| {
            let mut v = base_json();
            v.as_object_mut()
                .expect("an object")
                .insert("hull".into(), json!("__RAW__"));
            v.to_string()
                .replace("\"__RAW__\"", &hull.replace("RADIUS", r))
        };
        Scenario::from_json(&at("1e4"))
            .unwrap_or_else(|e| panic!("{field} = 1e4 must be allowed: {e}"));
        match Scenario::from_json(&at("1e6")) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(field) && msg.contains("10000] m"), "{msg}");
            }
            Ok(_) => panic!("{field} = 1e6 accepted"),
        }
    }
}

/// Start and goal velocities beyond any boat's are errors naming the
/// component; the ends of the range are allowed.
#[test]
fn start_and_goal_velocities_out_of_range_are_rejected() {
    for (i, hi) in [(3usize, 1e3), (4, 1e3), (5, 1e2)] {
        for which in ["start", "goal"] {
            let name = format!("{which}[{i}]");
            let mut sc = base();
            setter(&name)(&mut sc, hi);
            setter(&name)(&mut sc, -hi);
            if which == "start" {
                sc.validate()
                    .unwrap_or_else(|e| panic!("{name} = {} must be allowed: {e}", -hi));
            }
            for v in [1.7976931348623157e308, -1e6, 2.0 * hi] {
                let mut sc = base();
                setter(&name)(&mut sc, v);
                assert_rejected(&sc, &name, &number(v));
            }
        }
    }
}

#[test]
fn goal_inside_an_obstacle_is_rejected() {
    // static obstacle 0 sits at (10, 30)
    let mut sc = base();
    sc.goal[0] = Some(10.5);
    sc.goal[1] = Some(29.0);
    assert_rejected(&sc, "goal", "[10.5, 29]");
    let msg = sc.validate().unwrap_err().to_string();
    assert!(msg.contains("obstacles[0]"), "{msg}");
    // a moving obstacle is judged where it is at the final time (t = 30 s):
    // obstacle 2 moves 3 m east from its triangle at x 20..26
    let mut sc = base();
    sc.goal[0] = Some(26.0);
    sc.goal[1] = Some(41.0);
    let msg = sc.validate().unwrap_err().to_string();
    assert!(
        msg.contains("goal") && msg.contains("obstacles[2]"),
        "{msg}"
    );
    // a free goal position cannot lie inside anything
    let mut sc = base();
    sc.goal[0] = None;
    sc.goal[1] = None;
    sc.validate().expect("free goal position");
}

#[test]
fn non_convex_polygons_are_rejected() {
    let dent = vec![[0.0, 0.0], [6.0, 0.0], [3.0, 1.0], [6.0, 6.0], [0.0, 6.0]];
    let mut sc = base();
    sc.obstacles[2].points = Some(dent.clone());
    let err = sc.validate().unwrap_err();
    let msg = err.to_string();
    let (field, value) = field_and_value(Err(err));
    assert_eq!(field, "obstacles[2].points", "{msg}");
    // the value is the polygon as given, and the reason names the bad vertex
    assert!(value.contains("[3, 1]"), "{msg}");
    assert!(
        msg.contains("not convex") && msg.contains("point 2"),
        "{msg}"
    );
    // a pentagram turns the same way at every vertex but is not convex either
    let star: Vec<[f64; 2]> = (0..5)
        .map(|i| {
            let a = i as f64 * 4.0 * std::f64::consts::PI / 5.0;
            [10.0 * a.sin(), 10.0 * a.cos()]
        })
        .collect();
    sc.obstacles[2].points = Some(star);
    let msg = sc.validate().unwrap_err().to_string();
    assert!(
        msg.contains("obstacles[2].points") && msg.contains("self-intersecting"),
        "{msg}"
    );
    // the hull too
    let mut sc = base();
    sc.hull = Some(Hull {
        shape: HullShape::Polygon,
        radius: None,
        half_extents: None,
        points: Some(dent),
    });
    let err = sc.validate().unwrap_err();
    let msg = err.to_string();
    let (field, _) = field_and_value(Err(err));
    assert_eq!(field, "hull.points", "{msg}");
    assert!(msg.contains("not convex"), "{msg}");
    // collinear points and too few points
    let mut sc = base();
    sc.obstacles[2].points = Some(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]);
    let msg = sc.validate().unwrap_err().to_string();
    assert!(
        msg.contains("obstacles[2].points") && msg.contains("degenerate"),
        "{msg}"
    );
    sc.obstacles[2].points = Some(vec![[0.0, 0.0], [1.0, 1.0]]);
    let msg = sc.validate().unwrap_err().to_string();
    assert!(
        msg.contains("obstacles[2].points") && msg.contains("at least 3"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_are_rejected_naming_the_key() {
    for (pointer, key, path) in [
        ("", "colour", "colour"),
        ("/boat", "colour", "boat"),
        ("/horizon", "step", "horizon"),
        ("/limits", "thrust_max", "limits"),
        ("/costs", "fuell", "costs"),
        ("/solver", "max_iter", "solver"),
        ("/current", "speed", "current"),
        ("/obstacles/0", "centre", "obstacles[0]"),
    ] {
        let mut v = base_json();
        let obj = if pointer.is_empty() {
            &mut v
        } else {
            v.pointer_mut(pointer).unwrap()
        };
        obj.as_object_mut().unwrap().insert(key.into(), json!(1));
        assert_parse_error(&v.to_string(), &["unknown field", key, path]);
    }
    // the still-water current is a struct variant so that its keys are checked too
    assert_parse_error(
        &with_raw("/current", r#"{"kind": "none", "vx": 1}"#),
        &["unknown field", "vx", "current"],
    );
}

#[test]
fn unknown_kinds_are_rejected_naming_the_value() {
    assert_parse_error(
        &with_raw("/current", r#"{"kind": "tide", "vx": 1}"#),
        &["current", "unknown variant", "tide"],
    );
    assert_parse_error(
        &with_raw("/current", r#"{"vx": 1}"#),
        &["current", "missing field", "kind"],
    );
    assert_parse_error(
        &with_raw("/obstacles/0/shape", r#""blob""#),
        &["obstacles[0].shape", "unknown variant", "blob"],
    );
    assert_parse_error(
        &with_raw("/solver", r#"{"initial_guess": "psychic"}"#),
        &["solver.initial_guess", "psychic"],
    );
    assert_parse_error(
        &with_raw("/solver", r#"{"transcription": "rk4"}"#),
        &["solver.transcription", "rk4"],
    );
    assert_parse_error(
        &with_raw("/solver", r#"{"costed_starts": ["astern", "sideways"]}"#),
        &["solver.costed_starts", "sideways"],
    );
}

#[test]
fn costed_starts_must_be_distinct_starts() {
    use boat_sqp::InitialGuess::{Astern, Auto, ObstacleAware};
    let mut sc = base();
    sc.solver.costed_starts = vec![];
    assert_rejected(&sc, "solver.costed_starts", "[]");
    sc.solver.costed_starts = vec![ObstacleAware, Auto];
    assert_rejected(&sc, "solver.costed_starts[1]", "\"auto\"");
    sc.solver.costed_starts = vec![Astern, ObstacleAware, Astern];
    assert_rejected(&sc, "solver.costed_starts[2]", "\"astern\"");
    let e = sc.validate().expect_err("a repeat is rejected").to_string();
    assert!(e.contains("repeats costed_starts[0]"), "{e}");
    sc.solver.costed_starts = vec![Astern];
    sc.validate().expect("one start is a valid race");
}

#[test]
fn arrays_in_place_of_objects_are_rejected() {
    // serde's derived structs read an array as the fields in order: the
    // third number here would have set limits.reverse_thrust
    for (pointer, raw, path) in [
        ("/limits", "[10000, 1.2, 500]", "limits"),
        ("/horizon", "[150, 0.5]", "horizon"),
        ("/boat", "[]", "boat"),
        ("/solver", "[300]", "solver"),
    ] {
        assert_parse_error(
            &with_raw(pointer, raw),
            &[path, "expected an object with named fields, not an array"],
        );
    }
    // an obstacle (a tagged enum) was refused already, at its path
    assert_parse_error(&with_raw("/obstacles/0", "[[0, 0], 5]"), &["obstacles[0]"]);
}

#[test]
fn wrong_array_lengths_are_rejected() {
    assert_parse_error(
        &with_raw("/start", "[0, 0, 0, 0, 0]"),
        &["start", "length 5"],
    );
    assert_parse_error(
        &with_raw("/goal", "[0, 60, 0, 0, 0, 0, 0]"),
        &["goal: more elements than expected"],
    );
    assert_parse_error(
        &with_raw("/goal_tolerance", "[0.1]"),
        &["goal_tolerance", "length 1"],
    );
    assert_parse_error(
        &with_raw("/obstacles/0/center", "[1, 2, 3]"),
        &["obstacles[0].center"],
    );
    assert_parse_error(
        &with_raw("/obstacles/3/path/1", "[10, -18]"),
        &["obstacles[3].path[1]", "length 2"],
    );
    // a grid whose rows do not match its shape is a value error naming the row
    let mut sc = base();
    sc.current = CurrentField::Grid(GridField {
        origin: [0.0, 0.0],
        spacing: [10.0, 10.0],
        shape: vec![3, 2],
        vx: Samples::Steady(vec![vec![0.0; 3], vec![0.0; 2]]),
        vy: Samples::Steady(vec![vec![0.0; 3], vec![0.0; 3]]),
        interpolation: Interpolation::Bicubic,
        time_origin: None,
        time_step: None,
    });
    assert_rejected(&sc, "current.vx[1]", "2 samples");
}

#[test]
fn missing_required_fields_are_rejected() {
    for (key, path) in [("start", ""), ("goal", ""), ("horizon", "")] {
        let mut v = base_json();
        v.as_object_mut().unwrap().remove(key);
        let _ = path;
        assert_parse_error(&v.to_string(), &["missing field", key]);
    }
    assert_parse_error(
        &with_raw("/horizon", r#"{"steps": 10}"#),
        &["horizon", "dt"],
    );
    // a shape without its parameter is a value error naming the field
    let mut sc = base();
    sc.obstacles[0].radius = None;
    assert_rejected(&sc, "obstacles[0].radius", "missing");
}

#[test]
fn truncated_files_are_rejected() {
    let text = serde_json::to_string_pretty(&base_json()).unwrap();
    let mut cuts = 0;
    // every cut of the text leaves invalid JSON (the text is one object)
    for cut in (0..text.len() - 1).step_by(7) {
        if !text.is_char_boundary(cut) {
            continue;
        }
        match Scenario::from_json(&text[..cut]) {
            Err(PlanError::Parse(msg)) => {
                assert!(
                    msg.contains("EOF") || msg.contains("line"),
                    "cut at {cut}: {msg}"
                );
                cuts += 1;
            }
            other => panic!("cut at {cut}: expected a parse error, got {other:?}"),
        }
    }
    assert!(cuts > 50);
    // the position is in the message
    let half = &text[..text.len() / 2];
    assert_parse_error(half, &["EOF", "line"]);
    assert_parse_error("", &["EOF"]);
    // and a file cut short reads the same way
    let path = std::env::temp_dir().join(format!("boatsqp-truncated-{}.json", std::process::id()));
    std::fs::write(&path, half).unwrap();
    let r = Scenario::from_file(&path);
    let _ = std::fs::remove_file(&path);
    assert!(
        matches!(r, Err(PlanError::Parse(ref m)) if m.contains("EOF")),
        "{r:?}"
    );
}

#[test]
fn other_range_checks_name_the_field() {
    let mut sc = base();
    sc.limits.thrust_angle = 4.0;
    assert_rejected(&sc, "limits.thrust_angle", "4");
    let mut sc = base();
    sc.costs.time = 1.0;
    assert_rejected(&sc, "costs.time", "1");
    let mut sc = base();
    sc.solver.max_iterations = 0;
    assert_rejected(&sc, "solver.max_iterations", "0");
    let mut sc = base();
    sc.obstacles[3].path.as_mut().unwrap()[2][0] = 5.0;
    assert_rejected(&sc, "obstacles[3].path[2][0]", "5");
    let mut sc = base();
    sc.obstacles[3].path = Some(vec![]);
    assert_rejected(&sc, "obstacles[3].path", "[]");
    let mut sc = base();
    sc.obstacles[0].half_extents = Some([1.0, 1.0]);
    assert_rejected(&sc, "obstacles[0].half_extents", "given");
    let mut sc = base();
    sc.obstacles.push(Obstacle {
        shape: ObstacleShape::Circle,
        center: Some([0.0, 0.0]),
        radius: Some(1.0),
        half_extents: None,
        angle: None,
        points: None,
        velocity: Some([1.0, 0.0]),
        path: Some(vec![[0.0, 0.0, 0.0]]),
    });
    assert_rejected(&sc, "obstacles[4].path", "given");
}

#[test]
fn solver_settings_outside_their_working_range_name_the_field() {
    // each ended in a wrong verdict or a numerical error on
    // reference_default, which converges at the defaults
    type Case = (&'static str, fn(&mut Scenario), &'static str);
    let cases: [Case; 4] = [
        (
            "solver.feasibility_tolerance",
            |s| s.solver.feasibility_tolerance = 1e-16,
            "1e-16",
        ),
        (
            "solver.trust_weight",
            |s| s.solver.trust_weight = 1e3,
            "1000",
        ),
        ("solver.penalty", |s| s.solver.penalty = 1e15, "1e15"),
        (
            "solver.optimality_tolerance",
            |s| s.solver.optimality_tolerance = 1.0,
            "1",
        ),
    ];
    for (field, set, value) in cases {
        let mut sc = base();
        set(&mut sc);
        assert_rejected(&sc, field, value);
    }
}

#[test]
fn tolerances_and_clearances_beyond_any_meaning_name_the_field() {
    // both ended in a numerical error or a wrong verdict before the checks
    let mut sc = base();
    sc.goal_tolerance[0] = 1e12;
    assert_rejected(&sc, "goal_tolerance[0]", "1000000000000");
    let mut sc = base();
    sc.goal_tolerance[3] = 2001.0;
    assert_rejected(&sc, "goal_tolerance[3]", "2001");
    let mut sc = base();
    sc.clearance = 1e7;
    assert_rejected(&sc, "clearance", "10000000");
}

#[test]
fn a_rate_limit_that_cannot_bind_is_left_out_and_the_problem_solves() {
    // 1e12 rad/s turns the thrust angle across its range in a picosecond:
    // before, its rows left the subproblem without digits (numerical error)
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/fig7_slip_docking.json"
    );
    let mut sc = Scenario::from_file(path).unwrap();
    sc.limits.thrust_angle_rate = Some(1e12);
    sc.limits.thrust_rate = Some(1e12);
    let p = sc.resolve().unwrap();
    assert_eq!(p.scenario.limits.rates(), [None, None]);
    // a rate that can bind is kept
    let mut tight = sc.clone();
    tight.limits.thrust_angle_rate = Some(0.5);
    assert_eq!(
        tight.resolve().unwrap().scenario.limits.rates()[1],
        Some(0.5)
    );
    let r = boat_sqp::solve(&sc).unwrap();
    assert_eq!(r.status, boat_sqp::SolveStatus::Converged, "{}", r.message);
    // on a costed problem the race's rules too see no rates: the same
    // solve as without them (before, 129 iterations instead of 101, no
    // start dropped as settled)
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/harbor_polygons.json"
    );
    let free = Scenario::from_file(path).unwrap();
    let mut rated = free.clone();
    rated.limits.thrust_angle_rate = Some(1e12);
    rated.limits.thrust_rate = Some(1e12);
    let (a, b) = (
        boat_sqp::solve(&free).unwrap(),
        boat_sqp::solve(&rated).unwrap(),
    );
    assert_eq!(a.states, b.states);
    assert_eq!((a.iterations, &a.message), (b.iterations, &b.message));
}

// ------------------------------------------------------------ random scenarios

/// Proptest settings (`PROPTEST_CASES` overrides the number of cases);
/// failing cases go to `proptest-regressions/robustness.txt`.
///
/// The cases come from a fixed seed, so that CI judges the code and not
/// the draw (random draws kept finding extreme inputs, a 1e300 N thrust or
/// a 1e12 m/s current, each then made a range error); explore new cases
/// with `PROPTEST_RNG_SEED=<n>`.
fn config(cases: u32) -> ProptestConfig {
    let seeded = std::env::var("PROPTEST_RNG_SEED").is_ok();
    ProptestConfig {
        rng_seed: if seeded {
            ProptestConfig::default().rng_seed
        } else {
            proptest::test_runner::RngSeed::Fixed(20_261_216)
        },
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/robustness.txt",
        ))),
        // shrinking re-runs solves: keep it bounded
        max_shrink_iters: 64,
        ..ProptestConfig::default()
    }
}

/// A number in `lo..hi`, or now and then an extreme one (tiny, huge, negative zero).
fn num(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => lo..hi,
        1 => prop::sample::select(vec![
            0.0, -0.0, 1e-300, -1e-300, 1e-9, 1e6, -1e6, 1e12, 1e300, -1e300, f64::MAX,
        ]),
    ]
}

fn point(range: f64) -> impl Strategy<Value = Value> {
    (num(-range, range), num(-range, range)).prop_map(|(x, y)| json!([x, y]))
}

fn state(range: f64) -> impl Strategy<Value = Vec<f64>> {
    (
        num(-range, range),
        num(-range, range),
        num(-4.0, 4.0),
        num(-3.0, 3.0),
        num(-3.0, 3.0),
        num(-0.5, 0.5),
    )
        .prop_map(|(a, b, c, d, e, f)| vec![a, b, c, d, e, f])
}

/// A convex polygon (regular, turned, scaled) or, one time in four, random points.
fn polygon(center: (f64, f64), size: f64) -> impl Strategy<Value = Value> {
    let spread = if size.abs() > 1e-6 && size.is_finite() {
        size.abs()
    } else {
        1.0
    };
    prop_oneof![
        3 => (3usize..8, 0.0..6.3f64, num(0.2, 1.0)).prop_map(move |(k, rot, s)| {
            let pts: Vec<Value> = (0..k)
                .map(|i| {
                    let a = rot + i as f64 * std::f64::consts::TAU / k as f64;
                    json!([center.0 + s * size * a.sin(), center.1 + s * size * a.cos()])
                })
                .collect();
            Value::Array(pts)
        }),
        1 => prop::collection::vec(point(spread), 0..6).prop_map(Value::Array),
    ]
}

fn hull() -> impl Strategy<Value = Option<Value>> {
    prop_oneof![
        3 => Just(None),
        2 => num(0.3, 5.0).prop_map(|r| Some(json!({"shape": "disc", "radius": r}))),
        1 => Just(Some(json!({"shape": "rectangle"}))),
        1 => (num(0.3, 4.0), num(0.5, 9.0))
            .prop_map(|(a, b)| Some(json!({"shape": "rectangle", "half_extents": [a, b]}))),
        1 => polygon((0.0, 0.0), 5.0).prop_map(|p| Some(json!({"shape": "polygon", "points": p}))),
    ]
}

fn current() -> impl Strategy<Value = Value> {
    prop_oneof![
        2 => Just(json!({"kind": "none"})),
        3 => (num(-1.5, 1.5), num(-1.5, 1.5)).prop_map(|(vx, vy)| json!({"kind": "uniform", "vx": vx, "vy": vy})),
        1 => (num(-2.0, 2.0), point(50.0)).prop_map(|(s, c)| json!({"kind": "whirlpool", "scale": s, "center": c})),
        1 => (num(-2.0, 2.0), point(50.0)).prop_map(|(s, c)| json!({"kind": "vortex", "scale": s, "center": c})),
        1 => (num(-1.5, 1.5), num(1.0, 80.0), point(50.0), num(-4.0, 4.0)).prop_map(|(v, w, c, a)| {
            json!({"kind": "river", "vmax": v, "half_width": w, "center": c, "angle": a})
        }),
        1 => (2usize..5, 2usize..5, point(100.0), num(1.0, 50.0), prop::collection::vec(num(-1.0, 1.0), 32), any::<bool>())
            .prop_map(|(nx, ny, o, h, vals, cubic)| {
                let rows = |off: usize| -> Value {
                    (0..ny).map(|j| (0..nx).map(|i| vals[(off + j * nx + i) % vals.len()]).collect::<Vec<_>>()).collect::<Vec<_>>().into()
                };
                json!({"kind": "grid", "origin": o, "spacing": [h, h], "shape": [nx, ny],
                       "vx": rows(0), "vy": rows(16),
                       "interpolation": if cubic { "bicubic" } else { "bilinear" }})
            }),
    ]
}

fn motion() -> impl Strategy<Value = Option<(String, Value)>> {
    prop_oneof![
        4 => Just(None),
        1 => point(2.0).prop_map(|v| Some(("velocity".to_string(), v))),
        1 => prop::collection::vec((num(0.0, 60.0), num(-80.0, 80.0), num(-80.0, 80.0)), 1..4)
            .prop_map(|mut p| {
                p.sort_by(|a, b| a.0.total_cmp(&b.0));
                Some(("path".to_string(), json!(p.iter().map(|q| [q.0, q.1, q.2]).collect::<Vec<_>>())))
            }),
    ]
}

fn obstacle() -> impl Strategy<Value = Value> {
    let shape = prop_oneof![
        (point(80.0), num(0.2, 12.0))
            .prop_map(|(c, r)| json!({"shape": "circle", "center": c, "radius": r})),
        (point(80.0), num(0.2, 10.0), num(0.2, 10.0), num(-4.0, 4.0)).prop_map(|(c, a, b, t)| {
            json!({"shape": "rectangle", "center": c, "half_extents": [a, b], "angle": t})
        }),
        (-80.0..80.0f64, -80.0..80.0f64, num(1.0, 12.0))
            .prop_flat_map(|(x, y, s)| polygon((x, y), s))
            .prop_map(|p| json!({"shape": "polygon", "points": p})),
    ];
    (shape, motion()).prop_map(|(mut o, m)| {
        if let Some((k, v)) = m {
            o.as_object_mut().unwrap().insert(k, v);
        }
        o
    })
}

fn costs() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => Just(json!({})),
        1 => num(0.0, 1e-3).prop_map(|f| json!({"fuel": f})),
        1 => num(0.0, 1.0).prop_map(|d| json!({"distance": d})),
    ]
}

fn solver() -> impl Strategy<Value = Value> {
    (
        1usize..=5,
        prop::sample::select(vec!["auto", "straight_line", "obstacle_aware", "two_phase"]),
        prop::sample::select(vec!["forward_euler", "backward_euler"]),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(it, guess, tr, between, second)| {
            json!({"max_iterations": it, "time_limit": 2.0, "initial_guess": guess,
                   "transcription": tr, "check_between_knots": between, "second_order": second})
        })
}

fn steps() -> impl Strategy<Value = usize> {
    prop_oneof![10 => 1usize..80, 1 => prop::sample::select(vec![1usize, 2, 3, 400])]
}

/// A whole scenario as JSON: random fields, with extremes now and then.
fn scenario_json() -> impl Strategy<Value = Value> {
    let boat = prop_oneof![
        3 => Just(None),
        1 => (num(500.0, 1e5), num(1.0, 20.0), num(1.0, 8.0), num(0.2, 4.0), num(0.5, 12.0), num(0.01, 1.0))
            .prop_map(|(m, l, w, h, d, c)| Some(json!({"mass": m, "half_length": l, "width": w,
                                                        "draft": h, "drag_arm": d, "c_side": c}))),
    ];
    let goal = (
        state(100.0),
        prop::collection::vec(prop::bool::weighted(0.15), 6),
    )
        .prop_map(|(g, free)| {
            Value::Array(
                g.iter()
                    .zip(&free)
                    .map(|(v, f)| if *f { Value::Null } else { json!(v) })
                    .collect(),
            )
        });
    let tol = prop::collection::vec(prop_oneof![3 => Just(0.0), 2 => num(0.0, 1.0)], 6);
    let horizon = (steps(), num(0.05, 2.0)).prop_map(|(n, dt)| json!({"steps": n, "dt": dt}));
    let limits =
        (num(500.0, 3e4), num(0.1, 3.1)).prop_map(|(t, a)| json!({"thrust": t, "thrust_angle": a}));
    (
        (boat, hull(), current(), state(100.0), goal, tol),
        (
            horizon,
            limits,
            prop::collection::vec(obstacle(), 0..5),
            prop_oneof![3 => Just(0.0), 1 => num(0.0, 2.0)],
            costs(),
            solver(),
        ),
    )
        .prop_map(
            |((boat, hull, current, start, goal, tol), (horizon, limits, obstacles, clearance, costs, solver))| {
                let mut v = json!({
                    "name": "random", "current": current, "start": start, "goal": goal,
                    "goal_tolerance": tol, "horizon": horizon, "limits": limits,
                    "obstacles": obstacles, "clearance": clearance, "costs": costs, "solver": solver,
                });
                let o = v.as_object_mut().unwrap();
                if let Some(b) = boat {
                    o.insert("boat".into(), b);
                }
                if let Some(h) = hull {
                    o.insert("hull".into(), h);
                }
                v
            },
        )
}

/// A problem that a few iterations solve: a short move in weak water with
/// generous tolerances, perhaps past a rock off the line, perhaps with free
/// goal components, so that the success path (and its independent check)
/// is exercised too.
fn easy_scenario_json() -> impl Strategy<Value = Value> {
    (
        (-8.0..8.0f64, 2.0..15.0f64, -0.5..0.5f64, 0usize..4),
        (20usize..70, 0.3..1.0f64, -0.3..0.3f64, -0.3..0.3f64),
        (any::<bool>(), -1.0..1.0f64, 3usize..=15, solver()),
    )
        .prop_map(
            |((dx, dy, th, free), (n, dt, cx, cy), (rock, side, iters, mut solver))| {
                let mut goal = vec![json!(dx), json!(dy), json!(th), json!(0), json!(0), json!(0)];
                for g in goal.iter_mut().skip(6 - free.min(3)) {
                    *g = Value::Null;
                }
                solver["max_iterations"] = json!(iters);
                let obstacles = if rock {
                    vec![json!({"shape": "circle", "center": [dx / 2.0 + 6.0 * side.signum() + side, dy / 2.0], "radius": 1.0})]
                } else {
                    vec![]
                };
                json!({
                    "name": "easy", "current": {"kind": "uniform", "vx": cx, "vy": cy},
                    "start": [0, 0, 0, 0, 0, 0], "goal": goal,
                    "goal_tolerance": [0.5, 0.5, 0.3, 0.3, 0.3, 0.3],
                    "horizon": {"steps": n, "dt": dt}, "obstacles": obstacles, "solver": solver,
                })
            },
        )
}

/// A mutation of the JSON text: none, or one of the ways a file goes wrong.
#[derive(Debug, Clone)]
enum Mutation {
    None,
    /// Remove the n-th key met (depth first).
    DropKey(usize),
    /// Add an unknown key to the n-th object met.
    UnknownKey(usize),
    /// Replace the n-th leaf with raw JSON text.
    Replace(usize, &'static str),
    /// Cut the text at this fraction of its length.
    Truncate(f64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => Just(Mutation::None),
        1 => (0usize..200).prop_map(Mutation::DropKey),
        1 => (0usize..50).prop_map(Mutation::UnknownKey),
        2 => (0usize..200, prop::sample::select(vec![
            "null", "true", "\"x\"", "-1", "0", "1e999", "-1e999", "[]", "{}", "[1, 2]",
            "1e308", "-0.0", "18446744073709551616", "3.5",
        ])).prop_map(|(n, raw)| Mutation::Replace(n, raw)),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
    ]
}

/// Visit objects and leaves depth first; `f` sees each and may change it.
fn walk(v: &mut Value, count: &mut usize, f: &mut dyn FnMut(&mut Value, usize) -> bool) -> bool {
    if f(v, *count) {
        return true;
    }
    *count += 1;
    match v {
        Value::Object(m) => {
            for (_, c) in m.iter_mut() {
                if walk(c, count, f) {
                    return true;
                }
            }
        }
        Value::Array(a) => {
            for c in a.iter_mut() {
                if walk(c, count, f) {
                    return true;
                }
            }
        }
        _ => {}
    }
    false
}

fn apply(v: &Value, m: &Mutation) -> String {
    let mut v = v.clone();
    match m {
        Mutation::None => v.to_string(),
        Mutation::DropKey(n) => {
            let mut left = *n;
            walk(&mut v, &mut 0, &mut |node, _| {
                if let Value::Object(map) = node {
                    if left < map.len() {
                        let key = map.keys().nth(left).cloned().unwrap();
                        map.remove(&key);
                        return true;
                    }
                    left -= map.len();
                }
                false
            });
            v.to_string()
        }
        Mutation::UnknownKey(n) => {
            let mut left = *n;
            walk(&mut v, &mut 0, &mut |node, _| {
                if let Value::Object(map) = node {
                    if left == 0 {
                        map.insert("surprise".into(), json!(1));
                        return true;
                    }
                    left -= 1;
                }
                false
            });
            v.to_string()
        }
        Mutation::Replace(n, raw) => {
            let mut left = *n;
            walk(&mut v, &mut 0, &mut |node, _| {
                if !node.is_object() && !node.is_array() {
                    if left == 0 {
                        *node = json!("__RAW__");
                        return true;
                    }
                    left -= 1;
                }
                false
            });
            v.to_string().replace("\"__RAW__\"", raw)
        }
        Mutation::Truncate(f) => {
            let text = v.to_string();
            let mut cut = ((text.len() as f64) * f) as usize;
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
    }
}

/// Everything a random case must satisfy; `Err` describes the violation.
fn check_case(text: &str) -> Result<(), TestCaseError> {
    let sc = match Scenario::from_json(text) {
        Ok(sc) => sc,
        Err(PlanError::Parse(msg)) => {
            prop_assert!(!msg.is_empty());
            return Ok(());
        }
        Err(PlanError::Scenario(ModelError::InvalidParameter {
            field,
            value,
            reason,
        })) => {
            prop_assert!(!field.is_empty() && !value.is_empty() && !reason.is_empty());
            return Ok(());
        }
        Err(other) => {
            return Err(TestCaseError::fail(format!(
                "from_json gave neither Parse nor Scenario: {other:?}"
            )))
        }
    };
    // the round trip through the file format keeps the scenario
    let again = Scenario::from_json(&sc.to_json());
    prop_assert!(again.as_ref() == Ok(&sc), "round trip: {again:?}");
    let limit = sc.solver.time_limit;
    match watched_solve(&sc, Duration::from_secs(60)) {
        Outcome::Hung => Err(TestCaseError::fail("solve did not return within 60 s")),
        Outcome::Panicked(msg) => Err(TestCaseError::fail(format!("solve panicked: {msg}"))),
        Outcome::Returned(r, secs) => check_result(&sc, *r, secs, limit),
    }
}

fn check_result(
    sc: &Scenario,
    r: Result<SolveResult, PlanError>,
    secs: f64,
    limit: f64,
) -> Result<(), TestCaseError> {
    match r {
        Err(e) => Err(TestCaseError::fail(format!(
            "a validated scenario failed to solve: {e:?}"
        ))),
        Ok(r) => {
            if std::env::var_os("ROBUSTNESS_VERBOSE").is_some() {
                eprintln!(
                    "case: N {} {:?} {} obstacles -> {:?} success {} in {secs:.3} s, {} iterations: {}",
                    sc.horizon.steps,
                    sc.solver.initial_guess,
                    sc.obstacles.len(),
                    r.status,
                    r.success,
                    r.iterations,
                    r.message.chars().take(120).collect::<String>()
                );
                if r.status == boat_sqp::SolveStatus::NumericalError {
                    eprintln!(
                        "numerical_error scenario: {}",
                        serde_json::to_string(sc).unwrap_or_default()
                    );
                }
            }
            // a correctness bound on the time limit, not a speed claim
            prop_assert!(secs < limit + 10.0, "{secs} s for a {limit} s limit");
            prop_assert!(
                r.iterations <= sc.solver.max_iterations,
                "{} iterations for a limit of {}",
                r.iterations,
                sc.solver.max_iterations
            );
            // a subproblem that fails numerically is a planner bug, never an outcome
            prop_assert!(
                r.status != boat_sqp::SolveStatus::NumericalError,
                "numerical_error: {}",
                r.message
            );
            verdict(sc, &r).map_err(TestCaseError::fail)
        }
    }
}

proptest! {
    #![proptest_config(config(48))]

    /// Random scenarios, with extreme values and mangled text: a clean
    /// error, or a solve that returns in time with a result that is either a
    /// verified success or a diagnosed failure.
    #[test]
    fn random_scenarios_never_panic_hang_or_lie(
        v in prop_oneof![2 => scenario_json(), 1 => easy_scenario_json()],
        m in mutation(),
    ) {
        let text = apply(&v, &m);
        check_case(&text).map_err(|e| TestCaseError::fail(format!("{e}\nscenario text: {text}")))?;
    }
}

/// Shipped scenarios mangled by every mutation kind at many places.
#[test]
fn mangled_shipped_scenario_is_a_clean_error_or_solves() {
    let v: Value = serde_json::from_str(&base().to_json()).unwrap();
    let raws = ["null", "\"x\"", "-1", "0", "1e999", "[]", "{}"];
    for n in 0..120 {
        for m in [
            Mutation::DropKey(n),
            Mutation::UnknownKey(n % 20),
            Mutation::Replace(n, raws[n % raws.len()]),
        ] {
            let text = apply(&v, &m);
            if let Ok(mut sc) = Scenario::from_json(&text) {
                sc.solver.max_iterations = 2;
                sc.solver.time_limit = 1.0;
                check_case(&sc.to_json()).unwrap_or_else(|e| panic!("{m:?}: {e}\n{text}"));
            } else {
                check_case(&text).unwrap_or_else(|e| panic!("{m:?}: {e}\n{text}"));
            }
        }
    }
}

/// Problems built feasible (`easy_scenario_json`: a short move in weak water
/// with generous tolerances, a rock off the line at most, each with its own
/// random solver settings and 3 to 15 iterations), drawn from a fixed seed:
/// every result is clean, none is a numerical_error, and most are solved.
/// A solver that always failed (with a diagnosis) would pass the property
/// above; it fails this one. `EASY_CASES` overrides the number of cases.
#[test]
fn problems_built_feasible_are_mostly_solved() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
    let cases: usize = std::env::var("EASY_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let mut runner = TestRunner::new_with_rng(
        ProptestConfig::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[12; 32]),
    );
    let strategy = easy_scenario_json();
    let (mut solved, mut numerical) = (0usize, 0usize);
    for i in 0..cases {
        let v = strategy.new_tree(&mut runner).expect("a case").current();
        let mut sc = Scenario::from_json(&v.to_string()).expect("built valid");
        // the iteration limit, not the wall clock, bounds each solve here,
        // so that the count is the same on a loaded machine
        sc.solver.time_limit = 600.0;
        let r = boat_sqp::solve(&sc).expect("solve runs");
        if let Err(why) = verdict(&sc, &r) {
            panic!("case {i}: {why}\n{}", sc.to_json());
        }
        solved += usize::from(r.success);
        numerical += usize::from(r.status == boat_sqp::SolveStatus::NumericalError);
        if std::env::var_os("ROBUSTNESS_VERBOSE").is_some() {
            eprintln!("easy case {i}: {:?} {}", r.status, r.message);
        }
    }
    eprintln!("{solved} of {cases} problems built feasible solved");
    assert_eq!(
        numerical, 0,
        "numerical_error in {numerical} of {cases} cases"
    );
    // measured: 203 of 300 solved (0.68), the other 97 ended at their
    // iteration limit (3 to 15) with a diagnosis, none numerical_error
    // (planner at d420447); the floor leaves room below that
    const FLOOR: f64 = 0.6;
    let share = solved as f64 / cases as f64;
    assert!(
        share >= FLOOR,
        "{solved} of {cases} solved ({share:.2} < {FLOOR})"
    );
}
