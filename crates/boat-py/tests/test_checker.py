"""The independent checker (checker.py) itself: its model against a second
transcription and the compiled one, its geometry on closed-form cases, and
negative controls: every kind of broken plan, and every kind of input it does
not know, must be caught. A checker that passes anything would make every
other test pass with it."""

from __future__ import annotations

import copy
import json
import math
from typing import Any, Dict

import numpy as np
import pytest

import boatsqp
import checker
from conftest import SCENARIO_DIR, f_np, result_content
from test_model import BOATS, CURRENTS, random_points


def raw(name: str) -> Dict[str, Any]:
    return dict(json.loads((SCENARIO_DIR / f"{name}.json").read_text()))


@pytest.fixture(scope="module")
def reference() -> tuple[Dict[str, Any], Dict[str, Any]]:
    """reference_default (two rocks, still water) and its solution, in the file format."""
    sc = raw("reference_default")
    r = boatsqp.solve(sc)
    assert r.success, (r.status, r.message)
    return sc, result_content(r)


# ---------------------------------------------------------------- the model


@pytest.mark.parametrize("current", CURRENTS, ids=lambda c: "default" if c is None else c["kind"])
@pytest.mark.parametrize("boat", BOATS, ids=["table_i", "custom"])
def test_model_agrees_with_the_other_transcription_and_the_planner(current, boat) -> None:
    pts = random_points(8, seed=7)
    xs = np.array([x for x, _ in pts])
    us = np.array([u for _, u in pts])
    f = checker.derivative(xs, us, checker.boat_parameters(boat), current)
    for k, (x, u) in enumerate(pts):
        np.testing.assert_allclose(f[k], f_np(x, u, boat, current), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(f[k], boatsqp.dynamics(x, u, boat=boat, current=current), rtol=1e-11, atol=1e-13)


def test_river_has_still_water_beyond_its_banks() -> None:
    river = {"kind": "river", "vmax": 2.0, "half_width": 10.0, "center": [0.0, 0.0], "angle": math.pi / 2}
    # a channel flowing east along y = 0: full speed on its axis, half way to a bank 3/4 of it, none beyond
    cx, cy = checker.current_velocity(river, np.array([0.0, 5.0, 50.0, 3.0]), np.array([0.0, 5.0, 0.0, 11.0]))
    np.testing.assert_allclose(cx, [2.0, 1.5, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cy, 0.0, atol=1e-12)


# ---------------------------------------------------------------- geometry


def test_hull_frames_and_obstacle_rectangles() -> None:
    boat = checker.boat_parameters(None)
    rect = checker.hull_shape({"hull": {"shape": "rectangle"}}, boat)
    # 2 half_length along the heading, width across: heading pi/2 lies along x
    east = checker.hull_at(rect, np.array([0.0, 0.0, math.pi / 2, 0, 0, 0]))
    north = checker.hull_at(rect, np.array([0.0, 0.0, 0.0, 0, 0, 0]))
    rock = checker.obstacle_at({"shape": "circle", "center": [12.0, 0.0], "radius": 1.0}, 0.0, 0)
    assert checker.signed_distance(east, rock) == pytest.approx(12.0 - 8.0 - 1.0)
    assert checker.signed_distance(north, rock) == pytest.approx(12.0 - 2.5 - 1.0)
    # a rectangle obstacle turned like a heading: half_extents [across, along]
    wall = checker.obstacle_at({"shape": "rectangle", "center": [0.0, 20.0], "half_extents": [1.0, 5.0],
                                "angle": math.pi / 2}, 0.0, 0)
    disc = checker.hull_at(("disc", 2.5), np.array([0.0, 0.0, 0, 0, 0, 0]))
    assert checker.signed_distance(disc, wall) == pytest.approx(19.0 - 2.5)
    inside = checker.hull_at(("disc", 2.5), np.array([4.0, 20.0, 0, 0, 0, 0]))
    assert checker.signed_distance(inside, wall) == pytest.approx(-1.0 - 2.5)
    overlapping = checker.hull_at(("disc", 2.5), np.array([7.0, 20.0, 0, 0, 0, 0]))
    assert checker.signed_distance(overlapping, wall) == pytest.approx(2.0 - 2.5)
    # two boxes overlapping by 0.25 across x: the penetration depth
    a = checker.Convex(checker.box(1.0, 1.0))
    b = checker.Convex(checker.box(1.0, 1.0) + [1.75, 0.5])
    assert checker.signed_distance(a, b) == pytest.approx(-0.25)
    assert checker.signed_distance(a, checker.Convex(checker.box(1.0, 1.0) + [5.0, 0.0])) == pytest.approx(3.0)
    # a polygon hull's bow (body y) points along the heading, starboard (body x) to its right
    bow = checker.body_to_world(np.array([[0.0, 8.0], [1.0, 0.0]]), 1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(bow, [[9.0, 2.0], [1.0, 1.0]], atol=1e-12)


def test_obstacle_motion() -> None:
    moving = {"shape": "circle", "center": [1.0, 2.0], "radius": 1.0, "velocity": [0.5, -1.0]}
    np.testing.assert_allclose(checker.obstacle_at(moving, 4.0, 0).center, [3.0, -2.0])
    timed = {"shape": "rectangle", "center": [0.0, 0.0], "half_extents": [1.0, 2.0], "angle": 0.0,
             "path": [[2.0, 0.0, 0.0], [4.0, 10.0, 0.0]]}
    for t, x in [(0.0, 0.0), (3.0, 5.0), (9.0, 10.0)]:  # held before and after
        pts = checker.obstacle_at(timed, t, 0).points
        np.testing.assert_allclose(pts.mean(axis=0), [x, 0.0], atol=1e-12)
    poly = {"shape": "polygon", "points": [[0, 0], [2, 0], [2, 2], [0, 2]], "velocity": [1.0, 0.0]}
    np.testing.assert_allclose(checker.obstacle_at(poly, 1.0, 0).points.mean(axis=0), [2.0, 1.0])


# ---------------------------------------------------------------- negative controls


def test_a_solution_verifies(reference) -> None:
    sc, res = reference
    v = checker.check(sc, res)
    assert v.ok, str(v)
    assert v.unsupported == [] and v.failures == []
    assert v.max_defect <= 1e-6 and v.min_clearance is not None and v.min_clearance >= 0


@pytest.mark.parametrize("knot, component", [(1, 0), (75, 2), (150, 4), (40, 5)])
def test_a_broken_step_is_caught(reference, knot: int, component: int) -> None:
    sc, res = reference
    bad = copy.deepcopy(res)
    bad["states"][knot][component] += 1e-4
    v = checker.check(sc, bad)
    assert not v.ok and v.violated("dynamics"), str(v)
    assert v.max_defect == pytest.approx(1e-4, rel=1e-2)
    # 10 N more thrust on one step, the states unchanged: dt * 10 N / m off
    bad = copy.deepcopy(res)
    bad["inputs"][knot - 1][0] += 10.0
    v = checker.check(sc, bad)
    assert v.violated("dynamics") and v.max_defect >= 0.5 * 0.5 * 10.0 / 15000.0, str(v)


def test_nan_is_never_a_pass(reference) -> None:
    sc, res = reference
    for where in ("states", "inputs"):
        bad = copy.deepcopy(res)
        bad[where][20][1] = float("nan")
        v = checker.check(sc, bad)
        assert not v.ok and v.violated("shape") and v.violated("dynamics"), str(v)
        assert v.max_defect == math.inf
    bad = copy.deepcopy(res)
    bad["states"][-1] = [float("nan")] * 6
    v = checker.check(sc, bad)
    assert v.violated("goal") and v.violated("obstacle") and v.min_clearance == -math.inf


def test_start_goal_and_null_components(reference) -> None:
    sc, res = reference
    moved = copy.deepcopy(sc)
    moved["start"][0] += 0.01
    assert checker.check(moved, res).violated("start")
    elsewhere = copy.deepcopy(sc)
    elsewhere["goal"][1] += 0.01
    v = checker.check(elsewhere, res)
    assert v.violated("goal") and v.goal_excess[1] == pytest.approx(0.01, rel=1e-3)
    # a tolerance that covers the miss, or a free component, passes
    elsewhere["goal_tolerance"][1] = 0.02
    assert checker.check(elsewhere, res).ok
    elsewhere["goal"][1] = None
    elsewhere["goal_tolerance"][1] = 0.0
    v = checker.check(elsewhere, res)
    assert v.ok and 1 not in v.goal_excess


def test_input_bounds(reference) -> None:
    sc, res = reference
    u = np.asarray(res["inputs"])
    for key, value in [("thrust", 0.9 * np.abs(u[:, 0]).max()), ("thrust_angle", 0.9 * np.abs(u[:, 1]).max())]:
        tight = copy.deepcopy(sc)
        tight["limits"][key] = value
        assert checker.check(tight, res).violated("limit"), key
    # a default (absent) limit is MODEL.md's: 10 kN, 2 pi / 5
    bare = copy.deepcopy(sc)
    del bare["limits"]
    assert checker.check(bare, res).ok
    bad = copy.deepcopy(res)
    bad["inputs"][3][1] = -1.3  # beyond 2 pi / 5 = 1.2566
    assert checker.check(bare, bad).violated("limit")


def tiny(inputs: list, **extra: Any) -> tuple[Dict[str, Any], Dict[str, Any]]:
    """A three-step scenario and the exact Euler rollout of the given inputs, from the checker's own model."""
    sc: Dict[str, Any] = {"start": [0, 0, 0, 0, 0, 0], "goal": [None] * 6, "horizon": {"steps": 3, "dt": 0.5}}
    sc.update(extra)
    x = [np.zeros(6)]
    for u in inputs:
        x.append(x[-1] + 0.5 * checker.derivative(x[-1], u, checker.boat_parameters(None), None)[0])
    return sc, {"states": [s.tolist() for s in x], "inputs": inputs, "dt": 0.5}


def test_rate_limits_and_reverse_thrust() -> None:
    inputs = [[1000.0, 0.0], [3000.0, 0.0], [-1000.0, 0.5]]
    sc, res = tiny(inputs)
    assert checker.check(sc, res).ok
    sc, res = tiny(inputs, limits={"reverse_thrust": 500.0})
    assert checker.check(sc, res).violated("limit: reverse thrust")
    sc, res = tiny(inputs, limits={"thrust_rate": 8000.0})  # |dF| <= 4000 per step: met
    assert checker.check(sc, res).ok
    sc, res = tiny(inputs, limits={"thrust_rate": 7000.0})  # 3500: the step to -1000 breaks it
    assert checker.check(sc, res).violated("limit: thrust_rate")
    sc, res = tiny(inputs, limits={"thrust_angle_rate": 0.8})  # 0.4 per step: the 0.5 breaks it
    assert checker.check(sc, res).violated("limit: thrust_angle_rate")
    # from the held start inputs
    sc, res = tiny(inputs, limits={"thrust_rate": 8000.0}, start_inputs=[-4000.0, 0.0])
    assert checker.check(sc, res).violated("limit: thrust_rate")


def test_costs_are_recomputed() -> None:
    inputs = [[1000.0, 0.0], [-3000.0, 0.2], [2000.0, -0.2]]
    sc, res = tiny(inputs, costs={"fuel": 2.0})
    assert checker.check(sc, res).cost == pytest.approx(2.0 * 0.5 * 6000.0)
    sc, res = tiny(inputs, costs={"distance": 3.0})
    v2 = np.array([s[3] ** 2 + s[4] ** 2 for s in res["states"][:3]])  # knots 0..N-1
    assert v2[1:].min() > 0
    assert checker.check(sc, res).cost == pytest.approx(3.0 * 0.5 * v2.sum())
    sc, res = tiny(inputs, costs={"smoothness": 1.0, "time": 4.0})
    smooth = 0.5 * (((-4000.0 / 0.5) / 10000.0) ** 2 + (0.2 / 0.5) ** 2 + ((5000.0 / 0.5) / 10000.0) ** 2
                    + (-0.4 / 0.5) ** 2)
    assert checker.check(sc, res).cost == pytest.approx(smooth + 4.0 * 1.5)


def test_a_plan_through_an_obstacle_is_caught(reference) -> None:
    sc, res = reference
    mid = res["states"][75]
    rock = copy.deepcopy(sc)
    rock["obstacles"].append({"shape": "circle", "center": mid[:2], "radius": 1.0})
    v = checker.check(rock, res)
    assert v.violated("obstacle") and v.min_clearance == pytest.approx(-1.0 - 2.5)
    # a wall across the path, as a rectangle and as a polygon
    x, y = mid[0], mid[1]
    for o in ({"shape": "rectangle", "center": [x, y], "half_extents": [0.5, 30.0], "angle": 1.0},
              {"shape": "polygon", "points": [[x - 30, y - 0.5], [x + 30, y - 0.5], [x + 30, y + 0.5],
                                              [x - 30, y + 0.5]]}):
        wall = copy.deepcopy(sc)
        wall["obstacles"] = [o]
        assert checker.check(wall, res).violated("obstacle"), o
    # the margin counts: a plan is held to `clearance`
    margin = copy.deepcopy(sc)
    margin["clearance"] = checker.check(sc, res).min_clearance + 0.01
    assert checker.check(margin, res).violated("obstacle")


def test_moving_obstacles_are_where_they_move_to() -> None:
    # the crossing planned as if the obstacle were not there runs into it where it moves to
    sc = raw("moving_crossing")
    blind = copy.deepcopy(sc)
    blind["obstacles"] = []
    r = boatsqp.solve(blind)
    assert r.success, (r.status, r.message)
    res = result_content(r)
    v = checker.check(sc, res)
    assert v.violated("obstacle"), str(v)
    # it starts far from the boat's line: held where it starts, it is clear
    static = copy.deepcopy(sc)
    del static["obstacles"][0]["velocity"]
    assert checker.check(static, res).ok
    # the same motion given as a path agrees, and a path is held at its ends
    o = sc["obstacles"][0]
    end = 75.0
    pathed = copy.deepcopy(static)
    pathed["obstacles"][0]["path"] = [[0.0, *o["center"]],
                                      [end, o["center"][0] + end * o["velocity"][0], o["center"][1]]]
    a, b = checker.check(sc, res), checker.check(pathed, res)
    assert b.violated("obstacle") and b.min_clearance == pytest.approx(a.min_clearance, abs=1e-9)
    held = copy.deepcopy(static)
    held["obstacles"][0]["path"] = [[-10.0, *o["center"]], [-5.0, *o["center"]]]
    assert checker.check(held, res).ok


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda d: d.update(current={"kind": "grid", "origin": [0, 0], "spacing": [1, 1], "shape": [2, 2],
                                     "vx": [[0, 0], [0, 0]], "vy": [[0, 0], [0, 0]],
                                     "interpolation": "spline"}), "spline"),
        (lambda d: d.update(current={"kind": "tidal", "base": {"kind": "tidal", "base": None,
                                                                "constituents": []},
                                     "constituents": []}), "tidal"),
        (lambda d: d.update(current={"kind": "uniform", "vx": 1.0}), "without"),
        (lambda d: d.update(current={"kind": "vortex", "sclae": 1.0}), "sclae"),
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d.update(boat={"mas": 1.0}), "mas"),
        (lambda d: d.update(costs={"fuel": 1.0, "energy": 1.0}), "energy"),
        (lambda d: d["solver"].update(transcription="trapezoidal") if "solver" in d
         else d.update(solver={"transcription": "trapezoidal"}), "trapezoidal"),
        (lambda d: d["obstacles"].append({"shape": "polygon", "points": [[0, 0], [4, 0], [1, 1], [0, 4]]}),
         "convex"),
        (lambda d: d["obstacles"].append({"shape": "polygon", "points": [[0, 90], [4, 90], [4, 94]],
                                          "path": [[0, 0, 0], [1, 1, 1]]}), "path"),
        (lambda d: d["obstacles"].append({"shape": "ellipse", "center": [0, 90]}), "ellipse"),
        (lambda d: d.update(hull={"shape": "ellipse"}), "ellipse"),
    ],
    ids=["grid_interpolation", "tidal_of_tidal", "missing_parameter", "unknown_parameter", "unknown_key", "boat_key", "cost_key",
         "transcription", "non_convex", "polygon_path", "obstacle_shape", "hull_shape"],
)
def test_what_it_cannot_check_is_unsupported(reference, change, words: str) -> None:
    sc, res = reference
    sc = copy.deepcopy(sc)
    change(sc)
    v = checker.check(sc, res)
    assert not v.ok
    assert v.unsupported and words in v.unsupported[0], v.unsupported


def test_shapes_must_match_the_horizon(reference) -> None:
    sc, res = reference
    short = copy.deepcopy(res)
    short["states"] = short["states"][:-1]
    v = checker.check(sc, short)
    assert not v.ok and v.violated("shape")
    other = copy.deepcopy(res)
    other["dt"] = 0.25
    assert checker.check(sc, other).violated("dt")


# ---------------------------------------------------------------- grids and tides

def _fields(rng: np.random.Generator) -> Dict[str, Dict[str, Any]]:
    """A steady and a time-varying grid (each bicubic and bilinear) and a tide over the latter."""
    nx, ny, nt = 5, 4, 3
    steady = {"kind": "grid", "origin": [-2.0, 1.0], "spacing": [4.0, 5.0], "shape": [nx, ny],
              "vx": rng.normal(size=(ny, nx)).tolist(), "vy": rng.normal(size=(ny, nx)).tolist()}
    timed = {"kind": "grid", "origin": [-2.0, 1.0], "spacing": [4.0, 5.0], "shape": [nx, ny, nt],
             "vx": rng.normal(size=(nt, ny, nx)).tolist(), "vy": rng.normal(size=(nt, ny, nx)).tolist(),
             "time_origin": 3.0, "time_step": 20.0}
    tide = {"kind": "tidal", "base": timed, "mean": 0.2,
            "constituents": [{"amplitude": 1.0, "period": 90.0, "phase": 0.3}, {"amplitude": 0.4, "period": 40.0}]}
    return {"steady_bicubic": steady, "steady_bilinear": dict(steady, interpolation="bilinear"),
            "timed_bicubic": timed, "timed_bilinear": dict(timed, interpolation="bilinear"), "tidal": tide}


@pytest.mark.parametrize("name", ["steady_bicubic", "steady_bilinear", "timed_bicubic", "timed_bilinear", "tidal"])
def test_grid_and_tidal_fields_agree_with_the_planner(name: str) -> None:
    # two implementations of MODEL.md's grid and tidal fields, inside the grid, beyond its
    # edges and corners (ghost samples, held values) and before and after its frames
    rng = np.random.default_rng(11)
    field = _fields(rng)[name]
    x, y, t = rng.uniform(-8, 22, 400), rng.uniform(-4, 22, 400), rng.uniform(-15, 70, 400)
    cx, cy = checker.current_velocity(field, x, y, t)
    ours = np.array([boatsqp.current_at(field, x[i], y[i], t[i]) for i in range(len(x))], dtype=float)
    assert np.abs(cx - ours[:, 0]).max() <= 1e-12 and np.abs(cy - ours[:, 1]).max() <= 1e-12
    # the field does vary where the points are (the comparison is not of constants)
    assert np.ptp(cx) > 0.5


def test_catmull_rom_with_linear_ghosts_reproduces_a_linear_field() -> None:
    # an analytic property, independent of the planner: bicubic Catmull-Rom with ghost samples
    # 2 p0 - p1 is exact for a field linear in x, y and t, in every cell up to the edges
    xs, ys, ts = np.arange(6) * 3.0, np.arange(5) * 2.0, np.arange(4) * 10.0
    lin = lambda x, y, t: 0.3 + 0.05 * x - 0.02 * y + 0.01 * t  # noqa: E731
    frames = [[[lin(x, y, t) for x in xs] for y in ys] for t in ts]
    g = {"kind": "grid", "origin": [0.0, 0.0], "spacing": [3.0, 2.0], "shape": [6, 5, 4], "vx": frames,
         "vy": frames, "time_origin": 0.0, "time_step": 10.0}
    rng = np.random.default_rng(3)
    x, y, t = rng.uniform(0, 15, 300), rng.uniform(0, 8, 300), rng.uniform(0, 30, 300)
    cx, _ = checker.current_velocity(g, x, y, t)
    assert np.abs(cx - lin(x, y, t)).max() <= 1e-12
    # outside the grid and its time span the edge values hold
    hx, _ = checker.current_velocity(g, np.array([-5.0, 40.0]), np.array([-3.0, 20.0]), np.array([-9.0, 99.0]))
    assert hx == pytest.approx([lin(0, 0, 0), lin(15, 8, 30)], abs=1e-12)


def test_the_tide_turns_the_current() -> None:
    tide = {"kind": "tidal", "base": {"kind": "uniform", "vx": 1.0, "vy": -0.5}, "mean": 0.1,
            "constituents": [{"amplitude": 1.0, "period": 100.0, "phase": 0.0}]}
    cx, cy = checker.current_velocity(tide, np.zeros(3), np.zeros(3), np.array([0.0, 25.0, 50.0]))
    assert cx == pytest.approx([1.1, 0.1, -0.9], abs=1e-12) and cy == pytest.approx([-0.55, -0.05, 0.45], abs=1e-12)
