"""``predef simulate``: argument parsing for :mod:`agents.experiments.simulation`."""

from __future__ import annotations

import argparse

from agents.cli._base import add_config_and_out, command
from agents.experiments.simulation import DPI, settling_verdict, simulate
from agents.outputs import dumps_json
from agents.run_config import load_run_config


def _add_args(p: argparse.ArgumentParser) -> None:
    add_config_and_out(p)
    p.add_argument("--dt", type=float, default=None,
                   help="fine-rate mode: env and controller period in s (e.g. 1e-4); "
                        "t_final unchanged")
    p.add_argument("--t-final", type=float, default=None, help="horizon in s (default: config)")
    p.add_argument("--no-progress", "--quiet", dest="quiet", action="store_true",
                   help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--dpi", type=int, default=DPI, help=f"PNG resolution (default {DPI})")


SUMMARY_KEYS = ("u_mean", "u_var", "q_mean", "q_var", "max_abs_error_after_T", "rmse",
                "settling_time", "peak_abs_u", "peak_abs_v0", "outside_compact_frac", "wall_time_s")


@command("simulate", "run a run config's controller through the env; write metrics, "
                     "trajectory and the paper's figures")(_add_args)
def _run_simulate(args: argparse.Namespace) -> int:
    metrics = simulate(args.config, args.out, dt=args.dt, progress=not args.quiet,
                       t_final=args.t_final, figures=not args.no_figures, dpi=args.dpi,
                       overwrite=args.overwrite)
    print(dumps_json({k: metrics.get(k) for k in SUMMARY_KEYS}, indent=1))
    print(f"wrote {args.out}/metrics.json, trajectory.npz/.csv, resolved_config.yaml"
          + ("" if args.no_figures else ", figures"))
    print(settling_verdict(metrics, load_run_config(args.config)))
    return 0
