#!/bin/bash
# Pilot: SAC and TD3 from scratch on QuantizedElectromechRL-v0 with a = +-1 -> +-10000 rad/s^3
# (67 % of the 24 V supply) instead of the verdict grid's whole supply, the grid's settings
# otherwise (8 envs, 2 gradient steps per vector step, evaluation every 10k steps on 5
# episodes), seed 0, 40k env steps. Evaluation returns: SAC -1007, -138, -223, -63; TD3 -4387,
# -4347, -4245, -4195 (the grid's TD3 with the whole supply: -4370 .. -4408 up to 80k).
set -e
cd "$(dirname "$0")/../../.."
. .venv/bin/activate
for a in sac td3; do
  OMP_NUM_THREADS=1 predef train --algo $a --run-config configs/tasks/QuantizedElectromechRL-v0.yaml \
    --timesteps 40000 --seed 0 --set n_envs=8 --set hyperparams.gradient_steps=2 \
    --set eval.freq=10000 --set eval.n_episodes=5 --set checkpoint_freq=1000000 \
    --set scratch.u_limit=10000 --no-progress-bar --quiet \
    --out results/rl/offpolicy_pilot/${a}_u10000_s0 --overwrite
done
