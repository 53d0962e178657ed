#!/bin/bash
# One verdict-grid worker on this machine (any number may run; a rerun resumes the study):
#   nohup nice -n 10 bash results/rl/verdict2/worker.sh > results/rl/verdict2/worker_<n>.log 2>&1 &
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef sweep --grid configs/sweeps/verdict.yaml
date
