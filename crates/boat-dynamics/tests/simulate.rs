//! `simulate`: invalid arguments are rejected naming the field; output layout and agreement with the one-step maps.

use boat_dynamics::current::CurrentField;
use boat_dynamics::discrete::rk4_step;
use boat_dynamics::simulate::{simulate, Integrator, MAX_RK4_STEPS};
use boat_dynamics::{BoatParams, Control, ModelError, State};

fn start() -> State {
    State::from([1.0, -2.0, 0.3, 0.5, -0.2, 0.05])
}

fn inputs(n: usize) -> Vec<Control> {
    (0..n)
        .map(|k| Control::from([2000.0 + 500.0 * k as f64, 0.2 * (k as f64).sin()]))
        .collect()
}

const RK4: Integrator = Integrator::Rk4 { substeps: 4 };
const DOPRI: Integrator = Integrator::Dopri5 {
    rtol: 1e-8,
    atol: 1e-8,
};

fn run(
    p: &BoatParams,
    cur: &CurrentField,
    x0: &State,
    u: &[Control],
    dt: f64,
    integrator: Integrator,
) -> Result<Vec<State>, ModelError> {
    simulate(p, cur, x0, u, dt, integrator).map(|t| t.states)
}

fn field(r: Result<Vec<State>, ModelError>) -> String {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.field().to_string(),
    }
}

#[test]
fn rejects_bad_dt() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    for dt in [0.0, -0.5, f64::NAN, f64::INFINITY, 1e300, 86_401.0] {
        for integ in [RK4, DOPRI] {
            assert_eq!(
                field(run(&p, &cur, &start(), &inputs(3), dt, integ)),
                "dt",
                "dt = {dt}"
            );
        }
    }
}

#[test]
fn rejects_non_finite_start_naming_the_component() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    for i in 0..6 {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut x0 = start();
            x0[i] = bad;
            assert_eq!(
                field(run(&p, &cur, &x0, &inputs(3), 0.5, RK4)),
                format!("start[{i}]")
            );
        }
    }
}

#[test]
fn rejects_non_finite_inputs_naming_the_entry() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    for k in 0..3 {
        for i in 0..2 {
            let mut u = inputs(3);
            u[k][i] = f64::NAN;
            assert_eq!(
                field(run(&p, &cur, &start(), &u, 0.5, DOPRI)),
                format!("inputs[{k}][{i}]")
            );
            u[k][i] = f64::NEG_INFINITY;
            assert_eq!(
                field(run(&p, &cur, &start(), &u, 0.5, RK4)),
                format!("inputs[{k}][{i}]")
            );
        }
    }
}

#[test]
fn rejects_zero_substeps() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    let r = run(
        &p,
        &cur,
        &start(),
        &inputs(3),
        0.5,
        Integrator::Rk4 { substeps: 0 },
    );
    assert_eq!(field(r), "substeps");
}

#[test]
fn rejects_zero_substeps_even_without_inputs() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    let r = run(
        &p,
        &cur,
        &start(),
        &[],
        0.5,
        Integrator::Rk4 { substeps: 0 },
    );
    assert_eq!(field(r), "substeps");
}

#[test]
fn rejects_bad_dopri_tolerances() {
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    for bad in [0.0, -1e-6, f64::NAN] {
        let r = run(
            &p,
            &cur,
            &start(),
            &inputs(2),
            0.5,
            Integrator::Dopri5 {
                rtol: bad,
                atol: 1e-8,
            },
        );
        assert_eq!(field(r), "rtol");
        let r = run(
            &p,
            &cur,
            &start(),
            &inputs(2),
            0.5,
            Integrator::Dopri5 {
                rtol: 1e-8,
                atol: bad,
            },
        );
        assert_eq!(field(r), "atol");
    }
}

#[test]
fn rejects_invalid_boat_and_current_with_prefixed_names() {
    let cur = CurrentField::None {};
    let p = BoatParams {
        draft: -1.0,
        ..BoatParams::default()
    };
    assert_eq!(
        field(run(&p, &cur, &start(), &inputs(2), 0.5, RK4)),
        "boat.draft"
    );
    let river = CurrentField::River {
        vmax: 1.0,
        half_width: 0.0,
        center: [0.0, 0.0],
        angle: 0.0,
    };
    assert_eq!(
        field(run(
            &BoatParams::default(),
            &river,
            &start(),
            &inputs(2),
            0.5,
            RK4
        )),
        "current.half_width"
    );
}

#[test]
fn dopri5_never_returns_non_finite_states() {
    // Loose (but valid) tolerances and long intervals let the state blow up;
    // the integrator must then reject steps or fail, not hand back NaN.
    let cur = CurrentField::Whirlpool {
        scale: 1.0,
        center: [0.0, 0.0],
    };
    let x0 = State::from([-20.0, 10.0, 0.0, 0.0, 0.0, 0.0]);
    let r = simulate(
        &BoatParams::default(),
        &cur,
        &x0,
        &[Control::zeros(); 5],
        10.0,
        Integrator::Dopri5 {
            rtol: 1.0,
            atol: 1.0,
        },
    );
    if let Ok(tr) = r {
        for (k, x) in tr.states.iter().enumerate() {
            assert!(x.iter().all(|v| v.is_finite()), "state {k} is {x:?}");
        }
    }
}

#[test]
fn output_layout() {
    let (p, cur) = (
        BoatParams::default(),
        CurrentField::Uniform { vx: 0.3, vy: -0.1 },
    );
    for integ in [RK4, DOPRI] {
        let tr = simulate(&p, &cur, &start(), &inputs(7), 0.25, integ).unwrap();
        assert_eq!(tr.states.len(), 8);
        assert_eq!(tr.times.len(), 8);
        assert_eq!(tr.states[0], start());
        for (k, t) in tr.times.iter().enumerate() {
            approx::assert_abs_diff_eq!(*t, k as f64 * 0.25, epsilon = 1e-12);
        }
    }
    let tr = simulate(&p, &cur, &start(), &[], 0.25, RK4).unwrap();
    assert_eq!(tr.states, vec![start()]);
}

#[test]
fn rk4_simulation_is_repeated_rk4_steps_with_held_inputs() {
    let (p, cur) = (
        BoatParams::default(),
        CurrentField::Vortex {
            scale: 0.8,
            center: [5.0, 5.0],
        },
    );
    let (dt, substeps) = (0.4, 3);
    let u = inputs(5);
    let tr = simulate(&p, &cur, &start(), &u, dt, Integrator::Rk4 { substeps }).unwrap();
    let h = dt / substeps as f64;
    let mut x = start();
    for (k, uk) in u.iter().enumerate() {
        for i in 0..substeps {
            x = rk4_step(&p, &cur, &x, uk, k as f64 * dt + i as f64 * h, h);
        }
        approx::assert_abs_diff_eq!(tr.states[k + 1], x, epsilon = 1e-12);
    }
}

#[test]
fn integrators_agree_with_thrust_and_turning() {
    // Inputs jump at every interval; both integrators restart there.
    let (p, cur) = (
        BoatParams::default(),
        CurrentField::River {
            vmax: 1.2,
            half_width: 200.0,
            center: [0.0, 0.0],
            angle: 0.4,
        },
    );
    let u = inputs(20);
    let a = simulate(
        &p,
        &cur,
        &start(),
        &u,
        0.5,
        Integrator::Rk4 { substeps: 50 },
    )
    .unwrap();
    let b = simulate(
        &p,
        &cur,
        &start(),
        &u,
        0.5,
        Integrator::Dopri5 {
            rtol: 1e-11,
            atol: 1e-11,
        },
    )
    .unwrap();
    for (xa, xb) in a.states.iter().zip(&b.states) {
        approx::assert_abs_diff_eq!(*xa, *xb, epsilon = 1e-7);
    }
    // The thrust actually moved the boat (a stalled integrator would also "agree").
    let end = a.states.last().unwrap();
    assert!((end - start()).norm() > 1.0);
}

#[test]
fn dopri5_controls_its_step_on_a_stiff_light_boat() {
    // A 50 kg boat: drag time constants of a few milliseconds, far below the
    // first trial step. Only real error control (rejecting and shrinking
    // steps) matches a finely stepped RK4 here.
    let p = BoatParams {
        mass: 50.0,
        ..BoatParams::default()
    };
    let cur = CurrentField::Uniform { vx: 0.5, vy: -0.3 };
    let x0 = State::from([0.0, 0.0, 0.4, 3.0, -1.0, 0.5]);
    let u = vec![Control::from([300.0, 0.3]); 4];
    let fine = simulate(&p, &cur, &x0, &u, 0.5, Integrator::Rk4 { substeps: 1000 }).unwrap();
    let dp = simulate(
        &p,
        &cur,
        &x0,
        &u,
        0.5,
        Integrator::Dopri5 {
            rtol: 1e-9,
            atol: 1e-9,
        },
    )
    .unwrap();
    for (a, b) in fine.states.iter().zip(&dp.states) {
        assert!(b.iter().all(|v| v.is_finite()), "{b:?}");
        approx::assert_abs_diff_eq!(*a, *b, epsilon = 1e-6);
    }
}

#[test]
fn rejects_more_rk4_steps_than_the_bound() {
    // input steps times substeps beyond the bound: refused at once, named
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    for (n, substeps) in [(10, MAX_RK4_STEPS / 10 + 1), (0, MAX_RK4_STEPS + 1)] {
        let integ = Integrator::Rk4 { substeps };
        assert_eq!(
            field(run(&p, &cur, &start(), &inputs(n), 0.5, integ)),
            "substeps",
            "{n} x {substeps}"
        );
    }
    let within = Integrator::Rk4 { substeps: 1000 };
    assert!(run(&p, &cur, &start(), &inputs(2), 0.5, within).is_ok());
}

#[test]
fn a_motion_beyond_the_numbers_is_an_error_naming_dt() {
    // thrust of 1e300 N: the velocities overflow within the first step
    let (p, cur) = (BoatParams::default(), CurrentField::None {});
    let huge = vec![Control::from([1e300, 0.1]); 3];
    for integ in [RK4, DOPRI] {
        match run(&p, &cur, &start(), &huge, 0.5, integ) {
            Ok(states) => assert!(
                states.iter().flatten().all(|v| v.is_finite()),
                "non-finite states returned"
            ),
            Err(e) => assert!(["dt", "rtol"].contains(&e.field()), "{e}"),
        }
    }
}

/// Dormand-Prince's step cap is per input interval: over a day of a boat
/// turning circles at tight tolerances it is the interval the error names
/// (it named `rtol` alone), with the tolerances in its message.
#[test]
fn dopri5_over_an_interval_too_long_names_dt() {
    let p = BoatParams::default();
    let u = [Control::from([5000.0, 0.8])];
    let tight = Integrator::Dopri5 {
        rtol: 1e-12,
        atol: 1e-12,
    };
    let err = run(&p, &CurrentField::None {}, &start(), &u, 86400.0, tight)
        .expect_err("more than the cap");
    assert_eq!(err.field(), "dt", "{err}");
    let text = err.to_string();
    eprintln!("{text}");
    assert!(text.contains("dt = 86400"), "{text}");
    assert!(
        text.contains(&format!("rtol = {}", boat_dynamics::number(1e-12))),
        "{text}"
    );
    // the same day in steps of 10 s integrates (about 2.5e6 steps) ...
    let steps = vec![u[0]; 8640];
    assert!(run(&p, &CurrentField::None {}, &start(), &steps, 10.0, tight).is_ok());
    // ... but not two and a third days: more than MAX_DOPRI5_STEPS in all,
    // an error naming the inputs rather than a call that runs on
    let steps = vec![u[0]; 20_000];
    let err = run(&p, &CurrentField::None {}, &start(), &steps, 10.0, tight)
        .expect_err("more than the call's steps");
    assert_eq!(err.field(), "inputs", "{err}");
    assert!(err.to_string().contains("20000 rows"), "{err}");
}
