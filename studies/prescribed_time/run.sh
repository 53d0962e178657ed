#!/usr/bin/env bash
# Is T_j a settling-time setting for the prescribed-time controller, and how far is every
# controller from the physical limit T_min? (studies/prescribed_time/README.md)
# Usage (repository root): bash studies/prescribed_time/run.sh [STEP ...]
#   steps (default: all, in this order): tj tj30 rl compare summarise
# Run folders go to runs/prescribed_time/ (not tracked); their tables, figures and provenance
# are copied to results/prescribed_time/. CPU time on one core: tj and tj30 about 2 min each,
# rl about 15 min (T_min of 1,000 starts, then eight T_j), compare about 3 min.
set -euo pipefail
export OMP_NUM_THREADS=1
OUT=runs/prescribed_time
RES=results/prescribed_time
TJ="0.5 1 2 5 10 20"

keep() {  # keep() RUN_NAME FILE...: copy the small files of a run folder into results/
  local name=$1; shift
  mkdir -p "$RES/$name"
  for f in "$@"; do cp "$OUT/$name/$f" "$RES/$name/$f"; done
}

step_tj() {  # the reproduction setting: dawson1994, quantizer on, dt 0.01 s, 1,000 starts
  predef sweep-tj --config configs/prescribed_time.yaml --tj $TJ --n 1000 --seed 0 \
    --out "$OUT/tj_dawson1994" --overwrite --quiet
  keep tj_dawson1994 table.md table.csv tj_sweep.png provenance.json
}

step_tj30() {  # the same with +-30 % parameter errors drawn per episode (nominal model kept)
  predef sweep-tj --config configs/prescribed_time_param30.yaml --tj $TJ --n 1000 --seed 0 \
    --out "$OUT/tj_param30" --overwrite --quiet
  keep tj_param30 table.md table.csv tj_sweep.png provenance.json
}

step_rl() {  # RL-v0 (24 V, 4.8 A, 26.7 rad/s), with each start's T_min; 0.3 and 0.4 s to see where it fails
  predef sweep-tj --config configs/prescribed_time_rl.yaml --tj 0.3 0.4 $TJ --n 1000 --seed 0 \
    --min-time --out "$OUT/tj_rl" --overwrite --quiet
  keep tj_rl table.md table.csv tj_sweep.png provenance.json
}

step_compare() {  # every controller against T_min on the same 10 RL-v0 episodes
  predef compare --config configs/rl.yaml --episodes 10 --seed 0 --min-time \
    --policies zero paper=analytic tuned=configs/controller/tuned.yaml \
      pid=configs/controller/pid.yaml oracle=configs/controller/oracle.yaml mpc=configs/controller/mpc.yaml \
      prescribed_time=configs/controller/prescribed_time_rl.yaml \
      best_learned=results/rl/best/QuantizedElectromechRL-v0 \
    --out "$OUT/compare_rl" --overwrite --quiet
  keep compare_rl table.md table.csv min_time.csv error.png provenance.json
}

step_summarise() {  # results/prescribed_time/summary.md from the run folders
  python studies/prescribed_time/summarise.py "$OUT" "$RES/summary.md"
}

steps=("$@")
[ ${#steps[@]} -gt 0 ] || steps=(tj tj30 rl compare summarise)
for s in "${steps[@]}"; do "step_$s"; done
