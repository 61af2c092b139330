"""Wall time of boatsqp.solve_many on this machine: serial (threads=1)
against threads=2 and threads=None (every core), on 8 copies of
reference_default and 4 of fig7_slip_docking.

    .venv/bin/python benches/solve_many.py [--repeats 5]

Each configuration is timed ``--repeats`` times, interleaved, after one
warm-up batch; the table gives the median and the fastest wall time, and the
speedup of the medians over serial. The results of every parallel batch are
checked against the serial ones (same states, bit for bit).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import boatsqp

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    ref = boatsqp.Scenario.from_file(REPO / "scenarios" / "reference_default.json")
    fig7 = boatsqp.Scenario.from_file(REPO / "scenarios" / "fig7_slip_docking.json")
    batch = [ref] * 8 + [fig7] * 4
    # tests of correctness, not speed: no time limit may cut a solve short
    settings = {"time_limit": 600.0}
    configs = {"serial (threads=1)": 1, "threads=2": 2, "threads=None": None}
    serial = boatsqp.solve_many(batch, threads=1, **settings)  # warm-up and reference
    times: dict[str, list[float]] = {k: [] for k in configs}
    for _ in range(args.repeats):
        for name, threads in configs.items():
            t0 = time.perf_counter()
            results = boatsqp.solve_many(batch, threads=threads, **settings)
            times[name].append(time.perf_counter() - t0)
            assert all(np.array_equal(a.states, b.states) for a, b in zip(results, serial))
    one = [r.solve_time for r in serial]
    print(f"machine: {os.cpu_count()} logical cores; batch: 8 x reference_default + 4 x fig7_slip_docking")
    print(f"one solve: reference_default {one[0]:.3f} s, fig7_slip_docking {one[-1]:.3f} s "
          f"(sum over the batch {sum(one):.2f} s)")
    base = statistics.median(times["serial (threads=1)"])
    print(f"\n| solve_many | median wall (s) | fastest (s) | speedup (median) |")
    print("|---|---|---|---|")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"| {name} | {med:.3f} | {min(ts):.3f} | {base / med:.2f} |")
    print(f"\n{args.repeats} repeats each, interleaved; every parallel batch equals the serial one")


if __name__ == "__main__":
    main()
