#!/usr/bin/env bash
# Run every test of the project: the Rust workspace (release: solving is slow
# in debug) and the Python module's pytest suite. Sets up what it needs first.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --workspace --exclude boat-py --all-targets
bash scripts/python_env.sh
.venv/bin/python -m pytest -q crates/boat-py/tests
