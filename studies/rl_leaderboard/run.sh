#!/bin/bash
# Trains every learned row of the leaderboard: the grids below, in the order they were run (the
# tuned_* grids use the configs that studies/rl_tuning wrote). A rerun resumes each grid's study.
#   nohup nice -n 10 bash studies/rl_leaderboard/run.sh [GRID ...] [-- SWEEP_ARGS] > run.log 2>&1 &
# GRID: file names under grids/ without .yaml (default: all, in the order below). SWEEP_ARGS go to
# predef sweep (--status, --storage URL); start one worker per core.
set -euo pipefail
cd "$(dirname "$0")/../.."
names=() extra=()
while [ $# -gt 0 ]; do [ "$1" = "--" ] && { extra=("$@"); break; }; names+=("$1"); shift; done
[ ${#names[@]} -gt 0 ] || names=(pilot_ppo shipped_configs tuned_ppo tuned_ppo_residual tuned_robust_ppo_and_offpolicy tuned_offpolicy_transfer)
grids=()
for n in "${names[@]}"; do grids+=("studies/rl_leaderboard/grids/$n.yaml"); done
exec bash studies/sweep_grids.sh "${grids[@]}" "${extra[@]}"
