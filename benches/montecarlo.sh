#!/usr/bin/env bash
# Monte Carlo campaigns of issue 16 on fig7_slip_docking and
# fig6_upstream_slalom: open loop over a sweep of sigma, then LQR and MPC
# at the chosen sigma, with intervals, replanning figures, wall time and
# peak RSS at 100 and 1000 runs; then LQR at 0.02 and 0.05 m/s on both and
# MPC at 0.02 m/s on the docking (where the two part). Writes
# benches/results/montecarlo_DATE_COMMIT.md.
#
#   bash benches/montecarlo.sh [THREADS] [MPC_RUNS_FIG6]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
threads="${1:-1}"
fig6_mpc_runs="${2:-1000}"
cargo build --release --example montecarlo >/dev/null 2>&1
# a copy, so that a rebuild during the campaigns does not change the program
bin="$(mktemp /tmp/montecarlo.XXXXXX)"
trap 'rm -f "$bin"' EXIT
cp "${CARGO_TARGET_DIR:-target}/release/examples/montecarlo" "$bin"
chmod +x "$bin"
out="benches/results/montecarlo_$(date -u +%Y%m%d)_$(git rev-parse --short HEAD).md"
{
    echo "# Monte Carlo campaigns (issue 16)"
    echo
    echo "\`bash benches/montecarlo.sh $threads $fig6_mpc_runs\` at $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates examples || echo ' (with uncommitted changes)'), $(nproc) cores, load at the start: $(cut -d' ' -f1-3 /proc/loadavg), $threads campaign thread(s); seed 0; noise: length 20 m, tau 10 s, 32 modes, no thrust or heading noise; RK4 with 10 substeps per plan step; plan and replans with 0.25 m extra clearance, aiming at 0.3 of the arrival tolerance in position and 0.7 elsewhere; MPC replans every 2 s. Each row is its own process (peak RSS is that campaign's)."
    echo
    echo "## Open loop against sigma (1000 runs)"
    echo
    "$bin" sweep fig7_slip_docking 1000 0 0.005 0.01 0.02
    echo
    "$bin" sweep fig6_upstream_slalom 1000 0 0.01 | tail -n 2
    echo
    echo "## At sigma 0.01 m/s"
    echo
    "$bin" fig7_slip_docking lqr 1000 0.01 0 "$threads"
    "$bin" fig7_slip_docking mpc 100 0.01 0 "$threads" | tail -n 1
    "$bin" fig7_slip_docking mpc 1000 0.01 0 "$threads" | tail -n 1
    "$bin" fig6_upstream_slalom lqr 1000 0.01 0 "$threads" | tail -n 1
    "$bin" fig6_upstream_slalom mpc "$fig6_mpc_runs" 0.01 0 "$threads" | tail -n 1
    echo
    echo "## LQR and MPC at more noise"
    echo
    "$bin" fig7_slip_docking lqr 1000 0.02 0 "$threads"
    "$bin" fig7_slip_docking lqr 1000 0.05 0 "$threads" | tail -n 1
    "$bin" fig6_upstream_slalom lqr 1000 0.02 0 "$threads" | tail -n 1
    "$bin" fig6_upstream_slalom lqr 1000 0.05 0 "$threads" | tail -n 1
    "$bin" fig7_slip_docking mpc 1000 0.02 0 "$threads" | tail -n 1
    echo
    echo "Load at the end: $(cut -d' ' -f1-3 /proc/loadavg)."
} | tee "$out"
echo "wrote $out" >&2
