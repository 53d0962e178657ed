#!/bin/bash
# One worker of study precision (configs/sweeps/precision.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision/worker.sh > results/rl/precision/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision.yaml "$@"
