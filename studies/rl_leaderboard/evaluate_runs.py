"""Compute the stored evaluations that ``predef report`` reads, ahead of it and in parallel.

    python studies/rl_leaderboard/evaluate_runs.py results/rl/verdict_tuned [...] [--shard K/N]

For every learned run that ``predef report --results FOLDER`` would list and that lacks
``evaluation/`` or ``montecarlo/``, this computes them with the report's own function
(:func:`agents.experiments.policy_runs.load_evaluation`: ``predef evaluate`` 20 episodes, seed 0,
and ``predef montecarlo --n 1000 --seed 0``), so the numbers are the ones the report would
make. ``--shard K/N`` takes every N-th missing run from the K-th (0-based), so N processes
share the work; a run finished while this runs is picked up by the next call or by the report.
"""

from __future__ import annotations

import argparse

from agents.experiments.policy_runs import find_runs, load_evaluation, rel_path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("results", nargs="+")
    p.add_argument("--shard", default="0/1")
    args = p.parse_args()
    k, n = (int(x) for x in args.shard.split("/"))
    missing = [r for r in find_runs(args.results) if r.learned and not (
        (r.run_dir / "evaluation" / "episodes.csv").exists()
        and (r.run_dir / "montecarlo" / "summary.json").exists())]
    for run in missing[k::n]:
        print("evaluating", rel_path(run.run_dir), flush=True)
        load_evaluation(run, compute=True)


if __name__ == "__main__":
    main()
