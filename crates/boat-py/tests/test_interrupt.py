"""Ctrl-C interrupts a long solve at once: SIGINT sent to a child process in
the middle of ``solve`` and ``solve_many`` raises KeyboardInterrupt within a
fraction of a second, not when the solve ends, and the interrupted solves
are cancelled: the process goes idle instead of solving on in the
background until the time limit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]

CHILD = r"""
import sys, time
import boatsqp
d = boatsqp.Scenario.from_file(sys.argv[1]).to_dict()
# three times the knots: a solve of tens of seconds, bounded by the time limit
d["horizon"] = {"steps": 3 * d["horizon"]["steps"], "dt": d["horizon"]["dt"] / 3}
settings = dict(time_limit=60.0, max_iterations=100000)
print("ready", flush=True)
t0 = time.perf_counter()
try:
    if sys.argv[2] == "solve":
        boatsqp.solve(d, **settings)
    else:
        boatsqp.solve_many([d, d, d], threads=2, **settings)
    print("finished %.3f" % (time.perf_counter() - t0), flush=True)
except KeyboardInterrupt:
    print("interrupted %.3f" % (time.perf_counter() - t0), flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
@pytest.mark.parametrize("call", ["solve", "solve_many"])
def test_sigint_interrupts_a_long_solve(call: str) -> None:
    scenario = REPO / "scenarios" / "harbor_polygons.json"
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(scenario), call],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # well inside the solve
        sent = time.perf_counter()
        os.kill(child.pid, signal.SIGINT)
        out, err = child.communicate(timeout=30)
        after = time.perf_counter() - sent
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert out.startswith("interrupted"), (out, err[-2000:])
    assert child.returncode == 0, err[-2000:]
    # from the signal to the child's exit (interpreter shutdown included)
    assert after < 2.0, after
    elapsed = float(out.split()[1])
    assert elapsed < 1.0 + 2.0, elapsed


CHILD_BATCH = r"""
import sys, time
import boatsqp
d = boatsqp.Scenario.from_file(sys.argv[1]).to_dict()
d["horizon"] = {"steps": 3 * d["horizon"]["steps"], "dt": d["horizon"]["dt"] / 3}
settings = dict(time_limit=60.0, max_iterations=100000)
print("ready", flush=True)
try:
    if sys.argv[2] == "solve":
        boatsqp.solve(d, **settings)
    else:
        # five long solves, two at a time
        boatsqp.solve_many([d] * 5, threads=2, **settings)
    print("finished", flush=True)
except KeyboardInterrupt:
    pass
# the solves under way are cancelled (each stops within one subproblem) and
# none of the others may start: the process is idle from here on
time.sleep(0.5)
c0 = time.process_time()
time.sleep(2.0)
print("interrupted cpu %.3f" % (time.process_time() - c0), flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
@pytest.mark.parametrize("call", ["solve", "solve_many"])
def test_an_interrupted_solve_is_cancelled(call: str) -> None:
    scenario = REPO / "scenarios" / "harbor_polygons.json"
    child = subprocess.Popen([sys.executable, "-c", CHILD_BATCH, str(scenario), call],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        assert child.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        os.kill(child.pid, signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert out.startswith("interrupted"), (out, err[-2000:])
    # CPU time over 2 s of sleep: idle (a solve still running would burn
    # about 2 s, and two of them about 4 s)
    cpu = float(out.split()[2])
    assert cpu < 0.5, cpu
