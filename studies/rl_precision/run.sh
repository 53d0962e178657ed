#!/bin/bash
# Trains the RL-v0 precision grids (worst max|e| after T_j <= 0.01 rad on 1000 starts) in the
# order they were run: a *_finetune grid starts from a model of an earlier one (init_from).
#   nohup nice -n 10 bash studies/rl_precision/run.sh [GRID ...] [-- SWEEP_ARGS] > run.log 2>&1 &
# GRID: file names under grids/ without .yaml (default: all, in the order below). SWEEP_ARGS go to
# predef sweep (--status, --storage URL); start one worker per core.
set -euo pipefail
cd "$(dirname "$0")/../.."
names=() extra=()
while [ $# -gt 0 ]; do [ "$1" = "--" ] && { extra=("$@"); break; }; names+=("$1"); shift; done
[ ${#names[@]} -gt 0 ] || names=(narrow_band narrow_band_wide_starts narrow_band_wide_selection narrow_band_precise_selection narrow_band_finetune narrow_band_residual_tuned steep_reward steep_reward_finetune steep_reward_residual_tuned steep_reward_finetune_tuned steep_reward_finetune_tuned_lr5e-5 steep_reward_patient)
grids=()
for n in "${names[@]}"; do grids+=("studies/rl_precision/grids/$n.yaml"); done
exec bash studies/sweep_grids.sh "${grids[@]}" "${extra[@]}"
