"""Every shipped scenario solved through Python and judged by the independent
checker (checker.py), not by the solver's own figures.

The scenarios that have a solution must be solved, verified, and reported
with the figures the checker recomputes; those that have none must end
``infeasible`` with a diagnosis that names the goal, agrees with what the
checker measures, and a plan that still keeps to the input bounds.
"""

from __future__ import annotations

import numpy as np
import pytest

import boatsqp
import checker
from conftest import DATA, FEASIBLE, INFEASIBLE, SCENARIO_DIR, SCENARIO_FILES, assert_verified, result_content


def test_every_shipped_scenario_is_classified() -> None:
    # a new scenario must be added to FEASIBLE, INFEASIBLE or DATA, so that no file goes untested
    assert {p.stem for p in SCENARIO_FILES} == set(FEASIBLE) | set(INFEASIBLE) | set(DATA)
    assert not set(FEASIBLE) & set(INFEASIBLE)


@pytest.mark.parametrize("name", FEASIBLE)
def test_feasible_scenario_is_solved_and_verified(name: str, solved) -> None:
    sc, r = solved[name]
    assert r.success, (r.status, r.message, r.diagnosis)
    assert r.states.shape == (sc.steps + 1, 6) and r.inputs.shape == (sc.steps, 2)
    assert r.name == sc.name
    # the checker reads the file itself: nothing of the planner's resolution of it
    v = assert_verified(SCENARIO_DIR / f"{name}.json", r)
    if sc.obstacles:
        assert v.min_clearance is not None and v.min_clearance >= sc.clearance - 1e-6


@pytest.mark.parametrize("name", INFEASIBLE)
def test_infeasible_scenario_is_diagnosed(name: str, solved) -> None:
    sc, r = solved[name]
    assert not r.success
    assert r.status == "infeasible", (r.status, r.message)
    assert r.diagnosis, "a failed solve must say which constraints stay violated"
    for d in r.diagnosis:
        assert d["kind"] in {"goal", "obstacle", "dynamics", "limit", "horizon", "rate"}
        assert d["message"] and d["size"] > 0
    goals = [d for d in r.diagnosis if d["kind"] == "goal"]
    assert goals and all("goal" in d["message"] for d in goals)
    assert "goal" in r.message

    res = result_content(r)
    v = checker.check(SCENARIO_DIR / f"{name}.json", res)
    assert v.unsupported == []
    assert np.all(np.isfinite(r.states)) and np.all(np.isfinite(r.inputs))
    # the checker too finds the goal missed, and by the amounts the diagnosis gives
    missed = {i: e for i, e in v.goal_excess.items() if e > 1e-6}
    assert missed, str(v)
    assert {d["index"] for d in goals} == set(missed)
    for d in goals:
        assert d["size"] == pytest.approx(missed[d["index"]], rel=1e-6, abs=1e-9)
    # the plan keeps the start and the input bounds (SCENARIO.md: "meets ... the thrust limits exactly")
    assert not v.violated("start") and not v.violated("limit") and not v.violated("shape"), str(v)
    # dynamics the checker finds broken are owned up to in the diagnosis, and the claimed defect is the true one
    if v.violated("dynamics"):
        assert any(d["kind"] == "dynamics" for d in r.diagnosis), str(v)
    assert r.max_defect == pytest.approx(max(v.max_defect, v.start_error), abs=1e-11)
    assert r.cost == pytest.approx(v.cost, rel=1e-9, abs=1e-12)


def test_no_solution_is_a_result_not_an_exception() -> None:
    # 1 km in two seconds: no boat can
    r = boatsqp.solve({"name": "too_far", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 1000, 0, 0, 0, 0],
                       "horizon": {"steps": 4, "dt": 0.5}})
    assert not r.success
    assert r.status == "infeasible", (r.status, r.message)
    assert r.diagnosis and any(v["kind"] == "goal" for v in r.diagnosis)
    assert "1000" in r.message or "goal" in r.message
