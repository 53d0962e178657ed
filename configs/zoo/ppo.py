"""rl_zoo3's ``--conf-file agents.configs.zoo.ppo``: the PPO hyperparameters of ppo.yml beside this file."""

from __future__ import annotations

from typing import Any

from agents.configs.zoo import read


def __getattr__(name: str) -> Any:
    # read afresh on each access: rl_zoo3 deletes keys from the dict it gets
    if name == "hyperparams":
        return read("ppo")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
