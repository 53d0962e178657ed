#!/bin/bash
# Issue 12, target 3: predef tune of PPO from scratch on QuantizedElectromechRL-Robust-v0 itself
# (the RL-v0-tuned configs transfer badly: verdict_tuned's Robust row). run12.sh's PPO settings:
# the grid's first 320k env steps, 8 evaluations at the grid's steps, 5 episodes, so a trial's value
# compares with the verdict2 grid's Robust seed-0 point of the shipped config at the same step.
#   nohup nice -n 10 bash results/rl/tune/run_robust.sh > results/rl/tune/run_robust.log 2>&1 &
# A rerun resumes the study (PPO_TRIALS more trials).
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
date
predef tune --algo ppo --env predef_env/QuantizedElectromechRL-Robust-v0 --timesteps 320000 \
    --n-evaluations 8 --trials ${PPO_TRIALS:-20} --study ppo_rl_robust_v0_i12 \
    --out results/rl/tune/ppo_RL-Robust-v0 --set eval.n_episodes=5 --quiet \
    --config-out configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml
date
