#!/bin/bash
# Short pilot runs that chose the grids' settings (docs/RL_RESULTS.md quotes each):
#   bash studies/rl_pilots/run.sh [short] [offpolicy] [residual_tuned]      (default: all three)
# short: PPO on Robust-v0 (100k env steps) and SAC/TD3 speed on RL-v0 with the shipped configs
#   (results/rl/short/; the report lists them as rows "ppo@100k:ppo_s0" ...).
# offpolicy: SAC and TD3 from scratch on RL-v0 with a = +-1 -> +-10000 rad/s^3 (67 % of the 24 V
#   supply) instead of the whole supply, 8 envs, 2 gradient steps per vector step, evaluation
#   every 10k steps on 5 episodes, seed 0, 40k env steps. Evaluation returns: SAC -1007, -138,
#   -223, -63; TD3 -4387, -4347, -4245, -4195 (the grid's TD3 with the whole supply: -4370 ..
#   -4408 up to 80k). Out: results/rl/offpolicy_pilot/.
# residual_tuned: PPO residual on the tuned controller on RL-v0 with the residual's authority
#   raised to 30000 rad/s^3 (2x the 24 V supply, so a = -1 can undo any base action), seed 0,
#   600k env steps (with the grid's 8000 rad/s^3, results/rl/verdict2/RL-v0/ppo_res_tuned_s0,
#   every evaluation returned -4430: the base drives the current limit at once).
#   Out: results/rl/residual_tuned_pilot/run.
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1
V0=configs/tasks/QuantizedElectromechRL-v0.yaml
for part in ${*:-short offpolicy residual_tuned}; do
  case $part in
  short)
    predef train --algo ppo --run-config configs/tasks/QuantizedElectromechRL-Robust-v0.yaml \
      --timesteps 100000 --seed 0 --out results/rl/short/RL-Robust-v0/ppo_s0 --set eval.n_episodes=5 --no-progress-bar
    predef train --algo sac --run-config $V0 --timesteps 10000 --seed 0 --out results/rl/short/RL-v0/sac_s0 \
      --set eval.n_episodes=5 --set eval.freq=5000 --no-progress-bar
    predef train --algo td3 --run-config $V0 --timesteps 6000 --seed 0 --out results/rl/short/RL-v0/td3_s0 \
      --set eval.n_episodes=5 --set eval.freq=3000 --no-progress-bar
    ;;
  offpolicy)
    for a in sac td3; do
      predef train --algo $a --run-config $V0 --timesteps 40000 --seed 0 --set n_envs=8 \
        --set hyperparams.gradient_steps=2 --set eval.freq=10000 --set eval.n_episodes=5 \
        --set checkpoint_freq=1000000 --set scratch.u_limit=10000 --no-progress-bar --quiet \
        --out results/rl/offpolicy_pilot/${a}_u10000_s0 --overwrite
    done
    ;;
  residual_tuned)
    predef train --algo ppo --residual --controller configs/controller/tuned.yaml --run-config $V0 \
      --timesteps 600000 --seed 0 --set eval.n_episodes=5 --set eval.freq=40000 \
      --set checkpoint_freq=1000000 --set normalize.norm_reward=false --set residual.scale=30000 \
      --no-progress-bar --quiet --out results/rl/residual_tuned_pilot/run --overwrite
    ;;
  *) echo "unknown part $part (short | offpolicy | residual_tuned)" >&2; exit 2 ;;
  esac
done
