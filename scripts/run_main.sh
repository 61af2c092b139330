#!/usr/bin/env bash
# Set everything up on a fresh machine and run the main job: plan a shipped
# scenario, write its result file and a picture of the plan into out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-scenarios/fig7_slip_docking.json}"
name="$(basename "$scenario" .json)"
bash scripts/python_env.sh
mkdir -p out
.venv/bin/python -m boatsqp solve "$scenario" -o "out/$name.result.json" --plot "out/$name.png"
echo "wrote out/$name.result.json and out/$name.png"
