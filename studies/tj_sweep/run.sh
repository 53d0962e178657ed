#!/usr/bin/env bash
# T_j sweeps of docs/REPRODUCTION.md section 4 (is T_j a settling-time setting?): the paper's
# constants and the tuned set on both plant presets, p held and p*T_j held, at dt = 0.01 s (n = 200
# start states, 40 s horizon) and dt = 1e-3 s (n = 32, horizon T_j + 10 s). About 15 min of one
# idle core (it took 40 min on the shared 2-core machine, in three processes).
# Usage (repository root): bash studies/tj_sweep/run.sh
set -euo pipefail
export OMP_NUM_THREADS=1
TJ="0.5 1 2 5 10 20"
declare -A CONFIGS=(
  [paper]=configs/paper.yaml                                # paper constants, printed plant
  [dawson1994]=configs/dawson1994.yaml                      # paper constants, consistent plant
  [tuned]=configs/tuned.yaml                                # tuned set, consistent plant
  [tuned_paper_plant]=studies/reproduction/configs/tuned_paper_plant.yaml  # tuned set, printed plant
)
for name in paper dawson1994 tuned tuned_paper_plant; do
  for hold in p pT; do
    predef sweep-tj --config "${CONFIGS[$name]}" --tj $TJ --hold $hold --n 200 --seed 0 \
      --out results/tj_sweep/${name}_dt0.01_hold${hold} --overwrite
    predef sweep-tj --config "${CONFIGS[$name]}" --tj $TJ --hold $hold --n 32 --seed 0 \
      --dt 1e-3 --t-final-after 10 --out results/tj_sweep/${name}_dt1e-3_hold${hold} --overwrite
  done
done
# below the natural settling time of the tuned set (p T_j held: T_j >= 0.097 s keeps p < 0.5)
predef sweep-tj --config configs/tuned.yaml --tj 0.1 0.2 0.3 --hold pT --n 200 --seed 0 \
  --out results/tj_sweep/tuned_dt0.01_holdpT_short --overwrite
python studies/tj_sweep/summarise.py
