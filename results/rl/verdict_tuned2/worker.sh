#!/bin/bash
# One worker of the verdict_tuned2 grid (configs/sweeps/verdict_tuned2.yaml); a rerun resumes the study:
#   nohup nice -n 10 bash results/rl/verdict_tuned2/worker.sh > results/rl/verdict_tuned2/worker_<n>.log 2>&1 &
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef sweep --grid configs/sweeps/verdict_tuned2.yaml
date
