"""``predef sweep-tj``: argument parsing for :mod:`agents.experiments.tj_sweep`."""

from __future__ import annotations

import argparse
import math

from agents.cli._base import add_out, command
from agents.experiments.tj_sweep import HOLDS, sweep_tj, tj_markdown


def _add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True,
                   help="run config YAML (a predefined-time or prescribed-time controller)")
    p.add_argument("--tj", type=float, nargs="+", required=True, metavar="T_J",
                   help="predefined times T_j in s, each > 0")
    p.add_argument("--hold", choices=HOLDS, default="p",
                   help="what stays fixed as T_j moves. p (the default): the design as the paper "
                        "prints it, changing only T_j, so the gains scale as 1/T_j: this asks "
                        "whether T_j alone is a settling-time setting. pT: p*T_j held at the "
                        "config's value (p = p0 T0/T_j), so the gains stay put and only the "
                        "exponents 1 +- 2p move; a T_j needing p >= 0.5 is reported inadmissible")
    p.add_argument("--n", type=int, default=100, help="random start states per T_j")
    p.add_argument("--seed", type=int, default=0, help="seed of the start-state draw")
    p.add_argument("--band", type=float, default=None, help="settling band, rad (default: config)")
    p.add_argument("--t-final-after", type=float, default=None, metavar="SECONDS",
                   help="horizon T_j + SECONDS (default: max(t_final, 2 T_j))")
    p.add_argument("--dt", type=float, default=None, help="control period in s (default: config)")
    add_out(p)
    p.add_argument("--no-plots", action="store_true", help="skip tj_sweep.png")
    p.add_argument("--min-time", action="store_true",
                   help="also solve each start's minimum settling time T_min (CasADi) and add "
                        "T_s/T_min columns, and the share settled of the starts with "
                        "T_min <= 0.8 T_j")


@command("sweep-tj", "Monte Carlo at each predefined time T_j: does T_s track T_j? "
                     "(table.md/.csv, tj_sweep.png)")(_add_args)
def _run_sweep_tj(args: argparse.Namespace) -> int:
    rows = sweep_tj(args.config, args.tj, args.hold, args.n, args.seed, args.out, args.band,
                    args.t_final_after, plots=not args.no_plots, dt=args.dt,
                    overwrite=args.overwrite, min_time=args.min_time)
    design = f"hold {args.hold}" if math.isfinite(rows[0]["p"]) else "prescribed-time controller"
    print(tj_markdown(rows, f"<!-- {args.config}, {design}, n = {args.n} -->"), end="")
    return 0
