"""The Python API: round trips, attributes, pickling, settings, warm starts,
every error type, and the GIL being released while Rust works."""

from __future__ import annotations

import copy
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import boatsqp
import checker
from conftest import SCENARIO_DIR, SCENARIO_FILES, UNSOLVABLE, assert_verified, largest_pause_while, result_content

RESULT_KEYS = {"name", "status", "success", "message", "dt", "states", "inputs", "iterations",
               "solve_time", "cost", "max_defect", "min_clearance", "diagnosis"}


def test_scenarios_are_shipped() -> None:
    assert len(SCENARIO_FILES) >= 5


# ---------------------------------------------------------------- round trips


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_round_trips(path: Path) -> None:
    raw = json.loads(path.read_text())
    sc = boatsqp.Scenario.from_file(path)
    assert boatsqp.Scenario.from_file(str(path)) == sc
    assert boatsqp.Scenario.from_dict(raw) == sc
    assert boatsqp.Scenario.from_dict(sc.to_dict()) == sc
    assert boatsqp.Scenario.from_json(sc.to_json()) == sc
    assert json.loads(sc.to_json()) == sc.to_dict()
    assert pickle.loads(pickle.dumps(sc)) == sc
    assert copy.deepcopy(sc) == sc
    # the attributes say what the file says
    assert sc.name == raw.get("name", "")
    np.testing.assert_array_equal(sc.start, raw["start"])
    assert sc.goal == [None if g is None else float(g) for g in raw["goal"]]
    assert sc.steps == raw["horizon"]["steps"]
    assert sc.dt == raw["horizon"]["dt"]
    assert sc.horizon["steps"] == sc.steps
    assert sc.obstacles == raw.get("obstacles", [])
    assert sc.hull == raw.get("hull")
    for key, value in raw.get("current", {"kind": "none"}).items():
        assert sc.current[key] == value
    for key, value in raw.get("boat", {}).items():
        assert sc.boat[key] == value
    assert sc.start.shape == (6,) and sc.goal_tolerance.shape == (6,)
    assert set(sc.solver) >= {"max_iterations", "time_limit", "initial_guess", "verbose"}
    assert sc.name in repr(sc)


def test_defaults_fill_in(small_dict: dict) -> None:
    sc = boatsqp.Scenario.from_dict(small_dict)
    assert sc.boat["mass"] == 15000.0 and sc.boat["half_length"] == 8.0  # Table I
    assert sc.limits == {"thrust": 10000.0, "thrust_angle": pytest.approx(2 * math.pi / 5)}
    assert sc.hull is None
    assert sc.clearance == 0.0
    # a dict that changes after loading does not change the scenario
    small_dict["start"][0] = 99.0
    assert sc.start[0] == 0.0


def test_scenario_is_immutable(small_dict: dict) -> None:
    sc = boatsqp.Scenario.from_dict(small_dict)
    with pytest.raises(AttributeError):
        sc.name = "other"  # type: ignore[misc]
    sc.start[0] = 5.0  # a copy: the scenario keeps its start
    assert sc.start[0] == 0.0


def test_numpy_values_are_accepted(small_dict: dict) -> None:
    small_dict["start"] = np.zeros(6)
    small_dict["horizon"]["steps"] = np.int64(40)
    sc = boatsqp.Scenario.from_dict(small_dict)
    assert sc.steps == 40


def test_result_round_trips(small_dict: dict) -> None:
    r = boatsqp.solve(small_dict)
    assert_verified(small_dict, r)
    d = r.to_dict()
    assert RESULT_KEYS <= set(d)
    assert d["success"] == r.success and d["status"] == r.status
    assert boatsqp.Result.from_dict(d) == r
    assert boatsqp.Result.from_json(r.to_json()) == r
    assert pickle.loads(pickle.dumps(r)) == r
    assert r.states.shape == (41, 6) and r.inputs.shape == (40, 2) and r.times.shape == (41,)
    np.testing.assert_allclose(r.times, 0.5 * np.arange(41))
    np.testing.assert_array_equal(r.states, np.asarray(d["states"]))
    assert r.dt == 0.5 and r.name == "small"
    assert r.status == "converged"
    assert isinstance(r.history, list) and r.history and {"iteration", "cost", "defect"} <= set(r.history[0])
    assert isinstance(r.diagnosis, list)
    assert r.iterations >= 1 and r.solve_time >= 0.0
    assert r.min_clearance is not None  # it has an obstacle
    assert r.status in repr(r)


def test_a_result_with_nan_in_its_history_round_trips() -> None:
    # reference_default with goal = start: a step predicts nothing and its
    # ratio is NaN, which JSON holds as null; pickling and from_json raised
    sc = json.loads((SCENARIO_DIR / "reference_default.json").read_text())
    sc["goal"] = list(sc["start"])
    r = boatsqp.solve(sc)
    assert r.success, r.message
    assert any(h["ratio"] is None or math.isnan(h["ratio"]) for h in r.to_dict()["history"])
    back = pickle.loads(pickle.dumps(r))
    np.testing.assert_array_equal(back.states, r.states)
    assert boatsqp.Result.from_json(r.to_json()).to_json() == r.to_json()


def test_a_result_file_must_have_the_result_format(small_dict: dict) -> None:
    # a misspelt key, tables of the wrong length, a negative step: errors
    # naming them, not a Result that says something else (a NaN is
    # refused before, by the JSON conversion)
    d = boatsqp.solve(small_dict).to_dict()
    for mangle, words in [
        (lambda e: e.__setitem__("sucess", True), ["sucess"]),
        (lambda e: e["history"][0].__setitem__("kkt_residual", 0.0), ["kkt_residual"]),
        (lambda e: e.__setitem__("states", e["states"][:-1]), ["states", "40 rows", "expected 41"]),
        (lambda e: e.__setitem__("times", e["times"] + [99.0]), ["times", "42 rows"]),
        (lambda e: e.__setitem__("dt", -0.5), ["dt", "-0.5"]),
        (lambda e: e.__setitem__("status", "infeasible"), ["success", "contradicts status \"infeasible\""]),
        (lambda e: e.__setitem__("success", False), ["success", "contradicts status \"converged\""]),
    ]:
        bad = copy.deepcopy(d)
        mangle(bad)
        with pytest.raises(boatsqp.ScenarioError) as info:
            boatsqp.Result.from_dict(bad)
        assert all(w in str(info.value) for w in words), (words, str(info.value))
        assert "invalid scenario" not in str(info.value), str(info.value)


def test_a_result_relaxes_only_its_own_scenario(small_dict: dict) -> None:
    r = boatsqp.solve(small_dict)
    other = copy.deepcopy(small_dict)
    other["name"] = "another"
    with pytest.raises(boatsqp.ScenarioError, match="scenario.name") as info:
        r.relaxed_scenario(other)
    assert "small" in str(info.value)
    shorter = copy.deepcopy(small_dict)
    shorter["horizon"]["steps"] = 30
    with pytest.raises(boatsqp.ScenarioError, match="scenario.horizon.steps"):
        r.relaxed_scenario(shorter)
    assert r.relaxed_scenario(small_dict) == boatsqp.Scenario.from_dict(small_dict)
    # a solve cut short before a plan the boat can sail: no goal
    # tolerance makes a scenario it solves
    cut = boatsqp.solve(small_dict, max_iterations=1, initial_guess="straight_line")
    assert not cut.success and any(v["kind"] == "dynamics" for v in cut.diagnosis), cut.diagnosis
    with pytest.raises(boatsqp.ScenarioError, match="breaks the dynamics") as info:
        cut.relaxed_scenario(small_dict)
    assert info.value.field == "result"


def test_solve_takes_scenario_dict_or_path(tmp_path: Path, small_dict: dict) -> None:
    sc = boatsqp.Scenario.from_dict(small_dict)
    path = tmp_path / "small.json"
    path.write_text(sc.to_json())
    a = boatsqp.solve(sc)
    assert_verified(small_dict, a)
    b = boatsqp.solve(small_dict)
    c = boatsqp.solve(str(path))
    d = boatsqp.solve(path)
    for other in (b, c, d):
        assert other.status == a.status and other.success
        np.testing.assert_allclose(other.states, a.states, atol=1e-9)


# ---------------------------------------------------------------- settings and warm starts


def test_settings_override_the_scenario(small_dict: dict) -> None:
    r = boatsqp.solve(small_dict, max_iterations=2, initial_guess="straight_line")
    assert r.iterations <= 2
    assert len(r.history) <= 2


def test_guess_kinds_are_used(small_dict: dict) -> None:
    firsts = {}
    for kind in ("straight_line", "two_phase", "obstacle_aware"):
        r = boatsqp.solve(small_dict, initial_guess=kind, max_iterations=1)
        firsts[kind] = r.states
    assert not np.allclose(firsts["straight_line"], firsts["obstacle_aware"])


def test_warm_start_from_result_and_arrays(small_dict: dict) -> None:
    first = boatsqp.solve(small_dict)
    assert_verified(small_dict, first)
    again = boatsqp.solve(small_dict, initial_guess=first)
    pair = boatsqp.solve(small_dict, initial_guess=(first.states.tolist(), first.inputs))
    # a Result and its (states, inputs) are the same start
    assert again.status == pair.status
    np.testing.assert_allclose(again.states, pair.states, atol=1e-9)
    # starting from a solution of a problem without costs, the solver has (almost) nothing left to do
    assert_verified(small_dict, again)
    assert_verified(small_dict, pair)
    assert again.iterations <= 3, again.message
    np.testing.assert_allclose(again.states[-1, :2], first.states[-1, :2], atol=1e-6)


def test_warm_start_from_another_problem(small_dict: dict) -> None:
    # the solution of a nearby problem (the goal 2 m further) is a start, not an answer
    other = copy.deepcopy(small_dict)
    other["goal"][1] = 22.0
    near = boatsqp.solve(other)
    assert_verified(other, near)
    r = boatsqp.solve(small_dict, initial_guess=near)
    assert_verified(small_dict, r)
    assert abs(r.states[-1, 1] - 20.0) <= 1e-6


def test_free_time_result_and_warm_start(small_dict: dict) -> None:
    # free final time: the solver picks dt within the bounds, the Result says
    # which (dt, duration, times), and a warm start from it keeps that dt
    free = copy.deepcopy(small_dict)
    free["horizon"]["free_time"] = {"min_dt": 0.1, "max_dt": 1.0}
    free["costs"] = {"time": 1.0}
    r = boatsqp.solve(free)
    v = assert_verified(free, r)
    assert 0.1 <= r.dt <= 1.0 and r.dt != 0.5
    assert r.duration == pytest.approx(40 * r.dt, rel=1e-12)
    assert r.cost == pytest.approx(r.duration, rel=1e-9)
    np.testing.assert_allclose(r.times, r.dt * np.arange(41))
    assert v.cost == pytest.approx(r.cost, rel=1e-9)
    again = boatsqp.solve(free, initial_guess=r)
    assert_verified(free, again)
    assert again.iterations < r.iterations, (again.iterations, r.iterations)
    assert again.duration <= r.duration * (1 + 1e-3)
    # the pair form carries no dt: the solve starts from its own choice, and still solves
    pair = boatsqp.solve(free, initial_guess=(r.states, r.inputs))
    assert_verified(free, pair)


def test_infeasible_result_is_sailable_and_relaxes() -> None:
    # issue 17: with no solution the plan returned can be sailed (only the
    # goal is given up), and the scenario relaxed by what it gave up solves
    sc = boatsqp.Scenario.from_file(UNSOLVABLE)
    r = boatsqp.solve(sc)
    assert r.status == "infeasible" and not r.success
    v = checker.check(UNSOLVABLE, result_content(r))
    assert not v.violated("dynamics") and not v.violated("limit") and v.violated("goal"), str(v)
    assert {d["kind"] for d in r.diagnosis} == {"goal"}, r.diagnosis
    relaxed = r.relaxed_scenario(UNSOLVABLE)
    assert isinstance(relaxed, boatsqp.Scenario) and relaxed.name == "crossing_uniform_relaxed"
    for d in r.diagnosis:
        i = d["index"]
        assert relaxed.goal_tolerance[i] > sc.goal_tolerance[i] + d["size"]
    again = boatsqp.solve(relaxed)
    assert_verified(relaxed.to_dict(), again)
    # a solved result relaxes nothing
    assert again.relaxed_scenario(relaxed) == relaxed
    # no horizon helps a goal velocity the current forbids
    assert r.feasible_horizon is None


SHORT = {"name": "short", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 150, 0, 0, 0, 0],
         "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1], "horizon": {"steps": 60, "dt": 0.5}}


def test_too_short_a_horizon_says_how_long_would_do() -> None:
    # 150 m from rest to rest in 30 s is beyond the boat: the diagnosis says
    # which duration a free-time solve found, and that horizon solves
    r = boatsqp.solve(SHORT)
    assert r.status == "infeasible"
    need = r.feasible_horizon
    assert need is not None and need > 30.0, r.diagnosis
    entry = [d for d in r.diagnosis if d["kind"] == "horizon"]
    assert len(entry) == 1 and entry[0]["size"] == pytest.approx(need - 30.0)
    assert f"feasible with {need:.1f} s instead of 30.0 s" in entry[0]["message"]
    longer = copy.deepcopy(SHORT)
    longer["horizon"]["dt"] = need / 60
    again = boatsqp.solve(longer)
    assert_verified(longer, again)
    assert again.feasible_horizon is None


def test_goal_weights_are_a_validated_setting() -> None:
    with pytest.raises(boatsqp.ScenarioError) as info:
        boatsqp.solve(SHORT, goal_weights=[1, 1, 1, -2, 1, 1])
    assert "solver.goal_weights[3]" in str(info.value) and "-2" in str(info.value)
    # weighing velocity far above position gives up position instead
    r = boatsqp.solve(SHORT, goal_weights=[1, 1, 1, 100, 100, 100])
    default = boatsqp.solve(SHORT)
    miss = {(res is r, d["index"]): d["size"] for res in (r, default) for d in res.diagnosis if d["kind"] == "goal"}
    assert miss.get((True, 1), 0.0) > miss.get((False, 1), 0.0), miss
    assert miss.get((True, 4), 0.0) < miss.get((False, 4), 0.0), miss


# ---------------------------------------------------------------- errors


def test_exception_hierarchy() -> None:
    assert issubclass(boatsqp.ScenarioError, ValueError)
    assert issubclass(boatsqp.SolverError, RuntimeError)
    assert not issubclass(boatsqp.ScenarioError, boatsqp.SolverError)


@pytest.mark.parametrize(
    "change, field, words",
    [
        (lambda d: d.update(foo=1), "foo", ["foo", "unknown field"]),
        (lambda d: d.update(boat={"mas": 1.0}), "boat.mas", ["mas", "unknown field"]),
        (lambda d: d["obstacles"][0].update(radius=-2.0), "obstacles[0].radius", ["obstacles[0].radius", "-2"]),
        (lambda d: d.update(boat={"mass": -1.0}), "boat.mass", ["boat.mass", "-1"]),
        (lambda d: d.update(boat={"mass": 0.0}), "boat.mass", ["boat.mass", "0"]),
        (lambda d: d["start"].__setitem__(2, float("nan")), "start[2]", ["start[2]", "NaN"]),
        (lambda d: d["boat"].update(mass=float("inf")) if "boat" in d else d.update(boat={"mass": float("inf")}),
         "boat.mass", ["boat.mass", "inf"]),
        (lambda d: d["horizon"].update(dt="fast"), "horizon.dt", ["horizon.dt", "fast"]),
        (lambda d: d["horizon"].update(dt=-0.5), "horizon.dt", ["horizon.dt", "-0.5"]),
        (lambda d: d["horizon"].update(steps=0), "horizon.steps", ["horizon.steps", "0"]),
        (lambda d: d.update(boat={"draft": 1e300}), "boat.draft", ["boat.draft", "1e300", "must be within"]),
        (lambda d: d["horizon"].update(dt=1e-300), "horizon.dt", ["horizon.dt", "1e-300", "86400"]),
        (lambda d: d["goal_tolerance"].__setitem__(3, -0.1), "goal_tolerance[3]", ["goal_tolerance[3]", "-0.1"]),
        (lambda d: d.update(current={"kind": "tornado"}), None, ["tornado"]),
        (lambda d: d.update(goal=[8.0, 10.0, 0, 0, 0, 0]), "goal", ["goal", "obstacles[0]"]),
        (lambda d: d.pop("start"), None, ["start"]),
        (lambda d: d.update(limits=[10000.0, 1.2, 500.0]), "limits", ["limits", "not an array"]),
        (lambda d: d["obstacles"].__setitem__(0, [[0.0, 0.0], 5.0]), None, ["obstacles[0]"]),
    ],
)
def test_bad_scenarios_name_the_field(small_dict: dict, change, field, words) -> None:
    change(small_dict)
    with pytest.raises(boatsqp.ScenarioError) as info:
        boatsqp.Scenario.from_dict(small_dict)
    message = str(info.value)
    for w in words:
        assert w in message, message
    if field is not None:
        assert info.value.field == field
    # the same error through solve() and from a file
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.solve(small_dict)


def test_cyclic_or_deep_values_are_errors_not_crashes(small_dict: dict) -> None:
    # json.dumps refuses them; the search for the non-finite number that
    # follows overflowed the stack (the interpreter died, exit 139)
    cyclic = dict(small_dict)
    cyclic["x"] = cyclic
    with pytest.raises(boatsqp.ScenarioError, match="Circular reference"):
        boatsqp.Scenario.from_dict(cyclic)
    loop: list = []
    loop.append(loop)
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.Scenario.from_dict({**small_dict, "start": loop})
    boat: dict = {}
    boat["b"] = boat
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.dynamics([0] * 6, [0, 0], boat=boat)
    deep: dict = {}
    for _ in range(100_000):
        deep = {"a": deep}
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.Scenario.from_dict({**small_dict, "boat": deep})
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.solve(small_dict, costed_starts=loop)
    # two self-references: 2^64 paths to the depth limit (it hung)
    twice: list = []
    twice.append(twice)
    twice.append(twice)
    with pytest.raises(boatsqp.ScenarioError):
        boatsqp.Scenario.from_dict({**small_dict, "obstacles": twice})


def test_arrays_too_long_and_a_byte_order_mark(tmp_path: Path, small_dict: dict) -> None:
    small_dict["start"] = [0.0] * 7
    with pytest.raises(boatsqp.ScenarioError, match="start: more elements than expected"):
        boatsqp.Scenario.from_dict(small_dict)
    small_dict["start"] = [0.0] * 6
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + json.dumps(small_dict).encode())
    assert boatsqp.Scenario.from_file(bom).steps == small_dict["horizon"]["steps"]


def test_bad_file_errors(tmp_path: Path, small_dict: dict) -> None:
    with pytest.raises(boatsqp.ScenarioError, match="cannot read .*missing.json"):
        boatsqp.Scenario.from_file(tmp_path / "missing.json")
    with pytest.raises(boatsqp.ScenarioError, match="missing.json"):
        boatsqp.solve(str(tmp_path / "missing.json"))
    broken = tmp_path / "broken.json"
    broken.write_text('{"start": [0, 0, 0, 0, 0, 0], "goal": ')
    with pytest.raises(boatsqp.ScenarioError, match="line 1"):
        boatsqp.Scenario.from_file(broken)
    typo = tmp_path / "typo.json"
    small_dict["horizon"]["stpes"] = 3
    typo.write_text(json.dumps(small_dict, indent=1))
    with pytest.raises(boatsqp.ScenarioError, match="stpes") as info:
        boatsqp.Scenario.from_file(typo)
    assert info.value.field == "horizon.stpes"


def test_bad_argument_types(small_dict: dict) -> None:
    with pytest.raises(TypeError, match="Scenario, a dict or a path"):
        boatsqp.solve(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        boatsqp.Scenario.from_dict("start")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="initial_guess"):
        boatsqp.solve(small_dict, initial_guess=3.0)  # type: ignore[arg-type]
    with pytest.raises(boatsqp.ScenarioError, match="not JSON serializable"):
        boatsqp.Scenario.from_dict({"start": {"a": object()}})


def test_unknown_and_bad_settings(small_dict: dict) -> None:
    with pytest.raises(boatsqp.ScenarioError, match="max_iter") as info:
        boatsqp.solve(small_dict, max_iter=3)
    assert info.value.field == "solver.max_iter"
    with pytest.raises(boatsqp.ScenarioError, match="max_iterations"):
        boatsqp.solve(small_dict, max_iterations=-1)
    with pytest.raises(boatsqp.ScenarioError, match="solver.penalty"):
        boatsqp.solve(small_dict, penalty=0.0)
    with pytest.raises(boatsqp.ScenarioError, match="penalty"):
        boatsqp.solve(small_dict, penalty=float("nan"))
    with pytest.raises(boatsqp.ScenarioError, match="nope"):
        boatsqp.solve(small_dict, initial_guess="nope")
    small_dict["solver"] = {"max_iteratons": 4}
    with pytest.raises(boatsqp.ScenarioError, match="max_iteratons"):
        boatsqp.Scenario.from_dict(small_dict)


def test_wrong_array_shapes(small_dict: dict) -> None:
    with pytest.raises(boatsqp.ScenarioError, match=r"expected an array of shape \(6,\), got shape \(3,\)"):
        boatsqp.dynamics([0, 0, 0], [0, 0])
    with pytest.raises(boatsqp.ScenarioError, match=r"control: expected an array of shape \(2,\), got shape \(2, 1\)"):
        boatsqp.jacobians(np.zeros(6), np.zeros((2, 1)))
    with pytest.raises(boatsqp.ScenarioError, match=r"inputs: expected an array of shape \(N, 2\), got shape \(5, 3\)"):
        boatsqp.simulate(np.zeros(6), np.zeros((5, 3)), 0.5)
    with pytest.raises(boatsqp.ScenarioError, match=r"start: expected .*\(6,\), got shape \(6, 1\)"):
        boatsqp.simulate(np.zeros((6, 1)), np.zeros((5, 2)), 0.5)
    with pytest.raises(boatsqp.ScenarioError, match=r"states: expected an array of shape \(41, 6\), got shape \(40, 6\)"):
        boatsqp.solve(small_dict, initial_guess=(np.zeros((40, 6)), np.zeros((40, 2))))
    with pytest.raises(boatsqp.ScenarioError, match=r"inputs: expected an array of shape \(40, 2\), got shape \(41, 2\)"):
        boatsqp.solve(small_dict, initial_guess=(np.zeros((41, 6)), np.zeros((41, 2))))
    with pytest.raises(ValueError, match="broadcast"):
        boatsqp.current_at(None, np.zeros(3), np.zeros(4))


@pytest.mark.parametrize("where, value, field", [
    ("states", 1e300, "initial_guess.states[3][0]"),
    ("states", 1e9, "initial_guess.states[3][0]"),
    ("inputs", 1e300, "initial_guess.inputs[3][0]"),
])
def test_a_guess_beyond_any_boat_names_the_entry(small_dict: dict, where: str, value: float, field: str) -> None:
    # finite, but the model overflows on it: refused by name, not solved from
    first = boatsqp.solve(small_dict, max_iterations=1, initial_guess="straight_line")
    states, inputs = first.states.copy(), first.inputs.copy()
    (states if where == "states" else inputs)[3, 0] = value
    with pytest.raises(boatsqp.ScenarioError) as info:
        boatsqp.solve(small_dict, initial_guess=(states, inputs))
    assert info.value.field == field, str(info.value)


def test_bad_model_arguments() -> None:
    x, u = np.zeros(6), np.zeros(2)
    with pytest.raises(boatsqp.ScenarioError, match="boat.mass") as info:
        boatsqp.dynamics(x, u, boat={"mass": -3.0})
    assert info.value.field == "boat.mass" and info.value.value == "-3"
    with pytest.raises(boatsqp.ScenarioError, match="mas"):
        boatsqp.dynamics(x, u, boat={"mas": 3.0})
    with pytest.raises(boatsqp.ScenarioError, match="current.half_width"):
        boatsqp.dynamics(x, u, current={"kind": "river", "vmax": 1.0, "half_width": 0.0})
    with pytest.raises(boatsqp.ScenarioError, match="dt"):
        boatsqp.simulate(x, np.zeros((3, 2)), 0.0)
    with pytest.raises(boatsqp.ScenarioError, match=r"inputs\[1\]\[0\]"):
        boatsqp.simulate(x, [[0, 0], [float("nan"), 0]], 0.5)
    with pytest.raises(boatsqp.ScenarioError, match="substeps"):
        boatsqp.simulate(x, np.zeros((3, 2)), 0.5, substeps=0)
    with pytest.raises(ValueError, match="method"):
        boatsqp.simulate(x, np.zeros((3, 2)), 0.5, method="euler")
    with pytest.raises(ValueError, match="substeps"):
        boatsqp.simulate(x, np.zeros((3, 2)), 0.5, method="dopri5", substeps=4)
    with pytest.raises(ValueError, match="rtol"):
        boatsqp.simulate(x, np.zeros((3, 2)), 0.5, rtol=1e-6)
    with pytest.raises(TypeError, match="boat"):
        boatsqp.dynamics(x, u, boat=[1.0])  # type: ignore[arg-type]


def test_rust_panic_becomes_solver_error() -> None:
    with pytest.raises(boatsqp.SolverError, match="panicked: the message"):
        boatsqp._boatsqp._panic("the message")
    # and the interpreter carries on
    assert boatsqp.dynamics(np.zeros(6), np.zeros(2)).shape == (6,)


# ---------------------------------------------------------------- the GIL


def test_gil_is_released_while_solving_and_simulating() -> None:
    # a big subproblem (6x the knots) for a few iterations: a solve long enough to tell
    d = boatsqp.Scenario.from_file(SCENARIO_FILES[0]).to_dict()
    d["horizon"] = {"steps": 6 * d["horizon"]["steps"], "dt": d["horizon"]["dt"] / 6}
    duration, pause = largest_pause_while(
        lambda: boatsqp.solve(d, max_iterations=4, initial_guess="straight_line"))
    assert duration > 0.1, "too short to tell"
    assert pause < 0.5 * duration, (duration, pause)
    inputs = np.zeros((20000, 2))
    duration, pause = largest_pause_while(
        lambda: boatsqp.simulate(np.zeros(6), inputs, 0.5, current={"kind": "whirlpool"}, substeps=40))
    assert duration > 0.1, "too short to tell"
    assert pause < 0.5 * duration, (duration, pause)


def test_the_astern_start_reaches_a_goal_behind_the_bow_stern_first() -> None:
    """initial_guess="astern" (issue 13): distance_obstacles' goal lies behind
    the bow; backing all the way costs less than turning around (acados'
    39.97), and the plan verifies independently."""
    path = SCENARIO_FILES[0].parent / "distance_obstacles.json"
    r = boatsqp.solve(str(path), initial_guess="astern")
    assert r.success, r.message
    verdict = assert_verified(json.loads(path.read_text()), r)
    assert verdict.cost <= 39.97
    assert (np.asarray(r.inputs)[:, 0] < 0).mean() > 0.5


def test_the_result_reports_its_kkt_residual() -> None:
    """result.kkt (issue 13): the returned plan's relative first-order
    optimality residual on a costed problem, within the solver's stopping
    levels, every optimality iteration's in the history, with either
    transcription; None on a cost-free one."""
    for transcription in ["forward_euler", "backward_euler"]:
        costed = boatsqp.solve(
            str(SCENARIO_DIR / "harbor_polygons.json"), transcription=transcription
        )
        assert costed.success, costed.message
        assert costed.kkt is not None and 0.0 <= costed.kkt <= 1e-2, transcription
        steps = [h["kkt"] for h in costed.history if h["kkt"] is not None]
        assert len(steps) >= 3 and all(np.isfinite(steps)), transcription
    free = boatsqp.solve(str(SCENARIO_DIR / "reference_default.json"))
    assert free.success and free.kkt is None


def test_rate_limits_and_start_inputs() -> None:
    """Rate limits hold in the plan (recomputed here), start_inputs reads
    back, and a rate that makes the goal unreachable is named."""
    sc = json.loads((SCENARIO_DIR / "fig4_uniform.json").read_text())
    sc["limits"].update(thrust_rate=4000.0, thrust_angle_rate=0.5)
    sc["start_inputs"] = [0.0, 0.0]
    s = boatsqp.Scenario.from_dict(sc)
    assert s.start_inputs == [0.0, 0.0] and s.limits["thrust_rate"] == 4000.0
    r = boatsqp.solve(s)
    assert r.success, r.message
    u = np.vstack([[0.0, 0.0], r.inputs])
    rate = np.abs(np.diff(u, axis=0)) / r.dt
    assert rate[:, 0].max() <= 4000.0 * (1 + 1e-9) and rate[:, 1].max() <= 0.5 * (1 + 1e-9)
    sc["limits"]["thrust_angle_rate"] = 1e-4
    r = boatsqp.solve(sc)
    assert r.status == "infeasible"
    rates = [d for d in r.diagnosis if d["kind"] == "rate"]
    angle = [d for d in rates if d["index"] == 1]
    assert angle and "limits.thrust_angle_rate" in angle[0]["message"] and angle[0]["size"] > 0


def test_bad_rate_is_named() -> None:
    sc = json.loads((SCENARIO_DIR / "fig4_uniform.json").read_text())
    sc["limits"]["thrust_rate"] = -3.0
    with pytest.raises(ValueError, match=r"limits\.thrust_rate.*-3"):
        boatsqp.Scenario.from_dict(sc)
    sc["limits"]["thrust_rate"] = 3.0
    sc["start_inputs"] = [0.0, 5.0]
    with pytest.raises(ValueError, match=r"start_inputs\[1\]"):
        boatsqp.Scenario.from_dict(sc)


def test_the_costed_starts_are_a_setting() -> None:
    """distance_obstacles raced from two starts instead of three: the same
    verified plan in fewer iterations, the message counting two starts; an
    empty list, a repeat or an unknown start names the field and value."""
    path = SCENARIO_DIR / "distance_obstacles.json"
    three = boatsqp.solve(str(path), time_limit=600.0)
    two = boatsqp.solve(
        str(path), costed_starts=["obstacle_aware", "astern"], time_limit=600.0
    )
    assert_verified(path, two)
    assert "over 2 starts" in two.message and "over 3 starts" in three.message
    assert two.cost == three.cost and two.iterations < three.iterations
    for bad, field in (
        ([], "solver.costed_starts"),
        (["astern", "astern"], "solver.costed_starts[1]"),
        (["astern", "sideways"], "solver.costed_starts"),
    ):
        with pytest.raises(boatsqp.ScenarioError) as info:
            boatsqp.solve(str(path), costed_starts=bad)
        assert info.value.field == field, (bad, str(info.value))
        assert bad[-1] in str(info.value) if bad else "[]" in str(info.value)


def test_thrust_coordinates_are_a_setting() -> None:
    """distance_obstacles (a distance cost, no fuel cost): by default the
    optimality phase ends in thrust coordinates, which the history marks;
    with the setting off it stays polar. Both plans verify, and a value that
    is not a boolean names the field."""
    path = SCENARIO_DIR / "distance_obstacles.json"
    marked = {}
    for on in (True, False):
        r = boatsqp.solve(str(path), thrust_coordinates=on, time_limit=600.0)
        assert_verified(path, r)
        marked[on] = sum("thrust coordinates" in h["subproblem_status"] for h in r.history)
    assert marked[True] > 0 and marked[False] == 0, marked
    with pytest.raises(boatsqp.ScenarioError, match="thrust_coordinates"):
        boatsqp.solve(str(path), thrust_coordinates="yes")
