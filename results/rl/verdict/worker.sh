#!/bin/bash
# One worker of study verdict (results/rl/verdict/grid.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/verdict/worker.sh > results/rl/verdict/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" results/rl/verdict/grid.yaml "$@"
