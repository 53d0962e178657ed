"""Helpers shared by the controllers of :mod:`agents.control` (validation, batching, plants).

Observations are read as (n, obs_dim) float64 rows (:func:`batch_obs`), actions leave as
float32 (1,) or (n, 1) (:func:`float32_action`); :class:`StatefulBatch` keeps per-row state
arrays; :class:`ElectromechController` is the base of the model-based controllers (pid,
oracle), which need the order-3 electromechanical plant and warn on a model mismatch.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from predef_env.config import ConfigError, check_open_interval, from_dict, reject_unknown, to_dict
from predef_env.plant import ElectromechanicalPlant, make_plant

F32_MAX = float(np.finfo(np.float32).max)


def float_tuple(name: str, value: Any, m: int, check) -> tuple[float, ...]:
    """Validate a per-step sequence of length m; ``check(name, v)`` validates each entry."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(f"{name} must be a list of {m} numbers (one per step), got {value!r}")
    if len(value) != m:
        raise ConfigError(f"{name} must have length m={m} (one entry per step), "
                          f"got {len(value)}: {list(value)!r}")
    return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))


def from_yaml_keys(cls: type, data: Mapping[str, Any] | None, what: str) -> Any:
    """The config dataclass ``cls`` from a YAML mapping, where the field ``lam`` is ``lambda``
    (a Python keyword); unknown keys are a ConfigError naming ``what``."""
    data = dict(data or {})
    reject_unknown(what, data, ["lambda" if f.name == "lam" else f.name for f in dataclasses.fields(cls)])
    if "lambda" in data:
        data["lam"] = data.pop("lambda")
    return from_dict(cls, data, what)


def to_yaml_keys(config: Any) -> dict[str, Any]:
    """A config dataclass as a plain mapping with the YAML key names (``lambda``); the inverse
    of :func:`from_yaml_keys`."""
    return {("lambda" if f.name == "lam" else f.name): to_dict(getattr(config, f.name))
            for f in dataclasses.fields(config)}


def plant_order(env: Any) -> int | None:
    """The order m of the environment's plant (None without an environment)."""
    base = getattr(env, "unwrapped", env) if env is not None else None
    return getattr(base, "order", None)


def nominal_plant(env: Any) -> Any:
    """The environment's nominal plant (before any per-episode parameter draw), or None."""
    base = getattr(env, "unwrapped", env) if env is not None else None
    return getattr(base, "_nominal_plant", getattr(base, "plant", None))



def check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def check_rho(value: Any) -> float | None:
    return None if value is None else check_open_interval("rho", value, 0.0, 1.0)


def electromech_plant(spec: Any, env: Any, who: str) -> ElectromechanicalPlant:
    """The nominal plant a model-based baseline designs with.

    ``spec`` is a preset name, a mapping of overrides (as for the environment's ``plant``), or
    ``"env"``: the environment's nominal plant (needs ``env``).
    """
    if isinstance(spec, str) and spec == "env":
        if env is None:
            raise ConfigError(f"{who}: plant 'env' needs the environment (build_controller(..., env))")
        plant = nominal_plant(env)
    else:
        plant = make_plant(spec)
    if not isinstance(plant, ElectromechanicalPlant):
        raise ConfigError(f"{who}: plant must be the electromechanical plant (a preset name, a "
                          f"mapping of overrides or 'env'), got {spec!r}")
    return plant


def env_u_max(env: Any) -> float:
    """The environment's action bound u_max (rad/s^3), inf without an environment."""
    base = getattr(env, "unwrapped", env)
    return float(getattr(base, "u_max", math.inf)) if base is not None else math.inf


def env_current_limit(env: Any) -> float | None:
    """The armature current limit (A) the environment monitors, None when it monitors none
    (``constraint_mode: "off"``, the reproduction id) or without an environment."""
    base = getattr(env, "unwrapped", env)
    cfg = getattr(base, "config", None)
    if cfg is None or getattr(cfg, "constraint_mode", "off") == "off":
        return None
    return float(cfg.constraints.current_limit)


def env_param_randomization(env: Any) -> float:
    """The environment's parameter randomisation f (each parameter drawn in nominal x
    [1 - f, 1 + f] per episode); 0 without an environment or randomisation."""
    cfg = getattr(getattr(env, "unwrapped", env), "config", None)
    return float(getattr(cfg, "param_randomization", 0.0) or 0.0)


def batch_obs(observation: Any, m: int) -> tuple[np.ndarray, bool]:
    """Observation as (n, obs_dim) float64 and whether it came unbatched."""
    obs = np.asarray(observation, dtype=float)
    if obs.ndim not in (1, 2) or obs.shape[-1] < 2 * m + 1:
        raise ValueError(f"observation must have shape (obs_dim,) or (n_envs, obs_dim) with "
                         f"obs_dim >= {2 * m + 1}, got {obs.shape}")
    return (obs[None, :], True) if obs.ndim == 1 else (obs, False)


def float32_action(u: np.ndarray, single: bool) -> np.ndarray:
    """float32 action (1,) or (n, 1), clipped to the finite float32 range."""
    a = np.clip(np.nan_to_num(u, nan=0.0), -F32_MAX, F32_MAX).astype(np.float32).reshape(-1, 1)
    return a[0] if single else a


class StatefulBatch:
    """Per-row state arrays of a batched policy: (re)allocation and episode_start resets."""

    state_shapes: dict[str, tuple[int, ...]] = {}

    def _init_state(self) -> None:
        self._state: dict[str, np.ndarray] | None = None

    def _rows(self, n: int, episode_start: Any) -> dict[str, np.ndarray]:
        """The state for n rows; rows flagged in episode_start start afresh."""
        st = self._state
        if st is None:
            st = {k: np.zeros((n,) + shape) for k, shape in self.state_shapes.items()}
            st["started"] = np.zeros(n, dtype=bool)
        elif len(st["started"]) != n:
            raise ValueError(f"the controller holds {len(st['started'])} rows but the observation "
                             f"{n}; call reset() when the number of envs changes")
        if episode_start is not None:
            flag = np.asarray(episode_start, dtype=bool).reshape(-1)
            flag = np.broadcast_to(flag, (n,))
            for v in st.values():
                v[flag] = False if v.dtype == bool else 0.0
        self._state = st
        return st



class ElectromechController(StatefulBatch):
    """Base of the model-based controllers: built for the order-3 electromechanical plant.

    Subclasses take ``(config, env)`` and set ``self.plant`` (the plant they design with) and
    ``self.config`` (with the ``plant`` spec they were given).
    """

    kind = ""

    @classmethod
    def for_env(cls, data: Mapping[str, Any], env: Any = None) -> ElectromechController:
        """The controller of config mapping ``data`` for ``env``; warns on a model mismatch."""
        order = plant_order(env)
        if order is not None and order != 3:
            raise ConfigError(f"{cls.kind} controller needs the order-3 electromechanical plant, "
                              f"got order {order}")
        ctrl = cls(data, env=env)
        nominal = nominal_plant(env)
        if isinstance(nominal, ElectromechanicalPlant) and nominal.params != ctrl.plant.params:
            warnings.warn(f"{cls.kind} controller designed for plant {ctrl.config.plant!r}, but the "
                          f"environment simulates preset {nominal.preset!r} with other parameters "
                          "(model mismatch)", stacklevel=3)
        return ctrl
