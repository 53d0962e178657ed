"""``predef montecarlo``: argument parsing for :mod:`agents.experiments.montecarlo`."""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli._base import add_optional_config_and_out, add_policy, command
from agents.cli.arguments import existing_file
from agents.experiments.montecarlo import ETA_RANGE, NORM_RANGE, montecarlo
from agents.outputs import read_json


def _add_montecarlo(p: argparse.ArgumentParser) -> None:
    add_optional_config_and_out(p)
    p.add_argument("--n", type=int, default=1000, help="number of random start states")
    p.add_argument("--seed", type=int, default=0, help="seed of the start-state draw")
    p.add_argument("--x0-file", default=None, type=existing_file,
                   help=".npy/.csv of shape (n, 3) (x0) or (n, 6) (x0, eta_hat0); replaces --n")
    p.add_argument("--band", type=float, default=None, help="settling band, rad (default: config)")
    add_policy(p)
    p.add_argument("--norm-range", type=float, nargs=2, default=list(NORM_RANGE),
                   metavar=("LOW", "HIGH"), help="||x0|| range, log-uniform")
    p.add_argument("--eta-range", type=float, nargs=2, default=list(ETA_RANGE),
                   metavar=("LOW", "HIGH"), help="eta_hat0 range per component, uniform")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")


@command("montecarlo", "Monte Carlo check of the predefined-time settling claim (batched)")(_add_montecarlo)
def _run_montecarlo(args: argparse.Namespace) -> int:
    s = montecarlo(args.config, args.n, args.seed, args.x0_file, args.out, band=args.band,
                   policy_spec=args.policy, norm_range=tuple(args.norm_range),
                   eta_range=tuple(args.eta_range), plots=not args.no_plots,
                   overwrite=args.overwrite, progress=not args.quiet, env_id=args.env_id)
    timing = read_json(Path(args.out) / "timing.json")
    print(f"{s['n']} runs in {timing['wall_s']:.1f} s ({s['backend']}): {s['verdict']}")
    return 0
