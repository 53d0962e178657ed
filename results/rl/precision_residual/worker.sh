#!/bin/bash
# One worker of study precision_residual (configs/sweeps/precision_residual.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision_residual/worker.sh > results/rl/precision_residual/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision_residual.yaml "$@"
