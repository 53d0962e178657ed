#!/bin/bash
# Session 4: more trials for ppo_res_tuned_rl_v0_i12 (its best moved at its 20th and last trial).
# Two workers on the same journal, 8 trials each at most, time-boxed; the study's tuned config
# goes to a separate file so that configs/sweeps/verdict_tuned_residual.yaml keeps trial 19's:
#   bash results/rl/tune/resume_ppo_res_tuned.sh
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
for w in 1 2; do
    timeout ${TIME_BOX:-660} predef tune --algo ppo --residual --controller configs/controller/tuned.yaml \
        --env predef_env/QuantizedElectromechRL-v0 --timesteps 320000 --n-evaluations 8 --trials 8 \
        --study ppo_res_tuned_rl_v0_i12 --out results/rl/tune/ppo_res_tuned_RL-v0 \
        --set eval.n_episodes=5 --quiet \
        --config-out configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml &
    sleep 5
done
wait
