"""Every shipped scenario solved through Python, its result checked here,
independently of the solver's own figures.

Which scenarios succeed is not fixed (the planner is being tuned): a result
that reports success must verify, one that does not must say why.
"""

from __future__ import annotations

import numpy as np
import pytest

import boatsqp
from conftest import SCENARIO_FILES

TOL = 1e-6


def euler_defects(sc: boatsqp.Scenario, r: boatsqp.Result) -> np.ndarray:
    """x[k+1] - x[k] - dt f(x[k], u[k], t_k) (or f at k+1 for backward Euler), recomputed with boatsqp.dynamics."""
    backward = sc.solver["transcription"] == "backward_euler"
    boat, current, dt = sc.boat, sc.current, sc.dt
    out = []
    for k in range(sc.steps):
        j = k + 1 if backward else k
        f = boatsqp.dynamics(r.states[j], r.inputs[k], boat=boat, current=current, t=j * dt)
        out.append(r.states[k + 1] - r.states[k] - dt * f)
    return np.array(out)


def disc_clearances(sc: boatsqp.Scenario, r: boatsqp.Result) -> np.ndarray | None:
    """Hull-to-obstacle distance at every knot, for a disc hull among circles (else None)."""
    hull = sc.hull or {"shape": "disc", "radius": sc.boat["width"] / 2}
    if hull["shape"] != "disc" or any(o["shape"] != "circle" for o in sc.obstacles) or not sc.obstacles:
        return None
    from boatsqp.plot import obstacle_position

    d = []
    for k, x in enumerate(r.states):
        t = r.times[k]
        for o in sc.obstacles:
            c = obstacle_position(o, t)
            d.append(np.hypot(x[0] - c[0], x[1] - c[1]) - o["radius"] - hull["radius"])
    return np.array(d)


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_shipped_scenario(path, solved) -> None:
    sc, r = solved[path.stem]
    n = sc.steps
    assert r.states.shape == (n + 1, 6) and r.inputs.shape == (n, 2)
    assert np.all(np.isfinite(r.states)) and np.all(np.isfinite(r.inputs))
    assert r.name == sc.name
    if not r.success:
        assert r.status != "converged"
        assert r.diagnosis, "a failed solve must say which constraints stay violated"
        for v in r.diagnosis:
            assert v["kind"] in {"goal", "obstacle", "dynamics", "limit"}
            assert v["message"] and v["size"] > 0
        return

    assert r.diagnosis == []
    # the start is the scenario's
    np.testing.assert_allclose(r.states[0], sc.start, atol=TOL)
    # dynamics: forward Euler defect recomputed here
    defects = euler_defects(sc, r)
    assert np.abs(defects).max() <= TOL
    assert r.max_defect == pytest.approx(np.abs(defects).max(), abs=1e-9)
    # goal within tolerance
    final = r.states[-1]
    for i, (g, tol) in enumerate(zip(sc.goal, sc.goal_tolerance)):
        if g is not None:
            assert abs(final[i] - g) <= tol + TOL, (i, final[i], g, tol)
    # input bounds
    lim = sc.limits
    assert np.abs(r.inputs[:, 0]).max() <= lim["thrust"] + TOL
    assert np.abs(r.inputs[:, 1]).max() <= lim["thrust_angle"] + TOL
    # clearance: recomputed for discs among circles, the reported one otherwise
    if sc.obstacles:
        assert r.min_clearance is not None and r.min_clearance >= sc.clearance - TOL
        d = disc_clearances(sc, r)
        if d is not None:
            assert d.min() >= sc.clearance - TOL
            assert r.min_clearance == pytest.approx(d.min(), abs=1e-6)


def test_some_scenario_succeeds(solved) -> None:
    # the planner solves the paper's basic cases; if none at all succeeds, something is broken
    assert any(r.success for _, r in solved.values()), {k: r.status for k, (_, r) in solved.items()}


def test_no_solution_is_a_result_not_an_exception() -> None:
    # 1 km in two seconds: no boat can
    r = boatsqp.solve({"name": "too_far", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 1000, 0, 0, 0, 0],
                       "horizon": {"steps": 4, "dt": 0.5}})
    assert not r.success
    assert r.diagnosis and any(v["kind"] == "goal" for v in r.diagnosis)
    assert "1000" in r.message or "goal" in r.message
