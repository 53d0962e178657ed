#!/bin/bash
# Issue 12 campaign of this session (run from the repository root, in the background):
#   nohup nice -n 10 bash results/rl/campaign.sh > results/rl/campaign.log 2>&1 &
# 1. a short PPO-from-scratch tune on RL-v0 (the study file: results/rl/tune/ppo_QuantizedElectromechRL-v0/study.log)
# 2. the verdict grid (study file results/rl/verdict/study.log; a rerun resumes it)
set -x
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef tune --algo ppo --env predef_env/QuantizedElectromechRL-v0 --trials 6 --timesteps 60000 \
  --n-evaluations 3 --study ppo_rl_v0 --out results/rl/tune/ppo_QuantizedElectromechRL-v0 \
  --set hyperparams.n_steps=64 --seed 0
date
predef sweep --grid configs/sweeps/verdict.yaml
date
