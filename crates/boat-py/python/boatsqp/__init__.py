"""Trajectory planning for a motor boat in a water current.

A thin Python skin over the Rust crates ``boat-dynamics`` (the seed paper's
boat model) and ``boat-sqp`` (the sequential convex programming planner)::

    import boatsqp
    sc = boatsqp.Scenario.from_file("scenarios/fig7_slip_docking.json")
    result = boatsqp.solve(sc, max_iterations=50)
    if result.success:
        print(result.cost, result.states.shape)   # (N + 1, 6)
    else:
        for v in result.diagnosis:
            print(v["message"])

Scenarios, boats, currents and settings are dicts in the file format of
SCENARIO.md; trajectories are numpy arrays. Bad input raises
:class:`ScenarioError` (a ``ValueError``) naming the field and the value,
including a scenario file that cannot be read; a failure inside the planner
raises :class:`SolverError` (a ``RuntimeError``). :func:`solve_many` plans a
list of scenarios in parallel, and :func:`sweep` one scenario at several fixed
durations (a :class:`Sweep`); Ctrl-C interrupts a solve at once. Pictures are in
:mod:`boatsqp.plot` (the ``plot`` extra: matplotlib), currents read from
ocean-model NetCDF files in :mod:`boatsqp.currents` (the ``data`` extra:
xarray, pyproj, netCDF4), the command line in :mod:`boatsqp.cli`
(``python -m boatsqp --help``). The core install needs numpy only.
"""

from __future__ import annotations

import importlib
from typing import Any

from ._boatsqp import (
    Result,
    Scenario,
    ScenarioError,
    SolverError,
    __version__,
    current_at,
    dynamics,
    jacobians,
    simulate,
    solve,
    solve_many,
)
from .durations import Sweep, SweepPoint, sweep
from .montecarlo import MonteCarlo, monte_carlo

__all__ = [
    "Result",
    "Scenario",
    "ScenarioError",
    "SolverError",
    "__version__",
    "current_at",
    "dynamics",
    "jacobians",
    "simulate",
    "solve",
    "solve_many",
    "sweep",
    "Sweep",
    "SweepPoint",
    "monte_carlo",
    "MonteCarlo",
]


def __getattr__(name: str) -> Any:
    # matplotlib, xarray and pyproj are slow to import (and optional): load the
    # pictures, the data readers and the command line on first use.
    if name in ("plot", "cli", "currents"):
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
