"""The model through Python: dynamics against a direct numpy transcription of
MODEL.md, Jacobians against central differences, the simulators against each
other and against a numpy RK4, and the vectorized current field."""

from __future__ import annotations

import numpy as np
import pytest

import boatsqp
from conftest import TABLE_I, current_np, f_np

CURRENTS = [
    None,
    {"kind": "none"},
    {"kind": "uniform", "vx": 0.6, "vy": -0.3},
    {"kind": "whirlpool", "scale": 1.3, "center": [2.0, -1.0]},
    {"kind": "vortex"},
    {"kind": "river", "vmax": 1.2, "half_width": 40.0, "center": [1.0, 2.0], "angle": 0.7},
]
BOATS = [None, {"mass": 9000.0, "half_length": 6.0, "c_side": 0.7, "abs_smoothing": 0.02}]


def random_points(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    pts = []
    for _ in range(n):
        x = np.array([*rng.uniform(-30, 30, 2), rng.uniform(-np.pi, np.pi), *rng.uniform(-2, 2, 2),
                      rng.uniform(-0.3, 0.3)])
        u = np.array([rng.uniform(-10000, 10000), rng.uniform(-1.2, 1.2)])
        pts.append((x, u))
    return pts


@pytest.mark.parametrize("current", CURRENTS, ids=lambda c: "default" if c is None else c["kind"])
@pytest.mark.parametrize("boat", BOATS, ids=["table_i", "custom"])
def test_dynamics_match_model_md(current, boat) -> None:
    for x, u in random_points(6, seed=1):
        f = boatsqp.dynamics(x, u, boat=boat, current=current)
        assert f.shape == (6,)
        np.testing.assert_allclose(f, f_np(x, u, boat, current), rtol=1e-11, atol=1e-13)


def test_dynamics_at_hand_picked_points() -> None:
    # at rest, no thrust, no current: nothing happens
    np.testing.assert_array_equal(boatsqp.dynamics(np.zeros(6), np.zeros(2)), np.zeros(6))
    # full thrust straight ahead from rest, heading east: pure eastward acceleration F/m
    f = boatsqp.dynamics([0, 0, np.pi / 2, 0, 0, 0], [10000.0, 0.0])
    np.testing.assert_allclose(f, [0, 0, 0, 10000.0 / TABLE_I["mass"], 0, 0], atol=1e-15)
    # at rest in a uniform current: drag pushes the boat along with the water
    f = boatsqp.dynamics(np.zeros(6), np.zeros(2), current={"kind": "uniform", "vx": 1.0, "vy": 0.0})
    assert f[3] > 0 and abs(f[4]) < 1e-15
    # -F l sin(delta) / I: a negative thrust angle turns the boat clockwise (theta grows)
    f = boatsqp.dynamics(np.zeros(6), [5000.0, -0.5])
    assert f[5] > 0


@pytest.mark.parametrize("current", CURRENTS[2:], ids=lambda c: c["kind"])
def test_jacobians_match_central_differences(current) -> None:
    boat = BOATS[1]
    for x, u in random_points(5, seed=2):
        A, B = boatsqp.jacobians(x, u, boat=boat, current=current)
        assert A.shape == (6, 6) and B.shape == (6, 2)
        for j in range(6):
            h = 1e-6 * max(1.0, abs(x[j]))
            e = np.zeros(6)
            e[j] = h
            col = (boatsqp.dynamics(x + e, u, boat, current) - boatsqp.dynamics(x - e, u, boat, current)) / (2 * h)
            np.testing.assert_allclose(A[:, j], col, rtol=1e-5, atol=1e-7, err_msg=f"A[:, {j}]")
        for j in range(2):
            h = 1e-6 * max(1.0, abs(u[j]))
            e = np.zeros(2)
            e[j] = h
            col = (boatsqp.dynamics(x, u + e, boat, current) - boatsqp.dynamics(x, u - e, boat, current)) / (2 * h)
            np.testing.assert_allclose(B[:, j], col, rtol=1e-5, atol=1e-9, err_msg=f"B[:, {j}]")


def test_jacobian_of_numpy_model_too() -> None:
    # differences of the independent numpy model: the analytic A is the model's, not only the code's
    current = {"kind": "whirlpool"}
    x, u = random_points(1, seed=3)[0]
    A, _ = boatsqp.jacobians(x, u, current=current)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-6
        col = (f_np(x + e, u, None, current) - f_np(x - e, u, None, current)) / 2e-6
        np.testing.assert_allclose(A[:, j], col, rtol=1e-5, atol=1e-7)


def rk4_np(x, us, dt, current, substeps):
    h = dt / substeps
    out = [np.asarray(x, float)]
    for u in us:
        y = out[-1]
        for _ in range(substeps):
            k1 = f_np(y, u, None, current)
            k2 = f_np(y + h / 2 * k1, u, None, current)
            k3 = f_np(y + h / 2 * k2, u, None, current)
            k4 = f_np(y + h * k3, u, None, current)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y)
    return np.array(out)


def test_simulate_rk4_matches_numpy_rk4() -> None:
    current = {"kind": "vortex", "scale": 0.8}
    rng = np.random.default_rng(4)
    us = np.column_stack([rng.uniform(-8000, 8000, 30), rng.uniform(-1, 1, 30)])
    x0 = [3.0, -4.0, 0.3, 0.5, 0.0, 0.0]
    times, states = boatsqp.simulate(x0, us, 0.5, current=current, substeps=3)
    assert times.shape == (31,) and states.shape == (31, 6)
    np.testing.assert_allclose(times, 0.5 * np.arange(31))
    np.testing.assert_allclose(states, rk4_np(x0, us, 0.5, current, 3), rtol=1e-10, atol=1e-10)


def test_simulate_rk4_and_dopri5_agree() -> None:
    current = {"kind": "whirlpool"}
    rng = np.random.default_rng(5)
    us = np.column_stack([rng.uniform(-10000, 10000, 80), rng.uniform(-1.2, 1.2, 80)])
    x0 = [5.0, 5.0, 0.8, 0.0, 0.0, 0.0]
    _, rk4 = boatsqp.simulate(x0, us, 0.5, current=current)  # 10 substeps
    _, fine = boatsqp.simulate(x0, us, 0.5, current=current, method="rk4", substeps=100)
    t, dp = boatsqp.simulate(x0, us, 0.5, current=current, method="dopri5")
    _, loose = boatsqp.simulate(x0, us, 0.5, current=current, method="dopri5", rtol=1e-4, atol=1e-4)
    assert t.shape == (81,)
    np.testing.assert_allclose(dp, fine, atol=1e-7)
    np.testing.assert_allclose(rk4, fine, atol=1e-4)
    # tolerances are passed on: a loose one is measurably less accurate
    assert np.abs(loose - fine).max() > np.abs(dp - fine).max()


def test_simulate_sanity_of_model_md() -> None:
    # no current, no thrust: each world-frame velocity component decays monotonically
    # (the yaw rate need not: drag acting ahead of the centre of mass couples into it),
    # and the boat slows down (quadratic drag: like 1/t, bow first slowest)
    _, s = boatsqp.simulate([0, 0, 0.4, 1.5, -1.0, 0.2], np.zeros((400, 2)), 0.5)
    for i in (3, 4):
        assert np.all(np.diff(np.abs(s[:, i])) <= 1e-12)
    assert np.hypot(*s[-1, 3:5]) < 0.2 * np.hypot(*s[0, 3:5])
    assert abs(s[-1, 5]) < 1e-3
    # at rest in a uniform current, the boat drifts with it (Fig. 3 of the paper)
    _, s = boatsqp.simulate(np.zeros(6), np.zeros((400, 2)), 0.5, current={"kind": "uniform", "vx": 0.5, "vy": 0.0})
    assert s[-1, 0] > 50 and abs(s[-1, 3] - 0.5) < 0.05
    # no inputs: just the start
    t, s = boatsqp.simulate(np.ones(6), np.zeros((0, 2)), 0.5)
    assert t.shape == (1,) and s.shape == (1, 6)


@pytest.mark.parametrize("current", CURRENTS, ids=lambda c: "default" if c is None else c["kind"])
def test_current_at_is_vectorized(current) -> None:
    xs = np.linspace(-50, 50, 7)[:, None]
    ys = np.linspace(-30, 60, 5)[None, :]
    cx, cy = boatsqp.current_at(current, xs, ys)
    assert cx.shape == (7, 5) and cy.shape == (7, 5)
    ex, ey = current_np(current, *np.broadcast_arrays(xs, ys))
    np.testing.assert_allclose(cx, ex, atol=1e-14)
    np.testing.assert_allclose(cy, ey, atol=1e-14)
    # element by element, the same as a scalar query
    for i, j in [(0, 0), (3, 2), (6, 4)]:
        sx, sy = boatsqp.current_at(current, float(xs[i, 0]), float(ys[0, j]), t=2.0)
        assert sx.shape == () and sy.shape == ()
        assert float(sx) == pytest.approx(cx[i, j], abs=1e-14)
        assert float(sy) == pytest.approx(cy[i, j], abs=1e-14)


def test_current_at_takes_lists_and_ints() -> None:
    cx, cy = boatsqp.current_at({"kind": "uniform", "vx": 1, "vy": 2}, [1, 2, 3], 0)
    np.testing.assert_array_equal(cx, [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(cy, [2.0, 2.0, 2.0])
    # and the current in the dynamics is the one current_at reports
    c = {"kind": "whirlpool"}
    x = np.array([4.0, -3.0, 0.0, 0.0, 0.0, 0.0])
    cx, cy = boatsqp.current_at(c, x[0], x[1])
    still = x.copy()
    still[3:5] = [float(cx), float(cy)]
    f = boatsqp.dynamics(still, np.zeros(2), current=c)
    np.testing.assert_allclose(f[3:5], 0.0, atol=1e-15)  # moving with the water: no drag


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: boatsqp.dynamics([np.nan, 0, 0, 0, 0, 0], [1000.0, 0.1]), "state[0]"),
        (lambda: boatsqp.dynamics([0, 0, 0, 1, 0, 0], [np.inf, 0.0]), "control[0]"),
        (lambda: boatsqp.jacobians([0, 0, 0, 1, 0, 0], [1000.0, np.nan]), "control[1]"),
        (lambda: boatsqp.dynamics([0, 0, 0, 1, 0, 0], [1000.0, 0.1], t=np.nan), "t"),
        (lambda: boatsqp.current_at({"kind": "whirlpool"}, 0.0, 0.0, t=float("nan")), "t"),
        (lambda: boatsqp.current_at({"kind": "whirlpool"}, [0.0, np.inf], 0.0), "x"),
        # finite, but far beyond any boat: the answer would be inf and NaN
        (lambda: boatsqp.dynamics(np.full(6, 1e300), [1000.0, 0.1]), "state"),
        (lambda: boatsqp.jacobians(np.full(6, 1e300), [1000.0, 0.1]), "state"),
    ],
)
def test_the_model_refuses_non_finite_arguments_by_name(call, field: str) -> None:
    # the model would answer NaN; the error names the argument instead
    with pytest.raises(boatsqp.ScenarioError) as info:
        call()
    assert info.value.field == field, str(info.value)


@pytest.mark.parametrize("substeps", [0, -1, 2**70, 10**7 + 1])
def test_simulate_names_bad_substeps(substeps: int) -> None:
    # pyo3 alone raises an OverflowError naming neither the argument nor the value
    with pytest.raises(boatsqp.ScenarioError, match=f"substeps = {substeps}: must be within 1") as info:
        boatsqp.simulate([0, 0, 0, 1, 0, 0], [[1000.0, 0.0]], 0.5, substeps=substeps)
    assert info.value.field == "substeps"


def test_current_at_names_a_time_where_the_tide_is_not_finite() -> None:
    # cos(2 pi t / period) of t = 1e308 s over a 1 s period is not a number:
    # current_at returned NaN where dynamics() raised
    tide = {"kind": "tidal", "base": {"kind": "uniform", "vx": 1.0, "vy": 0.0},
            "constituents": [{"amplitude": 1.0, "period": 1.0}]}
    with pytest.raises(boatsqp.ScenarioError) as info:
        boatsqp.current_at(tide, 0.0, 0.0, t=1e308)
    assert info.value.field == "t", str(info.value)
    cx, _ = boatsqp.current_at(tide, 0.0, 0.0, t=0.0)
    assert float(cx) == pytest.approx(1.0)
