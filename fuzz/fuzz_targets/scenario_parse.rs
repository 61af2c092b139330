//! Arbitrary bytes, read as UTF-8 (lossily), through the scenario parser and,
//! when they parse, through `resolve()` (every range check, polygon
//! preparation, the goal-in-obstacle probe). Neither may panic, whatever the
//! input; an error must be `Parse` or `Scenario` and name something.
#![no_main]

use boat_sqp::{PlanError, Scenario};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match Scenario::from_json(&text) {
        Ok(sc) => {
            // from_json validated: resolving again must agree
            let problem = sc.resolve().expect("a parsed scenario resolves");
            assert_eq!(problem.steps(), sc.horizon.steps);
            assert_eq!(problem.obstacles.len(), sc.obstacles.len());
            // and the file format round-trips
            let again = Scenario::from_json(&sc.to_json()).expect("round trip parses");
            assert_eq!(again, sc);
        }
        Err(PlanError::Parse(msg)) => assert!(!msg.is_empty()),
        Err(PlanError::Scenario(e)) => assert!(!e.field().is_empty()),
        Err(other) => panic!("unexpected error kind: {other:?}"),
    }
});
