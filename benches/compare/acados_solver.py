"""acados as a peer in compare.py (issue 13): solver name `acados`.

The problem is compare.py's `Problem`, stated for acados' OCP interface
(acados_template, Python; generated C, SQP with exact Hessians, HPIPM):

- states x (6), inputs u = (F / thrust, delta): the thrust enters scaled to
  [-1, 1] (FORMULATION thrust_unit; with F in newtons acados_sweep.py
  verified 3 of the 11 scenarios, against 6 with F / thrust at the same
  penalties), plus u[2] = s (the fuel epigraph variable, in the same unit)
  when the scenario has a fuel cost;
- discrete dynamics, forward Euler: x_{k+1} = x_k + dt f(x_k, u_k, t_k) with
  compare.py's `dynamics_generic` in CasADi symbolics; t_k = k dt is the
  stage parameter p (every shipped current is time-independent, so t_k only
  moves the obstacles; it enters f too, as in the other solvers);
- x_0 = start (acados' x0 constraint, hard), |F| <= thrust and
  |delta| <= thrust_angle (hard input bounds);
- the end box |x_N[i] - goal[i]| <= tol[i] (null: free) as a terminal state
  bound, soft with an l1 slack penalty (FORMULATION end_penalty); the
  checker judges the hard box;
- per knot k = 0..N and circle obstacle (centre + velocity t_k)
  h = (x - cx)^2 + (y - cy)^2 >= (r_obs + r_hull + clearance)^2, a
  nonlinear path constraint (con_h_expr_0 / con_h_expr / con_h_expr_e), soft
  with an l1 slack penalty (clearance_penalty); the checker judges it hard;
- cost: fuel dt sum_k |F_k| through the epigraph s_k - F_k >= 0,
  s_k + F_k >= 0 (linear constraints D u >= 0, so exact |F| at the optimum,
  as Drake and CasADi do) + distance dt sum_{k<N} (vx_k^2 + vy_k^2), an
  EXTERNAL cost; cost_scaling 1 at every stage (acados' default multiplies
  stage k's cost by dt, which the expressions carry already). The reported
  cost is the checker's (exact |F|, no slack penalties);
- the paper's guess (compare.py `paper_guess`) at every stage, s_k = |F_k|.

Solver options (OPTIONS): nlp_solver_type SQP, hessian_approx EXACT,
regularize_method PROJECT (CONVEXIFY, the first choice, ended in QP failures
on 9 of the 11 scenarios in the sweep, at penalties 1e3, and verified 1), globalization MERIT_BACKTRACKING,
qp_solver PARTIAL_CONDENSING_HPIPM (HPIPM's Riccati recursion; acados'
default condensing horizon and HPIPM mode), nlp_solver_tol_stat 1e-6,
nlp_solver_tol_eq = _ineq = _comp 1e-7 (the IPOPTs' constr_viol_tol; so a
converged defect lies inside the checker's 1e-6),
nlp_solver_max_iter 1000, timeout_max_time T (acados stops when its next
iteration is predicted to cross T). Everything else: acados' defaults.

Code generation and compilation happen once per scenario and time limit
(cached across repeats), timed apart (`setup_time` in the run's extra); the
run's time is the wall clock of `AcadosOcpSolver.solve()` only. Generated
code goes to $BOATSQP_ACADOS_CODEGEN (default: <tmp>/boatsqp-acados-codegen).

Requires acados built from source, acados_template installed in the
interpreter, ACADOS_SOURCE_DIR set and acados' lib/ on LD_LIBRARY_PATH
(benches/compare/README.md, "acados").
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from typing import Any, Dict, Tuple

import numpy as np

# The formulation's free choices. end_penalty and clearance_penalty: l1
# penalties on the slacks of the soft end box and soft clearances (an exact
# penalty: above the multipliers it gives the hard problem's solutions where
# those exist; the checker judges the hard constraints regardless). The values
# were chosen by acados_sweep.py on the 11 scenarios (1e2 verified most; 1e3,
# 1e4 and 1e5 fewer; benches/results/compare_acados_sweep.md).
FORMULATION = {
    "end_penalty": 1e2,
    "clearance_penalty": 1e2,
    # u[0] = F / thrust_unit; "thrust": the scenario's thrust limit, so that
    # u[0] lies in [-1, 1] (1.0: F in newtons, as the other solvers get it)
    "thrust_unit": "thrust",
    "soft": True,        # soft end box and clearances (False: hard)
    "h_upper": 1e10,     # upper bound of h (>= 1e10: acados masks it)
}

OPTIONS = {
    "nlp_solver_type": "SQP",
    "hessian_approx": "EXACT",
    "regularize_method": "PROJECT",
    "globalization": "MERIT_BACKTRACKING",
    "qp_solver": "PARTIAL_CONDENSING_HPIPM",
    "integrator_type": "DISCRETE",
    "nlp_solver_tol_stat": 1e-6,
    "nlp_solver_tol_eq": 1e-7,
    "nlp_solver_tol_ineq": 1e-7,
    "nlp_solver_tol_comp": 1e-7,
    "nlp_solver_max_iter": 1000,
    "print_level": 0,
}

STATUS = {
    0: "success", 1: "NaN detected", 2: "maximum iterations", 3: "minimum step",
    4: "QP failure", 5: "ready", 6: "unbounded", 7: "timeout",
    8: "QP scaling bounds not satisfied", 9: "infeasible",
}

# Generated code goes here (outside the repository), one directory per scenario.
CODEGEN_ROOT = os.environ.get("BOATSQP_ACADOS_CODEGEN",
                              os.path.join(tempfile.gettempdir(), "boatsqp-acados-codegen"))

_cache: Dict[Tuple[str, float], Tuple[Any, Dict[str, Any]]] = {}


def _overrides(var: str = "BOATSQP_ACADOS_OPTIONS") -> Dict[str, Any]:
    """Overrides for experiments (a JSON object in BOATSQP_ACADOS_OPTIONS for
    solver options, BOATSQP_ACADOS_FORMULATION for FORMULATION); recorded in
    every run's extra. Unset in the benchmark."""
    import json

    text = os.environ.get(var, "")
    return json.loads(text) if text else {}


def thrust_unit(P, form: Dict[str, Any]) -> float:
    return float(P.thrust if form["thrust_unit"] == "thrust" else form["thrust_unit"])


def formulation() -> Dict[str, Any]:
    return dict(FORMULATION, **_overrides("BOATSQP_ACADOS_FORMULATION"))


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


# t_renderer: acados 21376cb asks for >= 0.2.1 (TERA_DEFAULT_VERSION) and tries
# to download one otherwise (no internet here). The newest tera_renderer
# sources at hand are 0.2.0 (5313666; acados pins a480a64, which is not in
# them); the commit that raised the requirement (acados a26c7d0) changed no
# template. So a t_renderer reporting 0.2.0 is accepted instead of a download.
TERA_ACCEPTED = "0.2.0"


def _accept_tera() -> None:
    import acados_template.utils as au

    path = au.get_tera_exec_path()
    if (not au.is_tera_version_sufficient(path, au.TERA_DEFAULT_VERSION)
            and au.is_tera_version_sufficient(path, TERA_ACCEPTED)):
        au.TERA_DEFAULT_VERSION = TERA_ACCEPTED


def build_ocp(P, T: float, compare):
    """The AcadosOcp of compare.Problem P (time limit T); `compare` is the
    compare module (for dynamics_generic)."""
    import casadi as ca
    from acados_template import AcadosModel, AcadosOcp

    if P.free_time:
        raise compare.Unsupported("free final time (not stated for acados)")
    form = formulation()
    N, dt = P.N, P.dt
    fuel = P.fuel > 0
    nu = 3 if fuel else 2
    un = thrust_unit(P, form)
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", nu)
    t = ca.SX.sym("t")  # t_k = k dt, the stage parameter
    f = ca.vertcat(*compare.dynamics_generic(P, x, ca.vertcat(un * u[0], u[1]), t, ca))

    model = AcadosModel()
    model.name = "boat_" + _safe(P.name)
    model.x = x
    model.u = u
    model.p = t
    model.disc_dyn_expr = x + dt * f

    ocp = AcadosOcp()
    ocp.model = model
    ocp.solver_options.N_horizon = N
    ocp.solver_options.tf = N * dt
    ocp.parameter_values = np.zeros(1)

    # cost (EXTERNAL): fuel dt s_k + distance dt (vx_k^2 + vy_k^2), k < N
    stage = 0.0 * x[0]
    if fuel:
        stage = stage + P.fuel * dt * un * u[2]
    if P.distance > 0:
        stage = stage + P.distance * dt * (x[3] ** 2 + x[4] ** 2)
    ocp.cost.cost_type_0 = "EXTERNAL"
    ocp.cost.cost_type = "EXTERNAL"
    ocp.cost.cost_type_e = "EXTERNAL"
    model.cost_expr_ext_cost_0 = stage
    model.cost_expr_ext_cost = stage
    model.cost_expr_ext_cost_e = 0.0 * x[0]

    c = ocp.constraints
    c.x0 = np.asarray(P.start, dtype=float)
    c.idxbu = np.array([0, 1])
    c.lbu = np.array([-P.thrust / un, -P.thrust_angle])
    c.ubu = np.array([P.thrust / un, P.thrust_angle])
    big = 1e10  # acados' ACADOS_INFTY: no bound
    if fuel:
        # epigraph: s - F >= 0, s + F >= 0 (stages 0..N-1)
        c.C = np.zeros((2, 6))
        c.D = np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
        c.lg = np.zeros(2)
        c.ug = np.full(2, big)

    # end box, soft (l1)
    idx = [i for i, g in enumerate(P.goal) if g is not None]
    if idx:
        g = np.array([P.goal[i] for i in idx])
        tol = np.array([P.tol[i] for i in idx])
        c.idxbx_e = np.array(idx)
        c.lbx_e = g - tol
        c.ubx_e = g + tol
        if form["soft"]:
            c.idxsbx_e = np.arange(len(idx))

    # clearances, soft (l1), at every knot 0..N
    nh = len(P.obstacles)
    if nh:
        def h_of(xx, tt):
            return ca.vertcat(*[(xx[0] - (o.cx + o.vx * tt)) ** 2
                                + (xx[1] - (o.cy + o.vy * tt)) ** 2 for o in P.obstacles])
        R2 = np.array([P.keep_out(o) ** 2 for o in P.obstacles])
        model.con_h_expr_0 = h_of(x, t)
        model.con_h_expr = h_of(x, t)
        model.con_h_expr_e = h_of(x, t)
        for suffix in ("_0", "", "_e"):
            setattr(c, "lh" + suffix, R2.copy())
            setattr(c, "uh" + suffix, np.full(nh, float(form["h_upper"])))
            if form["soft"]:
                setattr(c, "idxsh" + suffix, np.arange(nh))

    # slack penalties: stage 0 and 1..N-1 have the clearance slacks, N the
    # clearance and end-box slacks (acados orders them: bx, then h)
    cst = ocp.cost
    ns = nh if form["soft"] else 0
    for suffix in ("_0", ""):
        if ns:
            setattr(cst, "zl" + suffix, np.full(ns, form["clearance_penalty"]))
            setattr(cst, "zu" + suffix, np.full(ns, form["clearance_penalty"]))
            setattr(cst, "Zl" + suffix, np.zeros(ns))
            setattr(cst, "Zu" + suffix, np.zeros(ns))
    ne = len(idx) + nh
    if ne and form["soft"]:
        z = np.concatenate([np.full(len(idx), form["end_penalty"]),
                            np.full(nh, form["clearance_penalty"])])
        cst.zl_e = z.copy()
        cst.zu_e = z.copy()
        cst.Zl_e = np.zeros(ne)
        cst.Zu_e = np.zeros(ne)

    so = ocp.solver_options
    for k, v in dict(OPTIONS, **_overrides()).items():
        # only acados' own options: a misspelt name would otherwise become a
        # plain attribute that nothing reads (as tol_eq did in a first run)
        if not isinstance(getattr(type(so), k, None), property):
            raise ValueError(f"{k!r} is not an AcadosOcpOptions option")
        setattr(so, k, v)
    so.timeout_max_time = float(T)
    # acados scales stage k's cost by time_steps[k] unless told otherwise; the
    # cost above already carries its dt, and the slack penalties stay unscaled
    so.cost_scaling = np.ones(N + 1)

    d = os.path.join(CODEGEN_ROOT, _safe(P.name))
    ocp.code_gen_options.code_export_directory = os.path.join(d, "c_generated_code")
    ocp.code_gen_options.json_file = "acados_ocp.json"  # written into the export directory
    return ocp


def get_solver(P, T: float, compare):
    """The AcadosOcpSolver of P, generated and compiled on first use (timed)."""
    key = (P.name, float(T))
    if key in _cache:
        return _cache[key][0], dict(_cache[key][1], cached=True)
    from acados_template import AcadosOcpSolver

    _accept_tera()
    d = os.path.join(CODEGEN_ROOT, _safe(P.name))
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d, exist_ok=True)
    t0 = time.perf_counter()
    ocp = build_ocp(P, T, compare)
    cwd = os.getcwd()
    try:
        os.chdir(d)  # acados_template writes some files relative to the cwd
        solver = AcadosOcpSolver(ocp, verbose=False)
    finally:
        os.chdir(cwd)
    info = {"setup_time": time.perf_counter() - t0, "codegen_dir": d, "cached": False}
    _cache[key] = (solver, info)
    return solver, dict(info)


def solve_acados(P, T: float, X0, U0, run, compare=None) -> None:
    if compare is None:
        compare = sys.modules.get("compare") or sys.modules["__main__"]
    solver, info = get_solver(P, T, compare)
    run.extra.update(info)
    run.extra["formulation"] = formulation()
    run.extra["options"] = dict(OPTIONS, **_overrides(), timeout_max_time=float(T))
    if _overrides():
        run.extra["option_overrides"] = _overrides()
    un = thrust_unit(P, run.extra["formulation"])
    N, dt = P.N, P.dt
    fuel = P.fuel > 0
    solver.reset()
    for k in range(N + 1):
        solver.set(k, "p", np.array([k * dt]))
        solver.set(k, "x", np.asarray(X0[k], dtype=float))
        if k < N:
            uk = np.array([U0[k][0] / un, U0[k][1]], dtype=float)
            if fuel:
                uk = np.concatenate([uk, [abs(uk[0])]])
            solver.set(k, "u", uk)
    t0, c0 = time.perf_counter(), time.process_time()
    status = solver.solve()
    run.time = time.perf_counter() - t0
    run.cpu = time.process_time() - c0
    run.solver_success = status == 0
    run.status = f"{status} {STATUS.get(status, '?')}"
    run.iterations = int(solver.get_stats("sqp_iter"))
    run.X = np.array([solver.get(k, "x") for k in range(N + 1)])
    run.U = np.array([solver.get(k, "u")[:2] * np.array([un, 1.0]) for k in range(N)])
    run.extra["time_tot"] = float(solver.get_stats("time_tot"))
    run.extra["acados_cost"] = float(solver.get_cost())  # includes slack penalties
    try:
        res = solver.get_residuals()
        run.extra["residuals"] = [float(r) for r in res]  # stat, eq, ineq, comp
    except Exception:  # noqa: BLE001
        pass
    slack = 0.0
    for k in range(N + 1):
        for fld in ("sl", "su"):
            try:
                v = solver.get(k, fld)
            except Exception:  # noqa: BLE001
                continue
            if np.size(v):
                slack = max(slack, float(np.max(v)))
    run.extra["max_slack"] = slack
