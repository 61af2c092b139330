"""Plot the scaling benchmarks of `cargo bench --bench solve -- "^scaling"`.

Reads criterion's estimates under target/criterion/scaling_{iteration,solve}/
(N = 50 .. 600) and scaling_obstacles_{iteration,solve}/ (0, 5, 20, 50
obstacles near the route) and writes benches/results/scaling.png, with a
least-squares line through the per-iteration times against N (the cost of
one SCP iteration should grow linearly with N).

    cargo bench --bench solve -- "^scaling"
    .venv/bin/python benches/plot_scaling.py
"""

import json
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def estimates(group: str) -> tuple[np.ndarray, np.ndarray]:
    ns, ts = [], []
    for d in sorted((ROOT / "target" / "criterion" / group).iterdir()):
        f = d / "new" / "estimates.json"
        if d.name.isdigit() and f.exists():
            ns.append(int(d.name))
            ts.append(json.loads(f.read_text())["median"]["point_estimate"] / 1e6)
    order = np.argsort(ns)
    return np.array(ns)[order], np.array(ts)[order]


def panel(ax, group: str, title: str, xlabel: str, fit: bool) -> None:
    """One group's medians against its parameter, labelled, optionally with a line fit."""
    n, t = estimates(group)
    ax.plot(n, t, "o-", label="measured (median)")
    if fit and len(n) >= 2:
        slope, icpt = np.polyfit(n, t, 1)
        ax.plot(n, slope * n + icpt, "--", label=f"linear fit: {slope:.3f} ms per step")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("time (ms)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    ax.legend()
    for x, y in zip(n, t):
        ax.annotate(f"{y:.1f}", (x, y), textcoords="offset points", xytext=(4, -10), fontsize=8)


def main() -> None:
    fig, grid = plt.subplots(2, 2, figsize=(10, 8))
    steps, circles = "N (steps over the same 75 s)", "circles near the route (N = 150)"
    panel(grid[0][0], "scaling_iteration", "one SCP iteration, reference_default", steps, fit=True)
    panel(grid[0][1], "scaling_solve", "whole solve, reference_default", steps, fit=False)
    panel(grid[1][0], "scaling_obstacles_iteration", "one SCP iteration, reference_default + obstacles",
          circles, fit=False)
    panel(grid[1][1], "scaling_obstacles_solve", "whole solve, reference_default + obstacles", circles, fit=False)
    fig.tight_layout()
    out = ROOT / "benches" / "results" / "scaling.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
