"""``python -m boatsqp``: exit codes, one-line messages, files written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import boatsqp
from conftest import SCENARIO_FILES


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


def test_solve_writes_the_result_and_exits_by_success(tmp_path: Path) -> None:
    scenario = SCENARIO_FILES[0]
    proc = run("solve", str(scenario), "-o", "result.json", cwd=tmp_path)
    assert "Traceback" not in proc.stderr
    result = boatsqp.Result.from_json((tmp_path / "result.json").read_text())
    assert result.name == boatsqp.Scenario.from_file(scenario).name
    if result.success:
        assert proc.returncode == 0, proc.stderr
        assert len(proc.stdout.strip().splitlines()) == 1 and result.status in proc.stdout
    else:
        assert proc.returncode == 1
        assert "no solution" in one_line_error(proc)


def test_no_solution_exits_1_and_still_writes_the_diagnosis(tmp_path: Path) -> None:
    (tmp_path / "far.json").write_text(json.dumps({
        "name": "too_far", "start": [0, 0, 0, 0, 0, 0], "goal": [0, 1000, 0, 0, 0, 0],
        "horizon": {"steps": 4, "dt": 0.5}}))
    proc = run("solve", "far.json", "-o", "out.json", "--plot", "far.png", cwd=tmp_path)
    assert proc.returncode == 1
    line = one_line_error(proc)
    assert "no solution" in line and "too_far" in line
    data = json.loads((tmp_path / "out.json").read_text())
    assert data["success"] is False and data["diagnosis"]
    assert (tmp_path / "far.png").stat().st_size > 0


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
    proc = run("solve", str(SCENARIO_FILES[0]), "--set", "max_iter=3", cwd=tmp_path)
    assert proc.returncode == 2 and "max_iter" in one_line_error(proc)
    proc = run("solve", str(SCENARIO_FILES[0]), "--set", "max_iterations", cwd=tmp_path)
    assert proc.returncode == 2 and "KEY=VALUE" in one_line_error(proc)


def test_verbose_prints_iterations_and_set_applies(tmp_path: Path) -> None:
    proc = run("solve", str(SCENARIO_FILES[0]), "-v", "--set", "max_iterations=2",
               "--set", "initial_guess=straight_line", "-o", "r.json", cwd=tmp_path)
    assert proc.returncode in (0, 1)
    assert "iter" in proc.stderr and "Traceback" not in proc.stderr
    assert json.loads((tmp_path / "r.json").read_text())["iterations"] <= 2


def test_result_to_stdout(tmp_path: Path) -> None:
    proc = run("solve", str(SCENARIO_FILES[0]), "-o", "-", "--set", "max_iterations=3", cwd=tmp_path)
    assert proc.returncode in (0, 1)
    assert "states" in json.loads(proc.stdout)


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
    sc = boatsqp.Scenario.from_file(SCENARIO_FILES[0])
    inputs = np.column_stack([np.full(10, 3000.0), np.linspace(-0.5, 0.5, 10)])
    (tmp_path / "u.json").write_text(json.dumps(inputs.tolist()))
    (tmp_path / "r.json").write_text(json.dumps({"inputs": inputs.tolist()}))
    for spec in ("u.json", "r.json"):
        proc = run("simulate", str(SCENARIO_FILES[0]), "--inputs", spec, "--method", "dopri5", "-o", "t.json",
                   cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        data = json.loads((tmp_path / "t.json").read_text())
        _, states = boatsqp.simulate(sc.start, inputs, sc.dt, boat=sc.boat, current=sc.current, method="dopri5")
        np.testing.assert_allclose(data["states"], states)
    (tmp_path / "wide.json").write_text(json.dumps([[1, 2, 3]]))
    proc = run("simulate", str(SCENARIO_FILES[0]), "--inputs", "wide.json", cwd=tmp_path)
    assert proc.returncode == 2 and "(1, 3)" in one_line_error(proc)
    proc = run("simulate", str(SCENARIO_FILES[0]), "--inputs", "absent.json", cwd=tmp_path)
    assert proc.returncode == 2 and "absent.json" in one_line_error(proc)


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    assert run(cwd=tmp_path).returncode == 2
    assert run("fly", cwd=tmp_path).returncode == 2
    proc = run("--help", cwd=tmp_path)
    assert proc.returncode == 0 and "solve" in proc.stdout and "simulate" in proc.stdout
