"""Pictures of plans: the plan over the current, time series, and a GIF.

Figures are built on matplotlib's Agg canvas without pyplot, so they work
headless and never change the caller's backend; save them with
``ax.figure.savefig(path)`` / ``fig.savefig(path)``.

Conventions (MODEL.md): the body frame has x to starboard and y forward; the
heading ``theta`` is measured from +y toward +x (clockwise seen from above),
so a body point ``b`` is at ``p + R b`` in the world with
``R = [[cos th, sin th], [-sin th, cos th]]``. An obstacle rectangle's
``angle`` turns it like a heading.

``result`` may be a :class:`boatsqp.Result`, a dict in the result format (or
the trajectory file of ``python -m boatsqp simulate``), or a
``(times, states[, inputs])`` tuple. The titles give the total time ``N * dt``
(and, for a scenario with ``horizon.free_time``, the step the planner chose).
:func:`plot_sweep` draws a duration sweep (:func:`boatsqp.sweep`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np

try:
    from matplotlib import animation, colormaps
except ImportError as e:  # pragma: no cover - the tests install the extra
    raise ImportError(f"boatsqp.plot needs matplotlib ({e}): pip install 'boatsqp[plot]'") from e
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from numpy.typing import NDArray

from matplotlib.quiver import Quiver

from ._boatsqp import Result, Scenario, current_at
from .currents import series_at, varies_in_time
from .durations import Sweep, total_time_text

__all__ = ["plot_plan", "plot_timeseries", "plot_current_at_boat", "animate", "plot_sweep", "plot_monte_carlo"]

Array = NDArray[np.float64]
ScenarioLike = Union[Scenario, Dict[str, Any], str, "os.PathLike[str]"]
TIME_CMAP = "viridis"
OBSTACLE_FACE = "#8c8c8c"
CURRENT_COLOR = "#6baed6"


# ---------------------------------------------------------------- geometry


def rotation(theta: float) -> Array:
    """``R`` of the module docstring: body frame to world frame for heading ``theta``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, s], [-s, c]])


def to_world(body: Array, x: float, y: float, theta: float) -> Array:
    """Body-frame points (K, 2) to world points for the pose ``(x, y, theta)``."""
    world: Array = np.asarray(body, dtype=float) @ rotation(theta).T + np.array([x, y])
    return world


def _circle(radius: float, n: int = 48) -> Array:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    ring: Array = radius * np.column_stack([np.cos(a), np.sin(a)])
    return ring


def hull_outline(scenario: Scenario) -> Array:
    """The hull in the body frame as a closed-ring polygon (K, 2), default a disc of radius width/2."""
    hull = scenario.hull
    boat = scenario.boat
    if hull is None:
        return _circle(boat["width"] / 2.0)
    shape = hull["shape"]
    if shape == "disc":
        return _circle(float(hull["radius"]))
    if shape == "rectangle":
        a, b = hull.get("half_extents") or (boat["width"] / 2.0, boat["half_length"])
        return np.array([[-a, -b], [a, -b], [a, b], [-a, b]], dtype=float)
    points: Array = np.asarray(hull["points"], dtype=float)
    return points


def _reference_point(obstacle: dict[str, Any]) -> Array:
    """The point an obstacle's motion moves: the centre, or a polygon's vertex centroid."""
    if obstacle["shape"] == "polygon":
        centroid: Array = np.asarray(obstacle["points"], dtype=float).mean(axis=0)
        return centroid
    return np.asarray(obstacle["center"], dtype=float)


def obstacle_position(obstacle: dict[str, Any], t: float) -> Array:
    """Where the reference point of an obstacle is at time ``t`` (SCENARIO.md motion)."""
    if obstacle.get("velocity") is not None:
        return _reference_point(obstacle) + t * np.asarray(obstacle["velocity"], dtype=float)
    if obstacle.get("path"):
        path = np.asarray(obstacle["path"], dtype=float)
        # piecewise linear, held at its ends: exactly np.interp's behaviour
        return np.array([np.interp(t, path[:, 0], path[:, 1]), np.interp(t, path[:, 0], path[:, 2])])
    return _reference_point(obstacle)


def is_moving(obstacle: dict[str, Any]) -> bool:
    """Whether an obstacle has a velocity or a path."""
    return obstacle.get("velocity") is not None or bool(obstacle.get("path"))


def obstacle_outline(obstacle: dict[str, Any], t: float = 0.0) -> Array:
    """World-frame outline (K, 2) of an obstacle at time ``t``."""
    p = obstacle_position(obstacle, t)
    shape = obstacle["shape"]
    if shape == "circle":
        return _circle(float(obstacle["radius"]), 64) + p
    if shape == "rectangle":
        a, b = obstacle["half_extents"]
        corners = np.array([[-a, -b], [a, -b], [a, b], [-a, b]], dtype=float)
        return to_world(corners, p[0], p[1], float(obstacle.get("angle") or 0.0))
    points = np.asarray(obstacle["points"], dtype=float)
    moved: Array = points - points.mean(axis=0) + p
    return moved


# ---------------------------------------------------------------- inputs


def as_scenario(scenario: ScenarioLike) -> Scenario:
    """A Scenario from a Scenario, a dict in the file format, or a path."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        return Scenario.from_dict(scenario)
    return Scenario.from_file(os.fspath(scenario))


@dataclass
class Trajectory:
    """What the pictures need of a result or a rollout."""

    times: Array
    states: Array
    inputs: Optional[Array] = None
    title: str = ""
    info: dict[str, Any] = field(default_factory=dict)


def as_trajectory(result: Any, scenario: Optional[Scenario] = None) -> Trajectory:
    """A :class:`Trajectory` from a Result, a result or trajectory dict, or a tuple."""
    if isinstance(result, Result):
        d: dict[str, Any] = {
            "times": result.times,
            "states": result.states,
            "inputs": result.inputs,
            "status": result.status,
            "cost": result.cost,
            "iterations": result.iterations,
            "name": result.name,
            "dt": result.dt,
        }
    elif isinstance(result, dict):
        d = dict(result)
    elif isinstance(result, (tuple, list)) and len(result) in (2, 3):
        d = {"times": result[0], "states": result[1]}
        if len(result) == 3:
            d["inputs"] = result[2]
    else:
        raise TypeError(
            f"result must be a Result, a result dict or a (times, states[, inputs]) tuple, not {type(result).__name__}"
        )
    states = np.asarray(d["states"], dtype=float)
    if states.ndim != 2 or states.shape[1] != 6:
        raise ValueError(f"states: expected an array of shape (N + 1, 6), got shape {states.shape}")
    if d.get("times") is not None:
        times = np.asarray(d["times"], dtype=float)
    else:
        dt = float(d.get("dt") or (scenario.dt if scenario is not None else 1.0))
        times = dt * np.arange(len(states))
    if times.shape != (len(states),):
        raise ValueError(f"times: expected an array of shape ({len(states)},), got shape {times.shape}")
    inputs = d.get("inputs")
    inputs_arr = None if inputs is None else np.asarray(inputs, dtype=float).reshape(-1, 2)
    name = d.get("name") or (scenario.name if scenario is not None else "")
    if "status" in d:
        title = f"{name}: {d['status']}"
        if d.get("cost") is not None:
            title += f", cost {float(d['cost']):.4g}"
        if d.get("iterations") is not None:
            title += f", {int(d['iterations'])} iterations"
    else:
        method = d.get("method")
        title = f"{name}: rollout" + (f" ({method})" if method else "")
    return Trajectory(times, states, inputs_arr, title + "\n" + _duration(d, times, scenario), d)


def _duration(d: dict[str, Any], times: Array, scenario: Optional[Scenario]) -> str:
    """The total time of a result or rollout (what its dt was, and how a free-time plan chose it)."""
    n = len(times) - 1
    if d.get("dt") is None or n < 1:
        return f"total time {float(times[-1] - times[0]):.6g} s ({n} steps)"
    # a result of a free-time scenario: the planner chose its dt
    free = scenario.horizon.get("free_time") if scenario is not None and "status" in d else None
    return total_time_text(float(d["dt"]), n, free, sep="\n")


# ---------------------------------------------------------------- plan


def _new_axes(box: Tuple[float, float, float, float], side: float, extra: float) -> Tuple[Figure, Axes]:
    """A figure shaped like the plotted region: its longer side ``side``
    inches, plus ``extra`` inches of width for labels and a colour bar."""
    aspect = (box[1] - box[0]) / (box[3] - box[2])
    if aspect >= 1.0:
        figsize = (side + extra, min(side, side / aspect + 1.0))
    else:
        figsize = (side * aspect + extra, side)
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _bounds(sc: Scenario, traj: Trajectory, times: Sequence[float]) -> Tuple[float, float, float, float]:
    pts = [traj.states[:, :2], sc.start[None, :2]]
    g = sc.goal
    if g[0] is not None and g[1] is not None:
        pts.append(np.array([[g[0], g[1]]]))
    for o in sc.obstacles:
        for t in times if is_moving(o) else [0.0]:
            pts.append(obstacle_outline(o, t))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * max(hi[0] - lo[0], hi[1] - lo[1], 10.0) + 3.0
    lo, hi = lo - pad, hi + pad
    # no sliver of a picture: each side at least half the other
    span = hi - lo
    grow = np.maximum(0.5 * span[::-1] - span, 0.0)
    lo, hi = lo - grow / 2, hi + grow / 2
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def _quiver(ax: Axes, sc: Scenario, box: Tuple[float, float, float, float], t: float, n: int = 22,
            width: float = 0.0025, times: Sequence[float] = ()) -> Optional[Tuple[Quiver, Array, Array]]:
    """The current at time ``t`` as arrows on a grid over ``box``, scaled by
    the fastest arrow over ``t`` and ``times`` (so that an animation's arrows
    keep one scale); returns the quiver and its grid, to move the arrows."""
    current = sc.current
    if current.get("kind", "none") == "none":
        return None
    x0, x1, y0, y1 = box
    spacing = max(x1 - x0, y1 - y0) / n
    xs = np.arange(x0 + spacing / 2, x1, spacing)
    ys = np.arange(y0 + spacing / 2, y1, spacing)
    gx, gy = np.meshgrid(xs, ys)
    cx, cy = current_at(current, gx, gy, t)
    vmax = float(np.hypot(cx, cy).max())
    for other in times:
        ox, oy = current_at(current, gx, gy, float(other))
        vmax = max(vmax, float(np.hypot(ox, oy).max()))
    if vmax <= 0.0:
        return None
    when = f" at t = {t:g} s" if varies_in_time(current) else ""
    # the fastest arrow spans 0.9 grid cells
    q = ax.quiver(gx, gy, cx, cy, color=CURRENT_COLOR, angles="xy", scale_units="xy",
                  scale=vmax / (0.9 * spacing), width=width, zorder=0,
                  label=f"current{when} (up to {vmax:.2g} m/s)")
    return q, gx, gy


def _draw_hull(ax: Axes, body: Array, state: Array, color: Any, alpha: float = 1.0, zorder: int = 4) -> Tuple[Polygon, Any]:
    x, y, th = float(state[0]), float(state[1]), float(state[2])
    outline = to_world(body, x, y, th)
    patch = Polygon(outline, closed=True, facecolor="none", edgecolor=color, lw=1.4, alpha=alpha, zorder=zorder)
    ax.add_patch(patch)
    bow = to_world(np.array([[0.0, 0.0], [0.0, float(body[:, 1].max())]]), x, y, th)
    # a line from the centre of mass to the bow, ending in a dot at the bow
    (line,) = ax.plot(bow[:, 0], bow[:, 1], color=color, lw=1.4, alpha=alpha, zorder=zorder,
                      marker="o", markevery=[1], ms=3.5)
    return patch, line


def plot_plan(scenario: ScenarioLike, result: Any, ax: Optional[Axes] = None, *,
              snapshots: int = 12, quiver: bool = True, current_time: float = 0.0) -> Axes:
    """The plan seen from above.

    The current as a quiver underneath, at ``current_time`` (s); when the
    current varies in time, also an arrow at each snapshot of the boat for
    the current there at that knot's time; static obstacles in grey; moving
    obstacles drawn at the snapshot times, fading with time, their edges
    coloured by time like the hull outlines; the hull with a line to its bow
    at ``snapshots`` evenly spaced knots; the path; start and goal (with the
    goal heading, when fixed). Equal axis scale. Returns the axes.
    """
    sc = as_scenario(scenario)
    traj = as_trajectory(result, sc)
    n = len(traj.states) - 1
    knots = np.unique(np.linspace(0, n, max(2, snapshots)).round().astype(int))
    t_end = float(traj.times[-1]) if n > 0 else 1.0
    norm = Normalize(0.0, t_end if t_end > 0 else 1.0)
    cmap = ScalarMappable(norm=norm, cmap=TIME_CMAP)
    colormap = colormaps[TIME_CMAP]

    def colour(t: float) -> Any:
        return colormap(float(norm(t)))

    snap_times = [float(traj.times[k]) for k in knots]
    box = _bounds(sc, traj, snap_times)
    if ax is None:
        _, ax = _new_axes(box, 7.0, 1.8)

    if quiver:
        _quiver(ax, sc, box, current_time)

    labelled_static = labelled_moving = False
    for o in sc.obstacles:
        if not is_moving(o):
            ax.add_patch(Polygon(obstacle_outline(o), closed=True, facecolor=OBSTACLE_FACE,
                                 edgecolor="#505050", lw=1.0, zorder=2,
                                 label=None if labelled_static else "obstacle"))
            labelled_static = True
            continue
        fine = np.linspace(0.0, t_end, 100)
        centre = np.array([obstacle_position(o, t) for t in fine])
        ax.plot(centre[:, 0], centre[:, 1], ls=":", color="#505050", lw=1.0, zorder=2)
        for i, t in enumerate(snap_times):
            fade = 0.55 * (1.0 - t / (t_end if t_end > 0 else 1.0)) + 0.08
            ax.add_patch(Polygon(obstacle_outline(o, t), closed=True, facecolor=OBSTACLE_FACE,
                                 alpha=fade, edgecolor=colour(t), lw=1.2, zorder=2,
                                 label=None if (labelled_moving or i > 0) else "moving obstacle"))
        labelled_moving = True

    ax.plot(traj.states[:, 0], traj.states[:, 1], color="#08306b", lw=1.2, zorder=3, label="path")
    body = hull_outline(sc)
    for k in knots:
        _draw_hull(ax, body, traj.states[k], colour(float(traj.times[k])))
    if quiver and varies_in_time(sc.current):
        _current_at_knots(ax, sc, traj, knots, box)

    ax.plot(*sc.start[:2], marker="o", ms=8, color="#2ca02c", zorder=6, ls="none", label="start")
    g = sc.goal
    if g[0] is not None and g[1] is not None:
        ax.plot(g[0], g[1], marker="*", ms=14, color="#d62728", zorder=6, ls="none", label="goal")
        if g[2] is not None:
            arrow = to_world(np.array([[0.0, 0.0], [0.0, 2.0 * float(body[:, 1].max())]]), g[0], g[1], g[2])
            ax.annotate("", xy=arrow[1], xytext=arrow[0], zorder=6,
                        arrowprops={"arrowstyle": "->", "color": "#d62728", "lw": 1.5})

    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.grid(True, alpha=0.25)
    ax.set_title(traj.title)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    ax.figure.colorbar(cmap, ax=ax, label="time (s)", shrink=0.8)
    return ax


def _current_at_knots(ax: Axes, sc: Scenario, traj: Trajectory, knots: Any,
                      box: Tuple[float, float, float, float]) -> None:
    """Arrows of the current at the boat, each at its knot's time."""
    states = traj.states[knots]
    cx, cy = series_at(sc.current, states, traj.times[knots])
    vmax = float(np.hypot(cx, cy).max())
    if vmax <= 0.0:
        return
    length = 0.06 * max(box[1] - box[0], box[3] - box[2])
    ax.quiver(states[:, 0], states[:, 1], cx, cy, color="#08519c", angles="xy", scale_units="xy",
              scale=vmax / length, width=0.004, zorder=5,
              label=f"current at the boat, at the knot's time (up to {vmax:.2g} m/s)")


def plot_current_at_boat(scenario: ScenarioLike, result: Any) -> Figure:
    """The current the boat sails in against time: its east and north
    components, its speed, and its component along the boat's heading, each
    at the knot's position and time."""
    sc = as_scenario(scenario)
    traj = as_trajectory(result, sc)
    cx, cy = series_at(sc.current, traj.states, traj.times)
    th = traj.states[:, 2]
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    t = traj.times
    top.plot(t, cx, label="east (cx)", color="#08519c")
    top.plot(t, cy, label="north (cy)", color="#a50f15")
    top.plot(t, np.hypot(cx, cy), label="speed", color="#252525", ls="--")
    top.axhline(0.0, color="0.6", lw=0.8)
    top.set_ylabel("current (m/s)")
    top.legend(loc="best", fontsize=8)
    top.grid(True, alpha=0.3)
    bottom.plot(t, cx * np.sin(th) + cy * np.cos(th), color="#08306b", label="along the heading (+: from astern)")
    bottom.axhline(0.0, color="0.6", lw=0.8)
    bottom.set_ylabel("along heading (m/s)")
    bottom.set_xlabel("time (s)")
    bottom.legend(loc="best", fontsize=8)
    bottom.grid(True, alpha=0.3)
    fig.suptitle(f"{traj.title}: the current at the boat")
    return fig


# ---------------------------------------------------------------- time series

_STATE_LABELS = ["x (m)", "y (m)", "theta (rad)", "vx (m/s)", "vy (m/s)", "omega (rad/s)"]


def plot_timeseries(scenario: ScenarioLike, result: Any) -> Figure:
    """States and inputs against time: the goal of each fixed component
    (with its tolerance) at the final time, the input bounds dashed."""
    sc = as_scenario(scenario)
    traj = as_trajectory(result, sc)
    fig = Figure(figsize=(10.0, 11.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(5, 2, sharex=True)
    t = traj.times
    goal, tol = sc.goal, sc.goal_tolerance
    for i, label in enumerate(_STATE_LABELS):
        ax = axes.flat[i]
        ax.plot(t, traj.states[:, i], color="#08306b", lw=1.3)
        if goal[i] is not None:
            ax.errorbar([t[-1]], [goal[i]], yerr=[[tol[i]], [tol[i]]], fmt="*", color="#d62728",
                        ms=10, capsize=4, label="goal")
            ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    limits = sc.limits
    for j, (label, bound) in enumerate([("F (N)", limits["thrust"]), ("delta (rad)", limits["thrust_angle"])]):
        ax = axes.flat[6 + j]
        if traj.inputs is not None and len(traj.inputs):
            ax.stairs(traj.inputs[:, j], t[: len(traj.inputs) + 1], color="#08306b", lw=1.3, baseline=None)
        for b in (bound, -bound):
            ax.axhline(b, ls="--", color="#d62728", lw=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.set_ylim(-1.15 * bound, 1.15 * bound)
    _rate_panels(axes.flat[8:10], sc, traj)
    fig.suptitle(traj.title)
    return fig


def _rate_panels(axes: Sequence[Axes], sc: Scenario, traj: Trajectory) -> None:
    """The inputs' rates of change, ``(u[k] - u[k-1]) / dt`` (from
    ``start_inputs`` at the first step when the scenario gives it), with
    the rate limits dashed where the scenario sets them."""
    limits = sc.limits
    names = [("dF/dt (N/s)", "thrust_rate"), ("d delta/dt (rad/s)", "thrust_angle_rate")]
    t = traj.times
    for j, (label, key) in enumerate(names):
        ax = axes[j]
        if traj.inputs is not None and len(traj.inputs) and len(t) > 1:
            dt = float(t[1] - t[0])
            u = np.asarray(traj.inputs[:, j], dtype=float)
            start = sc.start_inputs
            prev = np.concatenate(([start[j]], u[:-1])) if start is not None else np.concatenate(([u[0]], u[:-1]))
            rate = (u - prev) / dt
            ax.stairs(rate, t[: len(u) + 1], color="#08306b", lw=1.3, baseline=None)
        bound = limits.get(key)
        if bound is not None:
            for b in (bound, -bound):
                ax.axhline(b, ls="--", color="#d62728", lw=1.0, label=f"{key} {bound:g}" if b > 0 else None)
            ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(label)
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)


# ---------------------------------------------------------------- animation


def animate(scenario: ScenarioLike, result: Any, path: Union[str, "os.PathLike[str]"], *,
            fps: int = 12, max_frames: int = 160, dpi: int = 80) -> str:
    """Write a GIF of the boat and the moving obstacles over the plan; returns the path.

    One frame per knot (every few knots when there are more than
    ``max_frames``), the path so far as a trail, the current underneath (at
    each frame's time: the arrows move when the current varies in time).
    """
    sc = as_scenario(scenario)
    traj = as_trajectory(result, sc)
    n = len(traj.states) - 1
    frames = np.unique(np.linspace(0, n, min(n + 1, max_frames)).round().astype(int))
    box = _bounds(sc, traj, [float(traj.times[k]) for k in frames])
    fig, ax = _new_axes(box, 6.0, 0.8)
    # the arrows move with a current that varies in time, on one scale
    moving_current = varies_in_time(sc.current)
    arrows = _quiver(ax, sc, box, 0.0, n=18, width=0.004,
                     times=[float(traj.times[k]) for k in frames] if moving_current else ())
    moving = []
    for o in sc.obstacles:
        patch = Polygon(obstacle_outline(o, 0.0), closed=True, facecolor=OBSTACLE_FACE,
                        edgecolor="#505050", lw=1.0, zorder=2)
        ax.add_patch(patch)
        if is_moving(o):
            moving.append((o, patch))
    ax.plot(traj.states[:, 0], traj.states[:, 1], color="#08306b", lw=0.8, alpha=0.25, zorder=3)
    (trail,) = ax.plot([], [], color="#08306b", lw=1.6, zorder=3)
    body = hull_outline(sc)
    hull, bow = _draw_hull(ax, body, traj.states[0], "#7f2704", zorder=5)
    hull.set_alpha(None)  # let the face keep its own transparency
    hull.set_facecolor((0.99, 0.55, 0.24, 0.6))
    ax.plot(*sc.start[:2], marker="o", ms=7, color="#2ca02c", zorder=6, ls="none")
    g = sc.goal
    if g[0] is not None and g[1] is not None:
        ax.plot(g[0], g[1], marker="*", ms=12, color="#d62728", zorder=6, ls="none")
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=10,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.grid(True, alpha=0.25)
    ax.set_title(traj.title, fontsize=10)
    tip = float(body[:, 1].max())

    def draw(k: int) -> list[Any]:
        s = traj.states[k]
        t = float(traj.times[k])
        hull.set_xy(to_world(body, s[0], s[1], s[2]))
        b = to_world(np.array([[0.0, 0.0], [0.0, tip]]), s[0], s[1], s[2])
        bow.set_data(b[:, 0], b[:, 1])
        trail.set_data(traj.states[: k + 1, 0], traj.states[: k + 1, 1])
        for o, patch in moving:
            patch.set_xy(obstacle_outline(o, t))
        clock.set_text(f"t = {t:5.1f} s")
        changed = [hull, bow, trail, clock] + [p for _, p in moving]
        if arrows is not None and moving_current:
            q, gx, gy = arrows
            cx, cy = current_at(sc.current, gx, gy, t)
            q.set_UVC(cx, cy)
            changed.append(q)
        return changed

    anim = animation.FuncAnimation(fig, draw, frames=[int(k) for k in frames], blit=False)
    out = os.fspath(path)
    anim.save(out, writer=animation.PillowWriter(fps=fps), dpi=dpi)
    return out


# ---------------------------------------------------------------- duration sweep


def plot_sweep(sweep: Union[Sweep, Dict[str, Any]]) -> Figure:
    """Cost and success against the total duration ``N * dt`` of a duration sweep.

    ``sweep`` is a :class:`boatsqp.Sweep` or its JSON content
    (``Sweep.to_dict()``, the file of ``python -m boatsqp sweep --json``).
    Above, the total cost of the durations that solved (and, when the scenario
    weighs time, the fixed-time cost without it, dashed); below, which
    durations solved and why the others did not. The shortest duration that
    solved is marked on both.
    """
    d = sweep.to_dict(results=False) if isinstance(sweep, Sweep) else dict(sweep)
    if not isinstance(d.get("points"), list):
        raise TypeError(f"sweep must be a Sweep or its dict (with 'points'), not {type(sweep).__name__}")
    points = sorted(d["points"], key=lambda p: float(p["duration"]))
    duration = np.array([float(p["duration"]) for p in points])
    ok = np.array([bool(p["success"]) for p in points], dtype=bool)

    def column(key: str) -> Array:
        return np.array([np.nan if p[key] is None else float(p[key]) for p in points])

    total, cost = column("total_cost"), column("cost")
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    top.plot(duration[ok], total[ok], marker="o", color="#08306b", lw=1.3, label="total cost")
    weight = float(d.get("time_weight") or 0.0)
    if weight > 0.0:
        top.plot(duration[ok], cost[ok], marker=".", ls="--", color="#6baed6", lw=1.0,
                 label=f"cost without time (time weight {weight:g})")
    top.set_ylabel("cost")
    top.grid(True, alpha=0.3)

    bottom.scatter(duration[ok], np.ones(int(ok.sum())), marker="o", color="#2ca02c", zorder=3, label="solved")
    bottom.scatter(duration[~ok], np.zeros(int((~ok).sum())), marker="x", color="#d62728", zorder=3,
                   label="not solved")
    for p in points:
        if not p["success"]:
            bottom.annotate(str(p["status"]), (float(p["duration"]), 0.0), xytext=(0, 6),
                            textcoords="offset points", ha="center", fontsize=7, color="#d62728")
    bottom.set_yticks([0, 1], ["failed", "solved"])
    bottom.set_ylim(-0.6, 1.6)
    bottom.set_xlabel("total duration N * dt (s)")
    bottom.grid(True, alpha=0.3)

    title = f"{d.get('name') or 'scenario'}: duration sweep, N = {d.get('steps')} steps"
    if ok.any():
        shortest = float(duration[ok].min())
        for ax in (top, bottom):
            ax.axvline(shortest, ls=":", color="#2ca02c", lw=1.2)
        title += f"\nshortest solved: {shortest:.6g} s of {len(points)} durations"
    else:
        title += f"\nno duration solved ({len(points)} tried)"
    if ok.any() or weight > 0.0:
        top.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    return fig


# ---------------------------------------------------------------- monte carlo


def plot_monte_carlo(mc: Any, max_paths: int = 400) -> Figure:
    """The fan of a Monte Carlo campaign (:func:`boatsqp.monte_carlo` with ``keep_paths=True``).

    Left, the sailed paths (green: success, red: failure; at most
    ``max_paths`` of them, the first in run order) over the nominal plan
    (black) and the obstacles at t = 0; right, histograms of the goal
    position error (the arrival tolerance dashed) and of the minimum
    clearance (contact at 0 dashed).
    """
    runs = list(mc.runs)
    paths = [r for r in runs if r.get("path")]
    if not paths:
        raise ValueError("plot_monte_carlo needs the sailed paths: run monte_carlo(..., keep_paths=True)")
    sc = mc.scenario
    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.6, 1.0])
    ax = fig.add_subplot(grid[:, 0])
    for o in sc.obstacles:
        ax.add_patch(Polygon(obstacle_outline(o, 0.0), closed=True, facecolor=OBSTACLE_FACE,
                             edgecolor="black", lw=0.6, alpha=0.8, zorder=2))
    for r in paths[:max_paths]:
        p = np.asarray(r["path"], dtype=float)
        ax.plot(p[:, 0], p[:, 1], color="#2ca02c" if r["success"] else "#d62728", lw=0.6, alpha=0.25,
                zorder=3)
    plan = np.asarray(mc.plan.states, dtype=float)
    ax.plot(plan[:, 0], plan[:, 1], color="black", lw=1.6, label="plan", zorder=4)
    goal = sc.goal
    if goal[0] is not None and goal[1] is not None:
        ax.plot([goal[0]], [goal[1]], marker="*", color="gold", markeredgecolor="black", ms=12, zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)

    s = mc.summary
    camp = mc.campaign
    err = np.array([float(r["goal_error"]) for r in runs])
    h1 = fig.add_subplot(grid[0, 1])
    h1.hist(err, bins=30, color="#08306b", alpha=0.8)
    arrival = camp.get("arrival") or [max(float(sc.goal_tolerance[0]), 0.5)]
    h1.axvline(float(arrival[0]), ls="--", color="black", lw=1.0, label="arrival tolerance (x)")
    h1.set_xlabel("goal position error at the end (m)")
    h1.set_ylabel("runs")
    h1.legend(fontsize=8)
    h2 = fig.add_subplot(grid[1, 1])
    clear = np.array([float(r["min_clearance"]) for r in runs if r["min_clearance"] is not None])
    if clear.size:
        h2.hist(clear, bins=30, color="#6baed6", alpha=0.9)
    h2.axvline(0.0, ls="--", color="#d62728", lw=1.0, label="contact")
    h2.set_xlabel("minimum clearance (m)")
    h2.set_ylabel("runs")
    h2.legend(fontsize=8)
    lo, hi = s["interval"]
    sigma = camp["noise"]["sigma"]
    fig.suptitle(f"{sc.name or 'scenario'}: {camp['controller']['kind']}, sigma {sigma:g} m/s, "
                 f"{s['successes']} of {s['runs']} succeeded (95 % interval {100 * lo:.1f}-{100 * hi:.1f} %)")
    return fig
