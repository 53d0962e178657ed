#!/bin/bash
# Short learned runs of this session (issue 12 item 6 fallback while the verdict grid runs):
#   nohup nice -n 10 bash results/rl/short/run.sh > results/rl/short/run.log 2>&1 &
. .venv/bin/activate
export OMP_NUM_THREADS=1
predef train --algo ppo --run-config configs/tasks/QuantizedElectromechRL-Robust-v0.yaml --timesteps 100000 \
  --seed 0 --out results/rl/short/RL-Robust-v0/ppo_s0 --set eval.n_episodes=5 --no-progress-bar
# SAC speed on RL-v0 with the grid's config (configs/train/sac.yaml: 4 envs, 2 gradient steps per vector step)
predef train --algo sac --run-config configs/tasks/QuantizedElectromechRL-v0.yaml --timesteps 10000 \
  --seed 0 --out results/rl/short/RL-v0/sac_s0 --set eval.n_episodes=5 --set eval.freq=5000 --no-progress-bar
# TD3 speed on RL-v0 with the grid's config
predef train --algo td3 --run-config configs/tasks/QuantizedElectromechRL-v0.yaml --timesteps 6000 \
  --seed 0 --out results/rl/short/RL-v0/td3_s0 --set eval.n_episodes=5 --set eval.freq=3000 --no-progress-bar
