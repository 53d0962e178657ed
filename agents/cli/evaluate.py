"""``predef evaluate``: argument parsing for :mod:`agents.experiments.evaluate`."""

from __future__ import annotations

import argparse

from agents.cli._base import add_batching, add_optional_config_and_out, add_policy, command
from agents.experiments.evaluate import evaluate


def _add_evaluate(p: argparse.ArgumentParser) -> None:
    add_policy(p)
    add_optional_config_and_out(p)
    p.add_argument("--episodes", type=int, default=20, help="number of seeded episodes")
    p.add_argument("--seed", type=int, default=0, help="master seed (SeedSequence)")
    p.add_argument("--fixed-x0", action="store_true",
                   help="start every episode at the run config's x0 (default: the env's draw)")
    add_batching(p)


@command("evaluate", "evaluate a policy on seeded episodes: episodes.csv and summary.json")(_add_evaluate)
def _run_evaluate(args: argparse.Namespace) -> int:
    s = evaluate(args.policy, args.config, args.episodes, args.seed, args.out, args.fixed_x0,
                 batched=args.batched, overwrite=args.overwrite, progress=not args.quiet,
                 env_id=args.env_id)
    score = (f", normalized score {s['normalized_score']['mean']:.1f}"
             if "normalized_score" in s else "")
    print(f"{s['policy']}: IAE mean {s['iae']['mean']:.4g} rad s, settled by T_j "
          f"{s['settled_by_T']['mean']:.0%} of {s['n_episodes']}{score}; wrote {args.out}")
    return 0
