"""``predef min-time``: argument parsing for :mod:`agents.experiments.min_time`."""

from __future__ import annotations

import argparse
import sys

from agents.cli._base import add_out, command
from agents.cli.arguments import existing_file, positive_float, run_config_arg
from agents.experiments.min_time import min_time
from agents.experiments.montecarlo import NORM_RANGE


def _add_min_time(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, type=run_config_arg,
                   help="run config: its environment's plant, limits, reference and dt")
    starts = p.add_mutually_exclusive_group()
    starts.add_argument("--x0-file", default=None, type=existing_file,
                        help=".npy/.csv of shape (n, 3) or (n, 6) (eta_hat0 columns ignored)")
    starts.add_argument("--n", type=int, default=100,
                        help="random start states, drawn as predef montecarlo draws them")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the start-state draw and of the episodes (parameters, reference)")
    p.add_argument("--band", type=float, default=None, help="settling band, rad (default: config)")
    p.add_argument("--t-max", type=positive_float, default=2.0, metavar="SECONDS",
                   help="longest T_min searched; a start not settled by then is reported as inf")
    p.add_argument("--hold", type=positive_float, default=0.5, metavar="SECONDS",
                   help="how long past t-max the band must hold")
    p.add_argument("--norm-range", type=float, nargs=2, default=list(NORM_RANGE),
                   metavar=("LOW", "HIGH"), help="||x0|| range of the draw, log-uniform")
    add_out(p, required=False, help="output folder for summary.json and min_time.csv (optional)")


@command("min-time", "minimum settling time T_min of each start under the supply and limits "
                     "(time-optimal control with CasADi/IPOPT): the physical limit")(_add_min_time)
def _run_min_time(args: argparse.Namespace) -> int:
    s = min_time(args.config, args.n, args.seed, args.x0_file, args.out, args.band, args.t_max,
                 args.hold, tuple(args.norm_range), overwrite=args.overwrite,
                 progress=not args.quiet)
    st = s["min_time_summary"]
    line = (f"{s['n']} starts: T_min median {st['median']:.3g} s, max {st['worst']:.3g} s"
            if st else f"{s['n']} starts: no T_min found")
    print(f"{line}; {s['unreachable']} not reachable within {s['t_max']:g} s; "
          f"{s['solver_failures']} solver failures (tolerance: one dt = {s['dt']:g} s, band "
          f"{s['band']:g} rad)" + (f"; wrote {args.out}" if args.out else ""))
    for msg in s["failures"][:5]:
        print(f"predef min-time: {msg}", file=sys.stderr)
    return 0
