"""The ``predef`` command line: thin argument parsing; each subcommand calls a library function.

Subcommands register themselves in :data:`COMMANDS` through :func:`command`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

COMMANDS: dict[str, tuple[Callable[[argparse.ArgumentParser], None], Callable, str]] = {}


def command(name: str, help: str):
    """Decorator pairing an argument-adding function with the function that runs it."""

    def wrap(add_args):
        def register(run):
            COMMANDS[name] = (add_args, run, help)
            return run

        return register

    return wrap


def add_config_and_out(p: argparse.ArgumentParser) -> None:
    """The two options every experiment subcommand takes: ``--config`` and ``--out``."""
    p.add_argument("--config", required=True, help="run config YAML (configs/*.yaml)")
    p.add_argument("--out", required=True, help="output folder")


def _add_info(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plant", default="paper", help="plant preset (paper, dawson1994)")
    p.add_argument("--no-quantizer", action="store_true", help="without the quantizer")


@command("info", "print the resolved environment configuration (plant, quantizer, spaces)")(_add_info)
def _run_info(args: argparse.Namespace) -> int:
    from predef_env import QuantizedElectromechEnv

    kw = {"plant": args.plant}
    if args.no_quantizer:
        kw["quantizer"] = None
    env = QuantizedElectromechEnv(**kw)
    out = env.resolved_config()
    out["observation_index"] = env.obs_index
    print(json.dumps(out, indent=2, default=str))
    return 0


def build_parser() -> argparse.ArgumentParser:
    _load_subcommands()
    parser = argparse.ArgumentParser(
        prog="predef",
        description="Predefined-time tracking control of a quantized electromechanical system.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (add_args, run, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        add_args(p)
        p.set_defaults(_run=run)
    return parser


# The modules whose subcommands ``predef`` offers (each registers through :func:`command`).
SUBCOMMAND_MODULES = (
    "agents.experiments.simulation",
    "agents.experiments.evaluate",
    "agents.experiments.montecarlo",
    "agents.experiments.compare",
    "agents.experiments.tj_sweep",
    "agents.experiments.bound",
    "agents.learning.training",
    "agents.learning.tune",
    "agents.learning.sweep",
)


def _load_subcommands() -> None:
    """Import the modules of :data:`SUBCOMMAND_MODULES` (a missing one is an error)."""
    import importlib

    for module in SUBCOMMAND_MODULES:
        importlib.import_module(module)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from predef_env.config import ConfigError

    try:
        return int(args._run(args) or 0)
    except ConfigError as exc:
        print(f"predef {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
