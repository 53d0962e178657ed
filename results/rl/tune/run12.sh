#!/bin/bash
# Issue 12 item 1: predef tune of PPO, SAC and TD3 on QuantizedElectromechRL-v0, from scratch and
# as residuals on the tuned controller (six studies, local journal files, run one after another):
#   nohup nice -n 10 bash results/rl/tune/run12.sh [STUDY...] > results/rl/tune/run12.log 2>&1 &
# A rerun resumes each study (its trials add to the journal). EXTRA adds predef tune arguments,
# e.g. EXTRA="--config-out FILE" where a grid uses the study's earlier tuned config (session 5:
#   OFF_TRIALS=10 EXTRA="--config-out configs/train/tuned/td3_QuantizedElectromechRL-v0.more_trials.yaml" \
#       bash results/rl/tune/run12.sh td3        # verdict_tuned2 keeps td3_QuantizedElectromechRL-v0.yaml
#   OFF_TRIALS=8 bash results/rl/tune/run12.sh td3_res_tuned   (~17 min each; td3's best did not move,
#   so its .more_trials file equalled the first and was not kept). The settings are the grid's
# (configs/sweeps/verdict.yaml): 5 evaluation episodes, no reward normalisation (ppo.yaml),
# SAC/TD3 on 8 envs; the budget is the grid's first 320k (PPO) / 60k (SAC, TD3) env steps, with
# evaluations at the grid's own steps, so a trial's value is comparable with the grid's seed-0
# point of the shipped config at the same step (results/rl/tune/summarise.py).
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
ENV=predef_env/QuantizedElectromechRL-v0
COMMON=(--env $ENV --set eval.n_episodes=5 --quiet)
PPO=(--timesteps 320000 --n-evaluations 8 --trials ${PPO_TRIALS:-20})
OFF=(--timesteps 60000 --n-evaluations 6 --trials ${OFF_TRIALS:-16} --set n_envs=8)
TUNED=(--residual --controller configs/controller/tuned.yaml)
run() {  # name, then predef tune arguments
    local name=$1; shift
    date; echo "== $name"
    predef tune "$@" --study "${name}_rl_v0_i12" --out "results/rl/tune/${name}_RL-v0" "${COMMON[@]}" ${EXTRA:-}
}
STUDIES=("$@")
sel() { [ ${#STUDIES[@]} -eq 0 ] || [[ " ${STUDIES[*]} " == *" $1 "* ]]; }
sel ppo && run ppo --algo ppo "${PPO[@]}"
sel ppo_res_tuned && run ppo_res_tuned --algo ppo "${TUNED[@]}" "${PPO[@]}"
sel sac && run sac --algo sac "${OFF[@]}"
sel td3 && run td3 --algo td3 "${OFF[@]}"
sel sac_res_tuned && run sac_res_tuned --algo sac "${TUNED[@]}" "${OFF[@]}"
sel td3_res_tuned && run td3_res_tuned --algo td3 "${TUNED[@]}" "${OFF[@]}"
date
