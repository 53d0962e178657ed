"""``predef report``: argument parsing for :mod:`agents.experiments.report`."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli._base import command
from agents.experiments.report import report
from predef_env.config import ConfigError


def _add_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", action="append", required=True,
                   help="a sweep folder (its results.csv) or a folder of train run dirs (repeatable)")
    p.add_argument("--out", required=True, help="docs folder (LEADERBOARD.md, RL_RESULTS.md, figures/rl/)")
    p.add_argument("--analytic", default=None, help="analytic rows' folder (default results/rl/analytic)")
    p.add_argument("--best", default=None, help="copy each task's best learned run to BEST/<task>/")
    p.add_argument("--no-compute", action="store_true",
                   help="refuse to compute a missing evaluation (check that all are committed)")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    p.add_argument("--targets", default=None, metavar="FILE",
                   help="a Python file defining targets(rows, stats): adds its verdict table "
                        "(e.g. studies/rl_leaderboard/targets.py); default: none")


@command("report", "leaderboard and verdict tables (rliable IQM, intervals) from results")(_add_report)
def _run_report(args: argparse.Namespace) -> int:
    if args.reps < 10:
        raise ConfigError(f"--reps must be >= 10, got {args.reps}")
    report(args.results, args.out, args.analytic, args.best, not args.no_compute, args.reps,
           targets=args.targets)
    print(f"wrote {Path(args.out) / 'LEADERBOARD.md'} and the report section of "
          f"{Path(args.out) / 'RL_RESULTS.md'}")
    return 0
