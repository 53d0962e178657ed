"""Evaluate a grid's trained models the way ``predef report`` does, one shard per core.

    python studies/evaluate_runs.py results/rl/STUDY [--shard K/N]

``predef report`` evaluates any model whose evaluation is not stored yet (``predef evaluate``,
20 episodes, seed 0, and ``predef montecarlo``, 1,000 starts, seed 0, into the model's
``evaluation/`` and ``montecarlo/``), one model after another. This runs the same function
(:func:`agents.experiments.policy_runs.load_evaluation`) on every K-th of N models (final and
best) of a results folder, so N processes share the work; the report then finds them stored.
Worth it where a model's Monte Carlo is slow (a residual on the MPC: ~15 min a model).
"""

from __future__ import annotations

import argparse
import time

from agents.experiments.policy_runs import find_runs, load_evaluation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="a results folder with a sweep's results.csv")
    ap.add_argument("--shard", default="0/1", help="K/N: evaluate models K, K+N, K+2N, ... (default 0/1)")
    args = ap.parse_args()
    try:
        k, n = (int(v) for v in args.shard.split("/"))
        if not 0 <= k < n:
            raise ValueError
    except ValueError:
        ap.error(f"--shard must be K/N with 0 <= K < N, got {args.shard!r}")
    runs = find_runs([args.folder])
    for run in runs[k::n]:
        t = time.time()
        load_evaluation(run)
        print(f"{run.agent} seed {run.seed}: {run.run_dir} ({time.time() - t:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
