"""Pictures: written, loadable, not blank; and the geometry they draw follows MODEL.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import boatsqp
from boatsqp import plot
from conftest import SCENARIO_FILES, assert_verified
from test_sweep import MINTIME, needs_free_time, needs_mintime


def assert_picture(path: Path, min_colours: int = 20) -> np.ndarray:
    with Image.open(path) as im:
        im.load()
        rgb = np.asarray(im.convert("RGB"), dtype=float)
    assert rgb.shape[0] > 100 and rgb.shape[1] > 100
    assert rgb.std() > 10.0, "blank picture"
    colours = np.unique(rgb.reshape(-1, 3), axis=0)
    assert len(colours) >= min_colours
    return rgb


def test_body_frame_convention_matches_the_model() -> None:
    # body +y (the bow) points along the heading; MODEL.md's thrust at delta = 0 accelerates along it
    for theta in (0.0, 0.7, np.pi / 2, -2.0):
        bow = plot.to_world(np.array([[0.0, 1.0]]), 0.0, 0.0, theta)[0]
        f = boatsqp.dynamics([0, 0, theta, 0, 0, 0], [10000.0, 0.0])
        np.testing.assert_allclose(bow, f[3:5] / np.hypot(*f[3:5]), atol=1e-12)
    # heading pi/2 points east; starboard of a north-pointing boat is east
    np.testing.assert_allclose(plot.to_world(np.array([[0.0, 1.0]]), 0, 0, np.pi / 2), [[1.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(plot.to_world(np.array([[1.0, 0.0]]), 2, 3, 0.0), [[3.0, 3.0]], atol=1e-12)


def test_obstacle_motion_follows_scenario_md() -> None:
    moving = {"shape": "circle", "center": [1.0, 2.0], "radius": 1.0, "velocity": [0.5, -1.0]}
    np.testing.assert_allclose(plot.obstacle_position(moving, 4.0), [3.0, -2.0])
    timed = {"shape": "rectangle", "center": [0, 0], "half_extents": [1, 2], "angle": 0.0,
             "path": [[2.0, 0.0, 0.0], [4.0, 10.0, 0.0]]}
    np.testing.assert_allclose(plot.obstacle_position(timed, 0.0), [0.0, 0.0])  # held before
    np.testing.assert_allclose(plot.obstacle_position(timed, 3.0), [5.0, 0.0])
    np.testing.assert_allclose(plot.obstacle_position(timed, 9.0), [10.0, 0.0])  # held after
    poly = {"shape": "polygon", "points": [[0, 0], [2, 0], [2, 2], [0, 2]], "velocity": [1.0, 0.0]}
    np.testing.assert_allclose(plot.obstacle_outline(poly, 1.0).mean(axis=0), [2.0, 1.0])
    # a rectangle turned by pi/2 lies along x: half_extents [a, b] = across, along the heading
    rect = {"shape": "rectangle", "center": [0, 0], "half_extents": [1.0, 5.0], "angle": np.pi / 2}
    out = plot.obstacle_outline(rect)
    np.testing.assert_allclose(np.ptp(out, axis=0), [10.0, 2.0], atol=1e-12)


def test_hull_outlines() -> None:
    sc = boatsqp.Scenario.from_dict({"start": [0] * 6, "goal": [1, 1, 0, 0, 0, 0], "horizon": {"steps": 2, "dt": 1},
                                     "hull": {"shape": "rectangle"}})
    np.testing.assert_allclose(np.ptp(plot.hull_outline(sc), axis=0), [5.0, 16.0])  # width x 2 half_length
    sc = boatsqp.Scenario.from_dict({"start": [0] * 6, "goal": [1, 1, 0, 0, 0, 0], "horizon": {"steps": 2, "dt": 1}})
    np.testing.assert_allclose(np.hypot(*plot.hull_outline(sc).T), 2.5)  # default disc of radius width/2


@pytest.fixture(scope="module")
def plan(request) -> tuple[boatsqp.Scenario, boatsqp.Result]:
    # a shipped scenario with a current and a moving obstacle, solved
    def moving(p: Path) -> bool:
        sc = boatsqp.Scenario.from_file(p)
        return any(plot.is_moving(o) for o in sc.obstacles) and sc.current["kind"] != "none"

    path = next(p for p in SCENARIO_FILES if moving(p))
    sc = boatsqp.Scenario.from_file(path)
    r = boatsqp.solve(sc)
    assert_verified(path, r)
    return sc, r


def test_plot_plan_png(tmp_path: Path, plan) -> None:
    sc, r = plan
    ax = plot.plot_plan(sc, r)
    assert ax.get_aspect() == 1.0  # equal axis scale
    assert r.status in ax.get_title()
    # the total time N * dt: the result's own
    n = len(r.inputs)
    assert f"total time {n * r.dt:.6g} s ({r.dt:.6g} s x {n})" in ax.get_title(), ax.get_title()
    assert "free time" not in ax.get_title()
    out = tmp_path / "plan.png"
    ax.figure.savefig(out)
    assert_picture(out)
    # also from a dict, a path, and a (times, states) tuple, onto given axes
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(1, 2)
    plot.plot_plan(sc.to_dict(), r.to_dict(), ax=axes[0])
    plot.plot_plan(SCENARIO_FILES[0], (r.times, r.states), ax=axes[1], quiver=False)
    fig.savefig(tmp_path / "two.png")
    assert_picture(tmp_path / "two.png")


def test_plot_timeseries_png(tmp_path: Path, plan) -> None:
    sc, r = plan
    fig = plot.plot_timeseries(sc, r)
    assert len(fig.axes) == 10
    n = len(r.inputs)
    assert f"total time {n * r.dt:.6g} s ({r.dt:.6g} s x {n})" in fig.get_suptitle(), fig.get_suptitle()
    # a rollout given as (times, states): its duration from the times
    fig = plot.plot_timeseries(sc, (r.times[:11], r.states[:11]))
    assert f"total time {10 * r.dt:.6g} s (10 steps)" in fig.get_suptitle(), fig.get_suptitle()
    out = tmp_path / "series.png"
    fig.savefig(out)
    assert_picture(out)


def test_animate_gif(tmp_path: Path, plan) -> None:
    sc, r = plan
    out = plot.animate(sc, r, tmp_path / "plan.gif", max_frames=12)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 12
        frames = []
        for i in (0, im.n_frames - 1):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert frames[0].std() > 10.0
    assert np.abs(frames[0] - frames[1]).max() > 0, "the boat does not move"


def test_plot_rejects_bad_trajectories(plan) -> None:
    sc, _ = plan
    with pytest.raises(ValueError, match="states"):
        plot.plot_plan(sc, (np.zeros(3), np.zeros((3, 4))))
    with pytest.raises(TypeError):
        plot.plot_plan(sc, 42)


# ---------------------------------------------------------------- free time, sweeps


@needs_free_time
@needs_mintime
def test_free_time_titles_say_the_dt_chosen(tmp_path: Path) -> None:
    sc = boatsqp.Scenario.from_file(MINTIME)
    r = boatsqp.solve(sc)
    assert_verified(MINTIME, r)
    free = sc.horizon["free_time"]
    n = len(r.inputs)
    words = [f"total time {n * r.dt:.6g} s ({r.dt:.6g} s x {n})",
             f"free time: chose dt = {r.dt:.6g} within [{free['min_dt']:g}, {free['max_dt']:g}]"]
    title = plot.plot_plan(sc, r).get_title()
    suptitle = plot.plot_timeseries(sc, r).get_suptitle()
    for w in words:
        assert w in title and w in suptitle, (w, title, suptitle)


SWEEP = {
    # the JSON of a sweep (Sweep.to_dict), written out: two durations solved, two not, out of order
    "name": "made_up", "steps": 100, "time_weight": 0.5, "free_time": None, "shortest": 2, "cheapest": 0,
    "points": [
        {"dt": 0.6, "duration": 60.0, "success": True, "status": "converged", "cost": 3.0, "total_cost": 33.0,
         "iterations": 9, "solve_time": 0.1},
        {"dt": 0.2, "duration": 20.0, "success": False, "status": "infeasible", "cost": 1.0, "total_cost": 11.0,
         "iterations": 90, "solve_time": 1.0},
        {"dt": 0.4, "duration": 40.0, "success": True, "status": "converged", "cost": 15.0, "total_cost": 35.0,
         "iterations": 12, "solve_time": 0.2},
        {"dt": 0.3, "duration": 30.0, "success": False, "status": "max_iterations", "cost": None,
         "total_cost": None, "iterations": 500, "solve_time": 3.0},
    ],
}


def test_plot_sweep_draws_cost_and_success_against_duration(tmp_path: Path) -> None:
    fig = plot.plot_sweep(SWEEP)
    top, bottom = fig.axes
    # the total cost of the durations that solved, in duration order, and the cost without time dashed
    total, cost = top.lines[0], top.lines[1]
    np.testing.assert_array_equal(total.get_xdata(), [40.0, 60.0])
    np.testing.assert_array_equal(total.get_ydata(), [35.0, 33.0])
    np.testing.assert_array_equal(cost.get_ydata(), [15.0, 3.0])
    assert cost.get_linestyle() == "--"
    solved, failed = bottom.collections
    np.testing.assert_array_equal(solved.get_offsets(), [[40.0, 1.0], [60.0, 1.0]])
    np.testing.assert_array_equal(failed.get_offsets(), [[20.0, 0.0], [30.0, 0.0]])
    assert {t.get_text() for t in bottom.texts} == {"infeasible", "max_iterations"}
    assert "shortest solved: 40 s" in fig.get_suptitle() and "made_up" in fig.get_suptitle()
    assert "total duration" in bottom.get_xlabel()
    fig.savefig(tmp_path / "sweep.png")
    assert_picture(tmp_path / "sweep.png")
    none = dict(SWEEP, points=[dict(p, success=False) for p in SWEEP["points"]])
    assert "no duration solved (4 tried)" in plot.plot_sweep(none).get_suptitle()
    with pytest.raises(TypeError, match="points"):
        plot.plot_sweep({"name": "x"})


def test_plot_sweep_of_a_sweep(tmp_path: Path, small_dict: dict) -> None:
    sw = boatsqp.sweep(small_dict, [0.2, 0.5], threads=2)
    fig = plot.plot_sweep(sw)
    ok = [p.duration for p in sw if p.success]
    assert ok, [p.status for p in sw]
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_xdata(), sorted(ok))
    fig.savefig(tmp_path / "sweep.png")
    assert_picture(tmp_path / "sweep.png")


def test_timeseries_rate_panels() -> None:
    """The last row shows (u[k] - u[k-1]) / dt from start_inputs, with the
    scenario's rate limits dashed."""
    from conftest import SCENARIO_DIR

    sc = boatsqp.Scenario.from_file(str(SCENARIO_DIR / "fig7_slip_docking_rates.json"))
    r = boatsqp.solve(sc)
    assert r.success, r.message
    fig = plot.plot_timeseries(sc, r)
    start = np.asarray(sc.start_inputs)
    prev = np.vstack([start, r.inputs[:-1]])
    expected = (r.inputs - prev) / r.dt
    for j, key in enumerate(("thrust_rate", "thrust_angle_rate")):
        ax = fig.axes[8 + j]
        (stairs,) = ax.patches
        np.testing.assert_allclose(stairs.get_data().values, expected[:, j], rtol=0, atol=1e-9)
        bound = sc.limits[key]
        assert np.abs(expected[:, j]).max() <= bound * (1 + 1e-9)
        levels = sorted(line.get_ydata()[0] for line in ax.get_lines())
        assert levels == [-bound, bound]
