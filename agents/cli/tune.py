"""``predef tune``: argument parsing for :mod:`agents.learning.tune`."""

from __future__ import annotations

import argparse
import shlex
import sys

from agents.cli._base import add_db_outage_limit, command, parse_kv
from agents.learning.config import ALGOS
from agents.learning.tune import PRUNERS, SAMPLERS, TASK_RUN_CONFIGS, tune
from agents.outputs import dumps_json


def _add_tune(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--residual", action="store_true", help="tune a residual agent on the base controller")
    p.add_argument("--env", default=None, metavar="ID", choices=sorted(TASK_RUN_CONFIGS),
                   help="registered task id (default: the train YAML's run config)")
    p.add_argument("--trials", type=int, required=True, help="trials this worker runs")
    p.add_argument("--timesteps", type=int, required=True, help="env steps per trial")
    p.add_argument("--study", required=True, help="Optuna study name (shared by all workers)")
    p.add_argument("--storage", default=None,
                   help="SQLAlchemy URL, e.g. postgresql://user:pw@host/db (default: DIR/study.log)")
    p.add_argument("--out", required=True, metavar="DIR", help="trial run directories (+ local study)")
    p.add_argument("--config", default=None,
                   help="train YAML to start from (default configs/train/ALGO.yaml)")
    p.add_argument("--controller", default=None, help="base controller YAML (residual agents)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="fixed train-config override")
    p.add_argument("--n-evaluations", type=int, default=5, help="evaluations per trial (pruner reports)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sampler", default="tpe", choices=sorted(SAMPLERS))
    p.add_argument("--pruner", default="median", choices=sorted(PRUNERS))
    p.add_argument("--config-out", default=None,
                   help="where to write the tuned train config (default: inside --out, named "
                        "ALGO[_residual[_BASE]]_TASK.yaml); nothing is written into the installed "
                        "package's configs")
    add_db_outage_limit(p)


@command("tune", "tune PPO/SAC/TD3 hyperparameters with Optuna (local file or shared PostgreSQL study)")(
    _add_tune)
def _run_tune(args: argparse.Namespace) -> int:

    summary = tune(args.algo, args.trials, args.timesteps, args.study, args.out, residual=args.residual,
                   env_id=args.env, storage=args.storage, config_path=args.config,
                   controller=args.controller, overrides=parse_kv(args.set, "--set"),
                   n_evaluations=args.n_evaluations, seed=args.seed, sampler=args.sampler,
                   pruner=args.pruner, config_out=args.config_out,
                   db_outage_limit=args.db_outage_limit)
    summary["command"] = shlex.join(["predef", "tune", *sys.argv[2:]]) if sys.argv[1:2] == ["tune"] else None
    print(dumps_json(summary))
    return 0
