#!/bin/bash
# One worker of the robust_select grid (configs/sweeps/robust_select.yaml); a rerun resumes the study:
#   nohup nice -n 10 bash results/rl/robust_select/worker.sh > results/rl/robust_select/worker_<n>.log 2>&1 &
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef sweep --grid configs/sweeps/robust_select.yaml
date
