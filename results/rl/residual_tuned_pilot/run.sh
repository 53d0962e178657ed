#!/bin/bash
# Pilot: PPO residual on the tuned controller on QuantizedElectromechRL-v0 with the residual's
# authority raised to 30000 rad/s^3 (2x the 24 V supply, so a = -1 can undo any base action),
# the verdict grid's settings otherwise, seed 0, 600k env steps. (With the grid's 8000 rad/s^3,
# results/rl/verdict2/RL-v0/ppo_res_tuned_s0, every evaluation returned -4430: the base drives
# the current limit at once.)
set -e
cd "$(dirname "$0")/../../.."
. .venv/bin/activate
OMP_NUM_THREADS=1 predef train --algo ppo --residual --controller configs/controller/tuned.yaml \
  --run-config configs/tasks/QuantizedElectromechRL-v0.yaml --timesteps 600000 --seed 0 \
  --set eval.n_episodes=5 --set eval.freq=40000 --set checkpoint_freq=1000000 \
  --set normalize.norm_reward=false --set residual.scale=30000 --no-progress-bar --quiet \
  --out results/rl/residual_tuned_pilot/run --overwrite
