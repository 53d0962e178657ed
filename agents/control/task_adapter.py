"""Analytic controllers on the RL task ids, and the zero-voltage policy (score 0).

The controllers of this package read the *raw* observation (x in rad, rad/s, rad/s^2,
y_r..y_r^(m), Q(u) in rad/s^3) and return u in rad/s^3. The RL ids
(:mod:`predef_env.tasks`) observe the same entries divided by ``env.obs_scale``
(``normalize_obs=True``) and take the armature voltage as a fraction of the supply
(``action_units="supply_fraction"``). :class:`TaskAdapter` converts both ways:

* observation: ``raw = obs * env.obs_scale`` (the env's public per-entry scales; the layout
  ``env.obs_index`` is the same on every id, so the physical state is read from the
  observation itself, noise included on the Robust id). The q entry comes back as Q(u) in the
  nominal plant's units (the supply fraction applied times the nominal ``u_max``), which is
  what a controller designed on the nominal model expects.
* action: ``a = clip(u / env.u_max, -1, 1)`` with ``env.u_max`` = v0_max / (M L) of the
  nominal plant: the voltage the controller would apply on its model, clipped to the supply.
  On the reproduction id (raw observation, u actions) the adapter only clips u to
  ``[-u_max, u_max]``.

:func:`adapt_to_env` wraps a controller when the environment needs it and returns it
unchanged otherwise; :func:`agents.run_config.make_controller` calls it, so ``predef
evaluate|compare`` put every analytic policy on the task the RL agents see.

:class:`ZeroVoltagePolicy` applies 0 V (u = 0) in every id: the 0 of
:func:`predef_env.normalized_score`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["TaskAdapter", "RawObservationPolicy", "ZeroVoltagePolicy", "adapt_to_env", "needs_adapter"]


def _base(env: Any) -> Any:
    return getattr(env, "unwrapped", env)


def _observation_width(env: Any) -> int:
    return int(_base(env).observation_space.shape[-1])


def check_observation(observation: Any, width: int, dtype: Any = float) -> np.ndarray:
    """``observation`` as a ``dtype`` array of shape (width,) or (N, width), else a ValueError
    that says which shape was expected (numpy's broadcast error would name neither)."""
    obs = np.asarray(observation, dtype=dtype)
    if obs.ndim not in (1, 2) or obs.shape[-1] != width:
        raise ValueError(f"observation must have shape ({width},) or (n, {width}) (the "
                         f"environment's observation), got {obs.shape}")
    return obs


def needs_adapter(env: Any) -> bool:
    """Whether ``env`` observes scaled entries or takes supply-fraction actions."""
    cfg = _base(env).config
    return bool(cfg.normalize_obs) or cfg.action_units == "supply_fraction"


class TaskAdapter:
    """A raw-unit controller as a policy of ``env`` (see the module docstring).

    Args:
        controller: any policy of :mod:`agents.control` (``predict`` on raw observations,
            single or (N, obs_dim) batched, returning u in rad/s^3).
        env: the environment (single or vector env of :mod:`predef_env`, or a wrapper of one).

    Attributes other than ``predict``/``reset`` (``eta_hat``, configs) are the controller's.
    """

    def __init__(self, controller: Any, env: Any):
        base = _base(env)
        self.controller = controller
        self.obs_scale = (np.asarray(base.obs_scale, dtype=float)
                          if base.config.normalize_obs else None)
        self.u_max = float(base.u_max)  # rad/s^3 at the full supply, nominal plant
        self.fraction = base.config.action_units == "supply_fraction"
        self.obs_width = _observation_width(env)

    def reset(self, seed: int | None = None) -> None:
        if hasattr(self.controller, "reset"):
            self.controller.reset(seed)

    def raw_observation(self, observation: Any) -> np.ndarray:
        """The raw observation (env units) of a (scaled) observation, (obs_dim,) or (N, obs_dim)."""
        obs = check_observation(observation, self.obs_width)
        return obs if self.obs_scale is None else obs * self.obs_scale

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        u, state = self.controller.predict(self.raw_observation(observation), state=state,
                                           episode_start=episode_start,
                                           deterministic=deterministic)
        u = np.nan_to_num(np.asarray(u, dtype=float), nan=0.0)
        a = np.clip(u / self.u_max, -1.0, 1.0) if self.fraction else np.clip(u, -self.u_max,
                                                                                self.u_max)
        return a.astype(np.float32), state

    def __getattr__(self, name: str) -> Any:
        # only reached for names the adapter lacks: the wrapped controller's (eta_hat, ...)
        if name == "controller":
            raise AttributeError(name)
        return getattr(self.controller, name)


class RawObservationPolicy:
    """A policy trained on raw observations (every learned agent: the trainers build their
    envs with ``normalize_obs=False`` and normalise with VecNormalize) acting in ``env``,
    which observes them scaled: ``raw = obs * env.obs_scale``. Its actions are passed on as
    they are (the trainers' action units are the env's: a supply fraction on the RL ids).
    Other attributes are the policy's."""

    def __init__(self, policy: Any, env: Any):
        self.policy = policy
        self.obs_scale = np.asarray(_base(env).obs_scale, dtype=float)
        self.obs_width = _observation_width(env)

    def reset(self, seed: int | None = None) -> None:
        if hasattr(self.policy, "reset"):
            self.policy.reset(seed)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        raw = check_observation(observation, self.obs_width) * self.obs_scale
        return self.policy.predict(raw, state=state, episode_start=episode_start,
                                   deterministic=deterministic)

    def __getattr__(self, name: str) -> Any:
        if name == "policy":
            raise AttributeError(name)
        return getattr(self.policy, name)


def adapt_to_env(controller: Any, env: Any) -> Any:
    """``TaskAdapter(controller, env)`` if the env needs it (:func:`needs_adapter`), else it."""
    return TaskAdapter(controller, env) if needs_adapter(env) else controller


class ZeroVoltagePolicy:
    """u = 0 (0 V) for every observation, single or (N, obs_dim) batched."""

    def reset(self, seed: int | None = None) -> None:
        """Stateless."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        shape = (1,) if obs.ndim == 1 else (obs.shape[0], 1)
        return np.zeros(shape, dtype=np.float32), state
