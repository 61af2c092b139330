"""The type stubs agree with the compiled module, and the package type-checks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "boatsqp"


def test_stubtest_is_clean() -> None:
    proc = subprocess.run([sys.executable, "-m", "mypy.stubtest", "boatsqp._boatsqp"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_stubs_and_py_typed_ship() -> None:
    assert (PACKAGE / "_boatsqp.pyi").is_file()
    assert (PACKAGE / "py.typed").is_file()


def test_package_type_checks_strictly() -> None:
    # the pure-Python modules against the stubs, with the strict settings of pyproject.toml
    root = PACKAGE.parents[1]
    proc = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(root / "pyproject.toml"),
                           str(PACKAGE)], capture_output=True, text=True, timeout=600, cwd=root)
    assert proc.returncode == 0, proc.stdout + proc.stderr
