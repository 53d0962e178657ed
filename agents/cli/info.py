"""``predef info``: print the resolved environment configuration."""

from __future__ import annotations

import argparse

from agents.cli._base import command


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
    from agents.outputs import dumps_json

    print(dumps_json(out))
    return 0


