"""``predef compare``: argument parsing for :mod:`agents.experiments.compare`."""

from __future__ import annotations

import argparse

from agents.cli._base import add_batching, add_optional_config_and_out, add_policy, command
from agents.experiments.compare import compare, compare_markdown, default_run_config


def _add_compare(p: argparse.ArgumentParser) -> None:
    add_optional_config_and_out(p)
    add_policy(p, "--policies", many=True)
    p.add_argument("--episodes", type=int, default=10, help="number of seeded episodes")
    p.add_argument("--seed", type=int, default=0, help="master seed")
    p.add_argument("--fixed-x0", action="store_true", help="start at the run config's x0")
    add_batching(p)
    p.add_argument("--min-time", action="store_true",
                   help="also solve each episode's minimum settling time T_min (CasADi) and add "
                        "T_s/T_min columns (the gap to physics)")


@command("compare", "compare policies on the same episodes: table.md/.csv and overlaid plots")(_add_compare)
def _run_compare(args: argparse.Namespace) -> int:
    rows = compare(args.config, args.policies, args.out, args.episodes, args.seed, args.fixed_x0,
                   args.batched, overwrite=args.overwrite, progress=not args.quiet,
                   env_id=args.env_id, min_time=args.min_time)
    run_cfg, path = default_run_config(args.config, args.policies, args.env_id)
    print(compare_markdown(rows, args.episodes, args.seed, path, run_cfg.band), end="")
    return 0
