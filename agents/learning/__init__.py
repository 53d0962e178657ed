"""Learning on the environment: residual-action wrappers, Stable-Baselines3 training, trained policies.

Example (a residual agent on the paper's controller; u = u_base + scale a)::

    from agents.learning import ResidualActionWrapper, train
    summary = train("sac", residual=True, timesteps=20_000, seed=0, out="runs/sac_res")

The wrappers and config helpers import eagerly; names whose modules import torch or
Stable-Baselines3 at the top (the callbacks) or pull them in at once (training, loading)
resolve on first access through :data:`_LAZY_MODULES` (as ``gymnasium.wrappers`` does).
"""

from __future__ import annotations

import importlib
from typing import Any

from agents.learning.config import ALGOS, TrainConfig, load_train_config
from agents.learning.envs import FixedSeedCycle, SelectObservation, build_env, eval_env_settings
from agents.learning.residual import (
    LimitActionSpace,
    ResidualActionWrapper,
    make_rescaled_env,
    rescale_action,
)

# name -> module that defines it, imported on first access
_LAZY_MODULES = {
    "ActorFreezeCallback": "agents.learning.callbacks",
    "SaveVecNormalizeOnBest": "agents.learning.callbacks",
    "LearnedPolicy": "agents.learning.loader",
    "load_policy_dir": "agents.learning.loader",
    "load_run_policy": "agents.learning.loader",
    "SB3Policy": "agents.learning.zoo",
    "load_sb3_policy": "agents.learning.zoo",
    "export_policy": "agents.learning.export",
    "make_model": "agents.learning.model",
    "train": "agents.learning.training",
    "build_vec_env": "agents.learning.vec_envs",
    "VecResidualAction": "agents.learning.vec_envs",
    "VecRescaleAction": "agents.learning.vec_envs",
    "VecSelectObservation": "agents.learning.vec_envs",
}

__all__ = [
    # wrappers
    "ResidualActionWrapper",
    "LimitActionSpace",
    "make_rescaled_env",
    "rescale_action",
    "SelectObservation",
    "FixedSeedCycle",
    # configs and environments
    "ALGOS",
    "TrainConfig",
    "load_train_config",
    "build_env",
    "eval_env_settings",
    # lazy (torch / Stable-Baselines3)
    *_LAZY_MODULES,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        return getattr(importlib.import_module(_LAZY_MODULES[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
