#!/bin/bash
# One worker of study precision_wide_select_precise (configs/sweeps/precision_wide_select_precise.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision_wide_select_precise/worker.sh > results/rl/precision_wide_select_precise/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision_wide_select_precise.yaml "$@"
