#!/bin/bash
# The leaderboard (docs/LEADERBOARD.md, the report block of docs/RL_RESULTS.md with the verdicts
# of targets.py, docs/figures/rl/) and results/rl/best/ from the stored results of the 25 grids
# and the short runs (step 1; evaluates, once, any model whose evaluation is not stored yet),
# then each task's best learned policy against every analytic controller on the same seeded
# episodes (step 2: results/rl/compare_best/<task>/ table.md/.csv, error.png, control.png).
#   bash studies/rl_leaderboard/summarise.sh [report] [compare]      (default: both)
set -euo pipefail
cd "$(dirname "$0")/../.."
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
steps=${*:-report compare}
for step in $steps; do
  case $step in
  report)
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
        --results results/rl/robust_oracle_residual_tight \
        --results results/rl/robust_mpc_residual_steep_reward --results results/rl/short \
        --targets studies/rl_leaderboard/targets.py --out docs --best results/rl/best --quiet
    ;;
  compare)
    for task in QuantizedElectromechRL-v0 QuantizedElectromechRL-Robust-v0; do
        predef compare --config "configs/tasks/$task.yaml" \
            --policies learned="results/rl/best/$task" mpc=configs/controller/mpc.yaml \
                oracle=configs/controller/oracle.yaml \
                pid=configs/controller/pid.yaml tuned=configs/controller/tuned.yaml \
                classical=configs/controller/classical.yaml paper=analytic \
            --episodes 20 --seed 0 --out "results/rl/compare_best/$task" --overwrite --quiet
    done
    ;;
  *) echo "unknown step $step (report | compare)" >&2; exit 2 ;;
  esac
done
