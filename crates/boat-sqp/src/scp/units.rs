//! The cost's units: the planner solves a scenario whose cost weights are
//! divided by a power of two chosen from the scenario alone, so that its
//! constants (the penalty on the defects, the trust weight, the relative
//! tolerances) meet costs of the size they were chosen on, whatever units
//! the user states the weights in.
//!
//! Without it the plan depended on the units: harbor_polygons with every
//! weight x100 ended at a plan 82 % costlier, fig7_slip_docking_hull x100
//! at the iteration limit, estuary x1e6 with a numerical error, and
//! estuary x1e-3 settled 13 % above its plan (docs/benchmarks.md, session
//! 24). A power of two divides exactly: weights `c w` and `w` with `c` a
//! power of two give the same subproblems bit for bit once both are out of
//! [`BAND`].
//!
//! Owns: [`cost_unit`] (the divisor), [`in_units`] (the scenario with its
//! weights divided; `scp::solve_cancellable` also leaves out the rate
//! limits that cannot bind) and [`restore`] (the result in the user's
//! units). The race's messages multiply by the unit the budget carries,
//! and the horizon search divides its records' own costs by it.

use std::borrow::Cow;

use crate::error::PlanError;
use crate::guess;
use crate::result::SolveResult;
use crate::scenario::Scenario;
use crate::verify;

/// The cost of the first trajectory that is solved as stated. Of the 302
/// costed problems the benchmarks measure (shipped, costed random of ten
/// seeds, long, harbour and traffic of seeds 20261212 and 7), whose costs
/// by the measure of [`cost_unit`] run from 1.54 to 857, it leaves all but
/// ten as they were: the estuary (300), eight long trips (265 to 857) and
/// seed 7's traffic_15 (260) are halved to quartered. Below about 1 the
/// relative stopping test, which is absolute near zero cost, stops early;
/// above a few hundred most shipped scenarios slow or fail. The band does
/// not make every size inside it safe: fig7_slip_docking_hull, the most
/// sensitive, took 429 iterations at 127 and hit the iteration limit at
/// 243 (docs/benchmarks.md, session 24).
pub(super) const BAND: (f64, f64) = (1.0, 256.0);

/// Most halvings or doublings: the weights are finite, so their cost is
/// within the exponents of an `f64`.
const MAX_EXPONENT: i32 = 1000;

/// The power of two the scenario's cost weights are divided by: 1 if the
/// cost of the straight-line guess (the paper's, with the inputs that
/// best follow it) lies in [`BAND`], else the one that brings it inside.
/// An error names the costs when that cost is not a finite number.
pub(super) fn cost_unit(scenario: &Scenario) -> Result<f64, PlanError> {
    if !scenario.costs.any() {
        return Ok(1.0);
    }
    let p = scenario.resolve()?;
    let g = guess::straight_line(&p);
    let inputs = guess::inverse_inputs(&p, &g.states);
    let j = verify::cost(&p, &g.states, &inputs, p.dt());
    if !j.is_finite() {
        let c = &scenario.costs;
        return Err(PlanError::invalid(
            "costs",
            format!(
                "{{fuel: {}, distance: {}, time: {}, smoothness: {}}}",
                c.fuel, c.distance, c.time, c.smoothness
            ),
            &format!("the straight line's cost is {j}: the weights are too large to compare"),
        ));
    }
    Ok(unit_for(j))
}

/// The power of two that brings a cost `j > 0` into [`BAND`].
fn unit_for(j: f64) -> f64 {
    let k = if j > BAND.1 {
        (j / BAND.1).log2().ceil()
    } else if j < BAND.0 && j > 0.0 {
        (j / BAND.0).log2().floor()
    } else {
        0.0
    };
    2f64.powi((k as i32).clamp(-MAX_EXPONENT, MAX_EXPONENT))
}

/// `scenario` with its cost weights divided by `unit`: the planner's
/// units.
#[allow(clippy::float_cmp)] // a power of two, exactly 1 in the band
pub(super) fn in_units(scenario: &Scenario, unit: f64) -> Cow<'_, Scenario> {
    if unit == 1.0 {
        return Cow::Borrowed(scenario);
    }
    let mut s = scenario.clone();
    let c = &mut s.costs;
    c.fuel /= unit;
    c.distance /= unit;
    c.time /= unit;
    c.smoothness /= unit;
    Cow::Owned(s)
}

/// The result in the user's units: its cost and every iteration's. The
/// KKT residuals stay the planner's (relative, in its units).
#[allow(clippy::float_cmp)] // a power of two, exactly 1 in the band
pub(super) fn restore(r: &mut SolveResult, unit: f64) {
    if unit == 1.0 {
        return;
    }
    r.cost *= unit;
    for h in &mut r.history {
        h.cost *= unit;
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // powers of two compare exactly
mod tests {
    use super::*;

    #[test]
    fn a_cost_outside_the_band_is_brought_inside_by_a_power_of_two() {
        assert_eq!(unit_for(5.0), 1.0);
        assert_eq!(unit_for(BAND.0), 1.0);
        assert_eq!(unit_for(BAND.1), 1.0);
        for j in [257.0, 1e3, 3.7e5, 1e300, 0.9, 1e-3, 1e-300] {
            let u = unit_for(j);
            assert_eq!(u.log2().fract(), 0.0, "{j}: {u} is a power of two");
            let inside = j / u;
            assert!((BAND.0..=BAND.1).contains(&inside), "{j} / {u} = {inside}");
        }
        // cost zero (or the measure failing) leaves the weights as stated
        assert_eq!(unit_for(0.0), 1.0);
    }
}
