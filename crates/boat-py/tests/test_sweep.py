"""boatsqp.sweep: every point is the fixed-time problem at its dt, solved as
solve would solve it and verified by the independent checker at that dt; a
duration too short to be sailed fails; the time cost is added back; bad
``dts`` and bad scenarios are named. The free-time tests (a minimum-time plan
and the sweep that backs it up) skip until the core plans free final time."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pytest

import boatsqp
import checker
from conftest import SCENARIO_DIR, SOLVABLE, assert_verified

REPO = Path(__file__).resolve().parents[3]
# the minimum-time docking of issue 14: shipped in scenarios/ (since e36c0ce), else the copy in ../shared
MINTIME_CANDIDATES = [SCENARIO_DIR / "mintime_docking.json",
                      REPO.parent / "shared" / "scenarios" / "free_time" / "mintime_docking.json",
                      Path("/work/shared/scenarios/free_time/mintime_docking.json")]
MINTIME = next((p for p in MINTIME_CANDIDATES if p.is_file()), None)


def free_time_in_core() -> bool:
    """Whether the compiled planner loads a scenario with horizon.free_time."""
    try:
        boatsqp.Scenario.from_dict({"start": [0] * 6, "goal": [0, 1, 0, 0, 0, 0],
                                    "horizon": {"steps": 2, "dt": 0.5, "free_time": {"min_dt": 0.1, "max_dt": 1.0}}})
    except boatsqp.ScenarioError:
        return False
    return True


needs_free_time = pytest.mark.skipif(not free_time_in_core(), reason="free time not in the core yet")
needs_mintime = pytest.mark.skipif(MINTIME is None, reason="mintime_docking.json not found")


def raw(path: Path) -> Dict[str, Any]:
    return dict(json.loads(Path(path).read_text()))


def fixed_time(content: Dict[str, Any], dt: float) -> Dict[str, Any]:
    """The fixed-time problem at ``dt``, written out here (not by the sweep): the checker's scenario."""
    d = copy.deepcopy(content)
    d["horizon"] = {"steps": d["horizon"]["steps"], "dt": dt}
    costs = {k: v for k, v in (d.get("costs") or {}).items() if k != "time"}
    if "costs" in d:
        d["costs"] = costs
    return d


# ---------------------------------------------------------------- fixed-time points


@pytest.fixture(scope="module")
def reference_sweep() -> boatsqp.Sweep:
    # 150 steps from (5, 5) to (-30, -30), at rest at both ends, in still water: the boat
    # accelerates at most 10000 N / 15000 kg, so 49.5 m take at least 2 sqrt(49.5 / 0.667) = 17.2 s
    # (drag only adds to it). dt 0.1 (15 s) cannot be sailed; 0.3 (45 s) and 0.5 (75 s) can.
    # Out of order on purpose: the shortest that solved is not the first that did.
    return boatsqp.sweep(SOLVABLE, [0.5, 0.1, 0.3], threads=2)


def test_points_in_order_with_their_durations(reference_sweep: boatsqp.Sweep) -> None:
    sw = reference_sweep
    assert [p.dt for p in sw.points] == [0.5, 0.1, 0.3]
    assert len(sw) == 3 and list(sw) == sw.points
    assert sw.name == "reference_default" and sw.steps == 150
    assert sw.time_weight == 0.0 and sw.free_time is None
    for p in sw:
        assert p.duration == pytest.approx(150 * p.dt, rel=1e-15)
        assert p.result.dt == p.dt and p.scenario.dt == p.dt and p.scenario.steps == 150
        assert p.result.times[-1] == pytest.approx(p.duration, rel=1e-12)
        # the point's figures are its result's
        assert (p.success, p.status, p.iterations, p.solve_time) == (
            p.result.success, p.result.status, p.result.iterations, p.result.solve_time)
        assert p.cost == p.result.cost and p.total_cost == p.cost


def test_successes_verified_at_the_swept_dt(reference_sweep: boatsqp.Sweep) -> None:
    content = raw(SOLVABLE)
    solved = [p for p in reference_sweep if p.dt != 0.1]
    assert len(solved) == 2
    for p in solved:
        assert p.success, (p.dt, p.status, p.result.message)
        assert_verified(fixed_time(content, p.dt), p.result)
        # the checker holds the result's dt to the scenario's: at another dt this plan fails
        other = checker.check(fixed_time(content, 0.4), json.loads(p.result.to_json()))
        assert other.violated("dt"), str(other)


def test_too_short_a_duration_fails(reference_sweep: boatsqp.Sweep) -> None:
    p = reference_sweep.points[1]
    assert p.dt == 0.1 and not p.success and p.status == "infeasible"
    assert any(d["kind"] == "goal" for d in p.result.diagnosis)
    v = checker.check(fixed_time(raw(SOLVABLE), 0.1), json.loads(p.result.to_json()))
    assert v.unsupported == [] and v.violated("goal") and not v.violated("limit"), str(v)
    # what the planner says it gave up is what the checker finds
    assert p.result.max_defect == pytest.approx(max(v.max_defect, v.start_error), abs=1e-11)


def test_points_are_what_solve_gives(reference_sweep: boatsqp.Sweep, solved: Any) -> None:
    _, plain = solved["reference_default"]  # dt 0.5, the file's own
    p = reference_sweep.points[0]
    assert p.dt == 0.5
    assert np.array_equal(p.result.states, plain.states) and np.array_equal(p.result.inputs, plain.inputs)
    assert p.iterations == plain.iterations


def test_shortest_cheapest_and_the_table(reference_sweep: boatsqp.Sweep) -> None:
    sw = reference_sweep
    assert sw.shortest() is sw.points[2]  # 45 s: the 15 s one failed
    assert [p.dt for p in sw.successes()] == [0.5, 0.3]
    assert sw.cheapest() is sw.points[0]  # no cost at all: the first of equals
    table = sw.as_table().splitlines()
    assert table[0].startswith("reference_default: 3 durations of N = 150 steps")
    rows = table[2:5]
    for row, p in zip(rows, sw.points):
        cells = row.split()
        assert float(cells[0]) == p.dt and float(cells[1]) == pytest.approx(p.duration)
        assert cells[2] == p.status and int(cells[3]) == p.iterations
    assert "shortest solved: 45 s (dt 0.3 s)" in table


def test_json_content(reference_sweep: boatsqp.Sweep) -> None:
    sw = reference_sweep
    data = json.loads(sw.to_json())
    assert data["name"] == "reference_default" and data["steps"] == 150
    assert data["shortest"] == 2 and data["cheapest"] == 0 and data["free_time"] is None
    for d, p in zip(data["points"], sw.points):
        assert d["dt"] == p.dt and d["duration"] == p.duration and d["success"] == p.success
        assert d["status"] == p.status and d["cost"] == p.cost and d["total_cost"] == p.total_cost
        assert d["result"] == json.loads(p.result.to_json())
    assert_verified(fixed_time(raw(SOLVABLE), 0.5), data["points"][0]["result"])
    assert all("result" not in d for d in sw.to_dict(results=False)["points"])


# ---------------------------------------------------------------- the time cost


def test_time_cost_added_back_and_cheapest_is_not_shortest(small_dict: dict) -> None:
    # a min-time version of the small scenario: the sweep sets free_time aside and
    # solves each duration with the distance cost alone, then adds 0.1 * N * dt.
    # 20 m from rest to rest take at least 2 sqrt(20 / 0.667) = 11 s: dt 0.2 (8 s) fails.
    small_dict["costs"] = {"distance": 0.1, "time": 0.1}
    small_dict["horizon"]["free_time"] = {"min_dt": 0.1, "max_dt": 1.0}
    dts = [0.2, 0.3, 0.5, 0.6]
    sw = boatsqp.sweep(small_dict, dts, threads=2)
    assert sw.time_weight == 0.1 and sw.free_time == (0.1, 1.0)
    assert [p.dt for p in sw] == dts
    assert not sw.points[0].success
    for p in sw:
        assert p.scenario.costs["time"] == 0.0 and "free_time" not in p.scenario.horizon
        assert p.total_cost == pytest.approx(p.cost + 0.1 * 40 * p.dt, rel=1e-12)
        if p.success:
            v = assert_verified(fixed_time(small_dict, p.dt), p.result)
            assert v.cost > 0.0  # the distance cost is there, so cost and total cost differ by the time alone
    ok = sw.successes()
    assert len(ok) == 3
    assert sw.shortest() is sw.points[1]
    assert sw.cheapest() is min(ok, key=lambda p: p.cost + 0.1 * p.duration)
    # with so light a time weight a longer plan is cheaper than the shortest one
    assert sw.cheapest() is not sw.shortest()
    assert "free time [0.1, 1] set aside" in sw.as_table()


@needs_mintime
def test_free_time_scenario_swept_at_fixed_time() -> None:
    # the sweep plans a free-time scenario whether or not the core plans free time
    sw = boatsqp.sweep(MINTIME, [0.3])
    content = raw(MINTIME)
    assert sw.free_time == (content["horizon"]["free_time"]["min_dt"], content["horizon"]["free_time"]["max_dt"])
    assert sw.time_weight == content["costs"]["time"]
    (p,) = sw.points
    assert p.success, (p.status, p.result.message)
    assert_verified(fixed_time(content, 0.3), p.result)
    assert p.total_cost == pytest.approx(p.cost + content["costs"]["time"] * 150 * 0.3, rel=1e-12)


# ---------------------------------------------------------------- arguments


def test_scenario_dict_path_alike(small_dict: dict) -> None:
    path = SOLVABLE
    forms: List[Any] = [boatsqp.Scenario.from_file(path), raw(path), str(path), path]
    sweeps = [boatsqp.sweep(f, [0.5], threads=1) for f in forms]
    for sw in sweeps[1:]:
        assert np.array_equal(sw.points[0].result.states, sweeps[0].points[0].result.states)
    # the sweep works on a copy: the caller's dict is left as it was
    before = copy.deepcopy(small_dict)
    boatsqp.sweep(small_dict, [0.5], max_iterations=1)
    assert small_dict == before


def test_settings_and_threads_reach_every_solve(small_dict: dict) -> None:
    one = boatsqp.sweep(small_dict, [0.4, 0.5, 0.6], threads=1, max_iterations=3)
    two = boatsqp.sweep(small_dict, [0.4, 0.5, 0.6], threads=2, max_iterations=3)
    for a, b in zip(one, two):
        assert a.iterations <= 3 and a.status == "max_iterations"
        assert np.array_equal(a.result.states, b.result.states)
    assert one.shortest() is None and one.cheapest() is None
    assert "no duration solved (3 of 3 failed)" in one.as_table()
    assert json.loads(one.to_json())["shortest"] is None
    with pytest.raises(boatsqp.ScenarioError, match="max_iter"):
        boatsqp.sweep(small_dict, [0.5], max_iter=3)
    with pytest.raises(ValueError, match="threads"):
        boatsqp.sweep(small_dict, [0.5], threads=0)


@pytest.mark.parametrize(
    "dts, words",
    [
        ([], ["dts", "empty"]),
        ([0.5, -1.0], ["dts[1]", "-1"]),
        ([0.5, math.nan], ["dts[1]", "nan"]),
        ([math.inf], ["dts[0]", "inf"]),
        (np.array([0.5, 0.0]), ["dts[1]", "= 0"]),
        ([0.5, None], ["dts[1]", "None"]),
        (["0.3"], ["dts[0]", "'0.3'"]),
        ("0.3", ["dts", "'0.3'"]),
        (0.3, ["dts", "0.3"]),
        ([0.5, 1e9], ["dts[1]", "1e+09", "horizon.dt"]),  # 150 steps of 1e9 s: beyond any horizon
    ],
    ids=["empty", "negative", "nan", "inf", "zero", "none", "text_item", "text", "scalar", "too_long"],
)
def test_bad_dts_named(dts: Any, words: List[str]) -> None:
    with pytest.raises(boatsqp.ScenarioError) as info:
        boatsqp.sweep(SOLVABLE, dts)
    message = str(info.value)
    for w in words:
        assert w in message, message
    assert info.value.field is not None and info.value.field.startswith("dts")
    assert isinstance(info.value, ValueError)


def test_bad_scenarios_named(tmp_path: Path, small_dict: dict) -> None:
    bad = copy.deepcopy(small_dict)
    bad["boat"] = {"mass": -15000}
    with pytest.raises(boatsqp.ScenarioError, match="boat.mass") as info:
        boatsqp.sweep(bad, [0.5])
    assert "-15000" in str(info.value)
    # a bad scenario with free time in it is named the same way
    bad["horizon"]["free_time"] = {"min_dt": 0.1, "max_dt": 1.0}
    with pytest.raises(boatsqp.ScenarioError, match="boat.mass"):
        boatsqp.sweep(bad, [0.5])
    negative = copy.deepcopy(small_dict)
    negative["costs"] = {"time": -1.0}
    negative["horizon"]["free_time"] = {"min_dt": 0.1, "max_dt": 1.0}
    with pytest.raises(boatsqp.ScenarioError, match="costs.time"):
        boatsqp.sweep(negative, [0.5])
    if free_time_in_core():
        # a time weight without free_time is the scenario's error, for the sweep as for solve
        fixed = copy.deepcopy(small_dict)
        fixed["costs"] = {"time": 1.0}
        with pytest.raises(boatsqp.ScenarioError, match="costs.time"):
            boatsqp.solve(fixed)
        with pytest.raises(boatsqp.ScenarioError, match="costs.time"):
            boatsqp.sweep(fixed, [0.5])
    with pytest.raises(boatsqp.ScenarioError, match="nowhere.json"):
        boatsqp.sweep(tmp_path / "nowhere.json", [0.5])
    (tmp_path / "cut.json").write_text('{"start": [0, 0, 0, 0, 0, 0], "goal": ')
    with pytest.raises(boatsqp.ScenarioError, match="line 1"):
        boatsqp.sweep(tmp_path / "cut.json", [0.5])
    with pytest.raises(TypeError, match="int"):
        boatsqp.sweep(42, [0.5])  # type: ignore[arg-type]


# ---------------------------------------------------------------- free final time (issue 14)


@pytest.fixture(scope="module")
def mintime() -> tuple[Dict[str, Any], boatsqp.Result]:
    if not free_time_in_core():
        pytest.skip("free time not in the core yet")
    if MINTIME is None:
        pytest.skip("mintime_docking.json not found")
    return raw(MINTIME), boatsqp.solve(MINTIME)


@needs_free_time
def test_free_time_plan_verified_with_its_dt(mintime: tuple[Dict[str, Any], boatsqp.Result]) -> None:
    content, r = mintime
    free = content["horizon"]["free_time"]
    assert free["min_dt"] <= r.dt <= free["max_dt"], r.dt
    # the checker takes the result's dt, holds it to the bounds, and recomputes the
    # cost with the time term: costs.time * N * dt
    v = assert_verified(MINTIME, r)
    assert v.cost == pytest.approx(content["costs"]["time"] * content["horizon"]["steps"] * r.dt, rel=1e-9)
    assert r.times[-1] == pytest.approx(content["horizon"]["steps"] * r.dt, rel=1e-12)
    assert len(r.inputs) == content["horizon"]["steps"]


@needs_free_time
def test_no_fixed_duration_shorter_than_the_free_time_plan_solves(
        mintime: tuple[Dict[str, Any], boatsqp.Result]) -> None:
    content, r = mintime
    n = content["horizon"]["steps"]
    total = n * r.dt
    # five durations from 70 % to 98.5 % of the planner's total time (all more than 1 % shorter)
    fractions = [0.70, 0.80, 0.90, 0.95, 0.985]
    sw = boatsqp.sweep(MINTIME, [f * total / n for f in fractions], threads=2)
    assert [p.duration for p in sw] == pytest.approx([f * total for f in fractions], rel=1e-12)
    solved = [(p.duration, p.status) for p in sw if p.success]
    assert solved == [], f"fixed durations shorter than the free-time plan's {total:.6g} s solved: {solved}"
    assert sw.shortest() is None
    for p in sw:
        # what the planner returned instead really misses something at that duration
        v = checker.check(fixed_time(content, p.dt), json.loads(p.result.to_json()))
        assert v.unsupported == [] and not v.ok, (p.dt, str(v))
