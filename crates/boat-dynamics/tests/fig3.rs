//! The paper's Fig. 3 drift in the whirlpool: RK4 and Dormand-Prince agree, forward Euler converges at first order, RK4 at fourth.

use boat_dynamics::current::CurrentField;
use boat_dynamics::discrete::euler_step;
use boat_dynamics::simulate::{simulate, Integrator};
use boat_dynamics::{BoatParams, Control, State};

const SECONDS: f64 = 50.0;
const DT: f64 = 0.5;

fn whirlpool() -> CurrentField {
    CurrentField::Whirlpool {
        scale: 1.0,
        center: [0.0, 0.0],
    }
}

fn start() -> State {
    State::from([-20.0, 10.0, 0.0, 0.0, 0.0, 0.0])
}

fn drift(integrator: Integrator) -> State {
    let inputs = vec![Control::zeros(); (SECONDS / DT).round() as usize];
    let tr = simulate(
        &BoatParams::default(),
        &whirlpool(),
        &start(),
        &inputs,
        DT,
        integrator,
    )
    .expect("valid");
    assert_eq!(tr.states.len(), inputs.len() + 1);
    assert!((tr.times.last().unwrap() - SECONDS).abs() < 1e-9);
    *tr.states.last().unwrap()
}

fn reference() -> State {
    drift(Integrator::Dopri5 {
        rtol: 1e-10,
        atol: 1e-10,
    })
}

fn euler(dt: f64) -> State {
    let (p, cur) = (BoatParams::default(), whirlpool());
    let steps = (SECONDS / dt).round() as usize;
    let mut x = start();
    for k in 0..steps {
        x = euler_step(&p, &cur, &x, &Control::zeros(), k as f64 * dt, dt);
    }
    x
}

fn position_error(a: &State, b: &State) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn rk4_and_dormand_prince_agree() {
    let dp = reference();
    let rk = drift(Integrator::Rk4 { substeps: 20 });
    // The drift is not trivial: the boat is carried tens of metres and turned.
    assert!(position_error(&dp, &start()) > 10.0, "moved only to {dp:?}");
    assert!(dp[2].abs() > 0.05, "heading barely changed: {}", dp[2]);
    let err = position_error(&rk, &dp);
    assert!(
        err < 1e-6,
        "RK4 and Dormand-Prince differ by {err} m in position"
    );
    for i in 2..6 {
        assert!(
            (rk[i] - dp[i]).abs() < 1e-7,
            "state[{i}]: RK4 {} vs Dormand-Prince {}",
            rk[i],
            dp[i]
        );
    }
}

#[test]
fn dormand_prince_error_follows_its_tolerance() {
    // Long input intervals (10 s) so that the step size is the controller's choice.
    let run = |tol: f64| {
        let inputs = vec![Control::zeros(); 5];
        let tr = simulate(
            &BoatParams::default(),
            &whirlpool(),
            &start(),
            &inputs,
            10.0,
            Integrator::Dopri5 {
                rtol: tol,
                atol: tol,
            },
        )
        .expect("valid");
        position_error(tr.states.last().unwrap(), &reference())
    };
    let (tight, loose) = (run(1e-10), run(1e-3));
    assert!(tight < 1e-6, "tolerance 1e-10 gives a {tight} m error");
    assert!(loose < 0.1, "tolerance 1e-3 gives a {loose} m error");
    assert!(
        loose > 100.0 * tight,
        "tolerance has no effect: {loose} vs {tight}"
    );
}

#[test]
fn forward_euler_converges_at_first_order() {
    let reference = reference();
    let errors: Vec<f64> = [0.1, 0.05, 0.025, 0.0125]
        .iter()
        .map(|&dt| position_error(&euler(dt), &reference))
        .collect();
    assert!(
        errors[0] > 1e-3,
        "Euler error at dt = 0.1 is suspiciously small: {errors:?}"
    );
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.7..=2.3).contains(&ratio),
            "Euler error ratio {ratio} (errors {errors:?})"
        );
    }
}

#[test]
fn rk4_converges_at_fourth_order() {
    let reference = reference();
    let errors: Vec<f64> = [1, 2, 4]
        .iter()
        .map(|&substeps| position_error(&drift(Integrator::Rk4 { substeps }), &reference))
        .collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (12.0..=20.0).contains(&ratio),
            "RK4 error ratio {ratio} (errors {errors:?})"
        );
    }
}
