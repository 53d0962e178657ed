"""Helpers shared by the controllers of :mod:`agents.control` (validation, batching, plants).

Observations are read as (n, obs_dim) float64 rows (:func:`batch_obs`), actions leave as
float32 (1,) or (n, 1) (:func:`float32_action`); :class:`StatefulBatch` keeps per-row state
arrays; :class:`ElectromechController` is the base of the model-based controllers (pid,
oracle, ...), which need the order-3 electromechanical plant and warn on a model mismatch.
The model-based controllers share the drive's current-limit setting
(:func:`check_current_limit`, :func:`current_limit_amps`) and the nominal plant sampled at
the control period (:func:`sampled_model`, :class:`SampledModel`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg

from predef_env.config import (
    ConfigError,
    _as_float,
    check_open_interval,
    check_positive,
    from_dict,
    reject_unknown,
    to_dict,
)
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


def check_current_limit(value: Any, what: str = "current_limit") -> str | float:
    """A drive's current-limit setting: ``"auto"``, ``"off"`` or a current in A (> 0).

    Args:
        value: the setting as given in a controller config.
        what: the setting's name in the error message.

    Returns:
        ``"auto"``, ``"off"`` or the current as a float.

    Raises:
        ConfigError: anything else, naming ``what`` and the allowed values.
    """
    if isinstance(value, str) and value in ("auto", "off"):
        return value
    if isinstance(value, (str, bool)) or value is None:
        raise ConfigError(f"{what} must be 'auto', 'off' or a current in A (> 0), got {value!r}")
    return check_positive(what, value)


def check_current_margin(value: Any, what: str = "current_margin") -> float:
    """The fraction (0, 1] of the environment's hard current limit a drive keeps to."""
    v = _as_float(what, value)
    if not 0.0 < v <= 1.0:
        raise ConfigError(f"{what} must lie in (0, 1], got {value!r}")
    return v


def current_limit_amps(setting: str | float, margin: float, env: Any) -> float | None:
    """The current (A) a drive limits to, or None for no limiting.

    ``setting`` (:func:`check_current_limit`): ``"auto"`` limits where the environment
    monitors the physical limits (the RL ids), at ``margin`` times its hard limit derated by
    ``1 - f`` for a parameter randomisation of +-f (the drive computes I from the nominal R;
    the true current is up to 1/(1 - f) times that); ``"off"`` never; a number is that limit.
    """
    if setting == "auto":
        limit = env_current_limit(env)
        return None if limit is None else margin * (1.0 - env_param_randomization(env)) * limit
    return None if setting == "off" else float(setting)


@dataclasses.dataclass(frozen=True)
class SampledModel:
    """The nominal electromechanical plant sampled at the control period (zero-order hold).

    Continuous model (a = N/M, b = B/M, c = K_B/(M L), r = c_R, docs/MODEL.md):
    x' = A x + e3 q + e2 w(x1), w = -a sin x1. Over one period with q held and w held at
    its midpoint value w(x1 + x2 dt/2) this is exactly (up to O(dt^2) in w)::

        x_{k+1} = Ad x_k + Bd q_k + Gd w_k,

    ``Bd1`` = int_0^dt e^{A(dt-s)} e3 s ds is the response to an input ramping as s (the
    slope correction of a held feed-forward). Arrays are (3, 3) and (3,); ``M`` turns x3 into
    the current, I = M x3 (A).
    """

    a: float
    b: float
    c: float
    r: float
    M: float
    dt: float
    A: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    Gd: np.ndarray
    Bd1: np.ndarray

    def gravity(self, x: np.ndarray) -> np.ndarray:
        """w_k = -a sin(x1 + x2 dt/2) for states (..., 3) (the midpoint gravity term)."""
        x = np.asarray(x, dtype=float)
        return -self.a * np.sin(x[..., 0] + 0.5 * self.dt * x[..., 1])

    def step(self, x: np.ndarray, q: np.ndarray | float) -> np.ndarray:
        """x_{k+1} for states (..., 3) and held inputs q (...) (rad/s^3)."""
        x = np.asarray(x, dtype=float)
        q = np.asarray(q, dtype=float)
        return (x @ self.Ad.T + q[..., None] * self.Bd
                + self.gravity(x)[..., None] * self.Gd)


def sampled_model(plant: ElectromechanicalPlant, dt: float) -> SampledModel:
    """The :class:`SampledModel` of ``plant`` at period ``dt`` (s), by one matrix exponential.

    Raises:
        ConfigError: ``dt`` not > 0.
    """
    dt = check_positive("dt", dt)
    p = plant.params
    a, b = p.N / p.M, p.B / p.M
    c, r = p.K_B / (p.M * p.L), p.c_R
    A = np.array([[0.0, 1.0, 0.0], [0.0, -b, 1.0], [0.0, -c, -r]])
    # One exponential gives Ad, Bd (held q), Gd (held w), Bd1 (q ramping as s).
    big = np.zeros((6, 6))
    big[:3, :3] = A
    big[2, 3] = 1.0  # q
    big[1, 4] = 1.0  # w
    big[3, 5] = 1.0  # q' : q(s) = q0 + s q'
    E = scipy.linalg.expm(big * dt)
    return SampledModel(a=a, b=b, c=c, r=r, M=p.M, dt=dt, A=A, Ad=E[:3, :3], Bd=E[:3, 3],
                        Gd=E[:3, 4], Bd1=E[:3, 5])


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
