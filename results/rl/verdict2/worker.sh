#!/bin/bash
# One worker of study verdict2 (configs/sweeps/verdict.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/verdict2/worker.sh > results/rl/verdict2/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/verdict.yaml "$@"
