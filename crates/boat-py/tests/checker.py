"""An independent checker of planner results, for the pytest suite.

It shares nothing with the planner but the file format (SCENARIO.md): it reads
a scenario and a result as plain JSON content (dicts or file paths), never a
``boatsqp`` object, and recomputes everything from the returned states and
inputs with its own transcription of MODEL.md (numpy), its own obstacle
motion and its own geometry (shapely for polygons and rectangles, closed
form for discs):

- the start state and the forward- (or backward-) Euler defect of every step;
- the goal, component by component, with its tolerances and ``null`` entries;
- the input bounds (thrust, reverse thrust, thrust angle, rate limits);
- the hull-to-obstacle clearance at every knot, moving obstacles included;
- the cost, from the scenario's weights.

NaN anywhere counts as a violation (an infinite excess), never as a pass.
What it does not know (current fields other than none, uniform, whirlpool,
vortex and river; a polygon moved along a ``path``; non-convex polygons; any
key it does not recognise) makes an explicit *unsupported* verdict: ``ok`` is
then False, so a test can never pass by the checker not looking.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

# Table I of the seed paper, as MODEL.md gives it
TABLE_I: Dict[str, float] = {
    "mass": 15000.0, "half_length": 8.0, "width": 5.0, "draft": 2.0, "drag_arm": 7.0,
    "c_front": 0.05, "c_side": 0.4, "water_density": 1000.0, "abs_smoothing": 0.1,
}
DEFAULT_THRUST = 10000.0
DEFAULT_THRUST_ANGLE = 2.0 * math.pi / 5.0

SCENARIO_KEYS = {"name", "boat", "hull", "current", "start", "goal", "goal_tolerance", "horizon", "limits",
                 "start_inputs", "obstacles", "clearance", "costs", "solver"}
LIMIT_KEYS = {"thrust", "thrust_angle", "reverse_thrust", "thrust_rate", "thrust_angle_rate"}
COST_KEYS = {"fuel", "distance", "time", "smoothness"}
HORIZON_KEYS = {"steps", "dt", "free_time"}
CURRENT_PARAMS = {
    "none": (set(), set()),
    "uniform": ({"vx", "vy"}, set()),
    "whirlpool": (set(), {"scale", "center"}),
    "vortex": (set(), {"scale", "center"}),
    "river": ({"vmax", "half_width"}, {"center", "angle"}),
    "grid": ({"origin", "spacing", "shape", "vx", "vy"}, {"interpolation", "time_origin", "time_step"}),
    "tidal": ({"base", "constituents"}, {"mean"}),
}

Json = Dict[str, Any]
Source = Union[Json, str, "PathLike[str]"]


class Unsupported(Exception):
    """Something the checker does not know how to check."""


def _load(source: Source) -> Json:
    if isinstance(source, dict):
        # a round trip through JSON: the file format, whatever produced the dict
        return dict(json.loads(json.dumps(source, default=_to_json)))
    return dict(json.loads(Path(source).read_text()))


def _to_json(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON content: {type(o).__name__}")


def _amax(a: Any) -> float:
    """Largest absolute entry; infinite when any entry is NaN (0 for nothing)."""
    a = np.abs(np.asarray(a, dtype=float))
    if a.size == 0:
        return 0.0
    if np.isnan(a).any():
        return math.inf
    return float(a.max())


def _excess(e: Any) -> float:
    """Largest ``max(0, e)``; infinite when any entry is NaN."""
    e = np.asarray(e, dtype=float)
    if e.size == 0:
        return 0.0
    if np.isnan(e).any():
        return math.inf
    return float(max(0.0, e.max()))


# ---------------------------------------------------------------- MODEL.md


def boat_parameters(boat: Optional[Json]) -> Dict[str, float]:
    boat = boat or {}
    unknown = set(boat) - set(TABLE_I)
    if unknown:
        raise Unsupported(f"boat parameters {sorted(unknown)}")
    return {k: float(boat.get(k, v)) for k, v in TABLE_I.items()}


def _catmull_rom(u: np.ndarray) -> np.ndarray:
    """Weights of samples i-1, i, i+1, i+2 at fraction u of the cell [i, i+1] (rows: points)."""
    u2, u3 = u * u, u * u * u
    return 0.5 * np.stack([-u + 2 * u2 - u3, 2 - 5 * u2 + 3 * u3, u + 4 * u2 - 3 * u3, -u2 + u3], axis=-1)


def _axis(c: np.ndarray, n: int, cubic: bool) -> Tuple[np.ndarray, np.ndarray]:
    """Sample indices (-1 and n are ghosts) and weights along one axis of ``n`` samples at grid
    coordinates ``c``; outside [0, n-1] the edge value holds."""
    c = np.clip(c, 0.0, n - 1.0)
    i = np.minimum(np.floor(c), n - 2).astype(int)
    u = c - i
    if cubic:
        return i[..., None] + np.arange(-1, 3), _catmull_rom(u)
    return i[..., None] + np.arange(2), np.stack([1.0 - u, u], axis=-1)


def _ghost(k: np.ndarray, n: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index ``k`` on an axis of ``n`` samples: the nearest real sample, its inner neighbour,
    and how far beyond the end ``k`` lies (0 inside, 1 for a ghost)."""
    k0 = np.clip(k, 0, n - 1)
    inner = np.where(k < 0, 1, np.where(k > n - 1, n - 2, k0))
    return k0, inner, np.abs(k - k0).astype(float)


def _grid_velocity(g: Json, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """MODEL.md's grid field: Catmull-Rom or bilinear in x, y and, with frames, in t; the edge
    values hold outside the grid and its time span. A ghost sample beyond an end is extrapolated
    linearly from the nearest real sample, ``p0 + sum over the axes it lies beyond of (p0 - p1)``
    (``2 p0 - p1`` beyond one end; at corners the corrections add, the rule tests/check and
    boat-dynamics follow, since MODEL.md does not single corners out)."""
    shape = [int(v) for v in g["shape"]]
    interpolation = g.get("interpolation", "bicubic")
    if interpolation not in ("bicubic", "bilinear") or len(shape) not in (2, 3) or min(shape) < 2:
        raise Unsupported(f"grid interpolation {interpolation!r} or shape {shape}")
    cubic = interpolation == "bicubic"
    timed = len(shape) == 3
    if timed != ("time_step" in g):
        raise Unsupported(f"grid shape {shape} with time_step {g.get('time_step')}")
    x0, y0 = (float(v) for v in g["origin"])
    dx, dy = (float(v) for v in g["spacing"])
    nx, ny = shape[0], shape[1]
    nt = shape[2] if timed else 1
    ix, wx = _axis((x - x0) / dx, nx, cubic)
    iy, wy = _axis((y - y0) / dy, ny, cubic)
    if timed:
        it, wt = _axis((t - float(g.get("time_origin", 0.0))) / float(g["time_step"]), nt, cubic)
    else:
        it, wt = np.zeros(x.shape + (1,), dtype=int), np.ones(x.shape + (1,))
    out = []
    for name in ("vx", "vy"):
        a = np.asarray(g[name], dtype=float)
        a = a if timed else a[None]
        if a.shape != (nt, ny, nx):
            raise Unsupported(f"grid {name} of shape {a.shape} for shape {shape}")
        v = np.zeros(x.shape)
        for p in range(it.shape[-1]):
            n0, n1, gt = _ghost(it[..., p], nt)
            for q in range(iy.shape[-1]):
                j0, j1, gj = _ghost(iy[..., q], ny)
                for r in range(ix.shape[-1]):
                    i0, i1, gi = _ghost(ix[..., r], nx)
                    base = a[n0, j0, i0]
                    sample = (base + gi * (base - a[n0, j0, i1]) + gj * (base - a[n0, j1, i0])
                              + gt * (base - a[n1, j0, i0]))
                    v = v + wt[..., p] * wy[..., q] * wx[..., r] * sample
        out.append(v)
    return out[0], out[1]


def _tidal_factor(current: Json, t: np.ndarray) -> np.ndarray:
    """s(t) = mean + sum_i amplitude_i cos(2 pi t / period_i - phase_i)."""
    s = np.zeros(t.shape) + float(current.get("mean", 0.0))
    for c in current["constituents"]:
        if set(c) - {"amplitude", "period", "phase"}:
            raise Unsupported(f"tidal constituent keys {sorted(c)}")
        s = s + float(c["amplitude"]) * np.cos(2 * math.pi * t / float(c["period"]) - float(c.get("phase", 0.0)))
    return s


def current_velocity(current: Optional[Json], x: np.ndarray, y: np.ndarray,
                     t: Any = 0.0) -> Tuple[np.ndarray, np.ndarray]:
    """(cx, cy) of MODEL.md's fields at arrays of points and times ``t`` (scenario time, broadcast)."""
    current = current or {"kind": "none"}
    kind = current.get("kind")
    if kind not in CURRENT_PARAMS:
        raise Unsupported(f"current kind {kind!r}")
    required, optional = CURRENT_PARAMS[kind]
    given = set(current) - {"kind"}
    if given - required - optional:
        raise Unsupported(f"current parameters {sorted(given - required - optional)} of {kind}")
    if required - given:
        raise Unsupported(f"current {kind} without {sorted(required - given)} (MODEL.md gives no default)")
    x, y, t = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, t)))
    zero = np.zeros(x.shape)
    if kind == "grid":
        return _grid_velocity(current, x, y, t)
    if kind == "tidal":
        base = current["base"]
        if not isinstance(base, dict) or base.get("kind") == "tidal":
            raise Unsupported(f"tidal base {base!r}")
        bx, by = current_velocity(base, x, y, t)
        s = _tidal_factor(current, t)
        return s * bx, s * by
    if kind == "none":
        return zero, zero.copy()
    if kind == "uniform":
        return zero + float(current["vx"]), zero + float(current["vy"])
    x0, y0 = (float(c) for c in current.get("center", [0.0, 0.0]))
    X, Y = x - x0, y - y0
    if kind in ("whirlpool", "vortex"):
        scale = float(current.get("scale", 1.0))
        r1 = np.sqrt(X * X + Y * Y) + 1.0
        if kind == "whirlpool":
            return scale * -Y / r1, scale * (-X - Y) / r1
        return scale * -Y / r1, scale * X / r1
    # river: along the direction `angle` (measured like a heading, from +y toward +x)
    angle = float(current.get("angle", 0.0))
    along = (math.sin(angle), math.cos(angle))
    n = X * math.cos(angle) - Y * math.sin(angle)  # across the channel (to starboard of `along`)
    q = n / float(current["half_width"])
    speed = np.where(np.abs(q) <= 1.0, float(current["vmax"]) * (1.0 - q * q), 0.0)
    return speed * along[0], speed * along[1]


def derivative(states: np.ndarray, inputs: np.ndarray, boat: Dict[str, float],
               current: Optional[Json], t: Any = 0.0) -> np.ndarray:
    """dx/dt of MODEL.md for rows of states and inputs (same number of rows) at times ``t``."""
    states = np.atleast_2d(np.asarray(states, dtype=float))
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    x, y, th, vx, vy, om = states.T
    F, delta = inputs.T
    m, l, w, h, d = boat["mass"], boat["half_length"], boat["width"], boat["draft"], boat["drag_arm"]
    rho, eps, cf, cs = boat["water_density"], boat["abs_smoothing"], boat["c_front"], boat["c_side"]
    c, s = np.cos(th), np.sin(th)
    area_y = w * h * c**2 + 2 * l * h * s**2
    area_x = w * h * s**2 + 2 * l * h * c**2
    coef_y = cf * c**2 + cs * s**2
    coef_x = cf * s**2 + cs * c**2
    cx, cy = current_velocity(current, x, y, t)
    rx, ry = vx - cx, vy - cy
    drag_x = -0.5 * rho * coef_x * area_x * rx * np.sqrt(rx**2 + eps)
    drag_y = -0.5 * rho * coef_y * area_y * ry * np.sqrt(ry**2 + eps)
    tau = -0.25 * rho * cs * h * l**4 * om * np.sqrt(om**2 + eps)
    inertia = m * ((2 * l) ** 2 + w**2) / 12.0
    return np.column_stack([
        vx,
        vy,
        om,
        (F * np.sin(th + delta) + drag_x) / m,
        (F * np.cos(th + delta) + drag_y) / m,
        (-F * l * np.sin(delta) + d * (drag_x * c - drag_y * s) + tau) / inertia,
    ])


# ---------------------------------------------------------------- geometry


@dataclass
class Disc:
    center: np.ndarray
    radius: float


@dataclass
class Convex:
    points: np.ndarray  # (k, 2), world frame


Shape = Union[Disc, Convex]


def body_to_world(points: np.ndarray, x: float, y: float, theta: float) -> np.ndarray:
    """Body frame (x starboard, y forward) to world, for a heading measured from +y toward +x."""
    p = np.asarray(points, dtype=float)
    c, s = math.cos(theta), math.sin(theta)
    return np.column_stack([x + p[:, 0] * c + p[:, 1] * s, y - p[:, 0] * s + p[:, 1] * c])


def box(a: float, b: float) -> np.ndarray:
    """The corners of a [-a, a] x [-b, b] box (across, along)."""
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]], dtype=float)


def _convex_points(points: Any, what: str) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3 or not np.isfinite(p).all():
        raise Unsupported(f"{what}: not a polygon of 3 or more finite points")
    e = np.roll(p, -1, axis=0) - p
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if not (np.all(cross >= -1e-12) or np.all(cross <= 1e-12)) or np.all(np.abs(cross) <= 1e-12):
        raise Unsupported(f"{what}: not a convex polygon")
    return p


def hull_shape(scenario: Json, boat: Dict[str, float]) -> Tuple[str, Any]:
    """('disc', radius) or ('polygon', body-frame points)."""
    hull = scenario.get("hull") or {"shape": "disc", "radius": boat["width"] / 2}
    kind = hull.get("shape")
    if kind == "disc" and set(hull) <= {"shape", "radius"}:
        return "disc", float(hull.get("radius", boat["width"] / 2))
    if kind == "rectangle" and set(hull) <= {"shape", "half_extents"}:
        a, b = hull.get("half_extents", [boat["width"] / 2, boat["half_length"]])
        return "polygon", box(float(a), float(b))
    if kind == "polygon" and set(hull) <= {"shape", "points"}:
        return "polygon", _convex_points(hull["points"], "hull")
    raise Unsupported(f"hull {hull}")


def hull_at(hull: Tuple[str, Any], state: np.ndarray) -> Shape:
    kind, data = hull
    if kind == "disc":
        return Disc(np.array(state[:2], dtype=float), data)
    return Convex(body_to_world(data, state[0], state[1], state[2]))


def _path_point(path: Any, t: float) -> np.ndarray:
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or np.any(np.diff(p[:, 0]) < 0):
        raise Unsupported(f"obstacle path {path}: not rows [t, x, y] in time order")
    if t <= p[0, 0]:
        return p[0, 1:].copy()
    for a, b in zip(p[:-1], p[1:]):
        if t <= b[0]:
            s = (t - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 1.0
            return a[1:] + s * (b[1:] - a[1:])
    return p[-1, 1:].copy()


def obstacle_at(o: Json, t: float, index: int) -> Shape:
    """Obstacle ``index`` at time ``t`` (SCENARIO.md: velocity or path, held at its ends)."""
    kind = o.get("shape")
    motion = {"velocity", "path"} & set(o)
    allowed = {"circle": {"center", "radius"}, "rectangle": {"center", "half_extents", "angle"},
               "polygon": {"points"}}.get(kind)
    if allowed is None or set(o) - allowed - {"shape", "velocity", "path"} or len(motion) > 1:
        raise Unsupported(f"obstacles[{index}] {o}")
    if kind == "polygon":
        pts = _convex_points(o["points"], f"obstacles[{index}]")
        if "path" in o:
            raise Unsupported(f"obstacles[{index}]: a polygon moved along a path (SCENARIO.md names no reference point)")
        if "velocity" in o:
            pts = pts + t * np.asarray(o["velocity"], dtype=float)
        return Convex(pts)
    center = np.asarray(o["center"], dtype=float)
    if "velocity" in o:
        center = center + t * np.asarray(o["velocity"], dtype=float)
    elif "path" in o:
        center = _path_point(o["path"], t)
    if kind == "circle":
        return Disc(center, float(o["radius"]))
    a, b = o["half_extents"]
    return Convex(body_to_world(box(float(a), float(b)), center[0], center[1], float(o.get("angle", 0.0))))


def _penetration(a: np.ndarray, b: np.ndarray) -> float:
    """Penetration depth of two overlapping convex polygons (separating axes over their edge normals)."""
    depth = math.inf
    for poly in (a, b):
        e = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([e[:, 1], -e[:, 0]])
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        pa, pb = a @ normals.T, b @ normals.T
        overlap = np.minimum(pa.max(axis=0) - pb.min(axis=0), pb.max(axis=0) - pa.min(axis=0))
        depth = min(depth, float(overlap.min()))
    return max(depth, 0.0)


def signed_distance(p: Shape, q: Shape) -> float:
    """Distance between two shapes, negative when they overlap."""
    if isinstance(p, Disc) and isinstance(q, Disc):
        return float(np.hypot(*(p.center - q.center))) - p.radius - q.radius
    from shapely.geometry import Point, Polygon

    if isinstance(p, Disc) or isinstance(q, Disc):
        disc, poly = (p, q) if isinstance(p, Disc) else (q, p)
        assert isinstance(disc, Disc) and isinstance(poly, Convex)
        shape, centre = Polygon(poly.points), Point(*disc.center)
        d = shape.exterior.distance(centre)
        return (-d if shape.covers(centre) else d) - disc.radius
    assert isinstance(p, Convex) and isinstance(q, Convex)
    a, b = Polygon(p.points), Polygon(q.points)
    if a.intersects(b):
        return -_penetration(p.points, q.points)
    return float(a.distance(b))


# ---------------------------------------------------------------- the verdict


@dataclass
class Verdict:
    """What the checker found. ``ok``: supported and no violation."""

    unsupported: List[str] = field(default_factory=list)
    failures: List[str] = field(default_factory=list)
    start_error: float = math.nan
    max_defect: float = math.nan  # dynamics only
    goal_excess: Dict[int, float] = field(default_factory=dict)
    limit_excess: float = math.nan
    min_clearance: Optional[float] = None
    cost: float = math.nan

    @property
    def ok(self) -> bool:
        return not self.unsupported and not self.failures

    def violated(self, what: str) -> bool:
        """Whether a failure of this kind (start, dynamics, goal, limit, obstacle, shape, dt) was found."""
        return any(f.startswith(what) for f in self.failures)

    def __str__(self) -> str:
        if self.ok:
            return (f"verified: defect {self.max_defect:.2e}, cost {self.cost:.6g}, "
                    f"min clearance {self.min_clearance}")
        return "; ".join([f"unsupported: {u}" for u in self.unsupported] + self.failures)


def check(scenario: Source, result: Source, *, defect_tol: float = 1e-6, tol: float = 1e-6) -> Verdict:
    """Check a result (file format) against its scenario (file format)."""
    v = Verdict()
    try:
        _check(_load(scenario), _load(result), v, defect_tol, tol)
    except Unsupported as e:
        v.unsupported.append(str(e))
    return v


def _check(sc: Json, res: Json, v: Verdict, defect_tol: float, tol: float) -> None:
    if set(sc) - SCENARIO_KEYS:
        raise Unsupported(f"scenario keys {sorted(set(sc) - SCENARIO_KEYS)}")
    boat = boat_parameters(sc.get("boat"))
    hull = hull_shape(sc, boat)
    current = sc.get("current")
    current_velocity(current, np.zeros(1), np.zeros(1))  # unsupported fields fail here, before any number
    horizon = sc["horizon"]
    if set(horizon) - HORIZON_KEYS:
        raise Unsupported(f"horizon keys {sorted(set(horizon) - HORIZON_KEYS)}")
    solver = sc.get("solver") or {}
    transcription = solver.get("transcription", "forward_euler")
    if transcription not in ("forward_euler", "backward_euler"):
        raise Unsupported(f"transcription {transcription!r}")
    limits = sc.get("limits") or {}
    if set(limits) - LIMIT_KEYS:
        raise Unsupported(f"limit keys {sorted(set(limits) - LIMIT_KEYS)}")
    costs = sc.get("costs") or {}
    if set(costs) - COST_KEYS:
        raise Unsupported(f"cost keys {sorted(set(costs) - COST_KEYS)}")

    n = int(horizon["steps"])
    states = np.asarray(res["states"], dtype=float)
    inputs = np.asarray(res["inputs"], dtype=float)
    if inputs.size == 0:
        inputs = inputs.reshape(0, 2)
    if states.shape != (n + 1, 6) or inputs.shape != (n, 2):
        v.failures.append(f"shape: states {states.shape}, inputs {inputs.shape} for N = {n}")
        return
    bad = ~np.isfinite(states).all(axis=1)
    if bad.any() or not np.isfinite(inputs).all():
        v.failures.append(f"shape: non-finite states at knots {np.flatnonzero(bad).tolist()[:10]} "
                          f"or inputs at {np.flatnonzero(~np.isfinite(inputs).all(axis=1)).tolist()[:10]}")

    # the step: fixed, or chosen within free_time's bounds
    dt = float(res.get("dt", horizon["dt"]))
    free = horizon.get("free_time")
    if free is None:
        if not dt == float(horizon["dt"]):
            v.failures.append(f"dt: {dt} is not the scenario's {horizon['dt']}")
    elif not (float(free["min_dt"]) - 1e-12 <= dt <= float(free["max_dt"]) + 1e-12):
        v.failures.append(f"dt: {dt} outside free_time [{free['min_dt']}, {free['max_dt']}]")

    # start and dynamics
    v.start_error = _amax(states[0] - np.asarray(sc["start"], dtype=float))
    if not v.start_error <= tol:
        v.failures.append(f"start: states[0] differs from the start by {v.start_error:.3g}")
    backward = transcription == "backward_euler"
    at = states[1:] if backward else states[:-1]
    t_at = dt * (np.arange(n) + (1.0 if backward else 0.0))
    defects = states[1:] - states[:-1] - dt * derivative(at, inputs, boat, current, t_at)
    v.max_defect = _amax(defects)
    if not v.max_defect <= defect_tol:
        worst = np.unravel_index(np.nanargmax(np.where(np.isnan(defects), np.inf, np.abs(defects))), defects.shape)
        v.failures.append(f"dynamics: {transcription} defect {v.max_defect:.3g} (step {worst[0]}, "
                          f"component {worst[1]}) above {defect_tol:g}")

    # goal
    goal = sc["goal"]
    goal_tol = sc.get("goal_tolerance") or [0.0] * 6
    for i in range(6):
        if goal[i] is None:
            continue
        e = _excess(abs(states[-1, i] - float(goal[i])) - float(goal_tol[i]))
        v.goal_excess[i] = e
        if not e <= tol:
            v.failures.append(f"goal: component {i} ends at {states[-1, i]:.6g}, {e:.3g} beyond "
                              f"{goal[i]} +- {goal_tol[i]}")

    # input bounds
    thrust = float(limits.get("thrust", DEFAULT_THRUST))
    reverse = float(limits.get("reverse_thrust", thrust))
    angle = float(limits.get("thrust_angle", DEFAULT_THRUST_ANGLE))
    F, delta = inputs[:, 0], inputs[:, 1]
    excesses = {"thrust": _excess(F - thrust), "reverse thrust": _excess(-F - reverse),
                "thrust angle": _excess(np.abs(delta) - angle)}
    for j, key in enumerate(("thrust_rate", "thrust_angle_rate")):
        if key in limits:
            u = inputs[:, j]
            if sc.get("start_inputs") is not None:
                u = np.concatenate([[float(sc["start_inputs"][j])], u])
            excesses[key] = _excess(np.abs(np.diff(u)) - float(limits[key]) * dt)
    v.limit_excess = max(excesses.values())
    for what, e in excesses.items():
        if not e <= tol:
            v.failures.append(f"limit: {what} exceeded by {e:.3g}")

    # obstacles, at every knot t = k dt
    margin = float(sc.get("clearance", 0.0))
    obstacles = sc.get("obstacles") or []
    if obstacles:
        d = np.full((len(obstacles), n + 1), math.nan)
        for k in range(n + 1):
            if not np.isfinite(states[k, :3]).all():
                continue  # NaN stays NaN: counted as a violation below
            body = hull_at(hull, states[k])
            for j, o in enumerate(obstacles):
                d[j, k] = signed_distance(body, obstacle_at(o, k * dt, j))
        v.min_clearance = -math.inf if np.isnan(d).any() else float(d.min())
        if not v.min_clearance >= margin - tol:
            j, k = np.unravel_index(np.argmin(np.where(np.isnan(d), -np.inf, d)), d.shape)
            v.failures.append(f"obstacle: {j} at knot {k}: clearance {d[j, k]:.4g} below {margin:g}")

    # cost
    cost = 0.0
    cost += float(costs.get("fuel", 0.0)) * dt * float(np.abs(F).sum())
    cost += float(costs.get("distance", 0.0)) * dt * float((states[:-1, 3] ** 2 + states[:-1, 4] ** 2).sum())
    cost += float(costs.get("time", 0.0)) * n * dt
    if costs.get("smoothness"):
        rate = np.diff(inputs, axis=0) / dt
        cost += float(costs["smoothness"]) * dt * float(((rate[:, 0] / thrust) ** 2 + rate[:, 1] ** 2).sum())
    v.cost = cost

