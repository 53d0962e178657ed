"""The training stack on the batched vector env: SB3 ``VecEnvWrapper`` versions of the agent's wrappers.

:func:`build_vec_env` is :func:`agents.learning.envs.build_env` for ``n`` sub-environments at
once: one :class:`~predef_env.vector.QuantizedElectromechVectorEnv` (raw observations, u in
rad/s^3) presented to Stable-Baselines3 by :class:`~predef_env.sb3.SB3VecEnvAdapter`, then

    VecResidualAction(base, scale)   [--residual]     a in [-1, 1]: u = u_base + scale a
    or VecRescaleAction(u_limit)     [from scratch]   a in [-1, 1]: u = u_limit a
    -> VecSelectObservation(keep)                     drops the ``obs_exclude`` entries
    -> VecMonitor                                     episode returns and lengths

The wrappers do per batch what :class:`~agents.learning.residual.ResidualActionWrapper`,
:func:`~agents.learning.residual.make_rescaled_env` and
:class:`~agents.learning.envs.SelectObservation` do per env: the residual base controller is
called once per step on the (N, obs_dim) raw observation (its batched ``predict``), and the
rows whose episode has just ended (the adapter resets them in the same step) are flagged
through ``episode_start``, so each row's controller state (eta_hat) starts afresh, as
``base_policy.reset`` does for a single env. :class:`VecFixedSeeds` resets an evaluation
env with the same held-out seeds every time (:class:`~agents.learning.envs.FixedSeedCycle`
for a batch: row i plays seed i). ``scale`` and ``u_limit`` are rad/s^3 and are converted to
the env's action units (a supply fraction on the RL ids) by
:func:`~agents.learning.residual.u_per_action`, as the single-env wrappers do.
SB3 is imported at the top; reach this module lazily.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor, VecNormalize

from agents.learning.config import TrainConfig
from agents.learning.envs import base_controller, feature_names, template_env
from agents.learning.residual import (
    rescale_map,
    residual_input,
    residual_units,
    resolve_base_obs_scale,
    scratch_action_limit,
    u_per_action,
)
from agents.run_config import env_settings
from predef_env import QuantizedElectromechVectorEnv
from predef_env.sb3 import SB3VecEnvAdapter

__all__ = ["VecSelectObservation", "VecRescaleAction", "VecResidualAction", "VecFixedSeeds",
           "build_vec_env", "vector_env", "action_wrapper", "StepMaps", "step_maps"]


def _bound(space: spaces.Box) -> float:
    return float(np.max(np.abs(np.concatenate([space.low, space.high]))))


def _u_max_and_per_action(venv: VecEnv) -> tuple[float, float]:
    """The raw vector env's u_max (rad/s^3) and its rad/s^3 per unit action."""
    u_max = float(venv.get_attr("u_max")[0])
    return u_max, u_per_action(u_max, venv.get_attr("config")[0].action_units)


class VecSelectObservation(VecEnvWrapper):
    """Keep the observation entries ``keep`` (also of ``infos[i]["terminal_observation"]``)."""

    def __init__(self, venv: VecEnv, keep: Sequence[int]):
        self.keep = np.asarray(keep, dtype=np.int64)
        space = venv.observation_space
        super().__init__(venv, observation_space=spaces.Box(space.low[self.keep],
                                                            space.high[self.keep],
                                                            dtype=space.dtype))

    def reset(self) -> np.ndarray:
        return self.venv.reset()[:, self.keep]

    def observe(self, obs: np.ndarray, done: np.ndarray) -> np.ndarray:
        """The observations the agent sees (:func:`step_maps`)."""
        return obs[:, self.keep]

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        for i in np.flatnonzero(done).tolist():
            infos[i]["terminal_observation"] = infos[i]["terminal_observation"][self.keep]
        return obs[:, self.keep], reward, done, infos


class VecRescaleAction(VecEnvWrapper):
    """a in [-1, 1] -> u = u_limit a (rad/s^3, clipped): :func:`make_rescaled_env` per batch.

    ``u_limit`` None is the environment's bound; a larger one is capped at it. The attribute
    ``u_limit`` is the applied limit in the env's action units (u_limit / u_max on the RL ids).
    """

    def __init__(self, venv: VecEnv, u_limit: float | None = None):
        self.u_limit = scratch_action_limit(u_limit, _u_max_and_per_action(venv)[1],
                                            _bound(venv.action_space))
        shape = venv.action_space.shape
        super().__init__(venv, action_space=spaces.Box(-1.0, 1.0, shape, np.float32))
        # Built once: per call, rescale_action would build two Box spaces (a large share of
        # an evaluation step).
        self.to_u = rescale_map(self.u_limit, shape)  # a -> u, the action map (step_maps)

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.to_u(actions))

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


class VecResidualAction(VecEnvWrapper):
    """u = u_base + scale a on top of a batched ``base_policy``; the agent acts in [-1, 1].

    Args:
        venv: an SB3 VecEnv of the raw environment (raw observations, u in rad/s^3).
        base_policy: a :class:`~agents.policy.Policy` with a batched ``predict`` and
            ``episode_start`` row resets (every controller of :mod:`agents.control`).
        scale: residual authority, rad/s^3 (> 0); the action gets ``action_scale = scale /
            u_per_action`` (env action units: a supply fraction on the RL ids).
        include_base_action_in_obs: append ``clip(u_base, -u_max, u_max) / base_obs_scale``
            (u_base in rad/s^3);
            the terminal observation of an ended row gets its entry from a copy of the base
            policy (its own state stays that of the running episodes).
        base_obs_scale: divisor of the appended base action, rad/s^3.
        clip_base: clip u_base to the env's action bound before adding the residual
            (:mod:`agents.learning.residual`).
    """

    def __init__(self, venv: VecEnv, base_policy: Any, scale: float, base_obs_scale: float,
                 include_base_action_in_obs: bool = False, clip_base: bool = False):
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0 (rad/s^3), got {scale!r}")
        self.base_policy = base_policy
        self.scale = float(scale)
        self.u_max, self.u_per_action = _u_max_and_per_action(venv)  # rad/s^3, per unit action
        self.action_scale, self.base_bound = residual_units(self.scale, self.u_max, self.u_per_action,
                                                            clip_base)
        self.include_base_action_in_obs = bool(include_base_action_in_obs)
        self.base_obs_scale = float(base_obs_scale)
        obs_space = venv.observation_space
        if self.include_base_action_in_obs:
            b = np.float32(self.u_max / self.base_obs_scale)
            obs_space = spaces.Box(np.append(obs_space.low, -b).astype(np.float32),
                                   np.append(obs_space.high, b).astype(np.float32), dtype=np.float32)
        super().__init__(venv, observation_space=obs_space,
                         action_space=spaces.Box(-1.0, 1.0, venv.action_space.shape, np.float32))
        self._obs: np.ndarray | None = None
        self._u_base: np.ndarray | None = None
        self._starts: np.ndarray | None = None

    def _base_action(self, obs: np.ndarray, starts: np.ndarray | None, policy: Any = None):
        policy = self.base_policy if policy is None else policy
        u, _ = policy.predict(obs, state=None, episode_start=starts, deterministic=True)
        return np.asarray(u, dtype=np.float64).reshape(self.num_envs, -1)

    def _extra(self, u_base: np.ndarray) -> np.ndarray:
        u = np.clip(u_base * self.u_per_action, -self.u_max, self.u_max)
        return (u / self.base_obs_scale).astype(np.float32)

    def _observe(self, obs: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        """Remember the raw observations; return what the agent sees."""
        self._obs, self._u_base, self._starts = obs, None, starts
        if not self.include_base_action_in_obs:
            return obs
        self._u_base = self._base_action(obs, starts)
        self._starts = None
        return np.concatenate([obs, self._extra(self._u_base)], axis=1)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        if hasattr(self.base_policy, "reset"):
            self.base_policy.reset()
        return self._observe(obs, None)

    def to_u(self, actions: np.ndarray) -> np.ndarray:
        """u = u_base + action_scale clip(a, -1, 1) for the last observations (the action map
        of :func:`step_maps`)."""
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        a = np.minimum(np.maximum(a, -1.0), 1.0)  # np.clip(a, -1, 1), microseconds faster
        u_base = self._u_base if self._u_base is not None else self._base_action(self._obs,
                                                                                 self._starts)
        return residual_input(u_base, a, self.action_scale, self.base_bound)

    def observe(self, obs: np.ndarray, done: np.ndarray) -> np.ndarray:
        """What the agent sees of the raw observations after a step (:func:`step_maps`; the
        ended rows' terminal observations are not extended)."""
        return self._observe(obs, done.copy() if done.any() else None)

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.to_u(actions))

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        rows = np.flatnonzero(done)
        if self.include_base_action_in_obs and rows.size:
            final = obs.copy()  # terminal observations of the ended rows, the others as they are
            for i in rows.tolist():
                final[i] = infos[i]["terminal_observation"]
            u_final = self._base_action(final, None, copy.deepcopy(self.base_policy))
            for i in rows.tolist():
                infos[i]["terminal_observation"] = np.append(final[i], self._extra(u_final[i]))
        return self._observe(obs, done.copy() if rows.size else None), reward, done, infos


class VecFixedSeeds(VecEnvWrapper):
    """Every ``reset()`` reseeds row i with ``seeds[i]``: the same held-out episodes each time."""

    def __init__(self, venv: VecEnv, seeds: Sequence[int]):
        super().__init__(venv)
        if len(seeds) != venv.num_envs:
            raise ValueError(f"need one seed per sub-environment ({venv.num_envs}), got {len(seeds)}")
        self.seeds = [int(s) for s in seeds]

    def reset(self) -> np.ndarray:
        # SB3's VecEnv.seed(s) gives row i the seed s + i; rows with other seeds get theirs
        # through the adapter's per-row seed list.
        self.venv.seed(self.seeds[0])
        if any(s != self.seeds[0] + i for i, s in enumerate(self.seeds)):
            self.unwrapped._seeds = list(self.seeds)
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


@dataclasses.dataclass
class StepMaps:
    """A wrapped VecEnv's step as its layers' array maps around the adapter (:func:`step_maps`).

    ``to_u``: the action maps, outermost first; ``observe``: the observation maps
    ``(obs, dones) -> obs``, innermost first; ``monitored``: a VecMonitor is in the stack
    (episode returns are then its float32 sums).
    """

    adapter: SB3VecEnvAdapter
    to_u: list[Callable[[np.ndarray], np.ndarray]]
    observe: list[Callable[[np.ndarray, np.ndarray], np.ndarray]]
    monitored: bool

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(obs, rewards float32, dones) of one step, as the stack's ``step`` returns them."""
        for f in self.to_u:
            actions = f(actions)
        obs, rewards, dones = self.adapter.step_arrays(actions)
        for f in self.observe:
            obs = f(obs, dones)
        return obs, rewards, dones


def step_maps(venv: VecEnv) -> StepMaps | None:
    """The step of ``venv`` (an evaluation stack) without its per-row ``infos``, or None.

    For a stack of this module's wrappers, VecFixedSeeds, VecMonitor (no monitor file) and
    VecNormalize (``training=False``, no reward normalisation) over an
    :class:`~predef_env.sb3.SB3VecEnvAdapter` that copies no ``is_success`` info: the same
    observations, rewards and dones as ``venv.step``, without building and passing on the
    per-row info dicts that each layer would handle (most of a step's time for a few rows).
    Layers' state between steps (the residual base controller's) is kept by their own
    methods. None for any other layer: step ``venv`` itself.
    """
    to_u, observe, monitored = [], [], False
    while True:
        if isinstance(venv, VecNormalize):
            if venv.training or venv.norm_reward:
                return None
            observe.insert(0, lambda obs, dones, vn=venv: vn.normalize_obs(obs))
        elif isinstance(venv, VecMonitor):
            if venv.results_writer is not None:
                return None
            monitored = True
        elif isinstance(venv, (VecSelectObservation, VecResidualAction)):
            observe.insert(0, venv.observe)
            if isinstance(venv, VecResidualAction):
                to_u.append(venv.to_u)
        elif isinstance(venv, VecRescaleAction):
            to_u.append(venv.to_u)
        elif isinstance(venv, SB3VecEnvAdapter):
            keys = venv.info_keys
            if keys is None or "is_success" in keys:
                return None
            return StepMaps(venv, to_u, observe, monitored)
        elif not isinstance(venv, VecFixedSeeds):
            return None
        venv = venv.venv


def vector_env(cfg: TrainConfig, n: int, evaluation: bool = False) -> SB3VecEnvAdapter:
    """The raw environment of ``cfg`` (training or evaluation settings) as an SB3 VecEnv of n."""
    settings = {**env_settings(cfg.run), **cfg.env_settings(evaluation), "normalize_obs": False}
    return SB3VecEnvAdapter(QuantizedElectromechVectorEnv(int(n), **settings), info_keys=())


def build_vec_env(cfg: TrainConfig, residual: bool, n: int, evaluation: bool = False,
                  monitor_file: str | None = None, template: Any = None) -> VecEnv:
    """The wrapped training (or evaluation) VecEnv of ``n`` rows (see module docstring).

    ``template``: a raw env of the same settings (:func:`~agents.learning.envs.template_env`)
    whose spaces, features and base-controller matching the stack uses; built here if None.
    """
    if template is None:
        template = template_env(cfg, evaluation)
    venv: VecEnv = vector_env(cfg, n, evaluation)
    if residual:
        r = cfg.residual
        venv = VecResidualAction(venv, base_controller(cfg, template), r.scale,
                                 resolve_base_obs_scale(template, r.base_obs_scale),
                                 r.include_base_action_in_obs, r.clip_base)
    else:
        venv = VecRescaleAction(venv, cfg.scratch.u_limit)
    _, keep = feature_names(cfg, template, residual)
    if len(keep) != venv.observation_space.shape[0]:
        venv = VecSelectObservation(venv, keep)
    return VecMonitor(venv, filename=monitor_file)


def action_wrapper(venv: VecEnv) -> VecResidualAction | VecRescaleAction:
    """The agent's action layer of a stack that :func:`build_vec_env` built (its ``scale``,
    ``base_obs_scale`` or ``u_limit`` are what the run applies)."""
    layer = venv
    while not isinstance(layer, (VecResidualAction, VecRescaleAction)):
        if not hasattr(layer, "venv"):
            raise ValueError(f"{type(venv).__name__} holds no VecResidualAction or VecRescaleAction")
        layer = layer.venv
    return layer
