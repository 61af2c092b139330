"""Monte Carlo campaigns from Python (issue 16): same seed, same statistics
on one and two threads and on a Dask LocalCluster of two worker processes;
the controllers against each other; bad input named; the command line and
the fan picture. Campaigns are small (a 20 s crossing, tens of runs)."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pytest

import boatsqp
from boatsqp.montecarlo import CONTROLLERS, run_chunk

# A 20 s crossing of 20 m in a 0.4 m/s cross current past a pile and a boat moving across.
CROSSING: Dict[str, Any] = {
    "name": "short_crossing",
    "current": {"kind": "uniform", "vx": 0.4, "vy": 0.0},
    "start": [0, 0, 0, 0, 0, 0],
    "goal": [0, 20, 0, 0, 0, 0],
    "goal_tolerance": [0.2, 0.2, 0.1, 0.1, 0.1, 0.1],
    "horizon": {"steps": 40, "dt": 0.5},
    "limits": {"thrust": 10000.0, "thrust_angle": 1.2566370614359172},
    "obstacles": [
        {"shape": "circle", "center": [-5, 10], "radius": 2.0},
        {"shape": "circle", "center": [22, 14], "radius": 1.5, "velocity": [-1.0, 0.0]},
    ],
}


def timeless(runs: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """The runs without the replanning wall times (which vary)."""
    out = []
    for r in runs:
        r = dict(r)
        r["replans"] = [{k: v for k, v in p.items() if k != "millis"} for p in r["replans"]]
        out.append(r)
    return out


def stats(mc: boatsqp.MonteCarlo) -> Dict[str, Any]:
    return {k: v for k, v in mc.summary.items() if k != "replan_millis"}


@pytest.fixture(scope="module")
def mpc_one_thread() -> boatsqp.MonteCarlo:
    return boatsqp.monte_carlo(CROSSING, controller="mpc", runs=8, noise={"sigma": 0.1}, seed=5, threads=1)


def test_same_seed_same_statistics_on_one_and_two_threads(mpc_one_thread: boatsqp.MonteCarlo) -> None:
    two = boatsqp.monte_carlo(CROSSING, controller="mpc", runs=8, noise={"sigma": 0.1}, seed=5, threads=2)
    assert timeless(two.runs) == timeless(mpc_one_thread.runs)
    assert stats(two) == stats(mpc_one_thread)
    assert [r["run"] for r in two.runs] == list(range(8))
    other = boatsqp.monte_carlo(CROSSING, controller="mpc", runs=8, noise={"sigma": 0.1}, seed=6, threads=2)
    assert timeless(other.runs) != timeless(mpc_one_thread.runs)


def test_same_seed_same_statistics_on_a_dask_local_cluster(mpc_one_thread: boatsqp.MonteCarlo) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = boatsqp.monte_carlo(CROSSING, controller="mpc", runs=8, noise={"sigma": 0.1}, seed=5,
                                      client=client)
        assert len(client.scheduler_info()["workers"]) == 2
    assert timeless(on_dask.runs) == timeless(mpc_one_thread.runs)
    assert stats(on_dask) == stats(mpc_one_thread)


def test_mpc_beats_open_loop_in_noisy_water() -> None:
    kw: Dict[str, Any] = dict(runs=12, noise={"sigma": 0.1}, seed=3, threads=2)
    open_loop = boatsqp.monte_carlo(CROSSING, controller="open_loop", **kw)
    lqr = boatsqp.monte_carlo(CROSSING, controller="lqr", **kw)
    mpc = boatsqp.monte_carlo(CROSSING, controller="mpc", **kw)
    assert mpc.summary["successes"] > open_loop.summary["successes"], (mpc, open_loop)
    assert mpc.summary["goal_error"][0] < open_loop.summary["goal_error"][0]
    assert lqr.summary["goal_error"][0] < open_loop.summary["goal_error"][0]
    assert mpc.summary["replans"] == 12 * 9 and open_loop.summary["replans"] == 0
    lo, hi = mpc.interval
    assert lo <= mpc.success_rate <= hi
    for r in mpc.runs:
        assert r["success"] == (r["arrived"] and not r["collision"])
        assert r["fuel"] > 0


def test_the_result_pickles_and_the_worker_function_runs_alone(mpc_one_thread: boatsqp.MonteCarlo) -> None:
    back = pickle.loads(pickle.dumps(mpc_one_thread))
    assert back.summary == mpc_one_thread.summary
    sc = boatsqp.Scenario.from_dict(CROSSING)
    text = run_chunk(sc.to_json(), mpc_one_thread.plan, json.dumps(mpc_one_thread.campaign), [3, 1])
    got = json.loads(text)
    assert [r["run"] for r in got] == [3, 1]
    assert timeless(got) == timeless([mpc_one_thread.runs[3], mpc_one_thread.runs[1]])


@pytest.mark.parametrize("kwargs, field", [
    ({"controller": "pid"}, "controller"),
    ({"runs": 0}, "runs"),
    ({"runs": -3}, "runs"),
    ({"noise": {"sigma": -0.1}}, "noise.sigma"),
    ({"noise": {"sigma": float("nan")}}, "sigma"),
    ({"noise": {"sigmaa": 0.1}}, "sigmaa"),
    ({"noise": "x"}, "noise: invalid type"),
    ({"noise": {"length": 0.0}}, "noise.length"),
    ({"replan_every": 0.0}, "replan_every"),
    ({"seed": -1}, "seed"),
    ({"threads": 0}, "threads"),
    # pyo3 alone raises an OverflowError naming neither
    ({"seed": 2**70}, "seed"),
    ({"runs": 2**70}, "runs"),
    ({"substeps": -2**70}, "substeps"),
    ({"substeps": 10**18}, "substeps"),  # would sail for ever
    ({"arrival": [1.0] * 5}, "arrival"),
    ({"arrival": 1.0}, "arrival"),
    ({"arrival": "123456"}, "arrival"),
    ({"aim": [0.5] * 3}, "aim"),
    ({"replan_every": "often"}, "replan_every"),
    ({"margin": None}, "margin"),
    ({"threads": 2**70}, "threads"),
    ({"aim": [0.0] * 6}, "aim[0]"),
])
def test_bad_input_names_the_field(kwargs: Dict[str, Any], field: str) -> None:
    with pytest.raises(boatsqp.ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        boatsqp.monte_carlo(CROSSING, **{"runs": 2, **kwargs})


def test_numpy_integers_are_whole_numbers_and_a_plan_without_solution_warns() -> None:
    mc = boatsqp.monte_carlo(CROSSING, controller="open_loop", runs=np.int64(2), seed=np.int32(3), threads=1)
    assert len(mc.runs) == 2
    short = json.loads(json.dumps(CROSSING))
    short["horizon"]["steps"] = 2
    with pytest.warns(UserWarning, match="no solution"):
        boatsqp.monte_carlo(short, controller="open_loop", runs=2, threads=1)


def test_client_without_dask_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    # a None entry in sys.modules makes the import fail as if dask were not installed
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ImportError, match=r"boatsqp\[mc\]"):
        boatsqp.monte_carlo(CROSSING, controller="open_loop", runs=2, client=object())


def test_command_line_and_fan_picture(tmp_path: Path) -> None:
    scenario = tmp_path / "crossing.json"
    scenario.write_text(json.dumps(CROSSING))
    fan, out = tmp_path / "fan.png", tmp_path / "mc.json"
    p = subprocess.run([sys.executable, "-m", "boatsqp", "montecarlo", str(scenario), "--controller", "lqr",
                        "--runs", "6", "--sigma", "0.1", "--threads", "2", "--plot", str(fan), "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "lqr, sigma 0.1 m/s" in p.stdout and "95 % interval" in p.stdout
    d = json.loads(out.read_text())
    assert d["summary"]["runs"] == 6 and len(d["runs"]) == 6
    assert all(len(r["path"]) == 41 for r in d["runs"])
    from PIL import Image

    with Image.open(fan) as im:
        assert im.size[0] > 600 and im.size[1] > 400
    bad = subprocess.run([sys.executable, "-m", "boatsqp", "montecarlo", str(scenario), "--sigma", "-1",
                          "--runs", "2"], capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "noise.sigma" in bad.stderr


def test_plot_needs_the_paths(mpc_one_thread: boatsqp.MonteCarlo) -> None:
    from boatsqp.plot import plot_monte_carlo

    with pytest.raises(ValueError, match="keep_paths"):
        plot_monte_carlo(mpc_one_thread)


def test_mpc_tracked_by_lqr_replans_as_mpc_does() -> None:
    kw: Dict[str, Any] = dict(runs=4, noise={"sigma": 0.1}, seed=3, threads=2)
    mpc = boatsqp.monte_carlo(CROSSING, controller="mpc", **kw)
    tracked = boatsqp.monte_carlo(CROSSING, controller="mpc_lqr", **kw)
    assert tracked.campaign["controller"]["kind"] == "mpc_lqr"
    assert tracked.summary["replans"] == mpc.summary["replans"] == 4 * 9
    assert tracked.summary["successes"] >= 1, tracked.summary
    assert "mpc_lqr" in CONTROLLERS
