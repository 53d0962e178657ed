#!/bin/bash
# Trains the Robust-v0 grids (learned policy above every analytic controller?) in the order they
# were run. A rerun resumes each grid's study.
#   nohup nice -n 10 bash studies/rl_robust/run.sh [GRID ...] [-- SWEEP_ARGS] > run.log 2>&1 &
# GRID: file names under grids/ without .yaml (default: all, in the order below). SWEEP_ARGS go to
# predef sweep (--status, --storage URL); start one worker per core.
set -euo pipefail
cd "$(dirname "$0")/../.."
names=() extra=()
while [ $# -gt 0 ]; do [ "$1" = "--" ] && { extra=("$@"); break; }; names+=("$1"); shift; done
[ ${#names[@]} -gt 0 ] || names=(selection_20_episodes steep_reward oracle_residual oracle_residual_gentle oracle_residual_steep_reward mpc_residual_steep_reward)
grids=()
for n in "${names[@]}"; do grids+=("studies/rl_robust/grids/$n.yaml"); done
exec bash studies/sweep_grids.sh "${grids[@]}" "${extra[@]}"
