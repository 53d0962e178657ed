#!/bin/bash
# PPO from scratch on QuantizedElectromechRL-v0 with and without VecNormalize's reward
# normalisation (and with it but clip_reward 1e4), 800k env steps, seeds 0 and 1; the settings
# of the verdict grid otherwise (studies/rl_leaderboard/grids/shipped_configs.yaml). Summarised by
#   python studies/rl_reward_normalisation/summarise.py
# Usage: bash studies/rl_reward_normalisation/run.sh [VARIANT_SEED ...]   (default: all)
set -e
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1
OUT=results/rl/norm_reward
run() {  # variant seed extra-args...
  local v=$1 s=$2; shift 2
  [ -f "$OUT/${v}_s$s/train_summary.json" ] && return 0
  predef train --algo ppo --run-config configs/tasks/QuantizedElectromechRL-v0.yaml \
    --timesteps 800000 --seed "$s" --set eval.n_episodes=5 --set scratch.u_limit=null \
    --set eval.freq=40000 --set checkpoint_freq=1000000 --no-progress-bar --quiet \
    --out "$OUT/${v}_s$s" "$@"
}
for s in 0 1; do
  run norm "$s"
  run nonorm "$s" --set normalize.norm_reward=false
  run noclip "$s" --set normalize.clip_reward=10000
done
