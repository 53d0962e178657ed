#!/bin/bash
# The verdict tables in docs/LEADERBOARD.md and docs/RL_RESULTS.md, and results/rl/best/, from the
# committed results (evaluates, once, every run dir that lacks evaluation/ or montecarlo/):
#   bash results/rl/verdict2/report.sh
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
predef report --results results/rl/verdict --results results/rl/verdict2 \
    --results results/rl/verdict_tuned --results results/rl/verdict_tuned_residual \
    --results results/rl/precision --results results/rl/precision_wide \
    --results results/rl/precision_wide_select --results results/rl/precision_wide_select_precise \
    --results results/rl/precision_finetune --results results/rl/precision_residual \
    --results results/rl/robust_select --results results/rl/verdict_tuned2 \
    --results results/rl/precision_tight --results results/rl/precision_tight_finetune \
    --results results/rl/precision_tight_residual_tuned --results results/rl/verdict_tuned3 \
    --results results/rl/precision_tight_finetune_tuned --results results/rl/robust_tight \
    --results results/rl/precision_tight_finetune_tuned_slow \
    --results results/rl/precision_tight_patient --results results/rl/robust_oracle_residual \
    --results results/rl/robust_oracle_residual_gentle \
    --results results/rl/robust_oracle_residual_tight --results results/rl/short \
    --out docs --best results/rl/best --quiet
