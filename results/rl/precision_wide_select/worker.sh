#!/bin/bash
# One worker of study precision_wide_select (configs/sweeps/precision_wide_select.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision_wide_select/worker.sh > results/rl/precision_wide_select/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision_wide_select.yaml "$@"
