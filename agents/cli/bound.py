"""``predef bound``: argument parsing for :mod:`agents.experiments.bound`."""

from __future__ import annotations

import argparse

from agents.cli._base import command
from agents.experiments.bound import bound_for_run
from agents.outputs import dumps_json


def _add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, help="run config YAML with a predefined-time "
                                                   "controller (configs/*.yaml)")
    p.add_argument("--eta-star", type=float, nargs="+", default=None, metavar="ETA",
                   help="eta_s = ||xi_s*||^2 per step (default 0: the smallest Delta)")
    p.add_argument("--approx-error", type=float, nargs="+", default=None, metavar="EPS",
                   help="approximation error eps_s per step (default 0)")
    p.add_argument("--measure", action="store_true",
                   help="also run the config's episode from x0 and report max |e| after T_j")


@command("bound", "Theorem 1's Delta, residual bound and settling-time bound of a run config "
                  "(JSON)")(_add_args)
def _run_bound(args: argparse.Namespace) -> int:
    out = bound_for_run(args.config, args.eta_star, args.approx_error, args.measure)
    print(dumps_json(out))
    return 0
