#!/bin/bash
# One worker of study robust_select (configs/sweeps/robust_select.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/robust_select/worker.sh > results/rl/robust_select/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/robust_select.yaml "$@"
