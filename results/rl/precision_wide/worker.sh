#!/bin/bash
# One worker of study precision_wide (configs/sweeps/precision_wide.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision_wide/worker.sh > results/rl/precision_wide/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision_wide.yaml "$@"
