//! Invalid boat and current parameters are rejected naming the field; scenario JSON parses strictly with Table I defaults.

use boat_dynamics::current::CurrentField;
use boat_dynamics::{BoatParams, GridField, Interpolation, ModelError, Samples};

const BAD: [f64; 5] = [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];

type Setter = fn(&mut BoatParams, f64);

const FIELDS: [(&str, Setter); 9] = [
    ("mass", |p, v| p.mass = v),
    ("half_length", |p, v| p.half_length = v),
    ("width", |p, v| p.width = v),
    ("draft", |p, v| p.draft = v),
    ("drag_arm", |p, v| p.drag_arm = v),
    ("c_front", |p, v| p.c_front = v),
    ("c_side", |p, v| p.c_side = v),
    ("water_density", |p, v| p.water_density = v),
    ("abs_smoothing", |p, v| p.abs_smoothing = v),
];

#[test]
fn defaults_are_table_one_and_valid() {
    let p = BoatParams::default();
    let expect = [15000.0, 8.0, 5.0, 2.0, 7.0, 0.05, 0.4, 1000.0, 0.1];
    let got = [
        p.mass,
        p.half_length,
        p.width,
        p.draft,
        p.drag_arm,
        p.c_front,
        p.c_side,
        p.water_density,
        p.abs_smoothing,
    ];
    for (g, e) in got.iter().zip(expect) {
        approx::assert_relative_eq!(*g, e);
    }
    assert_eq!(p.validate(), Ok(()));
    // I = m ((2l)^2 + w^2) / 12 (MODEL.md), not the paper's m (w^2 + l^2) / 12.
    approx::assert_relative_eq!(
        p.inertia(),
        15000.0 * (256.0 + 25.0) / 12.0,
        max_relative = 1e-14
    );
}

#[test]
fn every_invalid_boat_field_is_named() {
    for (name, set) in FIELDS {
        for bad in BAD {
            let mut p = BoatParams::default();
            set(&mut p, bad);
            let err = p.validate().expect_err(&format!("{name} = {bad} accepted"));
            assert_eq!(err.field(), name, "{name} = {bad}: {err}");
            let msg = err.to_string();
            assert!(msg.contains(name), "message {msg:?} does not name {name}");
        }
        // Small positive values are fine.
        let mut p = BoatParams::default();
        set(&mut p, 1e-3);
        assert_eq!(p.validate(), Ok(()), "{name} = 1e-3 rejected");
    }
}

#[test]
fn first_invalid_field_is_reported_when_several_are() {
    let p = BoatParams {
        width: -2.0,
        water_density: f64::NAN,
        ..BoatParams::default()
    };
    let err = p.validate().unwrap_err();
    assert!(
        err.field() == "width" || err.field() == "water_density",
        "{err}"
    );
}

fn grid(nx: usize, ny: usize) -> GridField {
    GridField {
        origin: [0.0, 0.0],
        spacing: [1.0, 2.0],
        shape: vec![nx, ny],
        vx: Samples::Steady(vec![vec![0.5; nx]; ny]),
        vy: Samples::Steady(vec![vec![-0.5; nx]; ny]),
        interpolation: Interpolation::Bicubic,
        time_origin: None,
        time_step: None,
    }
}

/// The rows of a steady grid's samples.
fn rows(s: &mut Samples) -> &mut Vec<Vec<f64>> {
    match s {
        Samples::Steady(r) => r,
        Samples::Frames(_) => panic!("not a steady grid"),
    }
}

fn field_of(c: CurrentField) -> String {
    match c.validate() {
        Ok(()) => panic!("{c:?} accepted"),
        Err(e) => e.field().to_string(),
    }
}

fn with_grid(f: impl FnOnce(&mut GridField)) -> CurrentField {
    let mut g = grid(4, 3);
    f(&mut g);
    CurrentField::Grid(g)
}

#[test]
fn valid_currents_pass() {
    for c in [
        CurrentField::None {},
        CurrentField::Uniform { vx: 1.0, vy: -2.0 },
        CurrentField::Whirlpool {
            scale: -1.0,
            center: [3.0, 4.0],
        },
        CurrentField::Vortex {
            scale: 0.0,
            center: [0.0, 0.0],
        },
        CurrentField::River {
            vmax: 2.0,
            half_width: 10.0,
            center: [0.0, 0.0],
            angle: 0.3,
        },
        CurrentField::Grid(grid(2, 2)),
    ] {
        assert_eq!(c.validate(), Ok(()), "{c:?}");
    }
}

#[test]
fn every_invalid_current_field_is_named() {
    let cases: Vec<(CurrentField, &str)> = vec![
        (
            CurrentField::Uniform {
                vx: f64::NAN,
                vy: 0.0,
            },
            "current.vx",
        ),
        (
            CurrentField::Uniform {
                vx: 0.0,
                vy: f64::INFINITY,
            },
            "current.vy",
        ),
        (
            CurrentField::Whirlpool {
                scale: f64::NAN,
                center: [0.0, 0.0],
            },
            "current.scale",
        ),
        (
            CurrentField::Whirlpool {
                scale: 1.0,
                center: [f64::INFINITY, 0.0],
            },
            "current.center[0]",
        ),
        (
            CurrentField::Vortex {
                scale: 1.0,
                center: [0.0, f64::NAN],
            },
            "current.center[1]",
        ),
        (
            CurrentField::River {
                vmax: 1.0,
                half_width: 0.0,
                center: [0.0, 0.0],
                angle: 0.0,
            },
            "current.half_width",
        ),
        (
            CurrentField::River {
                vmax: 1.0,
                half_width: -3.0,
                center: [0.0, 0.0],
                angle: 0.0,
            },
            "current.half_width",
        ),
        (
            CurrentField::River {
                vmax: 1.0,
                half_width: f64::NAN,
                center: [0.0, 0.0],
                angle: 0.0,
            },
            "current.half_width",
        ),
        (
            CurrentField::River {
                vmax: f64::NAN,
                half_width: 1.0,
                center: [0.0, 0.0],
                angle: 0.0,
            },
            "current.vmax",
        ),
        (
            CurrentField::River {
                vmax: 1.0,
                half_width: 1.0,
                center: [0.0, f64::NEG_INFINITY],
                angle: 0.0,
            },
            "current.center[1]",
        ),
        (
            CurrentField::River {
                vmax: 1.0,
                half_width: 1.0,
                center: [0.0, 0.0],
                angle: f64::NAN,
            },
            "current.angle",
        ),
        (with_grid(|g| g.origin[0] = f64::NAN), "current.origin[0]"),
        (
            with_grid(|g| g.origin[1] = f64::INFINITY),
            "current.origin[1]",
        ),
        (with_grid(|g| g.spacing[0] = 0.0), "current.spacing[0]"),
        (with_grid(|g| g.spacing[0] = -1.0), "current.spacing[0]"),
        (with_grid(|g| g.spacing[1] = 0.0), "current.spacing[1]"),
        (with_grid(|g| g.spacing[1] = f64::NAN), "current.spacing[1]"),
        (CurrentField::Grid(grid(1, 3)), "current.shape[0]"),
        (CurrentField::Grid(grid(0, 3)), "current.shape[0]"),
        (CurrentField::Grid(grid(3, 1)), "current.shape[1]"),
        // shape disagrees with the data: row count, then row length
        (with_grid(|g| g.shape = vec![4, 4]), "current.vx"),
        (
            with_grid(|g| rows(&mut g.vy).pop().map(drop).unwrap_or(())),
            "current.vy",
        ),
        (with_grid(|g| rows(&mut g.vx)[1].push(0.0)), "current.vx[1]"),
        (
            with_grid(|g| rows(&mut g.vy)[2].truncate(2)),
            "current.vy[2]",
        ),
        (with_grid(|g| g.shape = vec![5, 3]), "current.vx[0]"),
        // non-finite samples name the sample
        (
            with_grid(|g| rows(&mut g.vx)[1][2] = f64::NAN),
            "current.vx[1][2]",
        ),
        (
            with_grid(|g| rows(&mut g.vy)[2][3] = f64::INFINITY),
            "current.vy[2][3]",
        ),
    ];
    for (c, name) in cases {
        assert_eq!(field_of(c.clone()), name, "{c:?}");
        let msg = c.validate().unwrap_err().to_string();
        assert!(msg.contains(name), "message {msg:?} does not name {name}");
    }
}

#[test]
fn error_display_carries_value_and_reason() {
    let err = ModelError::invalid("mass", -1.0, "must be finite and > 0").within("boat");
    assert_eq!(err.field(), "boat.mass");
    let msg = err.to_string();
    assert!(
        msg.contains("boat.mass") && msg.contains("-1") && msg.contains("> 0"),
        "{msg}"
    );
}

/// Tiny and huge values are shown in exponent form, ordinary ones as written.
#[test]
fn error_values_are_readable_numbers() {
    assert_eq!(boat_dynamics::number(-1.0), "-1");
    assert_eq!(boat_dynamics::number(0.0), "0");
    assert_eq!(boat_dynamics::number(0.05), "0.05");
    assert_eq!(boat_dynamics::number(15000.0), "15000");
    assert_eq!(boat_dynamics::number(-1e-300), "-1e-300");
    assert_eq!(boat_dynamics::number(2.5e300), "2.5e300");
    assert_eq!(boat_dynamics::number(f64::NAN), "NaN");
    assert_eq!(boat_dynamics::number(f64::NEG_INFINITY), "-inf");
    let p = BoatParams {
        mass: -1e-300,
        ..BoatParams::default()
    };
    let msg = p.validate().unwrap_err().to_string();
    assert_eq!(msg, "invalid mass = -1e-300: must be finite and > 0");
}

// ---------------------------------------------------------------------------
// serde

#[test]
fn missing_boat_fields_take_table_one_defaults() {
    let p: BoatParams = serde_json::from_str("{}").unwrap();
    assert_eq!(p, BoatParams::default());
    let p: BoatParams = serde_json::from_str(r#"{"mass": 20000, "c_side": 0.5}"#).unwrap();
    approx::assert_relative_eq!(p.mass, 20000.0);
    approx::assert_relative_eq!(p.c_side, 0.5);
    approx::assert_relative_eq!(p.half_length, 8.0);
    approx::assert_relative_eq!(p.width, 5.0);
    approx::assert_relative_eq!(p.water_density, 1000.0);
    approx::assert_relative_eq!(p.abs_smoothing, 0.1);
}

#[test]
fn unknown_boat_key_is_rejected_naming_it() {
    let err = serde_json::from_str::<BoatParams>(r#"{"mass": 15000, "masss": 1}"#).unwrap_err();
    assert!(err.to_string().contains("masss"), "{err}");
    let err = serde_json::from_str::<BoatParams>(r#"{"length": 16}"#).unwrap_err();
    assert!(err.to_string().contains("length"), "{err}");
}

#[test]
fn boat_params_round_trip() {
    let p = BoatParams {
        mass: 1234.5,
        drag_arm: 3.25,
        ..BoatParams::default()
    };
    let back: BoatParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert_eq!(back, p);
}

fn parse(json: &str) -> Result<CurrentField, serde_json::Error> {
    serde_json::from_str(json)
}

#[test]
fn analytic_currents_parse_with_defaults() {
    assert_eq!(parse(r#"{"kind": "none"}"#).unwrap(), CurrentField::None {});
    assert_eq!(
        parse(r#"{"kind": "uniform", "vy": -1}"#).unwrap(),
        CurrentField::Uniform { vx: 0.0, vy: -1.0 }
    );
    assert_eq!(
        parse(r#"{"kind": "whirlpool"}"#).unwrap(),
        CurrentField::Whirlpool {
            scale: 1.0,
            center: [0.0, 0.0]
        }
    );
    assert_eq!(
        parse(r#"{"kind": "vortex", "scale": 2, "center": [1, -1]}"#).unwrap(),
        CurrentField::Vortex {
            scale: 2.0,
            center: [1.0, -1.0]
        }
    );
    assert_eq!(
        parse(r#"{"kind": "river", "vmax": 1.5, "half_width": 20}"#).unwrap(),
        CurrentField::River {
            vmax: 1.5,
            half_width: 20.0,
            center: [0.0, 0.0],
            angle: 0.0
        }
    );
    // river has no default speed or width
    let err = parse(r#"{"kind": "river", "vmax": 1.5}"#).unwrap_err();
    assert!(err.to_string().contains("half_width"), "{err}");
}

#[test]
fn unknown_current_kind_is_rejected() {
    let err = parse(r#"{"kind": "tornado", "scale": 1}"#).unwrap_err();
    assert!(err.to_string().contains("tornado"), "{err}");
    assert!(parse(r#"{"scale": 1}"#).is_err(), "missing kind accepted");
}

#[test]
fn misspelt_key_in_analytic_current_is_rejected() {
    for json in [
        r#"{"kind": "uniform", "vx": 1, "vz": 2}"#,
        r#"{"kind": "whirlpool", "scale": 1, "centre": [0, 0]}"#,
        r#"{"kind": "vortex", "sacle": 1}"#,
        r#"{"kind": "river", "vmax": 1, "half_width": 5, "angel": 0.3}"#,
    ] {
        let err = parse(json).expect_err(json);
        let bad = ["vz", "centre", "sacle", "angel"]
            .into_iter()
            .find(|k| json.contains(&format!("\"{k}\"")) && err.to_string().contains(k));
        assert!(bad.is_some(), "{json}: error {err} does not name the key");
    }
}

#[test]
fn stray_key_in_none_current_is_rejected() {
    let err = parse(r#"{"kind": "none", "vx": 1}"#).expect_err("stray key accepted for kind none");
    assert!(err.to_string().contains("vx"), "{err}");
}

const GRID_JSON: &str = r#"{
    "kind": "grid",
    "origin": [-10, 5],
    "spacing": [2.5, 4],
    "shape": [3, 2],
    "vx": [[0, 0.5, 1], [1, 1.5, 2]],
    "vy": [[-1, -1, -1], [0, 0, 0]]
}"#;

#[test]
fn grid_json_parses_into_grid_variant() {
    let c = parse(GRID_JSON).unwrap();
    let CurrentField::Grid(mut g) = c.clone() else {
        panic!("not a grid: {c:?}")
    };
    assert_eq!(g.shape, [3, 2]);
    approx::assert_relative_eq!(g.origin[0], -10.0);
    approx::assert_relative_eq!(g.spacing[1], 4.0);
    approx::assert_relative_eq!(rows(&mut g.vx)[1][2], 2.0);
    approx::assert_relative_eq!(rows(&mut g.vy)[0][1], -1.0);
    assert_eq!(
        g.interpolation,
        Interpolation::Bicubic,
        "bicubic is the default"
    );
    assert_eq!(c.validate(), Ok(()));
    // It evaluates: node (1, 1) is at (-7.5, 9).
    let v = c.velocity(-7.5, 9.0, 0.0);
    approx::assert_abs_diff_eq!(v.x, 1.5, epsilon = 1e-12);
    approx::assert_abs_diff_eq!(v.y, 0.0, epsilon = 1e-12);

    let bilinear = GRID_JSON.replace(
        "\"kind\": \"grid\",",
        "\"kind\": \"grid\", \"interpolation\": \"bilinear\",",
    );
    let CurrentField::Grid(g) = parse(&bilinear).unwrap() else {
        panic!("not a grid")
    };
    assert_eq!(g.interpolation, Interpolation::Bilinear);

    // Round trip through serde keeps the variant and the data.
    let back = parse(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn misspelt_grid_key_is_rejected() {
    // deny_unknown_fields must survive the internally tagged enum wrapping a newtype variant.
    let extra =
        |kv: &str| GRID_JSON.replace("\"kind\": \"grid\",", &format!("\"kind\": \"grid\", {kv},"));
    for (json, key) in [
        (GRID_JSON.replace("\"spacing\"", "\"spaceing\""), "spaceing"),
        (GRID_JSON.replace("\"origin\"", "\"orign\""), "orign"),
        (extra("\"interpolaton\": \"bilinear\""), "interpolaton"),
        (extra("\"vz\": []"), "vz"),
    ] {
        let err = parse(&json).expect_err(&json);
        assert!(
            err.to_string().contains(key),
            "error {err} does not name {key}"
        );
    }
    let err = parse(&extra("\"interpolation\": \"bicubik\"")).unwrap_err();
    assert!(err.to_string().contains("bicubik"), "{err}");
}
