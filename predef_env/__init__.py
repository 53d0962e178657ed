"""predef_env: a Gymnasium benchmark for predefined-time tracking of a quantized plant.

``import predef_env`` registers the reproduction id ``predef_env/QuantizedElectromech-v0`` (the
paper's settings) and the RL-ready ids ``predef_env/QuantizedElectromechRL-v0`` and
``predef_env/QuantizedElectromechRL-Robust-v0`` (settings in :mod:`predef_env.tasks`)::

    import gymnasium as gym
    import predef_env  # noqa: F401

    env = gym.make("predef_env/QuantizedElectromech-v0", plant="dawson1994", quantizer=None)
    envs = gym.make_vec("predef_env/QuantizedElectromech-v0", num_envs=1024,
                        vectorization_mode="vector_entry_point")  # QuantizedElectromechVectorEnv
    venv = predef_env.SB3VecEnvAdapter(envs)  # a Stable-Baselines3 VecEnv (loads SB3 here)

Names whose module imports a heavy package (SB3 and torch) are loaded on first access
through the ``_LAZY`` name-to-module table (as ``gymnasium.wrappers`` does).
"""

import importlib
from typing import Any

from gymnasium.envs.registration import register, registry

from predef_env.env import QuantizedElectromechEnv
from predef_env.env_config import EnvConfig, RewardConfig
from predef_env.plant import (
    PRESETS,
    ElectromechanicalPlant,
    ElectromechParams,
    StrictFeedbackPlant,
    make_plant,
)
from predef_env.quantizer import (
    HysteresisQuantizer,
    IdentityQuantizer,
    LogarithmicQuantizer,
    UniformQuantizer,
    make_quantizer,
)
from predef_env.reference import (
    MultiSineReference,
    RandomSmoothReference,
    SineReference,
    SmoothStepReference,
    make_reference,
)
from predef_env.tasks import RL_ENV_ID, RL_ROBUST_ENV_ID, TASKS, normalized_score
from predef_env.vector import QuantizedElectromechVectorEnv

__version__ = "0.1.0"

ENV_ID = "predef_env/QuantizedElectromech-v0"

# One env class; the RL ids are settings of it. max_episode_steps: t_final 40 s at dt 0.01 s
# (the env also truncates at t_final).
for _id, _kwargs in ((ENV_ID, {}), *TASKS.items()):
    if _id not in registry:
        register(
            id=_id,
            entry_point="predef_env.env:QuantizedElectromechEnv",
            vector_entry_point="predef_env.vector:QuantizedElectromechVectorEnv",
            max_episode_steps=4000,
            kwargs=_kwargs,
        )

__all__ = [
    "ENV_ID",
    "RL_ENV_ID",
    "RL_ROBUST_ENV_ID",
    "normalized_score",
    "EnvConfig",
    "RewardConfig",
    "QuantizedElectromechEnv",
    "QuantizedElectromechVectorEnv",
    "PRESETS",
    "ElectromechParams",
    "ElectromechanicalPlant",
    "StrictFeedbackPlant",
    "make_plant",
    "HysteresisQuantizer",
    "LogarithmicQuantizer",
    "UniformQuantizer",
    "IdentityQuantizer",
    "make_quantizer",
    "SineReference",
    "MultiSineReference",
    "SmoothStepReference",
    "RandomSmoothReference",
    "make_reference",
    # loaded on first access (_LAZY)
    "SB3VecEnvAdapter",
]

# Public name -> module that defines it, imported on first access (heavy imports).
_LAZY = {"SB3VecEnvAdapter": "predef_env.sb3"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
