#!/usr/bin/env python3
"""How acados_solver.py's free choices were made: each configuration below
solves the 11 disc scenarios of compare.py once from the paper's guess (time
limit T), judged by compare.py's checker. Writes
benches/results/compare_acados_sweep.md and .json.

  .venv-compare/bin/python benches/compare/acados_sweep.py     # about 10 min

Each configuration runs in its own process (acados_template loads each
generated solver library once per process, by path). Environment as for
compare.py's acados (ACADOS_SOURCE_DIR, LD_LIBRARY_PATH; README.md).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
T = 30.0

# label: (solver option overrides, formulation overrides) on top of
# acados_solver.OPTIONS / FORMULATION (which are the chosen configuration,
# "project_p1e2" here).
CONFIGS = {
    "convexify_p1e3": ({"regularize_method": "CONVEXIFY"},
                       {"end_penalty": 1e3, "clearance_penalty": 1e3}),
    "project_p1e2": ({}, {"end_penalty": 1e2, "clearance_penalty": 1e2}),
    "project_p1e3": ({}, {"end_penalty": 1e3, "clearance_penalty": 1e3}),
    "project_p1e4": ({}, {"end_penalty": 1e4, "clearance_penalty": 1e4}),
    "project_p1e5": ({}, {"end_penalty": 1e5, "clearance_penalty": 1e5}),
    "project_p1e3_thrust_in_newtons": ({}, {"end_penalty": 1e3, "clearance_penalty": 1e3,
                                            "thrust_unit": 1.0}),
    "project_p1e3_levenberg_marquardt_1e-2": ({"levenberg_marquardt": 0.01},
                                              {"end_penalty": 1e3, "clearance_penalty": 1e3}),
}


def one(label: str) -> None:
    """Solve every scenario with configuration `label` (env already set); one
    JSON line per scenario on stdout."""
    sys.path.insert(0, HERE)
    import compare as C

    for name in C.DISC_SCENARIOS:
        P = C.load_problem(os.path.join(ROOT, "scenarios", name + ".json"))
        X0, U0 = C.paper_guess(P)
        r = C.Run(name, "acados", 0)
        try:
            C.SOLVERS["acados"](P, T, X0, U0, r)
        except Exception as e:  # noqa: BLE001
            r.error = f"{type(e).__name__}: {e}"[:300]
        r.check = C.verify(P, r.X, r.U)
        rec = {"label": label, "scenario": name, "status": r.status, "iterations": r.iterations,
               "time": r.time, "error": r.error, "check": r.check,
               "extra": {k: v for k, v in r.extra.items() if k != "codegen_dir"}}
        print("@@" + json.dumps(rec, default=float), flush=True)


def main() -> int:
    if len(sys.argv) > 2 and sys.argv[1] == "--one":
        one(sys.argv[2])
        return 0
    recs = []
    t0 = time.perf_counter()
    for label, (opts, form) in CONFIGS.items():
        env = dict(os.environ, BOATSQP_ACADOS_OPTIONS=json.dumps(opts),
                   BOATSQP_ACADOS_FORMULATION=json.dumps(form))
        p = subprocess.run([sys.executable, "-W", "ignore", os.path.abspath(__file__), "--one",
                            label], env=env, capture_output=True, text=True)
        got = [json.loads(l[2:]) for l in p.stdout.splitlines() if l.startswith("@@")]
        if p.returncode != 0:
            print(p.stderr[-2000:], file=sys.stderr)
        for rec in got:
            c = rec["check"]
            print(f"{label:40s} {rec['scenario']:22s} {rec['status']:20s} it={rec['iterations']} "
                  f"t={rec['time']:.3f} verified={c.get('verified')} {c.get('violations')}",
                  flush=True)
        recs.extend(got)
    wall = time.perf_counter() - t0
    sys.path.insert(0, HERE)
    import compare as C

    lines = ["# acados: the configuration sweep behind acados_solver.py", "",
             "Regenerate: `.venv-compare/bin/python benches/compare/acados_sweep.py` "
             f"({wall / 60:.1f} min). Machine: {C.machine()}; shared with other jobs "
             f"(load average {C.loadavg()} at the end), so times are noisy; iteration counts "
             "repeat exactly from run to run.", "",
             f"Every configuration solves the 11 disc scenarios once from the paper's guess, "
             f"time limit {T:g} s, judged by compare.py's checker (`verify`). Columns: "
             "verified? / SQP iterations / acados status (0 success, 2 maximum iterations, "
             "4 QP failure, 7 timeout). The chosen configuration (acados_solver.py's "
             "defaults) is project_p1e2. Options not named: acados_solver.OPTIONS "
             "(PROJECT, F / thrust as the input).", ""]
    labels = list(CONFIGS)
    lines.append("| scenario | " + " | ".join(labels) + " |")
    lines.append("|---|" + "---|" * len(labels))
    for name in C.DISC_SCENARIOS:
        row = [name]
        for label in labels:
            rec = next((r for r in recs if r["label"] == label and r["scenario"] == name), None)
            if rec is None:
                row.append("not run")
                continue
            v = "yes" if rec["check"].get("verified") else "no"
            row.append(f"{v} / {rec['iterations']} / {rec['status'].split(' ')[0]}")
        lines.append("| " + " | ".join(row) + " |")
    lines.append("| verified | " + " | ".join(
        str(sum(1 for r in recs if r["label"] == label and r["check"].get("verified")))
        for label in labels) + " |")
    lines.append("")
    lines.append("Configurations: " + "; ".join(
        f"{label}: options {opts or '{}'}, formulation {form}"
        for label, (opts, form) in CONFIGS.items()) + ".")
    out = os.path.join(ROOT, "benches", "results", "compare_acados_sweep.md")
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    with open(os.path.splitext(out)[0] + ".json", "w") as fh:
        json.dump({"configs": CONFIGS, "time_limit": T, "wall": wall, "runs": recs}, fh,
                  indent=1, default=float)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
