"""The command line: ``python -m boatsqp solve|simulate ...``.

::

    python -m boatsqp solve SCENARIO.json [-o result.json] [--plot plan.png]
        [--timeseries series.png] [--animate plan.gif] [--set KEY=VALUE ...] [-v]
    python -m boatsqp simulate SCENARIO.json --inputs inputs.json|zero
        [-o trajectory.json] [--plot rollout.png] [--method rk4|dopri5]

``solve`` plans and prints one summary line; ``-v`` prints each SCP
iteration (the planner writes them to standard error as it goes) and, when
no solution is found, the diagnosis. ``--set`` overrides a solver setting
(the value is read as JSON, else as text: ``--set max_iterations=50``,
``--set initial_guess=two_phase``). ``-o -`` writes the result to standard
output.

``simulate`` rolls the scenario's start forward under given inputs: a JSON
list of ``[F, delta]`` rows, a result file (its ``inputs``), or ``zero`` for
the scenario's N steps without thrust (a drift, the paper's Fig. 3).

Exit status: 0 on success; 1 when no solution was found (the result file is
still written: it carries the diagnosis) or the planner failed; 2 on bad
input, with a one-line message naming the field.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Optional, Sequence, cast

import numpy as np

from ._boatsqp import Result, Scenario, ScenarioError, SolverError, simulate, solve

EXIT_OK = 0
EXIT_NO_SOLUTION = 1
EXIT_BAD_INPUT = 2

PROG = "python -m boatsqp"


class BadInput(Exception):
    """An input problem found by the command line itself (exit 2)."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Plan and simulate a motor boat in a water current.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{solve,simulate}")

    s = sub.add_parser("solve", help="plan a trajectory for a scenario file",
                       description="Plan a trajectory for a scenario file.")
    s.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    s.add_argument("-o", "--output", metavar="RESULT.json", help="write the result ('-': standard output)")
    s.add_argument("--plot", metavar="PLAN.png", help="draw the plan over the current")
    s.add_argument("--timeseries", metavar="SERIES.png", help="draw states and inputs against time")
    s.add_argument("--animate", metavar="PLAN.gif", help="write an animation of the plan")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="override a solver setting (repeatable)")
    s.add_argument("-v", "--verbose", action="store_true", help="print each SCP iteration")

    m = sub.add_parser("simulate", help="roll a scenario's start forward under given inputs",
                       description="Roll a scenario's start forward under given inputs.")
    m.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    m.add_argument("--inputs", required=True, metavar="INPUTS.json|zero",
                   help="[[F, delta], ...], a result file, or 'zero' for N steps without thrust")
    m.add_argument("-o", "--output", metavar="TRAJECTORY.json", help="write the trajectory ('-': standard output)")
    m.add_argument("--plot", metavar="ROLLOUT.png", help="draw the rollout over the current")
    m.add_argument("--method", choices=["rk4", "dopri5"], default="rk4", help="integrator (default rk4)")
    return parser


def _setting(text: str) -> tuple[str, Any]:
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise BadInput(f"--set expects KEY=VALUE, got {text!r}")
    try:
        value: Any = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip(), value


def _write(path: str, text: str) -> None:
    if path == "-":
        sys.stdout.write(text + "\n")
        return
    with open(path, "w", encoding="utf-8") as f:
        f.write(text + "\n")


def _pictures(scenario: Scenario, trajectory: Any, args: argparse.Namespace) -> None:
    if not (getattr(args, "plot", None) or getattr(args, "timeseries", None) or getattr(args, "animate", None)):
        return
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from . import plot

    if args.plot:
        ax = plot.plot_plan(scenario, trajectory)
        cast(Figure, ax.figure).savefig(args.plot, dpi=110)  # plot_plan made a Figure of its own
    if getattr(args, "timeseries", None):
        plot.plot_timeseries(scenario, trajectory).savefig(args.timeseries, dpi=100)
    if getattr(args, "animate", None):
        plot.animate(scenario, trajectory, args.animate)


def _solve(args: argparse.Namespace, out: Any) -> int:
    scenario = Scenario.from_file(args.scenario)
    settings = dict(_setting(s) for s in args.settings)
    if args.verbose:
        settings["verbose"] = True
    result: Result = solve(scenario, **settings)
    if args.output:
        _write(args.output, result.to_json())
    _pictures(scenario, result, args)
    clearance = "" if result.min_clearance is None else f", min clearance {result.min_clearance:.3f} m"
    name = scenario.name or args.scenario
    if result.success:
        print(f"{name}: {result.status} in {result.iterations} iterations, {result.solve_time:.2f} s, "
              f"cost {result.cost:.6g}, max defect {result.max_defect:.2e}{clearance}", file=out)
        return EXIT_OK
    if args.verbose:
        for v in result.diagnosis:
            print(f"  {v['kind']} {v['index']} at knots {v['knots'][0]}..{v['knots'][1]}: {v['message']}",
                  file=sys.stderr)
    print(f"{PROG}: no solution for {name} ({result.status}): {result.message}", file=sys.stderr)
    return EXIT_NO_SOLUTION


def _read_inputs(spec: str, scenario: Scenario) -> np.ndarray:
    if spec == "zero":
        return np.zeros((scenario.steps, 2))
    try:
        with open(spec, encoding="utf-8") as f:
            data = json.load(f)
    except OSError as e:
        raise BadInput(f"cannot read inputs file {spec}: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise BadInput(f"cannot parse inputs file {spec}: {e}") from None
    if isinstance(data, dict):
        if "inputs" not in data:
            raise BadInput(f"inputs file {spec} is a JSON object without an 'inputs' key")
        data = data["inputs"]
    try:
        inputs = np.asarray(data, dtype=float)
    except (TypeError, ValueError) as e:
        raise BadInput(f"inputs file {spec}: not a list of [F, delta] rows ({e})") from None
    if inputs.size == 0:
        inputs = inputs.reshape(0, 2)
    if inputs.ndim != 2 or inputs.shape[1] != 2:
        raise BadInput(f"inputs file {spec}: expected an array of shape (N, 2), got shape {inputs.shape}")
    return inputs


def _simulate(args: argparse.Namespace, out: Any) -> int:
    scenario = Scenario.from_file(args.scenario)
    inputs = _read_inputs(args.inputs, scenario)
    times, states = simulate(scenario.start, inputs, scenario.dt, boat=scenario.boat,
                             current=scenario.current, method=args.method)
    trajectory = {
        "name": scenario.name,
        "method": args.method,
        "dt": scenario.dt,
        "times": times.tolist(),
        "states": states.tolist(),
        "inputs": inputs.tolist(),
    }
    if args.output:
        _write(args.output, json.dumps(trajectory, indent=1))
    _pictures(scenario, trajectory, args)
    x, y, theta = states[-1, :3]
    print(f"{scenario.name or args.scenario}: simulated {len(inputs)} steps of {scenario.dt:g} s ({args.method}), "
          f"final position ({x:.2f}, {y:.2f}) m, heading {theta:.3f} rad", file=out)
    return EXIT_OK


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    # with the result on standard output, the summary goes to standard error
    out = sys.stderr if args.output == "-" else sys.stdout
    try:
        if args.command == "solve":
            return _solve(args, out)
        return _simulate(args, out)
    except SolverError as e:
        print(f"{PROG}: planner failure: {_one_line(e)}", file=sys.stderr)
        return EXIT_NO_SOLUTION
    except (ScenarioError, BadInput, ValueError, TypeError, OSError) as e:
        print(f"{PROG}: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
