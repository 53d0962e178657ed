#!/bin/bash
# Runs grids one after another with `predef sweep` (one worker); a rerun resumes each study where
# it stopped. The studies' run.sh call it with their grids in the order they were run:
#   bash studies/sweep_grids.sh GRID.yaml [GRID.yaml ...] [-- SWEEP_ARGS]
# SWEEP_ARGS go to every `predef sweep` (e.g. --status, --storage URL). Start one worker per core,
# on as many machines as wanted (with --storage): workers claim a study's points atomically
# (agents/learning/sweep.py).
set -euo pipefail
cd "$(dirname "$0")/.."
grids=() extra=()
while [ $# -gt 0 ]; do
    if [ "$1" = "--" ]; then shift; extra=("$@"); break; fi
    grids+=("$1"); shift
done
[ ${#grids[@]} -gt 0 ] || { echo "usage: bash studies/sweep_grids.sh GRID.yaml ... [-- SWEEP_ARGS]" >&2; exit 2; }
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
for g in "${grids[@]}"; do
    date
    predef sweep --grid "$g" "${extra[@]}"
done
date
