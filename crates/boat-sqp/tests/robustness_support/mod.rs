//! Shared by the robustness tests: the independent checker's verdict on a
//! returned trajectory (`tests/check` at the workspace root, included by
//! every test that includes this module, as `crate::check`; it shares only
//! the file format with the planner) and a watchdog that turns a hang or a
//! panic of the solver into a test failure that names the scenario.

#![allow(dead_code)]

use std::sync::mpsc;
use std::time::{Duration, Instant};

use boat_sqp::{PlanError, Scenario, SolveResult};

use crate::check::{self, Report, Tol};

/// The checker's report on `r` against `sc` (as its JSON, the file format).
pub fn report(sc: &Scenario, r: &SolveResult) -> Report {
    check::check(&check::json(&sc.to_json()), &r.states, &r.inputs, r.dt)
}

/// Recompute every constraint of `sc` from the trajectory in `r`; `Err`
/// says which ones fail and by how much.
pub fn independent_check(sc: &Scenario, r: &SolveResult) -> Result<(), String> {
    let rep = report(sc, r);
    let v = rep.verdict(Tol::default());
    if v.ok() {
        Ok(())
    } else {
        Err(format!("{v} ({})", rep.summary()))
    }
}

/// What the watchdog saw of one solve.
pub enum Outcome {
    /// `solve` returned (a result or an error) after this many seconds.
    Returned(Box<Result<SolveResult, PlanError>>, f64),
    /// `solve` panicked with this message.
    Panicked(String),
    /// `solve` had not returned when the watchdog gave up.
    Hung,
}

/// Run `boat_sqp::solve` on a thread of its own and wait at most `wait`.
/// A hung solve leaves its thread behind (the test fails anyway).
pub fn watched_solve(sc: &Scenario, wait: Duration) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let sc = sc.clone();
    let handle = std::thread::spawn(move || {
        let t0 = Instant::now();
        let r = boat_sqp::solve(&sc);
        let _ = tx.send((r, t0.elapsed().as_secs_f64()));
    });
    match rx.recv_timeout(wait) {
        Ok((r, secs)) => {
            let _ = handle.join();
            Outcome::Returned(Box::new(r), secs)
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => match handle.join() {
            Err(payload) => Outcome::Panicked(
                payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(no message)".into()),
            ),
            Ok(()) => Outcome::Panicked("the solve thread ended without a result".into()),
        },
        Err(mpsc::RecvTimeoutError::Timeout) => Outcome::Hung,
    }
}

/// The repository's copy of a shipped scenario.
pub fn shipped(name: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.json"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Whether a result is clean: its claimed max_defect, min_clearance and cost
/// are those of its trajectory, and it is a verified success or a failure
/// that says why.
pub fn verdict(sc: &Scenario, r: &SolveResult) -> Result<(), String> {
    // the result's own figures, success or not, are the trajectory's
    report(sc, r)
        .compare_claims(r.max_defect, r.min_clearance, r.cost)
        .map_err(|e| format!("the result's figures are wrong: {e}"))?;
    if r.success {
        independent_check(sc, r).map_err(|why| {
            format!(
                "success == true but the independent check fails: {why}\nstatus {:?}: {}",
                r.status, r.message
            )
        })?;
        if !r.diagnosis.is_empty() {
            return Err(format!("success with a diagnosis: {:?}", r.diagnosis));
        }
    } else if r.diagnosis.is_empty() {
        return Err(format!(
            "a failure ({:?}: {}) without a diagnosis",
            r.status, r.message
        ));
    }
    Ok(())
}

/// Panic unless the result is clean (see [`verdict`]).
pub fn assert_clean(sc: &Scenario, r: &SolveResult) {
    if let Err(why) = verdict(sc, r) {
        panic!("{why}\nscenario: {}", sc.to_json());
    }
}

/// `f` on a pool of `threads` threads (rayon), for results that must not
/// depend on the threads.
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}

/// `a` and `b` are the same result, bit for bit: status, iterations,
/// message, trajectory and cost.
pub fn assert_same_result(a: &SolveResult, b: &SolveResult) {
    assert_eq!(a.status, b.status);
    assert_eq!(a.iterations, b.iterations);
    assert_eq!(a.message, b.message);
    assert_eq!(a.states, b.states);
    assert_eq!(a.inputs, b.inputs);
    assert_eq!(a.cost.to_bits(), b.cost.to_bits());
}
