#!/usr/bin/env python3
"""IPOPT from our plans: how far boatsqp's returned costed plans stand from
the local optimum next to them (a benchmark, not CI).

For each problem:

  ours        boatsqp.solve(scenario) with its default guess;
  polished    CasADi + IPOPT (compare.py's statement and options: forward
              Euler, the same bounds, end box and clearances at the knots)
              started from our returned states, inputs and, with free final
              time, dt: it converges to the local optimum nearest our plan;
  again       boatsqp.solve started from the polished plan: what our own
              planner makes of it (compare.py states clearances at the knots
              only, ours also between them, so a polished plan can be
              cheaper by cutting a corner that ours may not cut).

Every plan is judged by compare.verify (at the dt it returned). The gap,
(ours - polished) / polished, measures what our stopping test leaves on the
table where both are verified: positive, IPOPT found a cheaper point next to
ours. An independent check of issue 13's tail and of the README's statement
on free-time plans.

Problems: the costed shipped disc scenarios (fixed time) and the free-time
variants of free_time.py (`--free-time`), and the benchmark's costed random
problems (`--random COUNT:SEED`, repeatable).

  .venv-compare/bin/python benches/compare/polish.py --free-time \
      --random 30:20261212 --random 30:7 --out benches/results/polish.md

Writes OUT (markdown) and OUT with .json (every run).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare as C  # noqa: E402
import free_time as F  # noqa: E402


def costed(P: C.Problem) -> bool:
    return P.fuel > 0 or P.distance > 0 or P.time_weight > 0


def shipped(free_time: bool) -> Dict[str, C.Problem]:
    """The costed shipped disc scenarios, fixed time; with `free_time` also
    free_time.py's variants (named free/NAME)."""
    out: Dict[str, C.Problem] = {}
    sdir = os.path.join(C.ROOT, "scenarios")
    for f in sorted(os.listdir(sdir)):
        if not f.endswith(".json"):
            continue
        try:
            P = C.load_problem(os.path.join(sdir, f))
        except C.Unsupported:
            continue
        if costed(P) and not P.free_time:
            out[P.name] = P
    if free_time:
        problems, _, _ = F.load_problems(F.FREE_TIME_SCENARIOS,
                                         [sdir, F.FREE_TIME_DIR])
        for name, P in problems.items():
            out[f"free/{name}"] = dataclasses.replace(P, name=f"free/{name}")
    return out


def random_costed(spec: str) -> Dict[str, C.Problem]:
    problems, _ = C.random_problems(spec)
    seed = spec.split(":")[1]
    return {f"seed{seed}/{n}": dataclasses.replace(P, name=f"seed{seed}/{n}")
            for n, P in problems.items() if costed(P)}


def ours(P: C.Problem, T: float, guess=None) -> C.Run:
    """boatsqp on P, from its own guess or from the plan `guess` (a Run)."""
    import boatsqp

    run = C.Run(P.name, "ours" if guess is None else "again", 0)
    kw: Dict[str, Any] = {"time_limit": float(T)}
    if guess is not None:
        kw["initial_guess"] = boatsqp.Result.from_dict({
            "name": P.name, "status": "converged", "success": False,
            "message": "IPOPT's polished plan", "dt": guess.dt or P.dt,
            "times": P.times(guess.dt).tolist(), "states": guess.X.tolist(),
            "inputs": guess.U.tolist(), "iterations": 0, "solve_time": 0.0,
            "cost": 0.0, "max_defect": 0.0, "min_clearance": None,
            "diagnosis": [], "history": []})
    t0 = time.perf_counter()
    r = boatsqp.solve(P.scenario, **kw)
    run.time = time.perf_counter() - t0
    run.status, run.iterations = str(r.status), int(r.iterations)
    run.solver_success = bool(r.success)
    run.X, run.U = np.asarray(r.states), np.asarray(r.inputs)
    run.dt = float(r.dt) if P.free_time else None
    run.extra["cost"] = float(r.cost)
    return run


def polished(P: C.Problem, T: float, start: C.Run) -> C.Run:
    """CasADi + IPOPT on P from the plan `start` (its dt as the start's)."""
    run = C.Run(P.name, "polished", 0)
    Q = dataclasses.replace(P, dt=start.dt) if P.free_time else P
    C.solve_casadi(Q, T, start.X.copy(), start.U.copy(), run)
    return run


def solve_one(P: C.Problem, T: float) -> Dict[str, Any]:
    a = ours(P, T)
    a.check = C.verify(P, a.X, a.U, a.dt)
    b = polished(P, T, a)
    b.check = C.verify(P, b.X, b.U, b.dt)
    row: Dict[str, Any] = {"name": P.name, "ours": a, "polished": b}
    if b.check.get("verified"):
        c = ours(P, T, guess=b)
        c.check = C.verify(P, c.X, c.U, c.dt)
        row["again"] = c
    ca, cb = a.check.get("cost"), b.check.get("cost")
    both = a.check.get("verified") and b.check.get("verified")
    row["gap"] = (ca - cb) / abs(cb) if both and cb else None
    return row


def fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def line(row: Dict[str, Any]) -> str:
    a, b, c = row["ours"], row["polished"], row.get("again")
    again = "-" if c is None else (
        f"{c.status}, {c.iterations} it, {fmt(c.check.get('cost'), '.4f')}"
        f"{'' if c.check.get('verified') else ' (not verified)'}")
    gap = row["gap"]
    return (f"| {row['name']} | {a.status}, {a.iterations} it | "
            f"{fmt(a.check.get('cost'), '.4f')}{'' if a.check.get('verified') else ' (not verified)'} | "
            f"{b.status}, {b.iterations} it | "
            f"{fmt(b.check.get('cost'), '.4f')}{'' if b.check.get('verified') else ' (not verified)'} | "
            f"{fmt(None if gap is None else 100 * gap, '+.3f')} | {again} |")


def summary(rows: List[Dict[str, Any]], label: str) -> List[str]:
    gaps = [r["gap"] for r in rows if r["gap"] is not None]
    if not gaps:
        return [f"- {label}: no problem with both plans verified."]
    over = [r["name"] for r in rows if r["gap"] is not None and r["gap"] > 1e-3]
    return [f"- {label}: {len(gaps)} of {len(rows)} with both plans verified; gap median "
            f"{100 * statistics.median(gaps):+.3f} %, largest {100 * max(gaps):+.3f} %, "
            f"smallest {100 * min(gaps):+.3f} %; {len(over)} over +0.1 %"
            + (f" ({', '.join(over)})" if over else "") + "."]


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--free-time", action="store_true",
                    help="also the free-time variants of free_time.py")
    ap.add_argument("--random", action="append", default=[], metavar="COUNT:SEED",
                    help="the benchmark's costed random problems (repeatable)")
    ap.add_argument("--no-shipped", action="store_true", help="random problems only")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--out", default=os.path.join(C.ROOT, "benches", "results", "polish.md"))
    args = ap.parse_args(argv)

    groups: List[Tuple[str, Dict[str, C.Problem]]] = []
    if not args.no_shipped:
        groups.append(("shipped", shipped(args.free_time)))
    for spec in args.random:
        groups.append((f"random {spec}", random_costed(spec)))
    head = ["# IPOPT from our plans (`benches/compare/polish.py`)", "",
            f"Command: `{' '.join(['benches/compare/polish.py'] + (argv or sys.argv[1:]))}`",
            "", C.versions(), "",
            "gap = (ours - polished) / polished, where both are verified by compare.verify "
            "(clearances at the knots); again: boatsqp started from the polished plan.", ""]
    md: List[str] = []
    out_rows: Dict[str, List[Dict[str, Any]]] = {}
    notes: List[str] = []
    for label, problems in groups:
        rows = []
        for P in problems.values():
            row = solve_one(P, args.time_limit)
            rows.append(row)
            print(line(row), flush=True)
        out_rows[label] = rows
        notes += summary([r for r in rows if not r["name"].startswith("free/")], label)
        free = [r for r in rows if r["name"].startswith("free/")]
        if free:
            notes += summary(free, f"{label}, free time")
        md += [f"## {label}", "",
               "| problem | ours | cost | polished (IPOPT) | cost | gap % | again (ours from the polished plan) |",
               "|---|---|---|---|---|---|---|"] + [line(r) for r in rows] + [""]
    md = head + ["## Summary", ""] + notes + [""] + md
    with open(args.out, "w") as fh:
        fh.write("\n".join(md) + "\n")
    raw = {label: [{k: (C.run_record(v) if isinstance(v, C.Run) else v) for k, v in r.items()}
                   for r in rows] for label, rows in out_rows.items()}
    with open(os.path.splitext(args.out)[0] + ".json", "w") as fh:
        json.dump(raw, fh, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    print("\n".join(notes))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
