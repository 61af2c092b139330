#!/usr/bin/env python3
"""Side-by-side benchmark: boatsqp (SCP, Rust) against the seed paper's solvers.

Issue 6. Every shipped disc-hull scenario is stated once (the `Problem` below:
MODEL.md's dynamics in closed form, forward Euler, fixed start, goal boxes,
input bounds, circle obstacles at every knot, epigraph fuel cost, distance
cost, the paper's initial guess) and solved by

  drake-ipopt   Drake MathematicalProgram (symbolic constraints) + IpoptSolver
  drake-snopt   Drake MathematicalProgram (the same program)      + SnoptSolver
  casadi-ipopt  CasADi Opti + IPOPT (exact Hessian from CasADi's AD)
  ours          boatsqp.solve(scenario, time_limit=T)  (its default guess)
  ours-paper    boatsqp.solve(scenario, time_limit=T, initial_guess=(X0, U0))
                with the very same paper guess arrays the others get
  acados        acados (acados_solver.py): SQP, exact Hessian, HPIPM,
                generated C, soft goal box and clearances (issue 13)

with the same time limit T for all, round-robin within each scenario and
repeat, and every returned trajectory is judged by ONE checker (`verify`,
numpy) so that "verified" means the same for every solver.

Commands (from the repository root, /work/main):

  python3 -m venv .venv-compare
  .venv-compare/bin/pip install -r benches/compare/requirements.txt
  # our module into the same venv (release build; a separate target dir keeps
  # it off the developers' target/):
  CARGO_TARGET_DIR=/tmp/boatsqp-compare-target \
      .venv-compare/bin/maturin build --release -m crates/boat-py/Cargo.toml -o /tmp/boatsqp-wheels
  .venv-compare/bin/pip install --force-reinstall --no-deps /tmp/boatsqp-wheels/boatsqp-*.whl
  # run (writes benches/results/compare.md and compare.json):
  .venv-compare/bin/python benches/compare/compare.py --repeats 1

Options: --repeats R, --time-limit T (30), --solvers a,b,..., --scenarios
name,..., --random COUNT:SEED (the benchmark's random problems too),
--out PATH (markdown; the raw runs go to PATH with .json). acados needs
ACADOS_SOURCE_DIR and its lib/ on LD_LIBRARY_PATH (README.md).
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import platform
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# --------------------------------------------------------------------------
# The problem, stated once
# --------------------------------------------------------------------------

TABLE_I = {
    "mass": 15000.0, "half_length": 8.0, "width": 5.0, "draft": 2.0, "drag_arm": 7.0,
    "c_front": 0.05, "c_side": 0.4, "water_density": 1000.0, "abs_smoothing": 0.1,
}

# Checker tolerances (the brief): the same for every solver.
TOL_DEFECT = 1e-6
TOL_CLEARANCE = 1e-6
TOL_GOAL = 1e-6
TOL_BOUNDS = 1e-9


@dataclass
class Obstacle:
    cx: float
    cy: float
    vx: float
    vy: float
    radius: float


@dataclass
class Problem:
    name: str
    scenario: Dict[str, Any]
    boat: Dict[str, float]
    hull_radius: float
    current: Dict[str, Any]
    start: np.ndarray
    goal: List[Optional[float]]
    tol: np.ndarray
    N: int
    dt: float
    thrust: float
    thrust_angle: float
    obstacles: List[Obstacle]
    clearance: float
    fuel: float
    distance: float
    # Free final time (free_time.py): one dt for all steps in [min_dt, max_dt]
    # (then `dt` is the scenario's, the starting value), cost time_weight * N dt.
    min_dt: Optional[float] = None
    max_dt: Optional[float] = None
    time_weight: float = 0.0

    @property
    def free_time(self) -> bool:
        return self.min_dt is not None

    def times(self, dt: Optional[float] = None) -> np.ndarray:
        return (self.dt if dt is None else dt) * np.arange(self.N + 1)

    def keep_out(self, o: Obstacle) -> float:
        """Centre distance the knots must keep from obstacle o."""
        return o.radius + self.hull_radius + self.clearance


class Unsupported(Exception):
    pass


SUPPORTED_CURRENTS = ("none", "uniform", "whirlpool", "vortex")


def load_problem(path: str, free_time: bool = False) -> Problem:
    with open(path) as fh:
        sc = json.load(fh)
    name = sc.get("name") or os.path.splitext(os.path.basename(path))[0]
    return problem_from_scenario(sc, name, free_time)


def problem_from_scenario(sc: Dict[str, Any], name: str, free_time: bool = False) -> Problem:
    """The Problem of scenario dict sc. Free final time (horizon.free_time) and a
    time cost are accepted only with free_time=True (the free-time mode)."""
    hull = sc.get("hull", {"shape": "disc"})
    boat = dict(TABLE_I)
    boat.update(sc.get("boat", {}))
    if hull.get("shape", "disc") != "disc":
        raise Unsupported(f"hull shape {hull.get('shape')!r} (only disc hulls are compared)")
    hull_radius = float(hull.get("radius", boat["width"] / 2.0))
    current = sc.get("current", {"kind": "none"})
    if current.get("kind", "none") not in SUPPORTED_CURRENTS:
        raise Unsupported(f"current kind {current.get('kind')!r}")
    hz = sc["horizon"]
    if "free_time" in hz and not free_time:
        raise Unsupported("free final time")
    ft = hz.get("free_time")
    lim = sc.get("limits", {})
    obstacles = []
    for o in sc.get("obstacles", []):
        if o.get("shape") != "circle" or "path" in o:
            raise Unsupported(f"obstacle {o.get('shape')} (only circles with constant velocity)")
        v = o.get("velocity", [0.0, 0.0])
        obstacles.append(Obstacle(float(o["center"][0]), float(o["center"][1]),
                                  float(v[0]), float(v[1]), float(o["radius"])))
    costs = sc.get("costs", {})
    if costs.get("time", 0.0) and not ft:
        raise Unsupported("time cost")
    for k in costs:
        if k not in ("fuel", "distance", "time"):
            raise Unsupported(f"cost {k!r}")
    return Problem(
        name=name, scenario=sc, boat=boat, hull_radius=hull_radius, current=current,
        start=np.array(sc["start"], dtype=float),
        goal=[None if g is None else float(g) for g in sc["goal"]],
        tol=np.array(sc.get("goal_tolerance", [0.0] * 6), dtype=float),
        N=int(hz["steps"]), dt=float(hz["dt"]),
        thrust=float(lim.get("thrust", 10000.0)),
        thrust_angle=float(lim.get("thrust_angle", 2 * math.pi / 5)),
        obstacles=obstacles, clearance=float(sc.get("clearance", 0.0)),
        fuel=float(costs.get("fuel", 0.0)), distance=float(costs.get("distance", 0.0)),
        min_dt=None if not ft else float(ft["min_dt"]),
        max_dt=None if not ft else float(ft["max_dt"]),
        time_weight=float(costs.get("time", 0.0)),
    )


# MODEL.md in closed form, generic over the math library L (numpy, casadi,
# pydrake.symbolic): L.sin, L.cos, L.sqrt.
def current_generic(cur: Dict[str, Any], x, y, t, L):
    kind = cur.get("kind", "none")
    if kind == "none":
        return 0.0 * x, 0.0 * y
    if kind == "uniform":
        return float(cur.get("vx", 0.0)) + 0.0 * x, float(cur.get("vy", 0.0)) + 0.0 * y
    c = cur.get("center", [0.0, 0.0])
    s = float(cur.get("scale", 1.0))
    X = x - float(c[0])
    Y = y - float(c[1])
    r1 = L.sqrt(X * X + Y * Y) + 1.0
    if kind == "whirlpool":
        return s * (-Y) / r1, s * (-X - Y) / r1
    if kind == "vortex":
        return s * (-Y) / r1, s * X / r1
    raise Unsupported(kind)


def dynamics_generic(P: Problem, s, u, t, L):
    b = P.boat
    m, l, w, h, d = b["mass"], b["half_length"], b["width"], b["draft"], b["drag_arm"]
    cf, cs, rho, eps = b["c_front"], b["c_side"], b["water_density"], b["abs_smoothing"]
    x, y, th, vx, vy, om = s[0], s[1], s[2], s[3], s[4], s[5]
    F, de = u[0], u[1]
    c = L.cos(th)
    sn = L.sin(th)
    c2 = c * c
    s2 = sn * sn
    Ay = w * h * c2 + 2 * l * h * s2
    Ax = w * h * s2 + 2 * l * h * c2
    Cy = cf * c2 + cs * s2
    Cx = cf * s2 + cs * c2
    cx, cy = current_generic(P.current, x, y, t, L)
    rx = vx - cx
    ry = vy - cy
    Fdx = -0.5 * rho * Cx * Ax * rx * L.sqrt(rx * rx + eps)
    Fdy = -0.5 * rho * Cy * Ay * ry * L.sqrt(ry * ry + eps)
    tau = -0.25 * rho * cs * h * l ** 4 * om * L.sqrt(om * om + eps)
    inertia = m * ((2 * l) ** 2 + w ** 2) / 12.0
    return [
        vx,
        vy,
        om,
        (F * L.sin(th + de) + Fdx) / m,
        (F * L.cos(th + de) + Fdy) / m,
        (-F * l * L.sin(de) + d * (Fdx * c - Fdy * sn) + tau) / inertia,
    ]


class NumpyLib:
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def paper_guess(P: Problem) -> Tuple[np.ndarray, np.ndarray]:
    """Section IV-A: straight line start->goal in x, y; a constant heading that
    points at the goal; constant velocity (goal - start)/(N dt); omega 0;
    F = 0; thrust angle = -(turn from the start heading to the goal
    direction) over the first 10 steps, -(turn from the goal direction to the
    goal heading) over the last 10, 0 between (clipped to the limit).
    Knot 0 is the start itself (it is fixed by a constraint anyway)."""
    N, T = P.N, P.N * P.dt
    s = P.start
    gx = s[0] if P.goal[0] is None else P.goal[0]
    gy = s[1] if P.goal[1] is None else P.goal[1]
    gth = P.goal[2]
    heading = math.atan2(gx - s[0], gy - s[1])  # theta from +y toward +x
    lam = np.linspace(0.0, 1.0, N + 1)
    X = np.zeros((N + 1, 6))
    X[:, 0] = s[0] + lam * (gx - s[0])
    X[:, 1] = s[1] + lam * (gy - s[1])
    X[:, 2] = heading
    X[:, 3] = (gx - s[0]) / T
    X[:, 4] = (gy - s[1]) / T
    X[:, 5] = 0.0
    X[0] = s
    U = np.zeros((N, 2))
    k = min(10, N)
    U[:k, 1] = -wrap(heading - s[2])
    if gth is not None:
        U[N - k:, 1] = -wrap(gth - heading)
    U[:, 1] = np.clip(U[:, 1], -P.thrust_angle, P.thrust_angle)
    return X, U


# --------------------------------------------------------------------------
# The checker (numpy, vectorized over knots; written apart from the solvers'
# model above and cross-checked against both it and boatsqp.dynamics)
# --------------------------------------------------------------------------

def _check_current(cur, x, y):
    kind = cur.get("kind", "none")
    if kind == "none":
        return np.zeros_like(x), np.zeros_like(y)
    if kind == "uniform":
        return np.full_like(x, cur.get("vx", 0.0)), np.full_like(y, cur.get("vy", 0.0))
    x0, y0 = cur.get("center", [0.0, 0.0])
    sc = cur.get("scale", 1.0)
    X, Y = x - x0, y - y0
    r1 = np.hypot(X, Y) + 1.0
    if kind == "whirlpool":
        return -sc * Y / r1, -sc * (X + Y) / r1
    if kind == "vortex":
        return -sc * Y / r1, sc * X / r1
    raise Unsupported(kind)


def check_f(P: Problem, S: np.ndarray, U: np.ndarray, t: np.ndarray) -> np.ndarray:
    """f for rows of states S (n,6), inputs U (n,2) at times t (n,)."""
    b = P.boat
    m, l, w, h, d = (b[k] for k in ("mass", "half_length", "width", "draft", "drag_arm"))
    cf, cs, rho, eps = (b[k] for k in ("c_front", "c_side", "water_density", "abs_smoothing"))
    th, vx, vy, om = S[:, 2], S[:, 3], S[:, 4], S[:, 5]
    F, de = U[:, 0], U[:, 1]
    c, s = np.cos(th), np.sin(th)
    area_x = h * (w * s ** 2 + 2 * l * c ** 2)
    area_y = h * (w * c ** 2 + 2 * l * s ** 2)
    coef_x = cf * s ** 2 + cs * c ** 2
    coef_y = cf * c ** 2 + cs * s ** 2
    ux, uy = _check_current(P.current, S[:, 0], S[:, 1])
    rx, ry = vx - ux, vy - uy
    drag_x = -0.5 * rho * coef_x * area_x * rx * np.sqrt(rx ** 2 + eps)
    drag_y = -0.5 * rho * coef_y * area_y * ry * np.sqrt(ry ** 2 + eps)
    tau_w = -0.25 * rho * cs * h * l ** 4 * om * np.sqrt(om ** 2 + eps)
    inertia = m * (4 * l * l + w * w) / 12
    out = np.empty_like(S)
    out[:, 0], out[:, 1], out[:, 2] = vx, vy, om
    out[:, 3] = (F * np.sin(th + de) + drag_x) / m
    out[:, 4] = (F * np.cos(th + de) + drag_y) / m
    out[:, 5] = (-F * l * np.sin(de) + d * (drag_x * c - drag_y * s) + tau_w) / inertia
    return out


def problem_cost(P: Problem, X: np.ndarray, U: np.ndarray, dt: Optional[float] = None) -> float:
    """time * N dt + fuel * sum_k dt |F_k| + distance * sum_{k<N} dt (vx_k^2 + vy_k^2)
    (exact |F|; the time term only with a time weight, i.e. free final time)."""
    dt = P.dt if dt is None else dt
    return float(P.fuel * dt * np.abs(U[:, 0]).sum()
                 + P.distance * dt * (X[:-1, 3] ** 2 + X[:-1, 4] ** 2).sum()
                 + (P.time_weight * P.N * dt if P.time_weight else 0.0))


def verify(P: Problem, X, U, dt: Optional[float] = None) -> Dict[str, Any]:
    """Judge (X, U) at step dt (default: the scenario's). With free final time
    the dt returned by the solver must be given, and must lie in [min_dt, max_dt]."""
    out: Dict[str, Any] = {"verified": False, "violations": []}
    if X is None or U is None:
        out["violations"].append("no trajectory")
        return out
    if P.free_time and dt is None:
        out["violations"].append("no dt")
        return out
    dt = P.dt if dt is None else float(dt)
    if not math.isfinite(dt):
        out["violations"].append("non-finite dt")
        return out
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    if X.shape != (P.N + 1, 6) or U.shape != (P.N, 2):
        out["violations"].append(f"shapes {X.shape} {U.shape}")
        return out
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U))):
        out["violations"].append("non-finite values")
        return out
    v = out["violations"]
    if P.free_time:
        out["dt"] = dt
        out["duration"] = P.N * dt
        dt_excess = max(P.min_dt - dt, dt - P.max_dt)
        out["dt_excess"] = dt_excess
        if dt_excess > TOL_BOUNDS:
            v.append(f"dt {dt:.6g} outside [{P.min_dt:g}, {P.max_dt:g}]")
    t = P.times(dt)
    defect = X[1:] - X[:-1] - dt * check_f(P, X[:-1], U, t[:-1])
    out["max_defect"] = float(np.abs(defect).max())
    if out["max_defect"] > TOL_DEFECT:
        v.append(f"defect {out['max_defect']:.1e}")
    start_err = float(np.abs(X[0] - P.start).max())
    if start_err > TOL_BOUNDS:
        v.append(f"start off by {start_err:.1e}")
    goal_excess = 0.0
    for i, g in enumerate(P.goal):
        if g is not None:
            goal_excess = max(goal_excess, abs(X[-1, i] - g) - P.tol[i])
    out["goal_excess"] = goal_excess
    if goal_excess > TOL_GOAL:
        v.append(f"goal missed by {goal_excess:.1e}")
    bnd = max(float(np.abs(U[:, 0]).max()) - P.thrust,
              float(np.abs(U[:, 1]).max()) - P.thrust_angle)
    out["bound_excess"] = bnd
    if bnd > TOL_BOUNDS:
        v.append(f"input bound exceeded by {bnd:.1e}")
    # clearance: centre distance minus keep-out distance, per knot and obstacle
    min_margin = math.inf
    min_gap = math.inf   # hull-to-obstacle distance (what "min clearance" reports)
    for o in P.obstacles:
        dist = np.hypot(X[:, 0] - (o.cx + o.vx * t), X[:, 1] - (o.cy + o.vy * t))
        min_margin = min(min_margin, float((dist - P.keep_out(o)).min()))
        min_gap = min(min_gap, float((dist - o.radius - P.hull_radius).min()))
    out["min_clearance"] = None if not P.obstacles else min_gap
    if P.obstacles and min_margin < -TOL_CLEARANCE:
        v.append(f"clearance violated by {-min_margin:.1e}")
    out["cost"] = problem_cost(P, X, U, dt)
    out["verified"] = not v
    return out


def crosscheck_model(P: Problem, boatsqp_mod) -> float:
    """Max relative difference over random points between the checker's f,
    the solvers' f (dynamics_generic) and boatsqp.dynamics."""
    rng = np.random.default_rng(6)
    n = 50
    S = np.column_stack([rng.uniform(-60, 60, n), rng.uniform(-60, 60, n), rng.uniform(-4, 4, n),
                         rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-0.5, 0.5, n)])
    U = np.column_stack([rng.uniform(-P.thrust, P.thrust, n),
                         rng.uniform(-P.thrust_angle, P.thrust_angle, n)])
    t = rng.uniform(0, P.N * P.dt, n)
    a = check_f(P, S, U, t)
    worst = 0.0
    for i in range(n):
        g = np.array([float(v) for v in dynamics_generic(P, S[i], U[i], t[i], NumpyLib)])
        refs = [g]
        if boatsqp_mod is not None:
            refs.append(np.asarray(boatsqp_mod.dynamics(S[i], U[i], boat=P.boat,
                                                        current=P.current, t=float(t[i]))))
        for r in refs:
            worst = max(worst, float(np.max(np.abs(r - a[i]) / (1.0 + np.abs(a[i])))))
    return worst


# --------------------------------------------------------------------------
# Solvers
# --------------------------------------------------------------------------

@dataclass
class Run:
    scenario: str
    solver: str
    repeat: int
    status: str = ""
    solver_success: bool = False
    time: float = float("nan")
    cpu: float = float("nan")
    iterations: Optional[int] = None
    dt: Optional[float] = None  # the step the solver returned (free final time)
    X: Optional[np.ndarray] = None
    U: Optional[np.ndarray] = None
    error: Optional[str] = None
    check: Dict[str, Any] = field(default_factory=dict)
    # solver-specific facts (acados: setup_time = code generation + compilation,
    # time_tot = acados' own solve time, max_slack, residuals, acados_cost)
    extra: Dict[str, Any] = field(default_factory=dict)


def ipopt_options(T: float) -> Dict[str, Any]:
    # The same IPOPT options for Drake and CasADi. Tolerances put IPOPT's
    # own "converged" inside the checker's 1e-6 (constraint violation is
    # absolute, unscaled). honor_original_bounds (default "no" since IPOPT
    # 3.14) projects the returned point back into the bounds IPOPT relaxes by
    # bound_relax_factor (1e-8 relative): without it a converged point may
    # exceed |delta| <= 2 pi / 5 by ~1e-8, beyond the checker's 1e-9.
    return {
        "honor_original_bounds": "yes",
        "tol": 1e-8,
        "constr_viol_tol": 1e-7,
        "acceptable_constr_viol_tol": 1e-7,
        "max_iter": 100000,
        "max_wall_time": float(T),
    }


def build_drake(P: Problem, X0, U0):
    from pydrake.math import eq
    from pydrake.solvers import MathematicalProgram
    import pydrake.symbolic as sym

    class DL:
        sin = staticmethod(sym.sin)
        cos = staticmethod(sym.cos)
        sqrt = staticmethod(sym.sqrt)

    prog = MathematicalProgram()
    N, dt = P.N, P.dt
    X = prog.NewContinuousVariables(N + 1, 6, "x")
    U = prog.NewContinuousVariables(N, 2, "u")
    t = P.times()
    for k in range(N):
        fk = dynamics_generic(P, X[k], U[k], t[k], DL)
        prog.AddConstraint(eq(X[k + 1], np.array([X[k][i] + dt * fk[i] for i in range(6)])))
    prog.AddBoundingBoxConstraint(P.start, P.start, X[0])
    for i, g in enumerate(P.goal):
        if g is not None:
            prog.AddBoundingBoxConstraint(g - P.tol[i], g + P.tol[i], X[N, i])
    prog.AddBoundingBoxConstraint(-P.thrust, P.thrust, U[:, 0])
    prog.AddBoundingBoxConstraint(-P.thrust_angle, P.thrust_angle, U[:, 1])
    for o in P.obstacles:
        R2 = P.keep_out(o) ** 2
        for k in range(N + 1):
            ex = X[k, 0] - (o.cx + o.vx * t[k])
            ey = X[k, 1] - (o.cy + o.vy * t[k])
            prog.AddConstraint(ex * ex + ey * ey >= R2)
    if P.fuel > 0:
        S = prog.NewContinuousVariables(N, "s")
        for k in range(N):
            prog.AddLinearConstraint(S[k] - U[k, 0] >= 0)
            prog.AddLinearConstraint(S[k] + U[k, 0] >= 0)
        prog.AddLinearCost(P.fuel * dt * np.ones(N), 0.0, S)
        prog.SetInitialGuess(S, np.abs(U0[:, 0]))
    if P.distance > 0:
        vv = X[:N, 3:5].reshape(-1)
        prog.AddQuadraticCost(2 * P.distance * dt * np.eye(2 * N), np.zeros(2 * N), vv,
                              is_convex=True)
    prog.SetInitialGuess(X, X0)
    prog.SetInitialGuess(U, U0)
    return prog, X, U


def solve_drake(P: Problem, which: str, T: float, X0, U0, run: Run,
                on_start: Optional[Callable[[], None]] = None) -> None:
    from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions

    prog, Xv, Uv = build_drake(P, X0, U0)
    opts = SolverOptions()
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "solver.log")
        if which == "ipopt":
            solver = IpoptSolver()
            sid = solver.solver_id()
            for k, v in ipopt_options(T).items():
                opts.SetOption(sid, k, v)
            opts.SetOption(sid, "print_level", 0)
            opts.SetOption(sid, "output_file", log)
            opts.SetOption(sid, "file_print_level", 3)
        else:
            solver = SnoptSolver()
            sid = solver.solver_id()
            opts.SetOption(sid, "Time limit", float(T))
            opts.SetOption(sid, "Major iterations limit", 100000)
            opts.SetOption(sid, "Iterations limit", 10000000)
            opts.SetOption(sid, "Major feasibility tolerance", 1e-7)
            opts.SetOption(sid, "Print file", log)
            opts.SetOption(sid, "Major print level", 1)
        if on_start is not None:
            on_start()
        t0, c0 = time.perf_counter(), time.process_time()
        res = solver.Solve(prog, None, opts)
        run.time = time.perf_counter() - t0
        run.cpu = time.process_time() - c0
        run.solver_success = bool(res.is_success())
        det = res.get_solver_details()
        text = open(log, errors="replace").read() if os.path.exists(log) else ""
    if which == "ipopt":
        m = re.search(r"Number of Iterations\.*:\s*(\d+)", text)
        run.iterations = int(m.group(1)) if m else None
        m = re.search(r"EXIT: (.*)", text)
        run.status = (m.group(1).strip() if m else f"ipopt status {det.status}")
    else:
        m = re.findall(r"No\. of major iterations\s+(\d+)", text)
        run.iterations = int(m[-1]) if m else None
        m = re.findall(r"SNOPTC?\s+EXIT\s+\d+\s+--\s+(.*)", text)
        run.status = f"info {det.info}" + (f": {m[-1].strip()}" if m else "")
    run.X = res.GetSolution(Xv)
    run.U = res.GetSolution(Uv)


def build_casadi(P: Problem, X0, U0):
    """CasADi Opti of P from the guess (X0, U0). Fixed time: dt is P.dt. Free
    final time: dt is one Opti variable for every step, bounded to
    [min_dt, max_dt] and started at P.dt, t_k = k dt in the dynamics and the
    obstacles' positions, and the cost gains time_weight * N dt (the fuel and
    distance terms keep their dt factor, now a variable)."""
    import casadi as ca

    N = P.N
    xs = ca.SX.sym("x", 6)
    us = ca.SX.sym("u", 2)
    ts = ca.SX.sym("t")
    f = ca.Function("f", [xs, us, ts], [ca.vertcat(*dynamics_generic(P, xs, us, ts, ca))])
    opti = ca.Opti()
    X = opti.variable(6, N + 1)
    U = opti.variable(2, N)
    if P.free_time:
        dt = opti.variable()
        opti.subject_to(opti.bounded(P.min_dt, dt, P.max_dt))
        opti.set_initial(dt, P.dt)
        t = [k * dt for k in range(N + 1)]
        k_row = ca.DM(np.arange(N + 1, dtype=float)).T
    else:
        dt = P.dt
        t = P.times()
    for k in range(N):
        opti.subject_to(X[:, k + 1] == X[:, k] + dt * f(X[:, k], U[:, k], t[k]))
    opti.subject_to(X[:, 0] == P.start)
    for i, g in enumerate(P.goal):
        if g is not None:
            if P.tol[i] == 0:
                opti.subject_to(X[i, N] == g)
            else:
                opti.subject_to(opti.bounded(g - P.tol[i], X[i, N], g + P.tol[i]))
    opti.subject_to(opti.bounded(-P.thrust, U[0, :], P.thrust))
    opti.subject_to(opti.bounded(-P.thrust_angle, U[1, :], P.thrust_angle))
    for o in P.obstacles:
        if P.free_time:
            cx = o.cx + o.vx * dt * k_row
            cy = o.cy + o.vy * dt * k_row
        else:
            cx = ca.DM(o.cx + o.vx * t).T
            cy = ca.DM(o.cy + o.vy * t).T
        opti.subject_to((X[0, :] - cx) ** 2 + (X[1, :] - cy) ** 2 >= P.keep_out(o) ** 2)
    J = 0
    if P.time_weight > 0:
        J = J + P.time_weight * N * dt
    if P.fuel > 0:
        S = opti.variable(1, N)
        opti.subject_to(S - U[0, :] >= 0)
        opti.subject_to(S + U[0, :] >= 0)
        J = J + P.fuel * dt * ca.sum2(S)
        opti.set_initial(S, np.abs(U0[:, 0])[None, :])
    if P.distance > 0:
        J = J + P.distance * dt * (ca.sumsqr(X[3, :N]) + ca.sumsqr(X[4, :N]))
    opti.minimize(J)
    opti.set_initial(X, X0.T)
    opti.set_initial(U, U0.T)
    return opti, X, U, dt


def solve_casadi(P: Problem, T: float, X0, U0, run: Run) -> None:
    opti, X, U, dt = build_casadi(P, X0, U0)
    popts = {"print_level": 0, "sb": "yes"}
    popts.update(ipopt_options(T))
    # detect_simple_bounds: pure variable bounds (start, goal, inputs, dt) go to
    # IPOPT as variable bounds, as Drake passes its bounding-box constraints.
    opti.solver("ipopt", {"print_time": False, "detect_simple_bounds": True}, popts)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        sol = opti.solve()
        run.time = time.perf_counter() - t0
        run.cpu = time.process_time() - c0
        val = sol.value
    except RuntimeError as e:  # IPOPT did not succeed: take its last point
        run.time = time.perf_counter() - t0
        run.cpu = time.process_time() - c0
        val = opti.debug.value
        run.error = str(e).splitlines()[-1][:200] if str(e) else None
    run.X = np.array(val(X)).T
    run.U = np.array(val(U)).T
    if P.free_time:
        run.dt = float(val(dt))
    st = opti.stats()
    run.solver_success = bool(st.get("success", False))
    run.status = str(st.get("return_status", ""))
    run.iterations = int(st["iter_count"]) if "iter_count" in st else None


def solve_ours(P: Problem, T: float, X0, U0, run: Run, paper_guess_too: bool) -> None:
    import boatsqp

    kw: Dict[str, Any] = {"time_limit": float(T)}
    if paper_guess_too:
        kw["initial_guess"] = (np.ascontiguousarray(X0), np.ascontiguousarray(U0))
        if P.free_time and hasattr(boatsqp, "Result"):
            # A (states, inputs) pair carries no dt, and boatsqp would start a
            # free-time solve from a dt of its own; a Result carries its dt, so
            # the paper's arrays go in as a Result at the scenario's dt (the
            # start IPOPT gets). Only dt, states and inputs are read from it.
            kw["initial_guess"] = boatsqp.Result.from_dict({
                "name": P.name, "status": "converged", "success": False,
                "message": "the paper's guess", "dt": P.dt, "times": P.times().tolist(),
                "states": X0.tolist(), "inputs": U0.tolist(), "iterations": 0,
                "solve_time": 0.0, "cost": 0.0, "max_defect": 0.0, "min_clearance": None,
                "diagnosis": [], "history": []})
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        r = boatsqp.solve(P.scenario, **kw)
    except boatsqp.ScenarioError as e:
        # A boatsqp without the free-time core rejects horizon.free_time and
        # costs.time: record "not supported" (no trajectory), not a crash.
        msg = str(e)
        if P.free_time and ("not supported" in msg or "free_time" in msg
                            or "costs.time" in msg):
            run.time = time.perf_counter() - t0
            run.cpu = time.process_time() - c0
            run.status = "not supported"
            run.error = msg[:300]
            return
        raise
    run.time = time.perf_counter() - t0
    run.cpu = time.process_time() - c0
    run.solver_success = bool(r.success)
    run.status = str(r.status)
    run.iterations = int(r.iterations)
    run.X = np.asarray(r.states)
    run.U = np.asarray(r.inputs)
    if P.free_time:
        run.dt = float(r.dt)


SNOPT_GRACE = 1.0  # seconds past T before the SNOPT child is killed


def solve_drake_snopt_limited(P: Problem, T: float, X0, U0, run: Run) -> None:
    """Drake's SNOPT (7.4-1.2) accepts but does not enforce "Time limit":
    run it in a forked child and kill the child at T + SNOPT_GRACE seconds
    after the solve starts. A killed run returns no trajectory (status
    "killed at time limit")."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    rx, tx = ctx.Pipe(duplex=False)
    started = ctx.Event()

    def child() -> None:
        r = Run(run.scenario, run.solver, run.repeat)
        try:
            solve_drake(P, "snopt", T, X0, U0, r, on_start=started.set)
        except Exception as e:  # noqa: BLE001
            r.error = f"{type(e).__name__}: {e}"[:300]
        tx.send((r.status, r.solver_success, r.time, r.cpu, r.iterations, r.X, r.U, r.error))
        tx.close()

    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    # The child builds the program (about 0.3 s) and then signals Solve().
    started.wait(120)
    t0 = time.perf_counter()
    deadline = t0 + T + SNOPT_GRACE
    got = None
    while time.perf_counter() < deadline:
        if rx.poll(0.05):
            got = rx.recv()
            break
        if not proc.is_alive() and not rx.poll(0):
            break
    if got is None:
        proc.kill()
        proc.join()
        run.time = time.perf_counter() - t0
        run.status = f"killed at time limit (+{SNOPT_GRACE:g} s)"
        return
    proc.join()
    (run.status, run.solver_success, run.time, run.cpu, run.iterations, run.X, run.U,
     run.error) = got


def solve_acados(P: Problem, T: float, X0, U0, run: Run) -> None:
    """acados (acados_solver.py): SQP, exact Hessian, HPIPM, generated C."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import acados_solver

    acados_solver.solve_acados(P, T, X0, U0, run, sys.modules[__name__])


SOLVERS: Dict[str, Callable[[Problem, float, Any, Any, Run], None]] = {
    "drake-ipopt": lambda P, T, X0, U0, run: solve_drake(P, "ipopt", T, X0, U0, run),
    "drake-snopt": solve_drake_snopt_limited,
    "casadi-ipopt": solve_casadi,
    "ours": lambda P, T, X0, U0, run: solve_ours(P, T, X0, U0, run, False),
    "ours-paper": lambda P, T, X0, U0, run: solve_ours(P, T, X0, U0, run, True),
    "acados": solve_acados,
}

DISC_SCENARIOS = [
    "reference_default", "fig4_uniform", "fig4_vortex", "fig4_whirlpool",
    "fig6_upstream_slalom", "fig7_slip_docking", "moving_crossing", "distance_obstacles",
    "crossing_uniform", "crossing_whirlpool", "fuel_whirlpool",
]


# --------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------

def machine() -> str:
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = "?"
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal"):
                mem = f"{int(line.split()[1]) / 2**20:.0f} GiB"
    except OSError:
        pass
    return f"nproc {os.cpu_count()}, {cpu}, {mem}, {platform.platform()}, Python {platform.python_version()}"


def loadavg() -> str:
    try:
        return " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "?"


def fmt(v, spec) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def versions(boatsqp_source: Optional[str] = None, acados_source: Optional[str] = None) -> str:
    from importlib import metadata

    out = []
    for dist in ("drake", "casadi", "numpy", "boatsqp", "acados_template"):
        try:
            out.append(f"{dist} {metadata.version(dist)}")
        except metadata.PackageNotFoundError:
            out.append(f"{dist} not installed")
    try:
        rev = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--", "crates", "src"],
                               capture_output=True, text=True).stdout.strip()
        out.append(f"repo HEAD {rev}" + (" (crates/ has uncommitted edits)" if dirty else ""))
    except OSError:
        pass
    if boatsqp_source:
        out.append(f"boatsqp built from {boatsqp_source}")
    if acados_source:
        out.append(f"acados built from {acados_source}")
    return ", ".join(out)


def report(runs: List[Run], problems: Dict[str, Problem], solvers: Sequence[str],
           skipped: Dict[str, str], meta: Dict[str, Any]) -> str:
    lines = []
    lines.append("# Side-by-side: boatsqp against Drake (IPOPT, SNOPT)"
                 + (", CasADi (IPOPT) and acados (SQP, HPIPM)" if "acados" in solvers
                    else " and CasADi (IPOPT)"))
    lines.append("")
    lines.append(f"Regenerate (from the repository root): `{meta['command']}`")
    lines.append("")
    lines.append(f"Machine: {meta['machine']}. Other jobs ran on it concurrently (load average "
                 f"{meta.get('load_start', '?')} at the start, {meta.get('load_end', '?')} at the "
                 "end): timings are noisy; cpu / time shows the share of a core a solve got.")
    lines.append(f"Software: {meta['versions']}.")
    lines.append(f"Time limit {meta['time_limit']:g} s for every solver; {meta['repeats']} "
                 "repeat(s), solvers round-robin within each scenario (order rotated each "
                 f"repeat); total wall time {meta.get('wall', float('nan')) / 60:.1f} min.")
    lines.append("")
    lines.append("Verified = the one checker in compare.py accepts the returned trajectory: max "
                 f"forward-Euler defect <= {TOL_DEFECT:g} over all knots and components, every "
                 f"knot's clearance >= -{TOL_CLEARANCE:g} m, goal within tolerance + {TOL_GOAL:g}, "
                 f"start and input bounds within {TOL_BOUNDS:g}; the column gives verified "
                 "repeats / repeats and, if not verified, what failed. Time = median wall clock "
                 "of the solve call over the repeats (Drake: `Solve()`; CasADi: `opti.solve()`, "
                 "which includes building its nlpsol; ours: `boatsqp.solve`), problem "
                 "construction excluded; cpu = process CPU time of the same call. Cost, defect "
                 "and clearance are the checker's, from the last repeat (cost: fuel * sum dt |F| "
                 "+ distance * sum dt (vx^2+vy^2), exact |F|). Min clearance = smallest "
                 "hull-to-obstacle distance over knots (the scenario's clearance margin is kept "
                 "on top). Speedup = that solver's median time / the median time of `ours` "
                 "(default guess) or of `ours-paper` (the paper's guess, as the others get), "
                 "where both are verified in every repeat.")
    lines.append("")
    lines.append("| scenario | solver | verified | status (last) | time (s) | cpu (s) | iterations | "
                 "cost | max defect | min clearance (m) | speedup of ours | speedup of ours-paper |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    summary = {s: [0, 0] for s in solvers}
    for name, P in problems.items():
        ref: Dict[str, Optional[float]] = {}
        for o in ("ours", "ours-paper"):
            ors = [r for r in runs if r.scenario == name and r.solver == o]
            ok = bool(ors) and all(r.check.get("verified") for r in ors)
            ref[o] = statistics.median([r.time for r in ors]) if ok else None
        for s in solvers:
            st = run_stats(runs, name, s)
            if st is None:
                continue
            rs, nver, last, med, cpu, it = st
            summary[s][0] += nver
            summary[s][1] += len(rs)
            c = last.check
            speeds = []
            for o in ("ours", "ours-paper"):
                t_o = ref[o]
                if not s.startswith("ours") and nver == len(rs) and t_o:
                    speeds.append(f"{med / t_o:.1f}x")
                else:
                    speeds.append("-")
            status = last.status if not last.error or last.status else f"error: {last.error}"
            status = status.replace("|", "/")[:60]
            viol = "" if c.get("verified") else (" (" + "; ".join(c.get("violations", []))[:70] + ")")
            lines.append(
                f"| {name} | {s} | {nver}/{len(rs)}{viol} | {status} | {fmt(med, '.2f')} | "
                f"{fmt(cpu, '.2f')} | "
                f"{it if it is not None else '-'} | {fmt(c.get('cost'), '.4g')} | "
                f"{fmt(c.get('max_defect'), '.1e')} | {fmt(c.get('min_clearance'), '.3f')} | "
                f"{speeds[0]} | {speeds[1]} |")
    lines.append("")
    lines.append("Verified runs per solver: " + ", ".join(
        f"{s} {v}/{n}" for s, (v, n) in summary.items()) + ".")
    if skipped:
        lines.append("")
        lines.append("Skipped: " + "; ".join(f"{k} ({v})" for k, v in skipped.items()) + ".")
    if "acados" in solvers:
        lines.extend(acados_report(runs, problems))
    lines.append("")
    lines.append("Problem statement (identical for all solvers; see compare.py `Problem`, "
                 "`dynamics_generic`, `build_drake`, `solve_casadi`): MODEL.md dynamics in closed "
                 "form, forward Euler at t_k = k dt, x_0 = start, |x_N[i] - goal[i]| <= tol[i] as "
                 "bounds, |F| <= thrust and |delta| <= thrust_angle as bounds, per knot and circle "
                 "obstacle (centre + velocity t_k) (x-cx)^2 + (y-cy)^2 >= (r_obs + r_hull + "
                 "clearance)^2 (the squared form of the distance constraint), fuel cost by an "
                 "epigraph s_k >= +-F_k (exact |F| at the optimum), distance cost as a convex "
                 "quadratic. Initial guess: the paper's (Sec. IV-A) straight line, for Drake, "
                 "CasADi and `ours-paper`; `ours` uses boatsqp's default `auto` guess. Ours "
                 "additionally keeps the swept hull clear between knots (a stricter problem). "
                 "Drake's IPOPT uses a limited-memory Hessian (Drake supplies no second "
                 "derivatives); CasADi's IPOPT the exact one. IPOPT options (both): tol 1e-8, "
                 "constr_viol_tol 1e-7, acceptable_constr_viol_tol 1e-7, max_iter 1e5, "
                 "max_wall_time T, honor_original_bounds yes; CasADi with detect_simple_bounds, so that "
                 "start, goal and input bounds reach IPOPT as variable bounds, as Drake's do. SNOPT: Time limit T, Major iterations limit 1e5, Iterations "
                 "limit 1e7, Major feasibility tolerance 1e-7, other options Drake's defaults; "
                 "Drake's SNOPT 7.4-1.2 does not enforce its Time limit, so it runs in a forked "
                 "child killed at T + 1 s (a killed run returns no trajectory; its iteration "
                 "count is not available, Drake's SNOPT writes no iteration log).")
    return "\n".join(lines) + "\n"


def acados_report(runs: List[Run], problems: Dict[str, Problem]) -> List[str]:
    """acados' own figures: code generation + compilation apart from the solve."""
    rs = [r for r in runs if r.solver == "acados"]
    if not rs:
        return []
    ex = next((r.extra for r in rs if r.extra.get("formulation")), {})
    out = ["", "## acados", "",
           "acados (acados_solver.py): SQP with exact Hessians, HPIPM (partial condensing), "
           "generated C, from the paper's guess; end box and clearances soft (l1 slack "
           "penalties), judged hard by the checker. Options: "
           + ", ".join(f"{k} {v}" for k, v in ex.get("options", {}).items())
           + "; formulation: " + ", ".join(f"{k} {v}" for k, v in ex.get("formulation", {}).items())
           + (f"; overrides {ex['option_overrides']}" if ex.get("option_overrides") else "")
           + ". solve = wall clock of `AcadosOcpSolver.solve()`; acados time_tot = acados' own "
           "timer of the same call; setup = code generation + compilation + loading, once per "
           "scenario (not in solve). Max slack = largest soft-constraint slack acados "
           "returned (0 when the soft constraints hold as hard ones).", "",
           "| scenario | repeat | status | SQP iterations | solve (s) | acados time_tot (s) | "
           "setup (s) | verified | cost | max slack | residuals (stat, eq, ineq, comp) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rs:
        c, e = r.check, r.extra
        res = e.get("residuals")
        viol = "yes" if c.get("verified") else ("no (" + "; ".join(c.get("violations", []))[:60] + ")")
        status = r.status if not r.error or r.status else f"error: {r.error}"
        out.append(
            f"| {r.scenario} | {r.repeat} | {status.replace('|', '/')[:60]} | "
            f"{r.iterations if r.iterations is not None else '-'} | {fmt(r.time, '.3f')} | "
            f"{fmt(e.get('time_tot'), '.3f')} | {fmt(e.get('setup_time'), '.1f')}"
            f"{' (cached)' if e.get('cached') else ''} | {viol} | {fmt(c.get('cost'), '.4g')} | "
            f"{fmt(e.get('max_slack'), '.1e')} | "
            + (", ".join(f"{v:.1e}" for v in res) if res else "-") + " |")
    return out


RUN_FIELDS = ("scenario", "solver", "repeat", "status", "solver_success", "time", "cpu",
              "iterations", "error", "check", "extra")


def run_record(r: Run) -> Dict[str, Any]:
    return {k: getattr(r, k) for k in RUN_FIELDS}


def run_stats(runs: Sequence["Run"], name: str, solver: str
              ) -> Optional[Tuple[List["Run"], int, "Run", float, float, Optional[int]]]:
    """The repeats of `solver` on scenario `name`: the runs, how many verified,
    the last run, the median wall and CPU time and the median iterations (None
    when none reported them); None when it was not run."""
    rs = [r for r in runs if r.scenario == name and r.solver == solver]
    if not rs:
        return None
    nver = sum(1 for r in rs if r.check.get("verified"))
    med = statistics.median([r.time for r in rs])
    cpu = statistics.median([r.cpu for r in rs])
    its = [r.iterations for r in rs if r.iterations is not None]
    it = int(statistics.median(its)) if its else None
    return rs, nver, rs[-1], med, cpu, it


def random_problems(spec: str) -> Tuple[Dict[str, Problem], Dict[str, str]]:
    """The benchmark's random problems COUNT:SEED (random_problems.py, draw for
    draw as examples/shared/random.rs), and those compare.py cannot state."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import random_problems as rp

    count, seed = (int(v) for v in spec.split(":"))
    problems: Dict[str, Problem] = {}
    skipped: Dict[str, str] = {}
    for sc in rp.random_scenarios(count, seed):
        try:
            problems[sc["name"]] = problem_from_scenario(sc, sc["name"])
        except Unsupported as e:
            skipped[sc["name"]] = str(e)
    return problems, skipped


def report_from(path: str, scenario_dir: str, out: str) -> int:
    """Rewrite the markdown from the raw runs (no solving)."""
    with open(path) as fh:
        data = json.load(fh)
    runs = [Run(**{k: v for k, v in rec.items() if k in RUN_FIELDS}) for rec in data["runs"]]
    for r in runs:  # json has no NaN for a missing cpu time of a killed run
        r.cpu = float("nan") if r.cpu is None else r.cpu
    names = list(dict.fromkeys(r.scenario for r in runs))
    drawn = random_problems(data["random"])[0] if data.get("random") else {}
    problems = {n: drawn[n] if n in drawn else load_problem(os.path.join(scenario_dir, n + ".json"))
                for n in names}
    solvers = data.get("solvers") or list(dict.fromkeys(r.solver for r in runs))
    md = report(runs, problems, solvers, data.get("skipped", {}), data)
    with open(out, "w") as fh:
        fh.write(md)
    print(md)
    print(f"wrote {out} from {path}")
    return 0


def check_inputs(problems: Dict[str, Problem], boatsqp_mod) -> bool:
    """Cross-check the three models on every problem and print the paper
    guess's defect; False on a model mismatch."""
    for name, P in problems.items():
        err = crosscheck_model(P, boatsqp_mod)
        print(f"[model] {name}: checker f vs solvers' f vs boatsqp.dynamics, max rel diff {err:.1e}",
              flush=True)
        if err > 1e-9:
            print("model mismatch: refusing to compare", file=sys.stderr)
            return False
        X0, U0 = paper_guess(P)
        g = verify(P, X0, U0, P.dt)
        print(f"[guess] {name}: paper guess max defect {g.get('max_defect', float('nan')):.2e}",
              flush=True)
    return True


def solve_all(problems: Dict[str, Problem], solvers: Sequence[str], T: float,
              repeats: int) -> List[Run]:
    """Round-robin: in each repeat every problem by every solver in turn (the
    order rotated per repeat), each from the paper's guess (`ours`: its own),
    each run judged by `verify` at the dt it returned (free final time) or
    the scenario's."""
    runs: List[Run] = []
    for rep in range(repeats):
        order = list(solvers[rep % len(solvers):]) + list(solvers[:rep % len(solvers)])
        for name, P in problems.items():
            X0, U0 = paper_guess(P)
            for s in order:
                run = Run(name, s, rep)
                try:
                    SOLVERS[s](P, T, X0.copy(), U0.copy(), run)
                except Exception as e:  # noqa: BLE001 - record and go on
                    run.error = f"{type(e).__name__}: {e}"[:300]
                    run.status = run.status or "exception"
                run.check = verify(P, run.X, run.U, run.dt)
                runs.append(run)
                c = run.check
                dur = f"N*dt={fmt(c.get('duration'), '.3f')}s " if P.free_time else ""
                print(f"[{rep}] {name:22s} {s:13s} verified={str(c.get('verified')):5s} "
                      f"t={run.time:7.2f}s cpu={run.cpu:7.2f}s it={run.iterations} {dur}"
                      f"cost={fmt(c.get('cost'), '.4g')} "
                      f"defect={fmt(c.get('max_defect'), '.1e')} "
                      f"clear={fmt(c.get('min_clearance'), '.3f')} status={run.status} "
                      f"{'; '.join(c.get('violations', []))} {run.error or ''}", flush=True)
    return runs


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--free-time" in argv:
        # Issue 14's free-time comparison (free_time.py, which reuses this module).
        sys.modules.setdefault("compare", sys.modules[__name__])
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import free_time

        return free_time.main([a for a in argv if a != "--free-time"])
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    ap.add_argument("--scenarios", default=",".join(DISC_SCENARIOS))
    ap.add_argument("--scenario-dir", default=os.path.join(ROOT, "scenarios"))
    ap.add_argument("--out", default=os.path.join(ROOT, "benches", "results", "compare.md"))
    ap.add_argument("--boatsqp-source", metavar="TEXT",
                    help="where the installed boatsqp was built from (recorded in the report)")
    ap.add_argument("--random", metavar="COUNT:SEED",
                    help="also the benchmark's random problems (examples/shared/random.rs) of "
                         "that count and seed, those compare.py can state")
    ap.add_argument("--acados-source", metavar="TEXT",
                    help="where the acados in ACADOS_SOURCE_DIR was built from (recorded)")
    ap.add_argument("--report-from", metavar="JSON",
                    help="only rewrite the markdown from the raw runs of an earlier run")
    args = ap.parse_args(argv)
    if args.report_from:
        return report_from(args.report_from, args.scenario_dir, args.out)
    exe = os.path.relpath(sys.executable, ROOT) if sys.executable.startswith(ROOT) else "python"
    command = exe + " benches/compare/compare.py " + shlex.join(argv)
    command = command.strip()
    solvers = [s for s in args.solvers.split(",") if s]
    for s in solvers:
        if s not in SOLVERS:
            ap.error(f"unknown solver {s!r}; known: {', '.join(SOLVERS)}")
    try:
        import boatsqp  # noqa: F401
    except ImportError:
        boatsqp = None
        if any(s.startswith("ours") for s in solvers):
            ap.error("boatsqp is not importable in this interpreter (see README.md)")
    if "acados" in solvers:
        try:
            import acados_template  # noqa: F401
        except ImportError:
            ap.error("acados_template is not importable in this interpreter: set up acados "
                     "(benches/compare/README.md) or leave `acados` out of --solvers")
        if not os.environ.get("ACADOS_SOURCE_DIR"):
            ap.error("ACADOS_SOURCE_DIR is not set (benches/compare/README.md, acados)")

    problems: Dict[str, Problem] = {}
    skipped: Dict[str, str] = {}
    for name in [s for s in args.scenarios.split(",") if s]:
        path = os.path.join(args.scenario_dir, name + ".json")
        try:
            problems[name] = load_problem(path)
        except Unsupported as e:
            skipped[name] = str(e)
    if args.random:
        drawn, unstated = random_problems(args.random)
        problems.update(drawn)
        skipped.update(unstated)
    if not check_inputs(problems, boatsqp):
        return 2

    args.load_start = loadavg()
    wall0 = time.perf_counter()
    runs = solve_all(problems, solvers, args.time_limit, args.repeats)
    wall = time.perf_counter() - wall0
    meta = {"command": command, "machine": machine(), "versions": versions(args.boatsqp_source, args.acados_source),
            "time_limit": args.time_limit, "repeats": args.repeats, "solvers": solvers,
            "load_start": args.load_start, "load_end": loadavg(), "wall": wall,
            "skipped": skipped, "random": args.random}
    md = report(runs, problems, solvers, skipped, meta)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as fh:
        fh.write(md)
    raw = os.path.splitext(args.out)[0] + ".json"
    with open(raw, "w") as fh:
        json.dump(dict(meta, runs=[run_record(r) for r in runs]), fh, indent=1)
    print()
    print(md)
    print(f"wrote {args.out} and {raw}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
