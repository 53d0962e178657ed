#!/bin/bash
# More trials for ppo_res_tuned_rl_v0_i12, on the same journal, time-boxed.
#   session 4: bash results/rl/tune/resume_ppo_res_tuned.sh
#              (2 workers x 8 trials; best 102.9 (trial 19) -> 162.4 (trial 32), 36 trials in all)
#   session 5: WORKERS=1 TRIALS=14 TIME_BOX=1800 bash results/rl/tune/resume_ppo_res_tuned.sh \
#                  configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.session5.yaml
#              (14 more, 50 in all; best still trial 32, so that file equalled the session-4 one and
#              was not kept)
# The study's tuned config goes to a separate file (argument 1; default the session-4 one) so that
# the grids that use an earlier best keep their config and their grid hash.
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
out=${1:-configs/train/tuned/ppo_residual_tuned_QuantizedElectromechRL-v0.more_trials.yaml}
for w in $(seq 1 ${WORKERS:-2}); do
    timeout ${TIME_BOX:-660} predef tune --algo ppo --residual --controller configs/controller/tuned.yaml \
        --env predef_env/QuantizedElectromechRL-v0 --timesteps 320000 --n-evaluations 8 --trials ${TRIALS:-8} \
        --study ppo_res_tuned_rl_v0_i12 --out results/rl/tune/ppo_res_tuned_RL-v0 \
        --set eval.n_episodes=5 --quiet --config-out "$out" &
    sleep 5
done
wait
