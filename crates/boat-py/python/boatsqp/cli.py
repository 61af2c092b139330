"""The command line: ``python -m boatsqp solve|sweep|simulate ...``.

::

    python -m boatsqp solve SCENARIO.json [-o result.json] [--plot plan.png]
        [--timeseries series.png] [--current-at-boat current.png] [--animate plan.gif]
        [--set KEY=VALUE ...] [-v]
    python -m boatsqp sweep SCENARIO.json --dt START:STOP:COUNT|DT,DT,...
        [--threads N] [--json sweep.json] [--plot sweep.png] [--set KEY=VALUE ...]
    python -m boatsqp simulate SCENARIO.json --inputs inputs.json|zero
        [-o trajectory.json] [--plot rollout.png] [--method rk4|dopri5]
    python -m boatsqp montecarlo SCENARIO.json [--controller open_loop|lqr|mpc]
        [--runs 1000] [--sigma 0.1] [--seed 0] [--threads N] [--scheduler ADDRESS]
        [-o mc.json] [--plot fan.png]

``solve`` plans and prints one summary line, with the total time
``N * dt`` (and, for a scenario with ``horizon.free_time``, the step the
planner chose within its bounds); ``-v`` prints each SCP iteration (the
planner writes them to standard error as it goes) and, when no solution is
found, the diagnosis. ``--set`` overrides a solver setting (the value is read
as JSON, else as text: ``--set max_iterations=50``, ``--set
initial_guess=two_phase``). ``-o -`` writes the result to standard output.

``sweep`` plans the scenario at fixed time for each step of ``--dt``
(``0.2:1.0:17``: 17 steps from 0.2 to 1.0 inclusive, as numpy.linspace; or a
list ``0.3,0.5,0.7``), in parallel (:func:`boatsqp.sweep`), and prints a
table of duration, status and cost. ``--json`` writes the sweep with every
result (``-``: standard output), ``--plot`` draws cost and success against
the duration.

``simulate`` rolls the scenario's start forward under given inputs: a JSON
list of ``[F, delta]`` rows, a result file (its ``inputs``), or ``zero`` for
the scenario's N steps without thrust (a drift, the paper's Fig. 3).

``montecarlo`` plans the scenario once and sails the plan through
``--runs`` realizations of noisy water (:func:`boatsqp.monte_carlo`), prints
the success rate with its 95 % interval, and with ``--plot`` draws the fan of
sailed paths with histograms of goal error and clearance.

Exit status: 0 on success (for ``sweep``: at least one duration solved); 1
when no solution was found (the result or sweep file is still written: it
carries the diagnosis) or the planner failed; 2 on bad input, with a one-line
message naming the field (or the option, ``--dt``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Optional, Sequence, cast

import numpy as np

from ._boatsqp import Result, Scenario, ScenarioError, SolverError, simulate, solve
from .durations import Sweep, check_dts, sweep, total_time_text

EXIT_OK = 0
EXIT_NO_SOLUTION = 1
EXIT_BAD_INPUT = 2

PROG = "python -m boatsqp"
MAX_SWEEP = 10_000  # steps of one --dt range: beyond, a typo rather than a sweep


class BadInput(Exception):
    """An input problem found by the command line itself (exit 2)."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Plan and simulate a motor boat in a water current.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="{solve,sweep,simulate,montecarlo}")

    s = sub.add_parser("solve", help="plan a trajectory for a scenario file",
                       description="Plan a trajectory for a scenario file.")
    s.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    s.add_argument("-o", "--output", metavar="RESULT.json", help="write the result ('-': standard output)")
    s.add_argument("--plot", metavar="PLAN.png", help="draw the plan over the current")
    s.add_argument("--timeseries", metavar="SERIES.png", help="draw states and inputs against time")
    s.add_argument("--current-at-boat", metavar="CURRENT.png", dest="current_at_boat",
                   help="draw the current at the boat against time (at each knot's position and time)")
    s.add_argument("--animate", metavar="PLAN.gif", help="write an animation of the plan")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="override a solver setting (repeatable)")
    s.add_argument("-v", "--verbose", action="store_true", help="print each SCP iteration")
    s.add_argument("--relaxed", metavar="RELAXED.json",
                   help="with no solution, write the scenario relaxed by what the closest plan gave up")

    w = sub.add_parser("sweep", help="plan a scenario at fixed time for each of several step lengths",
                       description="Plan a scenario at fixed time for each of several step lengths "
                                   "(free_time and costs.time set aside), in parallel.")
    w.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    w.add_argument("--dt", required=True, metavar="START:STOP:COUNT|DT,DT,...",
                   help="the steps: COUNT from START to STOP inclusive, or a comma list")
    w.add_argument("--threads", type=int, metavar="N", help="solve threads (default: every core)")
    w.add_argument("--json", metavar="SWEEP.json", help="write the sweep with every result ('-': standard output)")
    w.add_argument("--plot", metavar="SWEEP.png", help="draw cost and success against the duration")
    w.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="settings",
                   help="override a solver setting (repeatable)")

    m = sub.add_parser("simulate", help="roll a scenario's start forward under given inputs",
                       description="Roll a scenario's start forward under given inputs.")
    m.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    m.add_argument("--inputs", required=True, metavar="INPUTS.json|zero",
                   help="[[F, delta], ...], a result file, or 'zero' for N steps without thrust")
    m.add_argument("-o", "--output", metavar="TRAJECTORY.json", help="write the trajectory ('-': standard output)")
    m.add_argument("--plot", metavar="ROLLOUT.png", help="draw the rollout over the current")
    m.add_argument("--method", choices=["rk4", "dopri5"], default="rk4", help="integrator (default rk4)")
    _montecarlo_parser(sub)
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


# every file option, with its flag and whether it is a picture
_OUTPUTS = {"output": ("--output", False), "json": ("--json", False), "relaxed": ("--relaxed", False),
            "plot": ("--plot", True), "timeseries": ("--timeseries", True),
            "current_at_boat": ("--current-at-boat", True), "animate": ("--animate", False)}
# what matplotlib's PillowWriter writes as an animation
_ANIMATIONS = ("gif", "png", "webp")


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse, before any solve, an output whose directory does not exist or
    a picture in a format matplotlib cannot write (they failed only after
    the whole solve, without its summary)."""
    from pathlib import Path

    for name, (flag, picture) in _OUTPUTS.items():
        path = getattr(args, name, None)
        if not path or path == "-":
            continue
        parent = Path(path).parent
        if not parent.is_dir():
            raise BadInput(f"{flag} {path}: the directory {parent} does not exist")
        if Path(path).is_dir():
            raise BadInput(f"{flag} {path}: a directory, not a file")
        suffix = Path(path).suffix.lstrip(".").lower()
        if name == "animate" and suffix not in _ANIMATIONS:
            raise BadInput(f"{flag} {path}: an animation is one of {', '.join(_ANIMATIONS)}, not {suffix!r}")
        if picture:
            try:
                from matplotlib.figure import Figure
            except ImportError:
                raise BadInput(f"{flag} needs matplotlib, the 'plot' extra: pip install 'boatsqp[plot]'") from None
            formats = Figure().canvas.get_supported_filetypes()
            if suffix not in formats:
                raise BadInput(f"{flag} {path}: a picture is one of {', '.join(sorted(formats))}, not {suffix!r}")


def _write(path: str, text: str) -> None:
    if path == "-":
        sys.stdout.write(text + "\n")
        return
    with open(path, "w", encoding="utf-8") as f:
        f.write(text + "\n")


def _steps(text: str) -> list[float]:
    """The steps of ``--dt``: ``START:STOP:COUNT`` (inclusive, as numpy.linspace) or ``DT,DT,...``."""
    usage = f"--dt expects START:STOP:COUNT or a comma list of steps in seconds, got {text!r}"
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if not (math.isfinite(float(start)) and math.isfinite(float(stop))):
                raise BadInput(f"--dt {text!r}: START and STOP must be finite step lengths in seconds")
            if not 2 <= n <= MAX_SWEEP:
                raise BadInput(f"--dt {text!r}: COUNT must be within [2, {MAX_SWEEP}] "
                               f"(one step is a list of one: --dt {start})")
            with np.errstate(all="ignore"):  # an overflowing range is caught below, not warned about
                values = [float(v) for v in np.linspace(float(start), float(stop), n)]
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError:
        raise BadInput(usage) from None
    try:
        return check_dts(values, "step")
    except ScenarioError as e:
        raise BadInput(f"--dt {text!r}: {e}") from None


def _pictures(scenario: Scenario, trajectory: Any, args: argparse.Namespace) -> None:
    wanted = ("plot", "timeseries", "current_at_boat", "animate")
    if not any(getattr(args, name, None) for name in wanted):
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
    if getattr(args, "current_at_boat", None):
        plot.plot_current_at_boat(scenario, trajectory).savefig(args.current_at_boat, dpi=100)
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
        duration = total_time_text(result.dt, len(result.inputs), scenario.horizon.get("free_time"))
        print(f"{name}: {result.status} in {result.iterations} iterations, {result.solve_time:.2f} s, "
              f"cost {result.cost:.6g}, {duration}, max defect {result.max_defect:.2e}{clearance}"
              f"{rates_text(scenario, result)}", file=out)
        return EXIT_OK
    if args.verbose:
        for v in result.diagnosis:
            print(f"  {v['kind']} {v['index']} at knots {v['knots'][0]}..{v['knots'][1]}: {v['message']}",
                  file=sys.stderr)
    print(f"{PROG}: no solution for {name} ({result.status}): {result.message}", file=sys.stderr)
    if result.status == "infeasible":  # a verdict, not a search cut short: its plan gives up the least
        _suggest(scenario, result, args)
        _suggest_rates(result)
    return EXIT_NO_SOLUTION


def rates_text(scenario: Scenario, result: Result) -> str:
    """``, rates up to ... of ...`` for a scenario with rate limits: the
    fastest change of each limited input (from ``start_inputs`` at the first
    step) against its limit; empty without rate limits."""
    limits, start = scenario.limits, scenario.start_inputs
    inputs = np.asarray(result.inputs, dtype=float)
    if not len(inputs):
        return ""
    prev = np.vstack([start if start is not None else inputs[0], inputs[:-1]])
    rate = np.abs(inputs - prev).max(axis=0) / result.dt
    parts = [f"{key} {rate[j]:.4g} of {limits[key]:g} {unit}"
             for j, (key, unit) in enumerate((("thrust_rate", "N/s"), ("thrust_angle_rate", "rad/s")))
             if limits.get(key) is not None]
    return f", rates up to {', '.join(parts)}" if parts else ""


def _suggest_rates(result: Result) -> None:
    """Print the rate limits an infeasible verdict names (a plan exists
    without them)."""
    for v in result.diagnosis:
        if v["kind"] == "rate":
            print(f"{PROG}: {v['message']}", file=sys.stderr)


def _suggest(scenario: Scenario, result: Result, args: argparse.Namespace) -> None:
    """Print what the scenario must give up for the returned plan to be a
    solution (the goal tolerances the diagnosis names) and, for a fixed
    horizon too short, the duration that solves; write the relaxed scenario
    with ``--relaxed``."""
    relaxed = result.relaxed_scenario(scenario)
    old, new = scenario.goal_tolerance, relaxed.goal_tolerance
    changes = [f"goal_tolerance[{i}] {old[i]:.6g} -> {new[i]:.6g}" for i in range(6) if new[i] != old[i]]
    if changes:
        print(f"{PROG}: it solves with " + ", ".join(changes), file=sys.stderr)
    horizon = result.feasible_horizon
    if horizon is not None:
        steps = len(result.inputs)
        print(f"{PROG}: feasible with {horizon:.1f} s instead of {result.dt * steps:.1f} s "
              f"(horizon.dt {horizon / steps:.4g})", file=sys.stderr)
    if getattr(args, "relaxed", None):
        _write(args.relaxed, relaxed.to_json())


def _sweep(args: argparse.Namespace, out: Any) -> int:
    dts = _steps(args.dt)
    settings = dict(_setting(s) for s in args.settings)
    result: Sweep = sweep(args.scenario, dts, threads=args.threads, **settings)
    if args.json:
        _write(args.json, result.to_json())
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from . import plot

        plot.plot_sweep(result).savefig(args.plot, dpi=100)
    print(result.as_table(), file=out)
    if result.shortest() is not None:
        return EXIT_OK
    print(f"{PROG}: no solution for {result.name or args.scenario} at any of the {len(result)} durations",
          file=sys.stderr)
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


# ------------------------------------------------------------- montecarlo


def _montecarlo_parser(sub: Any) -> None:
    c = sub.add_parser("montecarlo", help="sail a scenario's plan through many realizations of noisy water",
                       description="Plan a scenario once and sail the plan through RUNS realizations of "
                                   "noisy water under a controller; print the success rate with its 95 %% "
                                   "Wilson interval (boatsqp.monte_carlo).")
    c.add_argument("scenario", help="scenario file (JSON, SCENARIO.md)")
    c.add_argument("--controller", choices=["open_loop", "lqr", "mpc", "mpc_lqr"], default="mpc", help="default mpc")
    c.add_argument("--runs", type=int, default=1000, help="number of runs (default 1000)")
    c.add_argument("--sigma", type=float, default=0.1, help="current noise, m/s per component (default 0.1)")
    c.add_argument("--length", type=float, default=20.0, help="its correlation length, m (default 20)")
    c.add_argument("--tau", type=float, default=10.0, help="its time constant, s (default 10)")
    c.add_argument("--thrust-noise", type=float, default=0.0, help="relative thrust noise (default 0)")
    c.add_argument("--heading-noise", type=float, default=0.0, help="heading-measurement noise, rad (default 0)")
    c.add_argument("--seed", type=int, default=0, help="seed of the campaign (default 0)")
    c.add_argument("--replan-every", type=float, default=2.0, help="mpc: seconds between replans (default 2)")
    c.add_argument("--threads", type=int, metavar="N", help="campaign threads (default: every core)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler")
    c.add_argument("-o", "--output", metavar="MC.json", help="write the summary and every run ('-': standard output)")
    c.add_argument("--plot", metavar="FAN.png", help="draw the fan of sailed paths with histograms")
    c.add_argument("--no-progress", action="store_true", help="no progress bar on standard error")


def _montecarlo(args: argparse.Namespace, out: Any) -> int:
    from .montecarlo import monte_carlo

    client = None
    if args.scheduler:
        import importlib

        try:
            distributed = importlib.import_module("dask.distributed")
        except ImportError as e:
            raise BadInput("--scheduler needs dask.distributed: pip install 'boatsqp[mc]'") from e
        client = distributed.Client(args.scheduler)
    noise = {"sigma": args.sigma, "length": args.length, "tau": args.tau,
             "thrust": args.thrust_noise, "heading": args.heading_noise}
    mc = monte_carlo(Scenario.from_file(args.scenario), controller=args.controller, runs=args.runs,
                     noise=noise, seed=args.seed, replan_every=args.replan_every, threads=args.threads,
                     client=client, keep_paths=bool(args.plot), progress=False if args.no_progress else None)
    s = mc.summary
    lo, hi = mc.interval
    line = (f"{mc.scenario.name or args.scenario}: {args.controller}, sigma {args.sigma:g} m/s: "
            f"{s['successes']} of {s['runs']} succeeded ({100 * s['success_rate']:.1f} %, "
            f"95 % interval {100 * lo:.1f}-{100 * hi:.1f} %), {s['collisions']} with contact, "
            f"goal error median {s['goal_error'][0]:.3f} m")
    if s["replans"]:
        line += (f"; {s['replans']} replans, median {s['replan_iterations'][0]:g} iterations, "
                 f"{s['replan_millis'][0]:.1f} ms")
    print(line, file=out)
    if args.output:
        _write(args.output, json.dumps({"summary": s, "campaign": mc.campaign, "runs": mc.runs}))
    if args.plot:
        from .plot import plot_monte_carlo

        plot_monte_carlo(mc).savefig(args.plot, dpi=110)
    return EXIT_OK


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    # with the result on standard output, the summary goes to standard error
    written = args.json if args.command == "sweep" else args.output
    out = sys.stderr if written == "-" else sys.stdout
    try:
        _check_outputs(args)
        if args.command == "solve":
            return _solve(args, out)
        if args.command == "sweep":
            return _sweep(args, out)
        if args.command == "montecarlo":
            return _montecarlo(args, out)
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
