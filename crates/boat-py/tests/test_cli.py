"""``python -m boatsqp``: exit codes, one-line messages, files written.

Every path runs on a scenario whose outcome is known: a solvable one must
exit 0 with a result file the independent checker verifies, an unsolvable
one must exit 1, bad input 2; each code is checked exactly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import boatsqp
import checker
from conftest import SCENARIO_FILES, SOLVABLE, UNSOLVABLE, assert_verified
from test_plot import assert_picture
from test_sweep import MINTIME, fixed_time, needs_free_time, needs_mintime


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "boatsqp", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.fixture
def bad_scenario(tmp_path: Path, small_dict: dict) -> Path:
    small_dict["boat"] = {"mass": -15000}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(small_dict))
    return path


def test_solve_writes_the_result_and_pictures_and_exits_0(tmp_path: Path) -> None:
    proc = run("solve", str(SOLVABLE), "-o", "result.json", "--plot", "plan.png", "--timeseries", "series.png",
               cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # (not empty: a fresh matplotlib may say it builds its font cache)
    assert "Traceback" not in proc.stderr and "no solution" not in proc.stderr, proc.stderr
    # one summary line naming the scenario and the status, with the figures of the result file
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("reference_default: converged in "), proc.stdout
    data = json.loads((tmp_path / "result.json").read_text())
    assert data["name"] == "reference_default"
    assert_verified(SOLVABLE, tmp_path / "result.json")
    assert f"{data['iterations']} iterations" in lines[0] and f"max defect {data['max_defect']:.2e}" in lines[0]
    assert f"min clearance {data['min_clearance']:.3f} m" in lines[0]
    # the total time N * dt, and no free-time note for a fixed-time scenario
    n = len(data["inputs"])
    assert n == 150 and f", total time {n * data['dt']:.6g} s ({data['dt']:.6g} s x {n})," in lines[0], lines[0]
    assert "total time 75 s (0.5 s x 150)" in lines[0] and "free time" not in lines[0]
    assert_picture(tmp_path / "plan.png")
    assert_picture(tmp_path / "series.png")


HOP = {
    # 4 m ahead in 8 s past a slowly moving rock: solvable, and short enough to animate quickly
    "name": "hop", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 4, 0, 0, 0, 0],
    "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1], "horizon": {"steps": 16, "dt": 0.5},
    "obstacles": [{"shape": "circle", "center": [6, 2], "radius": 1, "velocity": [0, 0.5]}],
}


def test_solve_animates_and_exits_0(tmp_path: Path) -> None:
    (tmp_path / "hop.json").write_text(json.dumps(HOP))
    proc = run("solve", "hop.json", "--animate", "plan.gif", "-o", "r.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("hop: converged in ")
    assert_verified(HOP, tmp_path / "r.json")
    with Image.open(tmp_path / "plan.gif") as im:
        assert im.format == "GIF" and im.n_frames == HOP["horizon"]["steps"] + 1  # a frame per knot


def test_shipped_infeasible_exits_1_with_the_diagnosis(tmp_path: Path) -> None:
    proc = run("solve", str(UNSOLVABLE), "-o", "out.json", "-v", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-2].startswith("python -m boatsqp: no solution for crossing_uniform (infeasible): ")
    # then what it takes: the goal tolerance the closest plan gave up
    assert lines[-1].startswith("python -m boatsqp: it solves with goal_tolerance[4] 0.1 -> "), lines[-1]
    data = json.loads((tmp_path / "out.json").read_text())
    assert data["success"] is False and data["status"] == "infeasible"
    # -v lists each entry of the diagnosis, the goal among them
    for d in data["diagnosis"]:
        assert f"  {d['kind']} {d['index']} at knots {d['knots'][0]}..{d['knots'][1]}: {d['message']}" in lines
    assert any(d["kind"] == "goal" for d in data["diagnosis"])
    v = checker.check(UNSOLVABLE, data)
    assert v.unsupported == [] and v.violated("goal") and not v.violated("limit"), str(v)


def test_no_solution_exits_1_and_still_writes_the_diagnosis(tmp_path: Path) -> None:
    (tmp_path / "far.json").write_text(json.dumps({
        "name": "too_far", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 1000, 0, 0, 0, 0],
        "horizon": {"steps": 4, "dt": 0.5}}))
    proc = run("solve", "far.json", "-o", "out.json", "--plot", "far.png", "--relaxed", "relaxed.json",
               cwd=tmp_path)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr, proc.stderr
    line, suggestion = proc.stderr.strip().splitlines()
    assert "no solution" in line and "too_far" in line
    assert suggestion.startswith("python -m boatsqp: it solves with goal_tolerance[1] 0 -> "), suggestion
    # the relaxed scenario solves, and its plan verifies
    r = boatsqp.solve(tmp_path / "relaxed.json")
    assert_verified(tmp_path / "relaxed.json", r)
    data = json.loads((tmp_path / "out.json").read_text())
    assert data["success"] is False and data["diagnosis"]
    assert (tmp_path / "far.png").stat().st_size > 0


def test_too_short_a_horizon_prints_the_one_that_solves(tmp_path: Path) -> None:
    (tmp_path / "short.json").write_text(json.dumps({
        "name": "short", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 150, 0, 0, 0, 0],
        "goal_tolerance": [0, 0, 0.1, 0.1, 0.1, 0.1], "horizon": {"steps": 60, "dt": 0.5}}))
    proc = run("solve", "short.json", "-o", "out.json", cwd=tmp_path)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    data = json.loads((tmp_path / "out.json").read_text())
    entry = [d for d in data["diagnosis"] if d["kind"] == "horizon"]
    assert len(entry) == 1, data["diagnosis"]
    need = 30.0 + entry[0]["size"]
    assert f"python -m boatsqp: feasible with {need:.1f} s instead of 30.0 s" in proc.stderr, proc.stderr


def test_bad_file_exits_2_naming_the_field(tmp_path: Path, bad_scenario: Path) -> None:
    proc = run("solve", str(bad_scenario), "-o", "out.json", cwd=tmp_path)
    assert proc.returncode == 2
    line = one_line_error(proc)
    assert "boat.mass" in line and "-15000" in line
    assert not (tmp_path / "out.json").exists()
    proc = run("simulate", str(bad_scenario), "--inputs", "zero", cwd=tmp_path)
    assert proc.returncode == 2 and "boat.mass" in one_line_error(proc)


@pytest.mark.parametrize(
    "content, words",
    [
        ('{"start": [0,0,0,0,0,0], "goal": [1,1,0,0,0,0], "horizon": {"steps": 5, "dt": 0.5}, "colour": 1}',
         ["colour"]),
        ('{"start": [0,0,0,0,0,0], "goal": [1,1,0,0,0,0], "horizon": {"steps": 5, "dt": "slow"}}',
         ["horizon.dt"]),
        ('{"start": [0,0,0,0,0,0], "goal": ', ["line 1"]),
    ],
    ids=["unknown_key", "wrong_type", "truncated"],
)
def test_bad_content_exits_2(tmp_path: Path, content: str, words: list) -> None:
    (tmp_path / "s.json").write_text(content)
    proc = run("solve", "s.json", cwd=tmp_path)
    assert proc.returncode == 2
    line = one_line_error(proc)
    for w in words:
        assert w in line, line


def test_missing_file_and_bad_settings_exit_2(tmp_path: Path) -> None:
    proc = run("solve", "nowhere.json", cwd=tmp_path)
    assert proc.returncode == 2 and "nowhere.json" in one_line_error(proc)
    proc = run("solve", str(SOLVABLE), "--set", "max_iter=3", cwd=tmp_path)
    assert proc.returncode == 2 and "max_iter" in one_line_error(proc)
    proc = run("solve", str(SOLVABLE), "--set", "max_iterations", cwd=tmp_path)
    assert proc.returncode == 2 and "KEY=VALUE" in one_line_error(proc)
    proc = run("solve", str(SOLVABLE), "--set", "max_iterations=-1", "-o", "out.json", cwd=tmp_path)
    assert proc.returncode == 2 and "max_iterations" in one_line_error(proc)
    assert not (tmp_path / "out.json").exists()


def test_verbose_prints_iterations_and_exits_0(tmp_path: Path) -> None:
    proc = run("solve", str(SOLVABLE), "-v", "-o", "r.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    iters = [line for line in proc.stderr.splitlines() if line.startswith("iter")]
    assert iters, proc.stderr
    # the summary alone on standard output, the iterations on standard error
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("reference_default: converged in "), proc.stdout
    assert_verified(SOLVABLE, tmp_path / "r.json")


def test_set_is_what_solve_gets(tmp_path: Path) -> None:
    # a JSON value and a text value: the result file is the one of solve() with those settings
    proc = run("solve", str(SOLVABLE), "--set", "max_iterations=100", "--set", "initial_guess=two_phase",
               "-o", "r.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert_verified(SOLVABLE, tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text())
    same = boatsqp.solve(SOLVABLE, max_iterations=100, initial_guess="two_phase")
    assert np.array_equal(np.asarray(data["states"]), same.states)
    assert np.array_equal(np.asarray(data["inputs"]), same.inputs)
    assert data["iterations"] == same.iterations


def test_set_limits_a_failing_solve_and_exits_1(tmp_path: Path) -> None:
    proc = run("solve", str(UNSOLVABLE), "-v", "--set", "max_iterations=2", "--set", "initial_guess=straight_line",
               "-o", "r.json", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len([line for line in proc.stderr.splitlines() if line.startswith("iter")]) <= 2
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["success"] is False and data["iterations"] <= 2
    assert proc.stderr.strip().splitlines()[-1].startswith(
        f"python -m boatsqp: no solution for crossing_uniform ({data['status']}): ")


def test_result_to_stdout(tmp_path: Path) -> None:
    proc = run("solve", str(SOLVABLE), "-o", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # the result on standard output, the summary on standard error
    data = json.loads(proc.stdout)
    assert_verified(SOLVABLE, data)
    assert proc.stderr.startswith("reference_default: converged in ") and len(proc.stderr.splitlines()) == 1


def test_console_script_runs_the_same_command_line(tmp_path: Path) -> None:
    script = Path(sys.executable).with_name("boatsqp")
    assert script.exists(), "the boatsqp console script of pyproject.toml is installed beside the interpreter"
    proc = subprocess.run([str(script), "solve", str(SOLVABLE), "-o", "r.json"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert_verified(SOLVABLE, tmp_path / "r.json")
    proc = subprocess.run([str(script), "solve", "nowhere.json"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2 and "nowhere.json" in one_line_error(proc)


def test_simulate_zero_inputs_is_a_drift(tmp_path: Path) -> None:
    scenario = next(p for p in SCENARIO_FILES if json.loads(p.read_text()).get("current", {}).get("kind")
                    not in (None, "none"))
    proc = run("simulate", str(scenario), "--inputs", "zero", "-o", "traj.json", "--plot", "drift.png",
               cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert len(proc.stdout.strip().splitlines()) == 1
    data = json.loads((tmp_path / "traj.json").read_text())
    sc = boatsqp.Scenario.from_file(scenario)
    times, states = boatsqp.simulate(sc.start, np.zeros((sc.steps, 2)), sc.dt, boat=sc.boat, current=sc.current)
    np.testing.assert_allclose(data["states"], states)
    np.testing.assert_allclose(data["times"], times)
    assert (tmp_path / "drift.png").stat().st_size > 10_000


def test_simulate_inputs_from_a_file(tmp_path: Path) -> None:
    sc = boatsqp.Scenario.from_file(SOLVABLE)
    inputs = np.column_stack([np.full(10, 3000.0), np.linspace(-0.5, 0.5, 10)])
    (tmp_path / "u.json").write_text(json.dumps(inputs.tolist()))
    (tmp_path / "r.json").write_text(json.dumps({"inputs": inputs.tolist()}))
    for spec in ("u.json", "r.json"):
        proc = run("simulate", str(SOLVABLE), "--inputs", spec, "--method", "dopri5", "-o", "t.json",
                   cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        data = json.loads((tmp_path / "t.json").read_text())
        _, states = boatsqp.simulate(sc.start, inputs, sc.dt, boat=sc.boat, current=sc.current, method="dopri5")
        np.testing.assert_allclose(data["states"], states)
    (tmp_path / "wide.json").write_text(json.dumps([[1, 2, 3]]))
    proc = run("simulate", str(SOLVABLE), "--inputs", "wide.json", cwd=tmp_path)
    assert proc.returncode == 2 and "(1, 3)" in one_line_error(proc)
    proc = run("simulate", str(SOLVABLE), "--inputs", "absent.json", cwd=tmp_path)
    assert proc.returncode == 2 and "absent.json" in one_line_error(proc)


def test_simulate_a_solved_plan_to_stdout(tmp_path: Path) -> None:
    # the result file of solve is an inputs file of simulate; '-o -' puts the trajectory on standard output
    assert run("solve", str(SOLVABLE), "-o", "plan.json", cwd=tmp_path).returncode == 0
    proc = run("simulate", str(SOLVABLE), "--inputs", "plan.json", "-o", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    plan = json.loads((tmp_path / "plan.json").read_text())
    np.testing.assert_array_equal(data["inputs"], plan["inputs"])
    assert np.asarray(data["states"]).shape == np.asarray(plan["states"]).shape
    np.testing.assert_array_equal(data["states"][0], plan["states"][0])
    assert proc.stderr.startswith("reference_default: simulated 150 steps of 0.5 s (rk4)")


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    assert run(cwd=tmp_path).returncode == 2
    assert run("fly", cwd=tmp_path).returncode == 2
    proc = run("--help", cwd=tmp_path)
    assert proc.returncode == 0 and "solve" in proc.stdout and "simulate" in proc.stdout and "sweep" in proc.stdout
    # outputs that cannot be written are refused before the solve
    for flag, path, words in [("--plot", str(tmp_path / "nowhere" / "p.png"), ["--plot", "does not exist"]),
                              ("-o", str(tmp_path / "nowhere" / "r.json"), ["--output", "does not exist"]),
                              ("--plot", "p.xyz", ["--plot", "'xyz'", "png"]),
                              ("-o", str(tmp_path), ["--output", "a directory"]),
                              ("--relaxed", str(tmp_path), ["--relaxed", "a directory"]),
                              ("--animate", "plan.txt", ["--animate", "'txt'", "gif"])]:
        proc = run("solve", str(SOLVABLE), flag, path, cwd=tmp_path)
        assert proc.returncode == 2 and all(w in proc.stderr for w in words), proc.stderr
        assert "iterations" not in proc.stdout + proc.stderr, proc.stderr  # no solve ran
    # the usage line names every command (it lacked montecarlo)
    usage = run(cwd=tmp_path).stderr
    assert "{solve,sweep,simulate,montecarlo}" in usage, usage


# ---------------------------------------------------------------- free final time, sweeps


@needs_free_time
@needs_mintime
def test_solve_free_time_says_the_dt_it_chose(tmp_path: Path) -> None:
    proc = run("solve", str(MINTIME), "-o", "r.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "r.json").read_text())
    assert_verified(MINTIME, tmp_path / "r.json")
    free = json.loads(MINTIME.read_text())["horizon"]["free_time"]
    dt, n = data["dt"], len(data["inputs"])
    (line,) = proc.stdout.strip().splitlines()
    assert f"total time {n * dt:.6g} s ({dt:.6g} s x {n})" in line, line
    assert f"free time: chose dt = {dt:.6g} within [{free['min_dt']:g}, {free['max_dt']:g}]" in line, line


def test_sweep_table_json_and_plot_exit_0(tmp_path: Path) -> None:
    # reference_default: 15 s (dt 0.1) is too short to sail (test_sweep says why), 75 s (dt 0.5) is not
    proc = run("sweep", str(SOLVABLE), "--dt", "0.1,0.5", "--threads", "2", "--json", "sw.json",
               "--plot", "sw.png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "no solution" not in proc.stderr, proc.stderr
    data = json.loads((tmp_path / "sw.json").read_text())
    points = data["points"]
    assert [p["dt"] for p in points] == [0.1, 0.5] and [p["duration"] for p in points] == [15.0, 75.0]
    assert [p["success"] for p in points] == [False, True] and points[0]["status"] == "infeasible"
    assert data["shortest"] == 1
    assert_verified(fixed_time(json.loads(SOLVABLE.read_text()), 0.5), points[1]["result"])
    # the table: a header, the column names, a row per duration, the shortest that solved
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("reference_default: 2 durations of N = 150 steps"), proc.stdout
    for line, p in zip(lines[2:4], points):
        cells = line.split()
        assert float(cells[0]) == p["dt"] and float(cells[1]) == p["duration"] and cells[2] == p["status"]
        assert int(cells[3]) == p["iterations"]
    assert "shortest solved: 75 s (dt 0.5 s)" in lines
    assert_picture(tmp_path / "sw.png")


def test_sweep_range_and_settings_none_solved_exits_1(tmp_path: Path) -> None:
    # one iteration is not enough for any of them: every point fails, the sweep is still written
    proc = run("sweep", str(SOLVABLE), "--dt", "0.3:0.5:3", "--set", "max_iterations=1", "--json", "-",
               cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)  # the sweep on standard output, the table on standard error
    assert [p["dt"] for p in data["points"]] == pytest.approx([0.3, 0.4, 0.5], abs=1e-15)
    for p in data["points"]:
        assert p["success"] is False and p["iterations"] <= 1 and p["status"] == "max_iterations"
    assert data["shortest"] is None
    err = proc.stderr.strip().splitlines()
    assert "Traceback" not in proc.stderr
    assert err[0].startswith("reference_default: 3 durations") and "no duration solved (3 of 3 failed)" in err
    assert err[-1] == "python -m boatsqp: no solution for reference_default at any of the 3 durations"


@pytest.mark.parametrize("text", ["abc", "0.2:1.0", "0.2:1.0:x", "0.2:1.0:1", "0.3,,0.5", "0,0.5", "nan",
                                  "0.5,-1", "0.2:1.0:100000", "0.5:inf:3"])
def test_sweep_bad_dt_exits_2(tmp_path: Path, text: str) -> None:
    proc = run("sweep", str(SOLVABLE), f"--dt={text}", "--json", "sw.json", cwd=tmp_path)
    assert proc.returncode == 2
    line = one_line_error(proc)
    assert line.startswith("python -m boatsqp: error: ") and "--dt" in line and repr(text) in line, line
    assert not (tmp_path / "sw.json").exists()


def test_sweep_bad_scenario_and_settings_exit_2(tmp_path: Path, bad_scenario: Path) -> None:
    proc = run("sweep", str(bad_scenario), "--dt", "0.5", cwd=tmp_path)
    assert proc.returncode == 2
    line = one_line_error(proc)
    assert "boat.mass" in line and "-15000" in line
    proc = run("sweep", "nowhere.json", "--dt", "0.5", cwd=tmp_path)
    assert proc.returncode == 2 and "nowhere.json" in one_line_error(proc)
    proc = run("sweep", str(SOLVABLE), "--dt", "0.5", "--set", "max_iter=3", cwd=tmp_path)
    assert proc.returncode == 2 and "max_iter" in one_line_error(proc)
    proc = run("sweep", str(SOLVABLE), "--dt", "0.5", "--threads", "0", cwd=tmp_path)
    assert proc.returncode == 2 and "threads" in one_line_error(proc)
    proc = run("sweep", str(SOLVABLE), cwd=tmp_path)  # --dt is required
    assert proc.returncode == 2 and "--dt" in proc.stderr


def test_solve_states_the_rates(tmp_path: Path) -> None:
    """With rate limits the summary line gives the fastest change of each
    input against its limit, recomputed here from the result file."""
    path = SOLVABLE.parent / "fig7_slip_docking_rates.json"
    proc = run("solve", str(path), "-o", "result.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "result.json").read_text())
    u = np.vstack([[0.0, 0.0], np.asarray(data["inputs"])])
    rate = np.abs(np.diff(u, axis=0)).max(axis=0) / data["dt"]
    assert f"rates up to thrust_rate {rate[0]:.4g} of 4000 N/s, thrust_angle_rate {rate[1]:.4g} of 0.5 rad/s" \
        in proc.stdout, proc.stdout
    assert_verified(path, tmp_path / "result.json")


def test_a_binding_rate_is_printed(tmp_path: Path) -> None:
    sc = json.loads((SOLVABLE.parent / "fig4_uniform.json").read_text())
    sc["limits"]["thrust_angle_rate"] = 1e-4
    sc["start_inputs"] = [0.0, 0.0]
    (tmp_path / "slow.json").write_text(json.dumps(sc))
    proc = run("solve", "slow.json", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "limits.thrust_angle_rate = 0.0001 rad/s may bind" in proc.stderr, proc.stderr


def test_solve_draws_the_current_at_the_boat(tmp_path: Path) -> None:
    proc = run("solve", str(SOLVABLE.parent / "estuary.json"), "--current-at-boat", "current.png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert_picture(tmp_path / "current.png")
