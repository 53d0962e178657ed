#!/bin/bash
# One worker of any grid (predef sweep); a rerun resumes the study where it stopped:
#   nohup nice -n 10 bash results/rl/worker.sh configs/sweeps/NAME.yaml > results/rl/NAME/worker_<n>.log 2>&1 &
# Arguments after the grid go to predef sweep (--status, --storage URL). Start one worker per
# core: workers claim the study's points atomically (agents/learning/sweep.py).
set -euo pipefail
grid=${1:?usage: bash results/rl/worker.sh configs/sweeps/NAME.yaml}
cd "$(dirname "$0")/../.."
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef sweep --grid "$grid" "${@:2}"   # extra arguments, e.g. --status or --storage URL
date
