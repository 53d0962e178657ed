#!/bin/bash
# One worker of study verdict_tuned2 (configs/sweeps/verdict_tuned2.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/verdict_tuned2/worker.sh > results/rl/verdict_tuned2/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/verdict_tuned2.yaml "$@"
