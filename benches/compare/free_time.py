#!/usr/bin/env python3
"""Free final time: boatsqp against CasADi + IPOPT on minimum-time problems (issue 14).

Run as `compare.py --free-time [options]` (or this file directly). It reuses
compare.py's problem statement, model, solvers and checker; what is new here
is only which problems are solved and the report.

Problems. For each chosen scenario the free-time variant is solved:

  * a shipped fixed-time scenario (scenarios/NAME.json) gets
    horizon.free_time = {min_dt: 0.2 dt, max_dt: 2 dt} and costs.time = 1,
    its other costs kept (the paper's fig4_* and reference_default have none,
    so their cost is the total time N dt alone, as in the issue's figures);
  * a scenario that already has horizon.free_time (mintime_docking,
    mintime_slalom: scenarios/ since e36c0ce, before that only
    shared/scenarios/free_time/, looked up second) is solved as shipped.

Solvers (same time limit T, round-robin, compare.solve_all):

  casadi-ipopt  CasADi Opti + IPOPT, one dt variable for all steps in
                [min_dt, max_dt], forward Euler with t_k = k dt (moving
                obstacles at centre + velocity k dt), cost time N dt + fuel
                sum dt |F| (epigraph) + distance sum dt (vx^2 + vy^2); the
                paper's guess with dt at the scenario's dt; compare.py's IPOPT
                options
  ours          boatsqp.solve(variant, time_limit=T) (its default guess)
  ours-paper    the same from the paper's guess arrays at the scenario's dt
                (passed as a boatsqp.Result, which carries dt; a bare
                (states, inputs) pair would start from boatsqp's own dt)

A boatsqp without the free-time core rejects horizon.free_time with a
ScenarioError: those runs are recorded as "not supported" (no trajectory).
Every returned trajectory is judged by compare.verify at the dt the solver
returned: forward-Euler defect <= 1e-6 with t_k = k dt, clearance, goal box,
input bounds, and dt within [min_dt, max_dt] (1e-9).

Writes benches/results/compare_free_time.md and .json (the raw runs and the
variant scenarios exactly as solved).
"""
from __future__ import annotations

import argparse
import copy
import hashlib
import json
import math
import os
import shlex
import statistics
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare as C  # noqa: E402

FREE_TIME_DIR = os.path.join(os.path.dirname(C.ROOT), "shared", "scenarios", "free_time")

# Every shipped disc-hull scenario for which some solver found a verified
# fixed-time trajectory (compare.md; crossing_uniform, crossing_whirlpool and
# fuel_whirlpool are left out: none did), and the two minimum-time scenarios.
FREE_TIME_SCENARIOS = [
    "reference_default", "fig4_uniform", "fig4_vortex", "fig4_whirlpool",
    "fig6_upstream_slalom", "fig7_slip_docking", "moving_crossing", "distance_obstacles",
    "mintime_docking", "mintime_slalom",
]
FREE_TIME_SOLVERS = ["casadi-ipopt", "ours", "ours-paper"]

# Issue 14's CasADi + IPOPT figures (cost = total time alone, dt in
# [0.2, 2] x 0.5 s, the paper's guess): (N dt in s, solve time in s,
# IPOPT iterations or None, note).
ISSUE_FIGURES: Dict[str, Tuple[Optional[float], Optional[float], Optional[int], str]] = {
    "reference_default": (33.23, 13.6, 961, ""),
    "fig4_uniform": (29.40, 8.0, None, ""),
    "fig4_vortex": (36.75, 10.0, None, ""),
    "fig4_whirlpool": (None, None, 3000, "fails after 3000 iterations"),
}

DT_LOW, DT_HIGH = 0.2, 2.0  # free_time bounds as multiples of the scenario's dt


def free_time_variant(sc: Dict[str, Any]) -> Tuple[Dict[str, Any], str]:
    """The free-time scenario solved for sc, and how it was made."""
    if "free_time" in sc.get("horizon", {}):
        return copy.deepcopy(sc), "as shipped"
    v = copy.deepcopy(sc)
    dt = float(v["horizon"]["dt"])
    v["horizon"]["free_time"] = {"min_dt": DT_LOW * dt, "max_dt": DT_HIGH * dt}
    costs = dict(v.get("costs", {}))
    costs["time"] = 1.0
    v["costs"] = costs
    return v, f"free_time [{DT_LOW:g}, {DT_HIGH:g}] x dt, costs.time = 1 added"


def find_scenario(name: str, dirs: Sequence[str]) -> str:
    for d in dirs:
        p = os.path.join(d, name + ".json")
        if os.path.exists(p):
            return p
    raise FileNotFoundError(f"scenario {name!r} in none of {', '.join(dirs)}")


def cost_terms(P: C.Problem) -> str:
    """The cost of P, as solved and as the checker computes it."""
    terms = []
    if P.time_weight:
        terms.append(f"{P.time_weight:g} N dt")
    if P.fuel:
        terms.append(f"{P.fuel:g} sum dt abs(F)")
    if P.distance:
        terms.append(f"{P.distance:g} sum dt v^2")
    return " + ".join(terms) if terms else "none"


def rel(path: str) -> str:
    try:
        return os.path.relpath(path, C.ROOT)
    except ValueError:
        return path


CONVERGED = ("Solve_Succeeded", "converged")


def limit_note(ip: C.Run, ours: C.Run) -> str:
    out = []
    if ip.status not in CONVERGED:
        out.append(f"IPOPT: {ip.status}")
    if ours.status not in CONVERGED:
        out.append(f"ours: {ours.status}")
    return "; ".join(out)


def report(runs: List[C.Run], problems: Dict[str, C.Problem], solvers: Sequence[str],
           meta: Dict[str, Any]) -> str:
    fmt = C.fmt
    L: List[str] = []
    L.append("# Free final time: boatsqp against CasADi + IPOPT (issue 14)")
    L.append("")
    L.append(f"Regenerate (from the repository root): `{meta['command']}`")
    L.append("")
    L.append(f"Machine: {meta['machine']}. Other jobs ran on it concurrently (load average "
             f"{meta.get('load_start', '?')} at the start, {meta.get('load_end', '?')} at the "
             "end): timings are noisy; cpu / time shows the share of a core a solve got.")
    L.append(f"Software: {meta['versions']}.")
    L.append(f"Time limit {meta['time_limit']:g} s for every solve; {meta['repeats']} repeat(s), "
             "solvers round-robin within each scenario (order rotated each repeat); total wall "
             f"time {meta.get('wall', float('nan')) / 60:.1f} min.")
    L.append("")
    L.append("Problems: the free-time variant of each scenario. A shipped fixed-time scenario "
             f"gets `horizon.free_time = {{min_dt: {DT_LOW:g} dt, max_dt: {DT_HIGH:g} dt}}` "
             "(dt = 0.5 s in all of them, so dt in [0.1, 1] s, N dt in [15, 150] s at N = 150) "
             "and `costs.time = 1`, its other costs kept; mintime_docking and mintime_slalom "
             "(free-time scenarios) are solved as shipped (files and hashes in the .json, "
             "`origins`). The `cost` column says exactly "
             "what each row minimizes (N dt = total duration; the fig4_* and reference_default "
             "rows minimize the total time alone, as in the issue's figures). The exact "
             "scenarios solved are in the .json (`scenarios`).")
    L.append("")
    L.append("Verified = compare.py's checker accepts the returned trajectory at the dt the "
             f"solver returned: max forward-Euler defect <= {C.TOL_DEFECT:g} with t_k = k dt, "
             f"every knot's clearance >= -{C.TOL_CLEARANCE:g} m (moving obstacles at centre + "
             f"velocity k dt), goal within tolerance + {C.TOL_GOAL:g}, start, input bounds and "
             f"dt in [min_dt, max_dt] within {C.TOL_BOUNDS:g}. N dt = total duration of the "
             "returned plan; cost = the checker's value of the row's cost at the returned "
             "trajectory and dt (exact abs(F)). Time = median wall clock of the solve call "
             "(CasADi: `opti.solve()`, including building its nlpsol; ours: `boatsqp.solve`); "
             "cpu = process CPU time of the same call. Duration, cost, defect and clearance "
             "are from the last repeat. `not supported`: the installed boatsqp rejected "
             "horizon.free_time (ScenarioError), no trajectory.")
    L.append("")
    L.append("| scenario | cost | solver | verified | status (last) | N dt (s) | dt (s) | "
             "cost value | time (s) | cpu (s) | iterations | max defect | min clearance (m) |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    summary = {s: [0, 0] for s in solvers}
    for name, P in problems.items():
        for s in solvers:
            st = C.run_stats(runs, name, s)
            if st is None:
                continue
            rs, nver, last, med, cpu, it = st
            summary[s][0] += nver
            summary[s][1] += len(rs)
            c = last.check
            if last.status == "not supported":
                ver = "-"
            else:
                ver = f"{nver}/{len(rs)}"
                if not c.get("verified"):
                    ver += " (" + "; ".join(c.get("violations", []))[:70] + ")"
            status = last.status if not last.error or last.status else f"error: {last.error}"
            status = status.replace("|", "/")[:60]
            L.append(f"| {name} | {cost_terms(P)} | {s} | {ver} | {status} | "
                     f"{fmt(c.get('duration'), '.3f')} | {fmt(c.get('dt'), '.5f')} | "
                     f"{fmt(c.get('cost'), '.5g')} | "
                     f"{'-' if ver == '-' else fmt(med, '.2f')} | "
                     f"{'-' if ver == '-' else fmt(cpu, '.2f')} | "
                     f"{it if it is not None else '-'} | {fmt(c.get('max_defect'), '.1e')} | "
                     f"{fmt(c.get('min_clearance'), '.3f')} |")
    L.append("")
    nsup = {s: sum(1 for r in runs if r.solver == s and r.status == "not supported")
            for s in solvers}
    L.append("Verified runs per solver: " + ", ".join(
        f"{s} {v}/{n}" + (f" ({nsup[s]} not supported)" if nsup[s] else "")
        for s, (v, n) in summary.items()) + ".")
    notes = twins(problems)
    if notes:
        L.append("")
        L.append("Same problems: " + "; ".join(notes) + ".")
    unsupported = sorted({r.solver for r in runs if r.status == "not supported"})
    if unsupported:
        msgs = sorted({r.error for r in runs if r.status == "not supported" and r.error})
        L.append("")
        L.append(f"Not supported by the installed boatsqp ({', '.join(unsupported)}): "
                 + "; ".join(f"`{m}`" for m in msgs[:2]) + ".")

    # side by side: each boatsqp variant against CasADi + IPOPT
    ours = [s for s in solvers if s.startswith("ours")]
    if "casadi-ipopt" in solvers and ours:
        L.append("")
        L.append("## Side by side (where both are verified in every repeat)")
        L.append("")
        L.append("Speedup = IPOPT's median time / ours; duration difference = ours' N dt - "
                 "IPOPT's N dt (negative: ours arrives sooner); cost difference relative to "
                 "IPOPT's cost (both the row's cost; both are local solutions of a nonconvex "
                 "problem, so they depend on the start: `ours-paper` starts where IPOPT does). "
                 "Verified means feasible by the checker, not converged: the note names a "
                 "solver that stopped at its limit, whose time is then the limit and whose "
                 "cost is not a local optimum.")
        L.append("")
        L.append("| scenario | ours | IPOPT N dt (s) | ours N dt (s) | duration diff (s) | "
                 "IPOPT cost | ours cost | cost diff | IPOPT time (s) | ours time (s) | speedup "
                 "| note |")
        L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name in problems:
            ip = [r for r in runs if r.scenario == name and r.solver == "casadi-ipopt"]
            for o in ours:
                rs = [r for r in runs if r.scenario == name and r.solver == o]
                if not rs or not ip:
                    continue
                ok_ip = all(r.check.get("verified") for r in ip)
                ok_o = all(r.check.get("verified") for r in rs)
                if not (ok_ip and ok_o):
                    why = []
                    if not ok_ip:
                        why.append("IPOPT not verified")
                    if not ok_o:
                        why.append("ours " + ("not supported" if rs[-1].status == "not supported"
                                              else "not verified"))
                    L.append(f"| {name} | {o} | {', '.join(why)} | | | | | | | | | |")
                    continue
                ti = statistics.median([r.time for r in ip])
                to = statistics.median([r.time for r in rs])
                ci, co = ip[-1].check, rs[-1].check
                dc = (co["cost"] - ci["cost"]) / abs(ci["cost"]) if ci["cost"] else float("nan")
                L.append(f"| {name} | {o} | {ci['duration']:.3f} | {co['duration']:.3f} | "
                         f"{co['duration'] - ci['duration']:+.3f} | {ci['cost']:.5g} | "
                         f"{co['cost']:.5g} | {100 * dc:+.2f} % | {ti:.2f} | {to:.2f} | "
                         f"{ti / to:.1f}x | {limit_note(ip[-1], rs[-1])} |")

    # the issue's figures against this run's CasADi + IPOPT
    if "casadi-ipopt" in solvers and any(n in problems for n in ISSUE_FIGURES):
        L.append("")
        L.append("## Issue 14's CasADi + IPOPT figures against this run")
        L.append("")
        L.append("| scenario | issue: N dt (s) | issue: solve (s) | issue: iterations | "
                 "here: verified | here: N dt (s) | here: time (s) | here: iterations |")
        L.append("|---|---|---|---|---|---|---|---|")
        for name, (dur, ts, it, note) in ISSUE_FIGURES.items():
            if name not in problems:
                continue
            ip = [r for r in runs if r.scenario == name and r.solver == "casadi-ipopt"]
            if not ip:
                continue
            last = ip[-1]
            issue_it = (note if note else (str(it) if it is not None else "-"))
            L.append(f"| {name} | {fmt(dur, '.2f')} | {fmt(ts, '.1f')} | {issue_it} | "
                     f"{'yes' if last.check.get('verified') else 'no (' + last.status + ')'} | "
                     f"{fmt(last.check.get('duration'), '.3f')} | "
                     f"{fmt(statistics.median([r.time for r in ip]), '.2f')} | "
                     f"{last.iterations if last.iterations is not None else '-'} |")
    L.append("")
    L.append("Problem statement (identical for all solvers; compare.py `Problem`, "
             "`dynamics_generic`, `build_casadi`): MODEL.md dynamics in closed form, forward "
             "Euler x_{k+1} = x_k + dt f(x_k, u_k, k dt) with ONE dt for all N steps, "
             "min_dt <= dt <= max_dt (a variable bound), x_0 = start, goal boxes and input "
             "bounds as variable bounds, per knot and circle obstacle (centre + velocity k dt) "
             "(x-cx)^2 + (y-cy)^2 >= (r_obs + r_hull + clearance)^2, fuel by an epigraph, "
             "distance as dt sum (vx^2 + vy^2). Initial guess: the paper's straight line at the "
             "scenario's dt (and dt = the scenario's) for CasADi and `ours-paper` (given to "
             "boatsqp as a Result carrying that dt); `ours` uses boatsqp's default guess "
             "(its own starting dt). Ours additionally keeps the swept hull clear between "
             "knots (a stricter problem). IPOPT (exact Hessian from CasADi, MUMPS): tol 1e-8, "
             "constr_viol_tol 1e-7, acceptable_constr_viol_tol 1e-7, max_iter 1e5, "
             "max_wall_time T, honor_original_bounds yes, detect_simple_bounds. Drake is not "
             "in this comparison (its symbolic evaluation, ~65 ms per IPOPT iteration at "
             "N = 150 in compare.md, would spend T on the ~1000 iterations these problems take).")
    return "\n".join(L) + "\n"


RUN_FIELDS = C.RUN_FIELDS + ("dt",)


def twins(problems: Dict[str, C.Problem]) -> List[str]:
    """Pairs of problems whose scenarios differ at most in name and costs."""
    def key(P: C.Problem) -> str:
        sc = {k: v for k, v in P.scenario.items() if k not in ("name", "costs")}
        return json.dumps(sc, sort_keys=True)

    out = []
    names = list(problems)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            pa, pb = problems[a], problems[b]
            if key(pa) == key(pb):
                if cost_terms(pa) == cost_terms(pb):
                    out.append(f"{b} is {a}'s free-time variant exactly")
                else:
                    out.append(f"{b} is {a}'s free-time variant with cost "
                               f"{cost_terms(pb)} (not {cost_terms(pa)})")
    return out


def load_problems(names: Sequence[str], dirs: Sequence[str]):
    problems: Dict[str, C.Problem] = {}
    origins: Dict[str, Dict[str, str]] = {}
    skipped: Dict[str, str] = {}
    for name in names:
        path = find_scenario(name, dirs)
        with open(path, "rb") as fh:
            raw = fh.read()
        sc = json.loads(raw)
        variant, how = free_time_variant(sc)
        try:
            problems[name] = C.problem_from_scenario(variant, sc.get("name") or name,
                                                     free_time=True)
        except C.Unsupported as e:
            skipped[name] = str(e)
            continue
        origins[name] = {"file": rel(path), "sha256": hashlib.sha256(raw).hexdigest()[:16],
                         "made": how}
    return problems, origins, skipped


def report_from(path: str, out: str) -> int:
    with open(path) as fh:
        data = json.load(fh)
    runs = [C.Run(**{k: v for k, v in rec.items() if k in RUN_FIELDS}) for rec in data["runs"]]
    for r in runs:
        r.cpu = float("nan") if r.cpu is None else r.cpu
    problems = {n: C.problem_from_scenario(sc, n, free_time=True)
                for n, sc in data["scenarios"].items()}
    md = report(runs, problems, data["solvers"], data)
    with open(out, "w") as fh:
        fh.write(md)
    print(md)
    print(f"wrote {out} from {path}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="compare.py --free-time",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--solvers", default=",".join(FREE_TIME_SOLVERS))
    ap.add_argument("--scenarios", default=",".join(FREE_TIME_SCENARIOS))
    ap.add_argument("--scenario-dir", default=os.path.join(C.ROOT, "scenarios"))
    ap.add_argument("--free-time-dir", default=FREE_TIME_DIR,
                    help="where mintime_* live (default: ../shared/scenarios/free_time)")
    ap.add_argument("--out", default=os.path.join(C.ROOT, "benches", "results",
                                                  "compare_free_time.md"))
    ap.add_argument("--boatsqp-source", metavar="TEXT",
                    help="where the installed boatsqp was built from (recorded in the report)")
    ap.add_argument("--report-from", metavar="JSON",
                    help="only rewrite the markdown from the raw runs of an earlier run")
    args = ap.parse_args(argv)
    if args.report_from:
        return report_from(args.report_from, args.out)
    exe = (os.path.relpath(sys.executable, C.ROOT) if sys.executable.startswith(C.ROOT)
           else "python")
    command = (exe + " benches/compare/compare.py --free-time " + shlex.join(argv)).strip()
    solvers = [s for s in args.solvers.split(",") if s]
    for s in solvers:
        if s not in FREE_TIME_SOLVERS:
            ap.error(f"solver {s!r} not in the free-time mode; known: "
                     f"{', '.join(FREE_TIME_SOLVERS)}")
    try:
        import boatsqp
    except ImportError:
        boatsqp = None
        if any(s.startswith("ours") for s in solvers):
            ap.error("boatsqp is not importable in this interpreter (see README.md)")

    names = [s for s in args.scenarios.split(",") if s]
    problems, origins, skipped = load_problems(names, [args.scenario_dir, args.free_time_dir])
    for name, P in problems.items():
        print(f"[problem] {name}: {origins[name]['made']}; dt {P.dt:g} in "
              f"[{P.min_dt:g}, {P.max_dt:g}]; cost {cost_terms(P)}", flush=True)
    if not C.check_inputs(problems, boatsqp):
        return 2
    load_start = C.loadavg()
    wall0 = time.perf_counter()
    runs = C.solve_all(problems, solvers, args.time_limit, args.repeats)
    wall = time.perf_counter() - wall0
    meta = {"command": command, "machine": C.machine(),
            "versions": C.versions(args.boatsqp_source), "time_limit": args.time_limit,
            "repeats": args.repeats, "solvers": solvers, "load_start": load_start,
            "load_end": C.loadavg(), "wall": wall, "skipped": skipped, "origins": origins,
            "scenarios": {n: P.scenario for n, P in problems.items()}}
    md = report(runs, problems, solvers, meta)
    if skipped:
        md += "\nSkipped: " + "; ".join(f"{k} ({v})" for k, v in skipped.items()) + ".\n"
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write(md)
    raw = os.path.splitext(args.out)[0] + ".json"
    with open(raw, "w") as fh:
        json.dump(dict(meta, runs=[{k: getattr(r, k) for k in RUN_FIELDS} for r in runs]),
                  fh, indent=1)
    print()
    print(md)
    print(f"wrote {args.out} and {raw}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
