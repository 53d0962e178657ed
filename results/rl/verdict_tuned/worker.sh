#!/bin/bash
# One worker of study verdict_tuned (configs/sweeps/verdict_tuned.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/verdict_tuned/worker.sh > results/rl/verdict_tuned/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/verdict_tuned.yaml "$@"
