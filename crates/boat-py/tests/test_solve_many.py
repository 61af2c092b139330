"""solve_many: parallel solves that give exactly what solve gives, in order,
with errors that name the scenario's index and panics caught at the boundary."""

from __future__ import annotations

import copy
import pickle
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import boatsqp
from conftest import SCENARIO_FILES, assert_verified, largest_pause_while

REPO = Path(__file__).resolve().parents[3]


def _variants(small_dict: dict) -> list[Any]:
    """Quick scenarios of every argument kind: dicts, Scenarios and a path."""
    out: list[Any] = []
    for dy, vx in [(20.0, 0.2), (25.0, -0.1), (15.0, 0.0), (30.0, 0.3)]:
        d = copy.deepcopy(small_dict)
        d["goal"][1] = dy
        d["current"]["vx"] = vx
        out.append(d)
    out.append(boatsqp.Scenario.from_dict(small_dict))
    out.append(REPO / "scenarios" / "reference_default.json")
    out.append(str(REPO / "scenarios" / "fig7_slip_docking.json"))
    return out


def _sources(small_dict: dict) -> list[Any]:
    """The file content of each of ``_variants``, for the checker."""
    out: list[Any] = []
    for item in _variants(small_dict):
        out.append(small_dict if isinstance(item, boatsqp.Scenario) else item)
    return out


def _assert_same(a: boatsqp.Result, b: boatsqp.Result) -> None:
    assert a.name == b.name
    assert a.status == b.status
    assert a.success == b.success
    assert a.iterations == b.iterations
    # bit for bit: the same arithmetic in the same order on any thread
    assert np.array_equal(a.states, b.states)
    assert np.array_equal(a.inputs, b.inputs)
    assert a.cost == b.cost
    assert a.max_defect == b.max_defect
    assert a.diagnosis == b.diagnosis


@pytest.mark.parametrize("threads", [None, 1, 2, 3])
def test_results_in_order_and_identical_to_one_by_one(small_dict: dict, threads: Any) -> None:
    items = _variants(small_dict)
    one_by_one = [boatsqp.solve(s) for s in items]
    for source, r in zip(_sources(small_dict), one_by_one):
        assert_verified(source, r)  # every variant is solvable
    many = boatsqp.solve_many(items, threads=threads)
    assert len(many) == len(items)
    for a, b in zip(many, one_by_one):
        _assert_same(a, b)
    # the order is the order given, not the order of completion: the goals differ
    ends = [r.states[-1, 1] for r in many[:4]]
    assert np.allclose(ends, [20.0, 25.0, 15.0, 30.0], atol=0.01)


def test_any_iterable_of_scenarios(small_dict: dict) -> None:
    items = _variants(small_dict)[:3]
    expected = [boatsqp.solve(s) for s in items]
    for arg in (tuple(items), (s for s in items)):
        got = boatsqp.solve_many(arg, threads=2)
        for a, b in zip(got, expected):
            _assert_same(a, b)
    assert boatsqp.solve_many([]) == []


def test_settings_apply_to_every_scenario(small_dict: dict) -> None:
    items = _variants(small_dict)[:3]
    many = boatsqp.solve_many(items, threads=2, max_iterations=1, initial_guess="straight_line")
    for s, r in zip(items, many):
        assert r.iterations == 1
        _assert_same(r, boatsqp.solve(s, max_iterations=1, initial_guess="straight_line"))
    with pytest.raises(boatsqp.ScenarioError, match="max_iter") as e:
        boatsqp.solve_many(items, max_iter=3)
    assert e.value.field == "solver.max_iter"
    with pytest.raises(boatsqp.ScenarioError, match="time_limit"):
        boatsqp.solve_many(items, time_limit=-1.0)


def test_a_bad_scenario_names_its_index(small_dict: dict) -> None:
    bad = copy.deepcopy(small_dict)
    bad["boat"] = {"mass": -1.0}
    items = [small_dict, small_dict, bad, small_dict]
    start = time.perf_counter()
    with pytest.raises(boatsqp.ScenarioError) as e:
        boatsqp.solve_many(items)
    # raised while reading the list, before anything is solved
    assert time.perf_counter() - start < 0.5
    assert str(e.value).startswith("scenarios[2]: invalid boat.mass = -1")
    assert e.value.index == 2  # type: ignore[attr-defined]
    assert e.value.field == "boat.mass"
    assert e.value.value == "-1"
    assert isinstance(e.value.__cause__, boatsqp.ScenarioError)
    # a parse error, a missing file and a NaN: the same, with their own index
    unknown = copy.deepcopy(small_dict)
    unknown["colour"] = "red"
    nan = copy.deepcopy(small_dict)
    nan["start"][3] = float("nan")
    for i, item, words in [
        (1, unknown, "unknown field `colour`"),
        (0, REPO / "no" / "such.json", "cannot read"),
        (3, nan, "start[3]"),
    ]:
        items = [small_dict] * 4
        items[i] = item
        with pytest.raises(boatsqp.ScenarioError, match=r"^scenarios\[%d\]: " % i) as e:
            boatsqp.solve_many(items, threads=2)
        assert words in str(e.value)
        assert e.value.index == i  # type: ignore[attr-defined]
    # an item that is no scenario at all: a TypeError naming its index
    with pytest.raises(TypeError, match=r"^scenarios\[1\]: scenario must be"):
        boatsqp.solve_many([small_dict, 42])


def test_bad_arguments(small_dict: dict) -> None:
    with pytest.raises(TypeError, match="use solve"):
        boatsqp.solve_many(small_dict)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="use solve"):
        boatsqp.solve_many(boatsqp.Scenario.from_dict(small_dict))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="use solve"):
        boatsqp.solve_many(str(SCENARIO_FILES[0]))
    with pytest.raises(ValueError, match="threads"):
        boatsqp.solve_many([small_dict], threads=0)
    # a ValueError naming the value, not pyo3's OverflowError
    with pytest.raises(boatsqp.ScenarioError, match="threads = -2: must be within 1") as info:
        boatsqp.solve_many([small_dict], threads=-2)
    assert info.value.field == "threads"
    with pytest.raises(boatsqp.ScenarioError, match=f"threads = {2**70}: must be within 1"):
        boatsqp.solve_many([small_dict], threads=2**70)
    with pytest.raises(TypeError):
        boatsqp.solve_many(42)  # type: ignore[arg-type]


@pytest.mark.parametrize("threads", [1, 2])
def test_a_panic_in_solve_many_becomes_solver_error(threads: int) -> None:
    with pytest.raises(boatsqp.SolverError, match=r"^scenarios\[2\]: the planner panicked: the message") as e:
        boatsqp._boatsqp._panic("the message", guard="solve_many", threads=threads)
    assert e.value.index == 2  # type: ignore[attr-defined]
    # and the pool and the interpreter carry on
    assert boatsqp.solve_many([REPO / "scenarios" / "reference_default.json"], threads=threads)[0].success


@pytest.mark.parametrize("guard", ["solve", "simulate"])
def test_every_guard_turns_a_panic_into_solver_error(guard: str) -> None:
    with pytest.raises(boatsqp.SolverError, match="panicked: boom"):
        boatsqp._boatsqp._panic("boom", guard=guard)
    with pytest.raises(ValueError, match="guard"):
        boatsqp._boatsqp._panic("boom", guard="nowhere")


def test_results_pickle(small_dict: dict) -> None:
    many = boatsqp.solve_many(_variants(small_dict)[:2], threads=2)
    again = pickle.loads(pickle.dumps(many))
    assert again == many
    for a, b in zip(again, many):
        _assert_same(a, b)
    sc = boatsqp.Scenario.from_dict(small_dict)
    assert pickle.loads(pickle.dumps([sc, sc])) == [sc, sc]


def test_gil_is_released_while_solving_many() -> None:
    d = boatsqp.Scenario.from_file(SCENARIO_FILES[0]).to_dict()
    d["horizon"] = {"steps": 6 * d["horizon"]["steps"], "dt": d["horizon"]["dt"] / 6}
    duration, pause = largest_pause_while(
        lambda: boatsqp.solve_many([d, d], threads=2, max_iterations=4, initial_guess="straight_line"))
    assert duration > 0.1, "too short to tell"
    assert pause < 0.5 * duration, (duration, pause)
