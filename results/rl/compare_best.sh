#!/bin/bash
# The best learned policy of each RL task against every analytic controller on the same seeded
# episodes (table.md/.csv, error.png, control.png under results/rl/compare_best/<task>/):
#   bash results/rl/compare_best.sh
# Run after results/rl/verdict2/report.sh, which picks results/rl/best/<task>/.
set -euo pipefail
cd "$(dirname "$0")/../.."
. .venv/bin/activate
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
for task in QuantizedElectromechRL-v0 QuantizedElectromechRL-Robust-v0; do
    predef compare --config "configs/tasks/$task.yaml" \
        --policies learned="results/rl/best/$task" oracle=configs/controller/oracle.yaml \
            pid=configs/controller/pid.yaml tuned=configs/controller/tuned.yaml \
            classical=configs/controller/classical.yaml paper=analytic \
        --episodes 20 --seed 0 --out "results/rl/compare_best/$task" --overwrite --quiet
done
