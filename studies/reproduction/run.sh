#!/usr/bin/env bash
# Regenerates every table and figure under results/ that docs/RESULTS.md quotes.
# Usage (repository root, venv active): bash studies/reproduction/run.sh [compare|montecarlo|robustness]...
# Sequential on purpose (one core); about 10 min in all on a 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
what=${*:-compare montecarlo robustness}
TUNED=()
[[ -f configs/tuned.yaml ]] && TUNED=(tuned=configs/tuned.yaml)
PAPER_POL=(analytic "${TUNED[@]}" classical=configs/controller/classical.yaml
           pid=studies/reproduction/configs/pid_env.yaml oracle=studies/reproduction/configs/oracle_env.yaml)
DAWSON_POL=(analytic "${TUNED[@]}" classical=configs/controller/classical.yaml
            pid=configs/controller/pid.yaml oracle=configs/controller/oracle.yaml)

for w in $what; do
  case $w in
  compare)
    predef compare --config configs/paper.yaml --policies "${PAPER_POL[@]}" --episodes 20 --seed 0 --out results/compare/paper --overwrite
    predef compare --config configs/paper.yaml --policies "${PAPER_POL[@]}" --episodes 1 --fixed-x0 --out results/compare/paper_x0 --overwrite
    predef compare --config configs/dawson1994.yaml --policies "${DAWSON_POL[@]}" --episodes 20 --seed 0 --out results/compare/dawson1994 --overwrite
    predef compare --config configs/dawson1994.yaml --policies "${DAWSON_POL[@]}" --episodes 1 --fixed-x0 --out results/compare/dawson1994_x0 --overwrite
    ;;
  montecarlo)
    predef montecarlo --config configs/paper.yaml --n 1000 --seed 0 --out results/montecarlo/paper --overwrite
    predef montecarlo --config configs/dawson1994.yaml --n 1000 --seed 0 --out results/montecarlo/dawson1994 --overwrite
    [[ -f configs/tuned.yaml ]] && predef montecarlo --config configs/tuned.yaml --n 1000 --seed 0 --out results/montecarlo/tuned --overwrite
    predef montecarlo --config configs/dawson1994.yaml --policy oracle=configs/controller/oracle.yaml --n 1000 --seed 0 --out results/montecarlo/dawson1994_oracle --overwrite
    ;;
  robustness)
    python studies/reproduction/robustness.py --config configs/dawson1994.yaml --policies "${DAWSON_POL[@]}" --episodes 10 --seed 0 --out results/robustness/dawson1994
    ;;
  *) echo "unknown part $w" >&2; exit 2 ;;
  esac
done
