#!/bin/bash
# One worker of the precision_wide_select grid (configs/sweeps/precision_wide_select.yaml); a rerun resumes the study:
#   nohup nice -n 10 bash results/rl/precision_wide_select/worker.sh > results/rl/precision_wide_select/worker_<n>.log 2>&1 &
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef sweep --grid configs/sweeps/precision_wide_select.yaml
date
