#!/usr/bin/env bash
# Create (or refresh) the Python environment of the project at .venv in the
# repository root and build the `boatsqp` module into it in release mode.
#
#   bash scripts/python_env.sh          # then: .venv/bin/python -c "import boatsqp"
#   .venv/bin/python -m pytest crates/boat-py/tests
#
# Needs only Rust (cargo), Python >= 3.9 with venv and pip, and PyPI. Safe to
# run again: an existing venv is kept, satisfied packages are not fetched
# again, and the module is rebuilt incrementally.
# PYTHON=python3.11 picks the interpreter (default: python3).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    echo "python_env: creating $venv with $("$python" --version 2>&1)"
    "$python" -m venv "$venv"
fi

# Only install what is missing: no network when everything is there. The
# module's own dependencies and its `plot`, `data`, `test` and `mc` extras (as
# crates/boat-py/pyproject.toml lists them), and maturin to build it.
pip_quiet=(--disable-pip-version-check --quiet)
"$venv/bin/python" -m pip install "${pip_quiet[@]}" \
    "maturin>=1.9,<2" "numpy>=1.23" \
    "matplotlib>=3.7" \
    "xarray>=2023.1" "netCDF4>=1.6" "pyproj>=3.5" \
    "pytest>=7" "mypy>=1.8" "pillow>=9" "shapely>=2"
"$venv/bin/python" -m pip install "${pip_quiet[@]}" "dask[distributed]>=2023.1" "tqdm>=4.60"

echo "python_env: building boatsqp (release)"
# maturin develop installs into the active environment: activate ours for it.
(
    export VIRTUAL_ENV="$venv"
    export PATH="$venv/bin:$PATH"
    unset CONDA_PREFIX
    cd "$root"
    maturin develop --release --quiet -m crates/boat-py/Cargo.toml
)

"$venv/bin/python" -c "import boatsqp; print('python_env: boatsqp', boatsqp.__version__, 'ready in', '$venv')"
