"""``predef train``: argument parsing for :mod:`agents.learning.training`."""

from __future__ import annotations

import argparse
import sys

from agents.cli._base import add_out, command, parse_kv
from agents.cli.arguments import controller_config_arg, run_config_arg, train_config_arg
from agents.learning.config import ALGOS
from agents.learning.model import BACKENDS
from agents.learning.training import train
from agents.outputs import dumps_json


def _add_train(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--residual", action="store_true",
                   help="learn a residual u = u_base + scale*a on top of the analytic controller")
    p.add_argument("--config", default=None, type=train_config_arg,
                   help="train YAML or shipped name (default configs/train/ALGO.yaml)")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps, >= 1 (default: YAML)")
    p.add_argument("--seed", type=int, default=0)
    add_out(p, help="run directory (a new or empty one; see --overwrite)")
    p.add_argument("--run-config", default=None, type=run_config_arg,
                   help="run config YAML or shipped name (default: the train YAML's)")
    p.add_argument("--controller", default=None, type=controller_config_arg,
                   help="base controller YAML or shipped name (residual agents)")
    p.add_argument("--env", action="append", metavar="KEY=VALUE",
                   help="env setting for training and evaluation, e.g. v0_max=24 (repeatable)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="train-config override, dotted, e.g. hyperparams.learning_rate=1e-3")
    p.add_argument("--backend", choices=BACKENDS, default="sb3",
                   help="sb3 (Stable-Baselines3, default) or sbx (sbx-rl, JAX; extra 'sbx'; "
                        "from-scratch agents; see docs/PERFORMANCE.md for when it is faster)")
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument("--verbose", type=int, default=0)


@command("train", "train a PPO/SAC/TD3 agent (from scratch or residual) with Stable-Baselines3")(_add_train)
def _run_train(args: argparse.Namespace) -> int:
    try:
        summary = train(args.algo, residual=args.residual, config_path=args.config,
                        timesteps=args.timesteps, seed=args.seed, out=args.out,
                        run_config=args.run_config, controller=args.controller,
                        env_overrides=parse_kv(args.env, "--env"), overrides=parse_kv(args.set, "--set"),
                        progress_bar=not (args.no_progress_bar or args.quiet) and sys.stderr.isatty(),
                        verbose=args.verbose, backend=args.backend, overwrite=args.overwrite)
    except KeyboardInterrupt:  # train() saved the last checkpoint and said where
        return 130
    print(dumps_json(summary))
    return 0
