"""Duration sweeps: one scenario planned at fixed time for each of several step lengths.

A scenario with ``horizon.free_time`` lets the planner choose the duration
``N * dt``; a sweep asks the question beside it: which fixed durations are
feasible, and what does each cost? For each ``dt`` of ``dts`` it solves the
*fixed-time* problem — the scenario with ``horizon.dt = dt``, without
``free_time`` and without ``costs.time`` (at fixed time the time cost is the
constant ``costs.time * N * dt``; it is added back in ``total_cost``) — all in
parallel with :func:`boatsqp.solve_many`::

    import boatsqp
    sw = boatsqp.sweep("scenarios/fig7_slip_docking.json", [0.2, 0.3, 0.5], threads=2)
    print(sw.as_table())
    best = sw.shortest()          # the shortest duration that solved, or None
    if best is not None:
        print(best.duration, best.result.states.shape)

A sweep is only a sample: a duration that fails was not solved, which is not
a proof that it has no solution (``status`` and the result's ``diagnosis`` say
what was given up).
"""

from __future__ import annotations

import copy
import json
import math
import numbers
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, Iterator, List, Optional, Tuple, Union

from ._boatsqp import Result, Scenario, ScenarioError, solve_many

__all__ = ["Sweep", "SweepPoint", "sweep", "check_dts", "total_time_text"]

ScenarioLike = Union[Scenario, Dict[str, Any], str, "os.PathLike[str]"]


@dataclass
class SweepPoint:
    """One fixed duration of a sweep: the step, what the planner made of it, and its result."""

    dt: float
    """the step length solved, seconds"""
    duration: float
    """the total time ``N * dt``, seconds"""
    success: bool
    status: str
    cost: float
    """the cost of the fixed-time problem (``costs.time`` left out)"""
    total_cost: float
    """``cost + costs.time * duration``: the cost the scenario asked for, time included"""
    iterations: int
    solve_time: float
    result: Result = field(repr=False)
    scenario: Scenario = field(repr=False)
    """the fixed-time scenario that was solved"""

    def to_dict(self, result: bool = True) -> Dict[str, Any]:
        """The point as JSON content (non-finite numbers as ``None``), with the result file's content."""
        d: Dict[str, Any] = {
            "dt": self.dt,
            "duration": self.duration,
            "success": self.success,
            "status": self.status,
            "cost": _finite_or_none(self.cost),
            "total_cost": _finite_or_none(self.total_cost),
            "iterations": self.iterations,
            "solve_time": _finite_or_none(self.solve_time),
        }
        if result:
            d["result"] = json.loads(self.result.to_json())
        return d


@dataclass
class Sweep:
    """A duration sweep: the fixed-time solves of one scenario, in the order of ``dts``."""

    name: str
    steps: int
    """N, the same for every point"""
    time_weight: float
    """the scenario's ``costs.time`` (0 when it has none)"""
    free_time: Optional[Tuple[float, float]]
    """the scenario's ``horizon.free_time`` bounds ``(min_dt, max_dt)``, set aside by the sweep"""
    points: List[SweepPoint]

    def __len__(self) -> int:
        return len(self.points)

    def __iter__(self) -> Iterator[SweepPoint]:
        return iter(self.points)

    def successes(self) -> List[SweepPoint]:
        """The points that solved, in sweep order."""
        return [p for p in self.points if p.success]

    def shortest(self) -> Optional[SweepPoint]:
        """The successful point of shortest duration (the first of equals), or None."""
        ok = self.successes()
        return min(ok, key=lambda p: p.duration) if ok else None

    def cheapest(self) -> Optional[SweepPoint]:
        """The successful point of least ``total_cost`` (the first of equals), or None."""
        ok = [p for p in self.successes() if math.isfinite(p.total_cost)]
        return min(ok, key=lambda p: p.total_cost) if ok else None

    def to_dict(self, results: bool = True) -> Dict[str, Any]:
        """The sweep as JSON content; ``shortest`` and ``cheapest`` are indices into ``points`` (or None)."""
        shortest, cheapest = self.shortest(), self.cheapest()
        return {
            "name": self.name,
            "steps": self.steps,
            "time_weight": self.time_weight,
            "free_time": None if self.free_time is None else
            {"min_dt": self.free_time[0], "max_dt": self.free_time[1]},
            "shortest": None if shortest is None else self.points.index(shortest),
            "cheapest": None if cheapest is None else self.points.index(cheapest),
            "points": [p.to_dict(result=results) for p in self.points],
        }

    def to_json(self, results: bool = True, indent: Optional[int] = 1) -> str:
        """:meth:`to_dict` as JSON text (strict JSON: no NaN)."""
        return json.dumps(self.to_dict(results=results), indent=indent, allow_nan=False)

    def as_table(self) -> str:
        """A printable table: one row per duration, then the shortest and the cheapest that solved."""
        head = f"{self.name or 'scenario'}: {len(self.points)} durations of N = {self.steps} steps"
        if self.time_weight:
            head += f", time weight {self.time_weight:g}"
        lines = [head]
        if self.free_time is not None:
            lines.append(f"(free time [{self.free_time[0]:g}, {self.free_time[1]:g}] set aside: "
                         "each duration is planned at fixed time)")
        lines.append(f"{'dt (s)':>9}  {'duration (s)':>12}  {'status':<14}  {'iter':>5}  {'cost':>12}  "
                     f"{'total cost':>12}  {'solve (s)':>9}")
        for p in self.points:
            lines.append(f"{p.dt:>9.4g}  {p.duration:>12.6g}  {p.status:<14}  {p.iterations:>5d}  "
                         f"{p.cost:>12.6g}  {p.total_cost:>12.6g}  {p.solve_time:>9.2f}")
        shortest, cheapest = self.shortest(), self.cheapest()
        if shortest is None:
            lines.append(f"no duration solved ({len(self.points)} of {len(self.points)} failed)")
        else:
            lines.append(f"shortest solved: {shortest.duration:.6g} s (dt {shortest.dt:.6g} s)")
        if cheapest is not None:
            lines.append(f"cheapest: total cost {cheapest.total_cost:.6g} at {cheapest.duration:.6g} s "
                         f"(dt {cheapest.dt:.6g} s)")
        return "\n".join(lines)


def sweep(scenario: ScenarioLike, dts: Iterable[float], *, threads: Optional[int] = None,
          **settings: Any) -> Sweep:
    """Solve the fixed-time problem of ``scenario`` at every step length of ``dts``, in parallel.

    ``scenario`` is a Scenario, a dict in the scenario format or a path, as for
    :func:`boatsqp.solve`; ``threads`` and the keyword ``settings`` are those of
    :func:`boatsqp.solve_many`. Each point solves the scenario with
    ``horizon.dt = dt``, its ``free_time`` and ``costs.time`` removed (see the
    module doc). Bad ``dts`` (empty, not numbers, not finite, not > 0) raise
    :class:`ScenarioError` naming ``dts[i]`` and the value, as does a step the
    scenario cannot take (``steps * dt`` beyond the longest horizon, say).
    Returns a :class:`Sweep` whatever the outcomes: check each point's ``success``.
    """
    steps_dt = check_dts(dts)
    content = _content(scenario)
    weight = _time_weight(content)
    free = _free_time(content)
    fixed = [_fixed_time(content, dt, i) for i, dt in enumerate(steps_dt)]
    results = solve_many(fixed, threads=threads, **settings)
    points = []
    for dt, sc, r in zip(steps_dt, fixed, results):
        duration = sc.steps * dt
        points.append(SweepPoint(dt=dt, duration=duration, success=r.success, status=r.status, cost=r.cost,
                                 total_cost=r.cost + weight * duration, iterations=r.iterations,
                                 solve_time=r.solve_time, result=r, scenario=sc))
    return Sweep(name=str(content.get("name") or ""), steps=fixed[0].steps, time_weight=weight, free_time=free,
                 points=points)


def check_dts(dts: Any, name: str = "dts") -> List[float]:
    """``dts`` as a list of floats, each finite and > 0; else ScenarioError naming ``name[i]`` and the value."""
    if isinstance(dts, (str, bytes)) or not isinstance(dts, Iterable):
        raise _error(f"{name} must be a sequence of step lengths in seconds, not {type(dts).__name__} {dts!r}",
                     name, repr(dts))
    try:
        values = list(dts)
    except TypeError:  # a 0-d numpy array says it is iterable
        raise _error(f"{name} must be a sequence of step lengths in seconds, not {dts!r}", name, repr(dts)) from None
    if not values:
        raise _error(f"{name} is empty: give at least one step length", name, "[]")
    out = []
    for i, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise _error(f"invalid {name}[{i}] = {v!r}: not a number", f"{name}[{i}]", repr(v))
        x = float(v)
        if not (math.isfinite(x) and x > 0.0):
            raise _error(f"invalid {name}[{i}] = {x:g}: must be finite and > 0 (a step length in seconds)",
                         f"{name}[{i}]", f"{x:g}")
        out.append(x)
    return out


def total_time_text(dt: float, steps: int, free_time: Optional[Dict[str, Any]] = None, sep: str = ", ") -> str:
    """``total time T s (dt s x N)``; with the scenario's ``free_time`` bounds, also (after ``sep``)
    ``free time: chose dt = ... within [min_dt, max_dt]`` (for the summary line and the plot titles)."""
    text = f"total time {steps * dt:.6g} s ({dt:.6g} s x {steps})"
    if free_time is not None:
        text += f"{sep}free time: chose dt = {dt:.6g} within [{free_time['min_dt']:g}, {free_time['max_dt']:g}]"
    return text


# ---------------------------------------------------------------- the scenario


def _error(message: str, field_name: str, value: str) -> ScenarioError:
    e = ScenarioError(message)
    e.field = field_name
    e.value = value
    return e


def _finite_or_none(x: float) -> Optional[float]:
    return x if math.isfinite(x) else None


def _content(scenario: ScenarioLike) -> Dict[str, Any]:
    """The scenario's file content (defaults filled in), checked as ``solve`` checks it."""
    if isinstance(scenario, Scenario):
        sc = scenario
    elif isinstance(scenario, dict):
        sc = Scenario.from_dict(scenario)
    elif isinstance(scenario, (str, os.PathLike)):
        sc = Scenario.from_file(os.fspath(scenario))
    else:
        raise TypeError(f"scenario must be a Scenario, a dict or a path, not {type(scenario).__name__}")
    return sc.to_dict()


def _without_free_time(content: Dict[str, Any]) -> Dict[str, Any]:
    d = copy.deepcopy(content)
    d["horizon"].pop("free_time", None)
    d["costs"].pop("time", None)
    return d


def _time_weight(content: Dict[str, Any]) -> float:
    return float(content["costs"].get("time", 0.0))


def _free_time(content: Dict[str, Any]) -> Optional[Tuple[float, float]]:
    free = content["horizon"].get("free_time")
    return None if free is None else (float(free["min_dt"]), float(free["max_dt"]))


def _fixed_time(content: Dict[str, Any], dt: float, i: int) -> Scenario:
    """The fixed-time scenario of point ``i``: ``horizon.dt = dt``, no free_time, no costs.time."""
    d = _without_free_time(content)
    d["horizon"]["dt"] = dt
    try:
        return Scenario.from_dict(d)
    except ScenarioError as e:
        raise _error(f"dts[{i}] = {dt:g}: {e}", f"dts[{i}]", f"{dt:g}") from e
