"""Action wrappers for learned policies: residual RL on top of a controller, and rescaling.

Residual RL (Johannink et al. 2019; Silver et al. 2018): the agent's action a in [-1, 1]
is a correction on top of a base controller (here the paper's predefined-time controller),

    u = u_base + scale * a,                                               u in rad/s^3

and the environment then clips u to [-u_max, u_max] and quantizes it. ``scale`` (and the
from-scratch ``u_limit``) are given in rad/s^3 on every environment; where the environment's
action is a supply fraction (the RL ids, ``action_units="supply_fraction"``), the wrappers
divide them by :func:`u_per_action` (the nominal ``u_max`` = v0_max/(M L) per unit action) and
add ``scale / u_per_action * a`` to the base controller's supply fraction. The trainers' single
and vector wrappers and the loader (:mod:`agents.learning.loader`) use the same rule. With a = 0 the agent
*is* the base controller, step for step: the wrapper calls ``base_policy.predict`` on the same
raw observations, in the same order, as :func:`agents.experiments.rollout.run_episode` does, and passes
``u_base`` on unchanged (``u_base + 0.0`` is ``u_base`` in floating point).

For learning from scratch, :func:`make_rescaled_env` maps a in [-1, 1] onto [-u_limit,
u_limit] with Gymnasium's own ``RescaleAction`` (and clips); :func:`rescale_action` is the
same map for use outside the wrapper stack (loading a trained policy). On a supply-fraction
environment a = +-1 is +-u_limit / u_max of the supply, or the full supply where u_limit is at
least u_max (or None).

``clip_base`` (``residual.clip_base`` in a train config): the base action is first clipped to
the environment's action bound, u = clip(u_base, -u_max, u_max) + scale * a. Where the base
asks for more than the supply (the tuned controller on the RL ids from most starts, the paper
controller's first samples), the environment clips u_base + scale * a anyway, and a residual
smaller than the excess has no effect at all; clipped first, a = -1 always takes ``scale`` off
the applied input. Where |u_base| <= u_max both are the same (a = 0 is still the base exactly).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import RescaleAction
from gymnasium.wrappers.utils import rescale_box

__all__ = ["DEFAULT_RESIDUAL_SCALE", "ResidualActionWrapper", "residual_input", "residual_units",
           "resolve_base_obs_scale", "LimitActionSpace", "make_rescaled_env", "rescale_action", "rescale_map",
           "scratch_action_limit", "u_per_action"]

#: Residual authority (rad/s^3 at a = +-1) where a train config or caller gives none.
DEFAULT_RESIDUAL_SCALE = 1e3


def u_per_action(u_max: float, action_units: str) -> float:
    """rad/s^3 (of the nominal plant) per unit of the environment's action.

    Args:
        u_max: the environment's ``u_max`` (rad/s^3; v0_max/(M L) where ``v0_max`` is set).
        action_units: the environment config's ``action_units``.

    Returns:
        ``u_max`` where the action is a supply fraction (``"supply_fraction"``), else 1 (the
        action is u itself). Authorities given in rad/s^3 are divided by it.
    """
    return float(u_max) if action_units == "supply_fraction" else 1.0


def residual_units(scale: float, u_max: float, per_action: float,
                   clip_base: bool) -> tuple[float, float | None]:
    """``(action_scale, base_bound)`` of :func:`residual_input` in env action units.

    ``scale`` and ``u_max`` are rad/s^3, ``per_action`` is :func:`u_per_action`; ``base_bound``
    is the env's bound ``u_max / per_action`` where ``clip_base`` is set, else None (no clip).
    """
    return scale / per_action, (u_max / per_action if clip_base else None)


def residual_input(u_base: np.ndarray, a: np.ndarray, action_scale: float,
                   base_bound: float | None) -> np.ndarray:
    """u = u_base + action_scale a, or clip(u_base, +-base_bound) + action_scale a (env action
    units; ``base_bound`` None: no clip); written once for the single, vector and loader paths."""
    if base_bound is not None:
        u_base = np.clip(u_base, -base_bound, base_bound)
    return u_base + action_scale * a


def resolve_base_obs_scale(env: Any, given: float | None = None) -> float:
    """Divisor (rad/s^3) of the base action appended to the observation: ``given``, else the
    env's reward ``effort_scale`` (the scale of its Q(u) entry), else 1e3."""
    if given is None:
        reward = getattr(getattr(getattr(env, "unwrapped", env), "config", None), "reward", None)
        given = getattr(reward, "effort_scale", 1e3)
    return float(given)


def _env_u_per_action(env: gym.Env) -> float:
    base = env.unwrapped
    return u_per_action(base.u_max, base.config.action_units)


class ResidualActionWrapper(gym.Wrapper):
    """u = u_base + scale * a on top of ``base_policy``; the agent acts in [-1, 1].

    Args:
        env: a :class:`~predef_env.env.QuantizedElectromechEnv` (possibly wrapped) with raw
            observations (``normalize_obs=False``): the base policy reads raw x and y_r.
        base_policy: a :class:`~agents.policy.Policy` (e.g. ``PredefinedTimeBackstepping``);
            ``reset(seed)`` is called on every ``reset`` and ``predict(obs)`` exactly once per
            observation, on the raw observation.
        scale: residual authority in rad/s^3 (a = +-1 adds +-scale to u_base), > 0; on a
            supply-fraction env the action gets ``action_scale = scale / u_per_action``.
        include_base_action_in_obs: append ``clip(u_base, -u_max, u_max) / base_obs_scale``
            (the base action as the plant would get it, in rad/s^3, u_max the env's) to the
            observation; the observation space is extended by one entry with bound
            ``u_max / base_obs_scale``.
        base_obs_scale: divisor of the appended base action, rad/s^3 (default: the reward's
            ``effort_scale``, 1e3, the same scale as the env's Q(u) entry).
        clip_base: clip u_base to the env's action bound before adding the residual (module
            docstring).

    ``info`` gains ``u_base`` (the base controller's action), ``u_residual`` (action_scale * a,
    after clipping a to [-1, 1]) and ``u_total`` (their sum, before the environment's clipping),
    all in the environment's action units (a supply fraction on the RL ids); ``info["u"]`` is
    the applied value after the clipping.

    With ``include_base_action_in_obs`` the base action of an observation is computed when
    the observation is produced (the agent must see it), so the terminal observation of an
    episode also gets one ``predict`` call; without it, the call happens in :meth:`step`.
    Either way the base policy sees exactly the sequence of observations that
    :func:`~agents.experiments.rollout.run_episode` would feed it.
    """

    def __init__(self, env: gym.Env, base_policy: Any, scale: float = DEFAULT_RESIDUAL_SCALE,
                 include_base_action_in_obs: bool = False, base_obs_scale: float | None = None,
                 clip_base: bool = False):
        super().__init__(env)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0 (rad/s^3), got {scale!r}")
        base = env.unwrapped
        if getattr(getattr(base, "config", None), "normalize_obs", False):
            raise ValueError("ResidualActionWrapper needs raw observations (normalize_obs=False): "
                             "the base controller reads x and y_r in the paper's units; normalise "
                             "for the agent with VecNormalize instead")
        self.base_policy = base_policy
        self.scale = float(scale)
        self.u_per_action = _env_u_per_action(env)
        self.include_base_action_in_obs = bool(include_base_action_in_obs)
        inner = env.action_space
        self.u_max = float(base.u_max)  # rad/s^3
        self.clip_base = bool(clip_base)
        # env action units per unit a, and the base's clip bound (None: unclipped)
        self.action_scale, self.base_bound = residual_units(self.scale, self.u_max, self.u_per_action,
                                                            self.clip_base)
        self.base_obs_scale = resolve_base_obs_scale(base, base_obs_scale)
        self.action_space = spaces.Box(-1.0, 1.0, inner.shape, np.float32)
        if self.include_base_action_in_obs:
            obs_space = env.observation_space
            bound = np.float32(self.u_max / self.base_obs_scale)
            self.observation_space = spaces.Box(np.append(obs_space.low, -bound).astype(np.float32),
                                                np.append(obs_space.high, bound).astype(np.float32),
                                                dtype=np.float32)
        self._obs: np.ndarray | None = None
        self._u_base: np.ndarray | None = None

    # --- base controller ----------------------------------------------------------------
    def _base_action(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.base_policy.predict(obs, state=None, episode_start=None, deterministic=True)
        return np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        """Remember the raw observation; return what the agent sees."""
        self._obs = obs
        self._u_base = None
        if not self.include_base_action_in_obs:
            return obs
        self._u_base = self._base_action(obs)
        extra = (np.clip(self._u_base * self.u_per_action, -self.u_max, self.u_max)
                 / self.base_obs_scale)
        return np.append(obs, extra.astype(np.float32)).astype(np.float32)

    # --- Gymnasium API --------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset the environment and the base controller (``base_policy.reset(seed)``).

        Args:
            seed: passed to the environment's ``reset`` and to the base controller.
            options: passed to the environment's ``reset``.

        Returns:
            The environment's ``(observation, info)``, the observation as this wrapper
            shapes it.
        """
        obs, info = self.env.reset(seed=seed, options=options)
        if hasattr(self.base_policy, "reset"):
            self.base_policy.reset(seed)
        return self._observe(obs), info

    def step(self, action):
        """Apply u = u_base + action_scale a: u_base is the base controller's action on the
        last observation (clipped to the env's bound with ``clip_base``), a is clipped to [-1, 1].

        Args:
            action: the residual a, shape (1,).

        Returns:
            The environment's ``(observation, reward, terminated, truncated, info)``.

        Raises:
            RuntimeError: :meth:`reset` was not called first.
        """
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.action_space.shape), -1.0, 1.0)
        u_base = self._u_base if self._u_base is not None else self._base_action(self._obs)
        u_res = self.action_scale * a
        u = residual_input(u_base, a, self.action_scale, self.base_bound)
        obs, reward, terminated, truncated, info = self.env.step(u)
        info = dict(info)
        info["u_base"] = float(u_base[0])
        info["u_residual"] = float(u_res[0])
        info["u_total"] = float(u[0])
        return self._observe(obs), reward, terminated, truncated, info


class LimitActionSpace(gym.ActionWrapper):
    """Narrow the action space to u_limit rad/s^3 either way and clip actions into it.

    Used under ``RescaleAction`` so that a = +-1 means +-u_limit rather than the environment's
    (very wide, default 1e6 rad/s^3) u_max. ``u_limit`` (rad/s^3) is converted to the
    environment's action units (divided by :func:`u_per_action`: a supply fraction on the RL
    ids) and capped at the environment's bound; the attribute ``u_limit`` is that applied limit
    in action units (``u_limit_resolved`` of a trained run).
    """

    def __init__(self, env: gym.Env, u_limit: float | None = None):
        super().__init__(env)
        inner = env.action_space
        bound = float(min(np.min(inner.high), -np.max(inner.low)))
        self.u_limit = scratch_action_limit(u_limit, _env_u_per_action(env), bound)
        self.action_space = spaces.Box(-self.u_limit, self.u_limit, inner.shape, np.float32)

    def action(self, action):
        return np.clip(action, self.action_space.low, self.action_space.high)


def scratch_action_limit(u_limit: float | None, per_action: float, bound: float) -> float:
    """The from-scratch limit in action units: u_limit (rad/s^3) / per_action, capped at bound."""
    if u_limit is not None and not (np.isfinite(u_limit) and u_limit > 0):
        raise ValueError(f"u_limit must be finite and > 0 (rad/s^3), got {u_limit!r}")
    limit = bound if u_limit is None else float(min(float(u_limit) / per_action, bound))
    if not limit > 0:
        raise ValueError(f"u_limit must be > 0 (rad/s^3), got {u_limit!r}")
    return limit


def make_rescaled_env(env: gym.Env, u_limit: float | None = None) -> gym.Env:
    """Agent action a in [-1, 1] -> u = a * u_limit (rad/s^3), for learning from scratch.

    ``RescaleAction(LimitActionSpace(env, u_limit), -1, 1)``; ``u_limit`` None uses the
    environment's bound; the applied limit, in the environment's action units (u_limit / u_max
    of the supply on the RL ids), is ``env.get_wrapper_attr("u_limit")``. Gymnasium's
    ``ClipAction`` is not stacked on top: since Gymnasium 1.0 it advertises an unbounded action
    space, which SAC/TD3 reject; clipping happens in :class:`LimitActionSpace` (a outside
    [-1, 1] maps outside [-u_limit, u_limit] and is clipped there, which is the same thing).

    Args:
        env: the environment (u in rad/s^3, or supply fractions on the RL ids).
        u_limit: the bound a = 1 maps to, rad/s^3 (None: the environment's).

    Returns:
        The wrapped environment, action space ``Box(-1, 1, (1,))``.
    """
    return RescaleAction(LimitActionSpace(env, u_limit), np.float32(-1.0), np.float32(1.0))


def rescale_map(u_limit: float, shape: tuple[int, ...] = (1,)):
    """The map of :func:`make_rescaled_env` as a function a -> action (float32), built once;
    ``u_limit`` is the applied limit in the environment's action units.

    Uses Gymnasium's own ``rescale_box`` so the arithmetic is that of ``RescaleAction``, then
    clips to [-u_limit, u_limit] as :class:`LimitActionSpace` does.
    """
    box = spaces.Box(-u_limit, u_limit, shape, np.float32)
    _, _, to_env = rescale_box(box, np.float32(-1.0), np.float32(1.0))
    low, high = box.low, box.high

    def to_u(a: np.ndarray) -> np.ndarray:
        return np.clip(to_env(np.asarray(a, dtype=np.float32)), low, high).astype(np.float32)

    return to_u


def rescale_action(a: np.ndarray, u_limit: float) -> np.ndarray:
    """The map of :func:`make_rescaled_env` outside the wrapper stack (float32, action units);
    see :func:`rescale_map` (which builds it once for repeated calls)."""
    return rescale_map(u_limit, np.shape(a)[-1:] or (1,))(a)
