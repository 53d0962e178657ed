"""EnvConfig and RewardConfig: the settings of :class:`~predef_env.env.QuantizedElectromechEnv`.

Reads a mapping (YAML, ``gym.make`` keyword arguments) through
:func:`predef_env.config.from_dict`; unknown keys and values outside their range are
:class:`~predef_env.config.ConfigError` naming the key. Units as in :mod:`predef_env.env`:
dt, t_final, predefined_time in s; u_max in rad/s^3; v0_max in V; x0, x0_range and
divergence_bound per state in rad, rad/s, rad/s^2.

Checks that need the plant's order m (one number per state) are :func:`state_settings`
(divergence bounds, x(0) ranges, noise, observation scales) and :func:`check_state`
(a given x(0)); the env calls them once it has built the plant. :func:`disturbance_settings`
reads ``load_disturbance``; :func:`check_horizon` refuses a T_j beyond the episode.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from predef_env.config import (
    ConfigError,
    _as_float,
    check_bool,
    check_choice,
    check_end_penalty,
    check_int,
    check_nonnegative,
    check_positive,
    from_dict,
)
from predef_env.constraints import ConstraintConfig, check_mode

__all__ = ["EnvConfig", "RewardConfig", "RENDER_MODES", "PAPER_QUANTIZER", "check_horizon",
           "StateSettings", "state_settings", "check_state", "per_state", "disturbance_settings"]

RENDER_MODES = ("human", "rgb_array")  # frames drawn by predef_env.rendering
PAPER_QUANTIZER = {"rho": 0.96, "u_min": 0.99}
# The action space is a float32 Box of +-u_max and the observation bound of Q(u) is about 2 u_max:
# both must stay finite in float32, so u_max (given, or v0_max / (M L)) is at most a quarter of
# float32's largest value.
U_MAX_LIMIT = float(np.finfo(np.float32).max) / 4.0


@dataclasses.dataclass
class RewardConfig:
    """Weights of the default reward (:func:`predef_env.step_terms.task_reward`).

    ``divergence_penalty`` is charged on the step that diverges: a number >= 0, or
    ``"remaining"`` (the RL ids): the steps left to ``t_final`` times the env's worst step
    cost, so ending an episode by divergence never pays
    (:func:`predef_env.step_terms.end_penalty`).
    """

    tracking_weight: float = 1.0
    error_clip: float = 10.0  # rad
    effort_weight: float = 1e-3
    effort_scale: float = 1e3  # rad/s^3
    band: float = 0.05  # rad
    band_bonus: float = 0.1
    divergence_penalty: float | str = 100.0

    def __post_init__(self) -> None:
        for name in ("tracking_weight", "effort_weight", "band_bonus"):
            setattr(self, name, check_nonnegative(f"reward.{name}", getattr(self, name)))
        self.divergence_penalty = check_end_penalty("reward.divergence_penalty",
                                                    self.divergence_penalty)
        for name in ("error_clip", "effort_scale", "band"):
            setattr(self, name, check_positive(f"reward.{name}", getattr(self, name)))


@dataclasses.dataclass
class EnvConfig:
    """Every setting of :class:`QuantizedElectromechEnv`; unknown keys are an error."""

    plant: Any = "paper"  # preset name or dict of overrides (see predef_env.plant.make_plant)
    quantizer: Any = dataclasses.field(default_factory=lambda: dict(PAPER_QUANTIZER))
    reference: Any = "sine"
    dt: float = 0.01  # control period, s
    t_final: float = 40.0  # s
    predefined_time: float = 20.0  # T_j, s
    substeps: int | None = None  # integrator sub-steps per period; None = automatic
    integrator: str = "etdrk4"
    u_max: float | None = None  # default 1e6 rad/s^3
    v0_max: float | None = None  # V; sets u_max = v0_max / (M L)
    x0: Sequence[float] | None = None
    x0_range: Sequence[float] | float = 1.0
    divergence_bound: Sequence[float] = (100.0, 1e4, 1e8)
    reward: RewardConfig = dataclasses.field(default_factory=RewardConfig)
    normalize_obs: bool = False
    obs_scale_x: Sequence[float] | None = None
    param_randomization: float = 0.0  # relative half-width of U(1-f, 1+f) per parameter
    load_disturbance: Mapping[str, float] | None = None  # {"bias", "amplitude", "omega"}, rad/s^2
    measurement_noise: Sequence[float] | float = 0.0  # std per state
    action_units: str = "u"  # "u": rad/s^3; "supply_fraction": v0 / v0_max in [-1, 1]
    constraint_mode: str = "off"  # "off", "penalize", "terminate" (predef_env.constraints)
    constraints: ConstraintConfig = dataclasses.field(default_factory=ConstraintConfig)
    dead_time_steps: int = 0  # the plant receives Q(u) this many control periods late
    render_mode: str | None = None

    def __post_init__(self) -> None:
        self.dt = check_positive("dt", self.dt)
        self.t_final = check_positive("t_final", self.t_final)
        self.predefined_time = check_positive("predefined_time", self.predefined_time)
        if self.t_final < self.dt:
            raise ConfigError(f"t_final must be >= dt, got t_final={self.t_final}, dt={self.dt}")
        self.normalize_obs = check_bool("normalize_obs", self.normalize_obs)
        check_choice("integrator", self.integrator, ("etdrk4", "rk4"))
        if self.substeps is not None:
            self.substeps = check_int("substeps", self.substeps, 1)
        if self.u_max is not None:
            self.u_max = check_positive("u_max", self.u_max)
            if self.u_max > U_MAX_LIMIT:
                raise ConfigError(f"u_max must lie in (0, {U_MAX_LIMIT:.7g}] rad/s^3 (finite float32 "
                                  f"action and observation bounds), got {self.u_max!r}")
        if self.v0_max is not None:
            self.v0_max = check_positive("v0_max", self.v0_max)
            if self.u_max is not None:
                raise ConfigError("set either u_max or v0_max, not both")
        if not isinstance(self.reward, RewardConfig):
            self.reward = from_dict(RewardConfig, self.reward, "reward")
        self.param_randomization = _as_float("param_randomization", self.param_randomization)
        if not 0.0 <= self.param_randomization < 1.0:
            raise ConfigError("param_randomization must lie in [0, 1), got "
                              f"{self.param_randomization!r}")
        if self.load_disturbance is not None:
            if not isinstance(self.load_disturbance, Mapping):
                raise ConfigError("load_disturbance must be a mapping with keys bias, amplitude, "
                                  "omega (rad/s^2, rad/s^2, rad/s)")
            allowed = {"bias", "amplitude", "omega", "random_phase"}
            unknown = sorted(set(self.load_disturbance) - allowed)
            if unknown:
                raise ConfigError(f"unknown key(s) {unknown} for load_disturbance; allowed keys: "
                                  f"{sorted(allowed)}")
        check_choice("render_mode", self.render_mode, (None, *RENDER_MODES))
        check_choice("action_units", self.action_units, ("u", "supply_fraction"))
        if self.action_units == "supply_fraction" and self.v0_max is None:
            raise ConfigError("action_units='supply_fraction' needs v0_max (the supply, V)")
        check_mode(self.constraint_mode)
        if not isinstance(self.constraints, ConstraintConfig):
            self.constraints = from_dict(ConstraintConfig, self.constraints, "constraints")
        if (isinstance(self.dead_time_steps, bool) or not isinstance(self.dead_time_steps, int)
                or self.dead_time_steps < 0):
            raise ConfigError("dead_time_steps must be an integer >= 0 (control periods), got "
                              f"{self.dead_time_steps!r}")


def check_horizon(config: EnvConfig, where: str = "") -> None:
    """Refuse a T_j (``predefined_time``) beyond the episode (``t_final``).

    Applied where both are the user's settings: a run config as written, and an env given
    ``predefined_time`` but the default horizon. A horizon shortened for one run
    (``predef simulate --t-final 1``, ``t_final=...`` with the config's T_j) is a truncated run
    and allowed; its after-T_j metrics are then empty.
    """
    if config.predefined_time > config.t_final:
        raise ConfigError(f"{where}predefined_time must be <= t_final (T_j inside the episode), "
                          f"got predefined_time={config.predefined_time:g} s, "
                          f"t_final={config.t_final:g} s")


def per_state(name: str, value: Any, m: int, check=check_nonnegative) -> list[float]:
    """``value`` (a number for every state, or m numbers) as m floats, each checked."""
    if isinstance(value, (int, float, np.number)) and not isinstance(value, (bool, np.bool_)):
        value = [value] * m
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(f"{name} must be a number or {m} numbers (one per state), got {value!r}")
    value = list(value)
    if len(value) != m:
        raise ConfigError(f"{name} must have {m} entries (one per state), got {len(value)}")
    return [check(name, v) for v in value]


class StateSettings(NamedTuple):
    """The per-state settings of a config for a plant of order m, as m floats each."""

    divergence_bound: list[float]  # |x_i| beyond it ends the episode
    x0_range: list[float]  # x_i(0) ~ U(-r_i, r_i)
    x0: list[float] | None  # the config's fixed x(0), or None (drawn)
    noise_std: list[float]  # measurement noise std
    obs_scale_x: list[float]  # scales of x in the observation (normalize_obs)


def state_settings(config: EnvConfig, m: int) -> StateSettings:
    """The config's per-state settings checked for order m (ConfigError naming the key).

    x0_range must lie inside divergence_bound (starts inside the observation space), and
    so must x0 (:func:`check_state`);
    obs_scale_x defaults to (pi, 10, 100) and is padded with 100 beyond three states.
    """
    bound = per_state("divergence_bound", config.divergence_bound, m, check_positive)
    x0_range = per_state("x0_range", config.x0_range, m)
    for i, (r, b) in enumerate(zip(x0_range, bound)):
        if r > b:  # starts would lie outside the observation space (and diverge at once)
            raise ConfigError(f"x0_range[{i}] must be <= divergence_bound[{i}] = {b:g} (the "
                              f"observation bound of x{i + 1}), got {r!r}")
    x0 = None if config.x0 is None else check_state(config.x0, "x0", bound)
    noise_std = per_state("measurement_noise", config.measurement_noise, m)
    x_scale = config.obs_scale_x if config.obs_scale_x is not None else [math.pi, 10.0, 100.0][:m]
    if not isinstance(x_scale, (Sequence, np.ndarray)) or isinstance(x_scale, str):
        raise ConfigError(f"obs_scale_x must be a list of {m} positive numbers, got {x_scale!r}")
    if len(x_scale) < m:
        x_scale = list(x_scale) + [100.0] * (m - len(x_scale))
    x_scale = per_state("obs_scale_x", x_scale, m, check_positive)
    return StateSettings(bound, x0_range, x0, noise_std, x_scale)


def check_state(x0: Any, name: str, bound: Sequence[float]) -> list[float]:
    """x(0) as m = len(bound) floats; ConfigError (naming ``name``) unless finite and inside."""
    m = len(bound)
    try:
        x0 = np.asarray(x0, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be {m} numbers, got {x0!r}") from None
    if x0.shape != (m,):
        raise ConfigError(f"{name} must have {m} entries, got shape {x0.shape}")
    if not np.all(np.isfinite(x0)):
        raise ConfigError(f"{name} must be finite, got {x0.tolist()}")
    outside = np.abs(x0) > np.asarray(bound)
    if outside.any():
        i = int(np.argmax(outside))
        raise ConfigError(f"{name}[{i}] = {float(x0[i])!r} lies outside the observation bounds "
                          f"(|x{i + 1}| <= divergence_bound[{i}] = {bound[i]:g})")
    return x0.tolist()


def disturbance_settings(spec: Mapping[str, Any] | None) -> dict[str, Any]:
    """``load_disturbance`` read: bias, amplitude (rad/s^2), omega (rad/s), random_phase, on.

    Missing keys default to bias 0, amplitude 0, omega 1, random_phase False; ``on`` is
    True when bias or amplitude is nonzero.
    """
    dist = dict(spec or {})
    out = {"bias": _as_float("load_disturbance.bias", dist.get("bias", 0.0)),
           "amplitude": _as_float("load_disturbance.amplitude", dist.get("amplitude", 0.0)),
           "omega": check_nonnegative("load_disturbance.omega", dist.get("omega", 1.0)),
           "random_phase": check_bool("load_disturbance.random_phase",
                                      dist.get("random_phase", False))}
    out["on"] = bool(out["bias"] or out["amplitude"])
    return out
