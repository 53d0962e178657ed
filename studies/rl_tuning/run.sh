#!/bin/bash
# predef tune of PPO, SAC and TD3 on QuantizedElectromechRL-v0, from scratch and as residuals on the
# tuned controller (six studies, local journal files, run one after another), and of PPO on
# QuantizedElectromechRL-Robust-v0 itself (the RL-v0-tuned configs transfer badly there):
#   nohup nice -n 10 bash studies/rl_tuning/run.sh [STUDY ...] > run.log 2>&1 &
# STUDY: ppo ppo_res_tuned sac td3 sac_res_tuned td3_res_tuned (RL-v0) and ppo_robust (default:
# all); ppo_pilot (the first short PPO tune) and resume (below) only when named. A rerun
# resumes each study (its trials add to its journal, results/rl/tune/<name>/study.log).
# The settings are those of the leaderboard's shipped_configs grid: 5 evaluation episodes, no
# reward normalisation (ppo.yaml), SAC/TD3 on 8 envs; the budget is that grid's first 320k (PPO) /
# 60k (SAC, TD3) env steps, with evaluations at the grid's own steps, so a trial's value compares
# with the grid's seed-0 point of the shipped config at the same step (summarise.py).
# Environment: PPO_TRIALS / OFF_TRIALS (trials per study, default 20 / 16); EXTRA adds predef tune
# arguments, e.g. EXTRA="--config-out FILE" so that a resumed study writes its tuned config to
# a new file and the grids that use the earlier best keep theirs. How the committed studies grew:
#   ppo_res_tuned: 20 trials, then WORKERS=2 TRIALS=8 (two workers x 8, time-boxed 660 s each;
#     best 102.9 at trial 19 -> 162.4 at trial 32, written to
#     configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml), then 14
#     more with one worker (50 in all; the best stayed trial 32): the "resume" part below.
#   td3: 16, then OFF_TRIALS=10 EXTRA="--config-out ...td3_QuantizedElectromechRL-v0.more_trials.yaml"
#     (its best did not move, so that file equalled the first and was not kept); td3_res_tuned:
#     16 + OFF_TRIALS=8.
#   nohup nice -n 10 bash studies/rl_tuning/run.sh resume > resume.log 2>&1 &
#     (WORKERS, TRIALS, TIME_BOX: parallel workers of more ppo_res_tuned trials, default 2 x 8, 660 s)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
OUT=results/rl/tune
ENV=predef_env/QuantizedElectromechRL-v0
COMMON=(--env $ENV --set eval.n_episodes=5 --quiet)
PPO=(--timesteps 320000 --n-evaluations 8 --trials ${PPO_TRIALS:-20})
OFF=(--timesteps 60000 --n-evaluations 6 --trials ${OFF_TRIALS:-16} --set n_envs=8)
TUNED=(--residual --controller configs/controller/tuned.yaml)
run() {  # name, then predef tune arguments
    local name=$1; shift
    date; echo "== $name"
    predef tune "$@" --study "${name}_rl_v0_i12" --out "$OUT/${name}_RL-v0" "${COMMON[@]}" ${EXTRA:-}
}
STUDIES=("$@")
sel() { [ ${#STUDIES[@]} -eq 0 ] || [[ " ${STUDIES[*]} " == *" $1 "* ]]; }
sel ppo && run ppo --algo ppo "${PPO[@]}"
sel ppo_res_tuned && run ppo_res_tuned --algo ppo "${TUNED[@]}" "${PPO[@]}"
sel sac && run sac --algo sac "${OFF[@]}"
sel td3 && run td3 --algo td3 "${OFF[@]}"
sel sac_res_tuned && run sac_res_tuned --algo sac "${TUNED[@]}" "${OFF[@]}"
sel td3_res_tuned && run td3_res_tuned --algo td3 "${TUNED[@]}" "${OFF[@]}"
if sel ppo_robust; then
    date; echo "== ppo_robust"
    predef tune --algo ppo --env predef_env/QuantizedElectromechRL-Robust-v0 "${PPO[@]}" \
        --study ppo_rl_robust_v0_i12 --out $OUT/ppo_RL-Robust-v0 --set eval.n_episodes=5 --quiet \
        --config-out configs/train/tuned/ppo_QuantizedElectromechRL-Robust-v0.yaml
fi
if [[ " ${STUDIES[*]} " == *" ppo_pilot "* ]]; then  # the first, short PPO tune (6 trials of 60k)
    predef tune --algo ppo --env $ENV --trials 6 --timesteps 60000 --n-evaluations 3 --study ppo_rl_v0 \
        --out $OUT/ppo_QuantizedElectromechRL-v0 --set hyperparams.n_steps=64 --seed 0
fi
if [[ " ${STUDIES[*]} " == *" resume "* ]]; then  # more trials of ppo_res_tuned, parallel, time-boxed
    out=${CONFIG_OUT:-configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml}
    for w in $(seq 1 ${WORKERS:-2}); do
        timeout ${TIME_BOX:-660} predef tune --algo ppo "${TUNED[@]}" --env $ENV --timesteps 320000 \
            --n-evaluations 8 --trials ${TRIALS:-8} --study ppo_res_tuned_rl_v0_i12 \
            --out $OUT/ppo_res_tuned_RL-v0 --set eval.n_episodes=5 --quiet --config-out "$out" &
        sleep 5
    done
    wait
fi
date
