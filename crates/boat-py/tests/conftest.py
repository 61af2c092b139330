"""Shared fixtures: the shipped scenarios, solved once per session, which of
them must be solved, a direct numpy transcription of MODEL.md to check the
compiled model against, and ``assert_verified``: a result judged by the
independent checker (checker.py) and the planner's own figures held to it."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, Optional, Union

import numpy as np
import pytest

import boatsqp
import checker

REPO = Path(__file__).resolve().parents[3]
SCENARIO_DIR = REPO / "scenarios"
SCENARIO_FILES = sorted(SCENARIO_DIR.glob("*.json"))

# The shipped scenarios that have a solution, which the planner must find, and
# those that have none (the boat cannot stop at the goal against the current
# in the time given), which it must diagnose; mintime_* choose their duration
# (horizon.free_time); *_rates hold actuator rate limits. Every shipped file is one or the
# other (test_scenarios checks it).
FEASIBLE = ("distance_obstacles", "fig4_uniform", "fig4_vortex", "fig4_whirlpool", "fig6_upstream_slalom",
            "fig7_slip_docking", "fig7_slip_docking_hull", "harbor_polygons", "moving_crossing",
            "reference_default", "mintime_docking", "mintime_slalom",
            "fig7_slip_docking_rates", "harbor_polygons_rates")
INFEASIBLE = ("crossing_uniform", "crossing_whirlpool", "fuel_whirlpool")
# Made from the NetCDF sample in data/ (a grid that varies in time): solved in
# test_currents.py and verified there by checker.py, and by the Rust checker in
# tests/tidal.rs.
DATA = ("estuary",)
# quick solvable ones, for the command line and the API
SOLVABLE = SCENARIO_DIR / "reference_default.json"
SOLVABLE_DOCKING = SCENARIO_DIR / "fig7_slip_docking.json"
UNSOLVABLE = SCENARIO_DIR / "crossing_uniform.json"

# Table I of the seed paper (MODEL.md)
TABLE_I = {
    "mass": 15000.0, "half_length": 8.0, "width": 5.0, "draft": 2.0, "drag_arm": 7.0,
    "c_front": 0.05, "c_side": 0.4, "water_density": 1000.0, "abs_smoothing": 0.1,
}


def current_np(current: Optional[Dict[str, Any]], x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """MODEL.md's analytic current fields, written out with numpy."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    kind = "none" if current is None else current["kind"]
    if kind == "none":
        return np.zeros_like(x + y), np.zeros_like(x + y)
    if kind == "uniform":
        return (np.full_like(x + y, current.get("vx", 0.0)), np.full_like(x + y, current.get("vy", 0.0)))
    if kind in ("whirlpool", "vortex"):
        x0, y0 = current.get("center", [0.0, 0.0])
        s = current.get("scale", 1.0)
        X, Y = x - x0, y - y0
        r1 = np.sqrt(X**2 + Y**2) + 1.0
        if kind == "whirlpool":
            return s * -Y / r1, s * (-X - Y) / r1
        return s * -Y / r1, s * X / r1
    if kind == "river":
        x0, y0 = current.get("center", [0.0, 0.0])
        a = current.get("angle", 0.0)
        along = np.array([np.sin(a), np.cos(a)])
        across = np.array([np.cos(a), -np.sin(a)])
        n = (x - x0) * across[0] + (y - y0) * across[1]
        q = n / current["half_width"]
        speed = np.where(np.abs(q) < 1.0, current["vmax"] * (1.0 - q**2), 0.0)
        return speed * along[0], speed * along[1]
    raise ValueError(kind)


def f_np(state: Any, control: Any, boat: Optional[Dict[str, float]] = None,
         current: Optional[Dict[str, Any]] = None) -> np.ndarray:
    """dx/dt of MODEL.md, term by term."""
    p = dict(TABLE_I, **(boat or {}))
    x, y, th, vx, vy, om = np.asarray(state, dtype=float)
    F, delta = np.asarray(control, dtype=float)
    m, l, w, h, d = p["mass"], p["half_length"], p["width"], p["draft"], p["drag_arm"]
    rho, eps = p["water_density"], p["abs_smoothing"]
    c, s = np.cos(th), np.sin(th)
    A_y = w * h * c**2 + 2 * l * h * s**2
    A_x = w * h * s**2 + 2 * l * h * c**2
    C_y = p["c_front"] * c**2 + p["c_side"] * s**2
    C_x = p["c_front"] * s**2 + p["c_side"] * c**2
    cx, cy = current_np(current, x, y)
    rx, ry = vx - float(cx), vy - float(cy)
    F_dx = -0.5 * rho * C_x * A_x * rx * np.sqrt(rx**2 + eps)
    F_dy = -0.5 * rho * C_y * A_y * ry * np.sqrt(ry**2 + eps)
    tau_w = -0.25 * rho * p["c_side"] * h * l**4 * om * np.sqrt(om**2 + eps)
    inertia = m * ((2 * l) ** 2 + w**2) / 12.0
    return np.array([
        vx,
        vy,
        om,
        (F * np.sin(th + delta) + F_dx) / m,
        (F * np.cos(th + delta) + F_dy) / m,
        (-F * l * np.sin(delta) + d * (F_dx * c - F_dy * s) + tau_w) / inertia,
    ])


def result_content(result: Union[boatsqp.Result, Dict[str, Any], str, Path]) -> Dict[str, Any]:
    """A result in the file format, from a Result, a dict or a result file."""
    if isinstance(result, boatsqp.Result):
        return dict(json.loads(result.to_json()))
    if isinstance(result, dict):
        return result
    return dict(json.loads(Path(result).read_text()))


def assert_verified(scenario: Any, result: Union[boatsqp.Result, Dict[str, Any], str, Path]) -> checker.Verdict:
    """The result reports success, the independent checker verifies it, and the
    figures the planner claims (max_defect, cost, min_clearance) are the ones the
    checker recomputes. ``scenario``: a scenario file or dict in the file format."""
    res = result_content(result)
    assert res["success"] is True and res["status"] == "converged", (res["status"], res["message"])
    assert res["diagnosis"] == []
    v = checker.check(scenario, res)
    assert v.ok, str(v)
    assert res["max_defect"] == pytest.approx(max(v.max_defect, v.start_error), abs=1e-11)
    assert res["cost"] == pytest.approx(v.cost, rel=1e-9, abs=1e-12)
    if v.min_clearance is None:
        assert res["min_clearance"] is None
    else:
        assert res["min_clearance"] == pytest.approx(v.min_clearance, abs=1e-9)
    return v


def largest_pause_while(work: Callable[[], object]) -> tuple[float, float]:
    """Run ``work`` in a thread; return its duration and the longest the main
    thread was kept from running meanwhile."""
    done = threading.Event()

    def run() -> None:
        work()
        done.set()

    thread = threading.Thread(target=run)
    start = time.perf_counter()
    thread.start()
    last, pause = time.perf_counter(), 0.0
    while not done.is_set():
        now = time.perf_counter()
        pause = max(pause, now - last)
        last = now
        time.sleep(0.001)
    thread.join()
    pause = max(pause, time.perf_counter() - last)
    return time.perf_counter() - start, pause


class _Solved:
    """Shipped scenarios by name, each solved on first use and kept for the session
    (one at a time: a scenario that fails to load or solve fails only its own tests)."""

    def __init__(self) -> None:
        self._done: Dict[str, tuple[boatsqp.Scenario, boatsqp.Result]] = {}

    def __getitem__(self, name: str) -> tuple[boatsqp.Scenario, boatsqp.Result]:
        if name not in self._done:
            sc = boatsqp.Scenario.from_file(SCENARIO_DIR / f"{name}.json")
            self._done[name] = (sc, boatsqp.solve(sc))
        return self._done[name]


@pytest.fixture(scope="session")
def solved() -> _Solved:
    """Every shipped scenario with its result, solved once."""
    return _Solved()


@pytest.fixture
def small_dict() -> Dict[str, Any]:
    """A small scenario in the file format: a short move in a uniform current past one rock."""
    return {
        "name": "small",
        "current": {"kind": "uniform", "vx": 0.2, "vy": 0.0},
        "start": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "goal": [0.0, 20.0, 0.0, 0.0, 0.0, None],
        "goal_tolerance": [0.0, 0.0, 0.1, 0.1, 0.1, 0.0],
        "horizon": {"steps": 40, "dt": 0.5},
        "obstacles": [{"shape": "circle", "center": [8.0, 10.0], "radius": 2.0}],
    }
