#!/usr/bin/env bash
# Theorem 1's bounds of every run config, with the run's own measurement from its x0
# (docs/REPRODUCTION.md section 5). A few seconds. Usage: bash studies/theorem_bound/run.sh
set -euo pipefail
export OMP_NUM_THREADS=1
for name in paper dawson1994 tuned; do
  predef bound --config configs/$name.yaml --measure > results/bound/$name.json
done
predef bound --config studies/reproduction/configs/tuned_paper_plant.yaml --measure > results/bound/tuned_paper_plant.json
python studies/theorem_bound/summarise.py
