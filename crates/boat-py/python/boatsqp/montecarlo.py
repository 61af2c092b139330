"""Monte Carlo campaigns: a plan sailed many times through noisy water.

:func:`monte_carlo` plans the scenario once, then sails the plan through
``runs`` realizations of the water (``boat_sqp::noise``: the nominal current
plus spatially correlated random Fourier modes drifting by Ornstein-Uhlenbeck,
optional thrust and heading-measurement noise) under a controller
(``open_loop``, ``lqr`` or ``mpc``), and sums the outcomes up in a
:class:`MonteCarlo`. Run ``r`` is a pure function of the scenario, the plan,
the campaign and ``r`` (its random numbers come from ChaCha streams keyed by
``(seed, r)``), so the runs can go to rayon threads (``threads``) or to a
Dask cluster (``client``) and give the same statistics either way.

Dask and tqdm are optional (``pip install boatsqp[mc]``): a progress bar is
drawn on standard error for campaigns of 50 runs or more when tqdm is there.
"""

from __future__ import annotations

import importlib
import json
import math
import numbers
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

from . import _boatsqp
from ._boatsqp import Result, Scenario, ScenarioError

__all__ = ["monte_carlo", "MonteCarlo", "CONTROLLERS", "PROGRESS_FROM"]

CONTROLLERS = ("open_loop", "lqr", "mpc", "mpc_lqr")
#: Campaigns of this many runs or more draw a progress bar (when tqdm is installed).
PROGRESS_FROM = 50

ScenarioLike = Union[Scenario, Dict[str, Any], str, "os.PathLike[str]"]


@dataclass(frozen=True)
class MonteCarlo:
    """The outcome of a campaign.

    ``runs`` holds one dict per run, in run order: ``run``, ``goal_error``
    (m, distance from the goal position at the end), ``goal_errors`` (per
    component), ``min_clearance`` (m, None when no obstacle came near),
    ``collision``, ``fuel`` (N s), ``arrived``, ``success`` (arrived without
    contact), ``end`` (the end state), ``replans`` (each with ``time``,
    ``steps``, ``iterations``, ``millis``, ``accepted``) and ``path`` (the
    sailed positions, with ``keep_paths=True``). ``summary`` holds the
    success rate with its 95 % Wilson ``interval``, counts, quantiles and the
    replanning figures. ``campaign`` is the campaign as run, ``plan`` the
    nominal plan every run sails.
    """

    scenario: Scenario
    plan: Result
    campaign: Dict[str, Any]
    runs: List[Dict[str, Any]]
    summary: Dict[str, Any]

    @property
    def success_rate(self) -> float:
        """Fraction of runs that arrived without contact."""
        return float(self.summary["success_rate"])

    @property
    def interval(self) -> tuple[float, float]:
        """95 % Wilson score interval of the success rate."""
        lo, hi = self.summary["interval"]
        return float(lo), float(hi)

    def __repr__(self) -> str:
        s = self.summary
        lo, hi = self.interval
        return (f"MonteCarlo({self.scenario.name!r}, {self.campaign['controller']['kind']}, "
                f"{s['successes']}/{s['runs']} succeeded, 95 % interval {lo:.3f}-{hi:.3f})")


def _scenario(scenario: ScenarioLike) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        return Scenario.from_dict(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        return Scenario.from_file(scenario)
    raise TypeError(f"scenario must be a Scenario, a dict or a path, not {type(scenario).__name__}")


def _count(name: str, value: Any) -> int:
    # numbers.Integral: numpy's integers are whole numbers too
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ScenarioError(f"invalid {name} = {value!r}: must be a whole number")
    return int(value)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ScenarioError(f"invalid {name} = {value!r}: must be a number")
    return float(value)


def _six(name: str, value: Any) -> Optional[List[float]]:
    """Six numbers (``arrival``, ``aim``), or None."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)):
        raise ScenarioError(f"invalid {name} = {value!r}: must be six numbers (or None)")
    try:
        six = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ScenarioError(f"invalid {name} = {value!r}: must be six numbers (or None)") from None
    if len(six) != 6:
        raise ScenarioError(f"invalid {name} = {value!r}: must be six numbers, got {len(six)}")
    return six


def _chunks(indices: Sequence[int], size: int) -> List[List[int]]:
    return [list(indices[i:i + size]) for i in range(0, len(indices), size)]


def _progress(total: int, progress: Optional[bool]) -> Any:
    """A tqdm bar on stderr, or None (no tqdm, a short campaign, or ``progress=False``)."""
    if progress is False or (progress is None and total < PROGRESS_FROM):
        return None
    try:
        tqdm = importlib.import_module("tqdm").tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc="monte carlo", unit="run", file=sys.stderr)


def run_chunk(scenario_json: str, plan: Result, campaign: str, runs: List[int],
              threads: Optional[int] = 1) -> str:
    """Outcomes (JSON text) of runs ``runs``: what a Dask worker runs."""
    return _boatsqp._monte_carlo_runs(Scenario.from_json(scenario_json), plan, campaign, runs, threads)


def _local(sc: Scenario, plan: Result, campaign: str, indices: List[int], threads: Optional[int],
           tick: Callable[[int], None]) -> List[Dict[str, Any]]:
    cores = os.cpu_count() or 1
    width = min(threads or cores, cores)  # the Rust pool starts no more
    out: List[Dict[str, Any]] = []
    for chunk in _chunks(indices, max(4 * width, 8)):
        out.extend(json.loads(_boatsqp._monte_carlo_runs(sc, plan, campaign, chunk, threads)))
        tick(len(chunk))
    return out


def _dask(client: Any, sc: Scenario, plan: Result, campaign: str, indices: List[int],
          tick: Callable[[int], None]) -> List[Dict[str, Any]]:
    try:
        as_completed = importlib.import_module("dask.distributed").as_completed
    except ImportError as e:
        raise ImportError("client= needs dask.distributed: pip install 'boatsqp[mc]'") from e
    workers = max(len(client.scheduler_info().get("workers", {})), 1)
    size = max(1, min(25, math.ceil(len(indices) / (4 * workers))))
    chunks = _chunks(indices, size)
    text = sc.to_json()
    futures = [client.submit(run_chunk, text, plan, campaign, c, 1, pure=False) for c in chunks]
    out: List[Dict[str, Any]] = []
    for future in as_completed(futures):
        got = json.loads(future.result())
        out.extend(got)
        tick(len(got))
    out.sort(key=lambda o: o["run"])
    return out


def monte_carlo(scenario: ScenarioLike, controller: str = "mpc", runs: int = 1000,
                noise: Optional[Dict[str, Any]] = None, seed: int = 0, replan_every: float = 2.0,
                threads: Optional[int] = None, client: Any = None, *,
                arrival: Optional[Sequence[float]] = None, substeps: int = 10, margin: float = 0.25,
                aim: Optional[Sequence[float]] = None, keep_paths: bool = False,
                progress: Optional[bool] = None) -> MonteCarlo:
    """Plan ``scenario`` once and sail the plan ``runs`` times through noisy water.

    ``controller``: ``"open_loop"`` (the planned inputs), ``"lqr"`` (the plan
    re-sailed in the simulated model, RK4 in the nominal water, by iterative
    LQR with its end pulled onto the goal, plus time-varying LQR feedback
    along it, saturated at the limits) or ``"mpc"`` (replan every
    ``replan_every`` s from the measured state over the remaining horizon,
    warm-started from the shifted plan rolled out from the measured state
    with feedback; between replans the replan's inputs open loop) or
    ``"mpc_lqr"`` (the same replans, each followed with its own LQR tracker
    between replans). The plan and every replan weigh a goal component's miss
    by one over its arrival tolerance. ``noise``: a dict
    of ``sigma`` (m/s, standard deviation of each current component, default
    0.1), ``length`` (m, correlation length, 20), ``tau`` (s, time constant,
    10), ``modes`` (32), ``thrust`` (relative thrust noise, 0), ``heading``
    (rad, heading-measurement noise, 0). A run succeeds when it ends without
    contact and within ``arrival`` of the goal (per component; default the
    scenario's tolerance, at least 0.5 m, 0.1 rad, 0.2 m/s and 0.1 rad/s).
    The plan and every replan keep ``margin`` m more clearance and aim
    within ``aim`` (default 0.3 in position, 0.7 elsewhere) of the arrival
    tolerance. ``substeps``: RK4 steps per plan step.

    ``threads``: rayon threads (None: every core); ``client``: a
    ``dask.distributed.Client`` to spread the runs over instead. Either way
    the same seed gives the same outcomes (the replanning wall times aside).
    ``progress``: None draws a tqdm bar on stderr from 50 runs on (if tqdm
    is installed), True always, False never.

    Bad input (unknown controller, ``sigma < 0``, ``runs = 0``, an unknown
    noise key, ...) raises :class:`ScenarioError` naming the field and value.
    """
    sc = _scenario(scenario)
    if not isinstance(controller, str):
        raise ScenarioError(f"invalid controller = {controller!r}: must be one of {', '.join(CONTROLLERS)}")
    runs = _count("runs", runs)
    campaign = _boatsqp._campaign(
        controller, runs, noise, _count("seed", seed), _number("replan_every", replan_every),
        _six("arrival", arrival), _count("substeps", substeps), _number("margin", margin),
        _six("aim", aim), bool(keep_paths))
    if threads is not None and (_count("threads", threads) < 1):
        raise ScenarioError(f"invalid threads = {threads}: must be >= 1")
    plan = _boatsqp._monte_carlo_plan(sc, campaign)
    if not plan.success:
        warnings.warn(f"the plan has no solution ({plan.status}: {plan.message}); the runs sail the "
                      "closest plan it returned", stacklevel=2)
    indices = list(range(runs))
    bar = _progress(runs, progress)
    tick: Callable[[int], None] = bar.update if bar is not None else (lambda n: None)
    try:
        if client is not None:
            outcomes = _dask(client, sc, plan, campaign, indices, tick)
        else:
            outcomes = _local(sc, plan, campaign, indices, threads, tick)
    finally:
        if bar is not None:
            bar.close()
    summary = json.loads(_boatsqp._monte_carlo_summary(json.dumps(outcomes)))
    return MonteCarlo(scenario=sc, plan=plan, campaign=json.loads(campaign), runs=outcomes, summary=summary)
