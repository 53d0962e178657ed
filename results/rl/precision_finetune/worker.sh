#!/bin/bash
# One worker of study precision_finetune (configs/sweeps/precision_finetune.yaml); a rerun resumes it:
#   nohup nice -n 10 bash results/rl/precision_finetune/worker.sh > results/rl/precision_finetune/worker_<n>.log 2>&1 &
exec bash "$(dirname "$0")/../worker.sh" configs/sweeps/precision_finetune.yaml "$@"
