#!/bin/bash
# One worker of study verdict_tuned_residual (configs/sweeps/verdict_tuned_residual.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/verdict_tuned_residual/worker.sh > results/rl/verdict_tuned_residual/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/verdict_tuned_residual.yaml "$@"
