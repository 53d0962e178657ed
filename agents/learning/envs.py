"""The wrapped environments an agent trains and is evaluated on (see :mod:`agents.learning.training`).

:func:`build_env` stacks, on the run config's environment (raw observations, u in
rad/s^3): :class:`~agents.learning.residual.ResidualActionWrapper` (residual agents, a in
[-1, 1]: u = u_base + scale a) or the rescaled action space (from scratch: u = u_limit a),
then :class:`SelectObservation` dropping the entries named in ``obs_exclude`` (default the
t / T_j entry). :func:`template_env` is its raw environment alone (what a stack's spaces,
features and base controller are built from). :class:`FixedSeedCycle` gives a single
evaluation env the same held-out episodes at every evaluation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.learning.config import TrainConfig, eval_env_settings
from agents.learning.residual import ResidualActionWrapper, make_rescaled_env
from agents.run_config import make_controller, make_env
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError

__all__ = [
    "SelectObservation",
    "FixedSeedCycle",
    "base_controller",
    "feature_names",
    "eval_env_settings",
    "template_env",
    "build_env",
]


class SelectObservation(gym.ObservationWrapper):
    """Keep the observation entries ``keep`` (indices into a Box observation), in order."""

    def __init__(self, env: gym.Env, keep: Sequence[int]):
        super().__init__(env)
        self.keep = np.asarray(keep, dtype=np.int64)
        space = env.observation_space
        self.observation_space = spaces.Box(space.low[self.keep], space.high[self.keep],
                                            dtype=space.dtype)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation)[self.keep]


class FixedSeedCycle(gym.Wrapper):
    """Every ``reset()`` without a seed uses the next seed of ``seeds`` (cyclically).

    Gives the EvalCallback the same held-out episodes at every evaluation, so its learning
    curve compares like with like.
    """

    def __init__(self, env: gym.Env, seeds: Sequence[int]):
        super().__init__(env)
        self.seeds = [int(s) for s in seeds]
        self._i = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is None:
            seed = self.seeds[self._i % len(self.seeds)]
            self._i += 1
        return self.env.reset(seed=seed, options=options)


def base_controller(cfg: TrainConfig, env: Any):
    """The analytic controller of the run config (or ``cfg.controller``), matched to env."""
    return make_controller(cfg.run, env.unwrapped, cfg.controller)


def feature_names(cfg: TrainConfig, base_env: Any, residual: bool) -> tuple[list[str], list[int]]:
    """Names of the agent's observation entries and their indices in the wrapped observation."""
    names = sorted(base_env.obs_index, key=base_env.obs_index.get)
    if residual and cfg.residual.include_base_action_in_obs:
        names = names + ["u_base"]
    exclude = list(cfg.obs_exclude)
    unknown = sorted(set(exclude) - set(names))
    if unknown:
        raise ConfigError(f"obs_exclude names {unknown} not in the observation {names}")
    keep = [i for i, n in enumerate(names) if n not in exclude]
    return [names[i] for i in keep], keep


def template_env(cfg: TrainConfig, evaluation: bool = False) -> QuantizedElectromechEnv:
    """One raw environment of the training (or evaluation) settings, raw observations
    (VecNormalize normalises; the base controller reads raw x and y_r): the spaces, features
    and controller matching of a stack, and what ``resolved_config.yaml`` records."""
    return make_env(cfg.run, **{**cfg.env_settings(evaluation), "normalize_obs": False})


def build_env(cfg: TrainConfig, residual: bool, evaluation: bool = False) -> gym.Env:
    """One wrapped training (or EvalCallback) environment for ``cfg`` (see module docstring)."""
    base = template_env(cfg, evaluation)
    if residual:
        r = cfg.residual
        env: gym.Env = ResidualActionWrapper(
            base, base_controller(cfg, base), scale=r.scale,
            include_base_action_in_obs=r.include_base_action_in_obs,
            base_obs_scale=r.base_obs_scale, clip_base=r.clip_base)
    else:
        env = make_rescaled_env(base, cfg.scratch.u_limit)
    _, keep = feature_names(cfg, base, residual)
    if len(keep) != env.observation_space.shape[0]:
        env = SelectObservation(env, keep)
    return env
