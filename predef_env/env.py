"""QuantizedElectromechEnv: predefined-time tracking of a quantized electromechanical plant.

The environment wraps four swappable parts: the plant (:mod:`predef_env.plant`, a
strict-feedback system of order m; default the DC-motor/link/load example of Zhang & Yu,
Actuators 2024, Section 4), the stateful input quantizer (:mod:`predef_env.quantizer`,
default the hysteresis quantizer (12) with rho = 0.96, u_min = 0.99), the reference
(:mod:`predef_env.reference`, default y_r = sin t) and the held-input integrator
(:mod:`predef_env.dynamics`). The agent chooses u; the plant receives Q(u), held over the
control period ``dt`` (zero-order hold).

=====================  ===================================================================
Action space           ``Box(-u_max, u_max, (1,), float32)``: u before quantization, in the
                       paper's units (rad/s^3; u = v0/(M L)). Default u_max = 1e6 does not
                       clip the paper's controller (its first sample is about -3.5e4).
                       ``v0_max`` (V) sets u_max = v0_max/(M L) instead. Out-of-bound actions
                       are clipped (``info["action_clipped"]``); a non-finite action raises.
Observation space      ``Box(-high, high, (2m+4,), float32)``, raw by default (see below),
                       high from the divergence bounds, the reference's bounds and u_max;
                       ``normalize_obs=True`` divides each entry (and high) by its scale.
Reward                 ``-w_e min(e^2, e_clip^2) - w_u min((u/u_s)^2, 1e2)
                       + w_b 1[t >= T_j and |e| <= band] - w_d 1[diverged]``, defaults
                       w_e = 1, e_clip = 10 rad, w_u = 1e-3, u_s = 1e3, w_b = 0.1,
                       band = 0.05 rad, w_d = 100 (:class:`RewardConfig`); t is the time
                       at the end of the step.
Starting state         ``options={"x0": [...]}`` or config ``x0``; else
                       x_i(0) ~ U(-x0_range_i, x0_range_i), default x0_range = (1, 1, 1),
                       inside the observation bounds (|x0_i| <= divergence_bound_i, else a
                       ConfigError; ``options`` must be a mapping),
                       drawn from ``self.np_random``. The quantizer is reset (Q = 0,
                       u_{-1} = 0) and random references/parameters are redrawn.
Episode end            truncated when t reaches ``t_final`` (default 40 s; the registered
                       id also sets ``max_episode_steps`` = 4000 for dt = 0.01);
                       terminated with ``info["diverged"] = True`` when a state is
                       non-finite or |x_i| > divergence_bound_i (default (100, 1e4, 1e8)).
                       A ``step`` after the episode ended (terminated or truncated) raises
                       ``gymnasium.error.ResetNeeded`` until ``reset``; the vector env
                       resets ended rows itself (autoreset) and is not affected.
Rendering              ``render_mode`` None, ``"rgb_array"`` (``render()`` returns a uint8
                       (400, 640, 3) frame: link at x1 over a ghost at y_r, strip charts of
                       e and of u vs Q(u); :mod:`predef_env.rendering`) or ``"human"`` (that
                       frame in a window at ``metadata["render_fps"]`` = 1/dt). Never changes
                       a trajectory. Needs ``pip install -e ".[render]"`` (pygame).
=====================  ===================================================================

Observation entries (raw units; default scale used by ``normalize_obs``):

==========  ========================  ===========================  =====================
index       symbol                    unit                         scale
==========  ========================  ===========================  =====================
0..m-1      x_1..x_m                  rad, rad/s, rad/s^2          ``obs_scale_x``,
                                                                    default (pi, 10, 100)
m..2m       y_r, y_r', .., y_r^(m)    rad/s^k                      reference bound of order k
2m+1        e = x_1 - y_r             rad                          1
2m+2        t / T_j                   1                            1
2m+3        Q(u) over the last step   rad/s^3                      ``reward.effort_scale``
==========  ========================  ===========================  =====================

``env.obs_index`` maps these names ("x1".., "yr0".., "e", "t_over_T", "q") to indices.
With measurement noise on, x and e in the observation are the noisy measurements.

``info`` on every step: ``t`` (s), ``u`` (applied action after clipping), ``q`` (Q(u)
applied), ``e`` (true y - y_r at t), ``quantizer_switches`` (level changes so far),
``diverged``, ``action_clipped``, ``yr`` (y_r at t).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from predef_env.config import (
    ConfigError,
    _as_float,
    check_bool,
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
    from_dict,
    to_dict,
)
from predef_env.constraints import ConstraintConfig, check_mode, constrained_reward, monitor
from predef_env.dynamics import HeldInputIntegrator
from predef_env.plant import (
    RANDOMIZED_PARAMS,
    ElectromechanicalPlant,
    StrictFeedbackPlant,
    make_plant,
)
from predef_env.quantizer import Quantizer, make_quantizer
from predef_env.reference import Reference, make_reference

__all__ = ["QuantizedElectromechEnv", "EnvConfig", "RewardConfig", "task_reward", "check_horizon",
           "observation_entries", "step_info", "load_disturbance", "episode_constants"]

RENDER_MODES = ("human", "rgb_array")  # frames drawn by predef_env.rendering
PAPER_QUANTIZER = {"rho": 0.96, "u_min": 0.99}


@dataclasses.dataclass
class RewardConfig:
    """Weights of the default reward (see the module docstring)."""

    tracking_weight: float = 1.0
    error_clip: float = 10.0  # rad
    effort_weight: float = 1e-3
    effort_scale: float = 1e3  # rad/s^3
    band: float = 0.05  # rad
    band_bonus: float = 0.1
    divergence_penalty: float = 100.0

    def __post_init__(self) -> None:
        for name in ("tracking_weight", "effort_weight", "band_bonus", "divergence_penalty"):
            setattr(self, name, check_nonnegative(f"reward.{name}", getattr(self, name)))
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


def task_reward(e, u, t, diverged, rc: RewardConfig, predefined_time: float):
    """The default reward, written once for floats and arrays (single and vector env).

    ``-w_e min(e^2, e_clip^2) - w_u min((u/u_s)^2, 1e2) + w_b 1[t >= T_j, |e| <= band]``, or
    ``-w_e e_clip^2 - w_d`` on the step that diverges. e in rad, u in rad/s^3, t in s.
    """
    with np.errstate(invalid="ignore", over="ignore"):
        r = (-rc.tracking_weight * np.minimum(e * e, rc.error_clip**2)
             - rc.effort_weight * np.minimum((u / rc.effort_scale) ** 2, 1e2)
             + rc.band_bonus * ((t >= predefined_time - 1e-9) & (np.abs(e) <= rc.band)))
    return np.where(diverged, -rc.tracking_weight * rc.error_clip**2 - rc.divergence_penalty, r)


def observation_entries(x, yr, t_over_T, q) -> list:
    """The observation entries in layout order (``obs_index``), for floats or arrays.

    ``[x_1..x_m, y_r..y_r^(m), x_1 - y_r, t/T_j, Q(u)]``: x (m entries, rad, rad/s, rad/s^2),
    yr (m+1 entries, rad/s^k), t_over_T (1), q (rad/s^3). Each entry is a float (single env)
    or an (n,) array (vector env, x and yr given as sequences of columns).
    """
    return [*x, *yr, x[0] - yr[0], t_over_T, q]


def step_info(t, u, q, e, yr, switches, diverged, clipped) -> dict[str, Any]:
    """The ``info`` dict (keys in the module docstring), for floats or (n,) arrays.

    t (s), u (applied action after clipping, rad/s^3), q (Q(u), rad/s^3), e (y - y_r, rad),
    yr (y_r, rad), switches (quantizer level changes so far), diverged, clipped (flags).
    """
    return {"t": t, "u": u, "q": q, "e": e, "yr": yr, "quantizer_switches": switches,
            "diverged": diverged, "action_clipped": clipped}


def load_disturbance(k, dt: float, bias: float, amplitude: float, omega: float, phase,
                     sin=math.sin):
    """Load disturbance d (rad/s^2 on x_2) held over the period that starts at t = k dt.

    ``bias + amplitude sin(omega k dt + phase)``; k an int or an array of step counts, phase in
    rad (float or array); pass ``sin=np.sin`` for arrays.
    """
    return bias + amplitude * sin(omega * k * dt + phase)


def episode_constants(params, v0_max: float | None, u_max: float, supply_fraction: bool):
    """Per-episode constants of the true plant, for floats or (n,) arrays of parameters.

    Returns (M, L, u per unit action, q observation factor): M and L of the
    :class:`~predef_env.plant.ElectromechParams` ``params`` (NaN for None; the constraint
    monitor's I = M x3), and with ``supply_fraction`` u = a v0_max/(M L) per unit action and
    the factor u_max/(that) of the q entry (else 1 and 1).
    """
    M, L = (math.nan, math.nan) if params is None else (params.M, params.L)
    u_per_a = v0_max / (M * L) if supply_fraction else 1.0
    return M, L, u_per_a, (u_max / u_per_a if supply_fraction else 1.0)


def _per_state(name: str, value: Any, m: int, check=check_nonnegative) -> list[float]:
    if isinstance(value, (int, float, np.number)) and not isinstance(value, (bool, np.bool_)):
        value = [value] * m
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(f"{name} must be a number or {m} numbers (one per state), got {value!r}")
    value = list(value)
    if len(value) != m:
        raise ConfigError(f"{name} must have {m} entries (one per state), got {len(value)}")
    return [check(name, v) for v in value]


class QuantizedElectromechEnv(gym.Env):
    """Gymnasium environment; keyword arguments are the fields of :class:`EnvConfig`.

    Registered ids (``import predef_env``), all this class with different settings
    (:mod:`predef_env.tasks` for the RL ids; ``gym.make(id, **fields)`` overrides any field):

    ==============  ==================================  ===================================
    id              action / observation                reward per step, episode end
    ==============  ==================================  ===================================
    ``predef_env/   ``Box(-1e6, 1e6, (1,))``: u in      ``-min(e^2, 100) - 1e-3
    QuantizedElec   rad/s^3 (paper plant, paper units);  min((u/1e3)^2, 100) + 0.1 1[t >= T_j,
    tromech-v0``    obs raw, ``Box`` from the           |e| <= 0.05]``; terminated on
    (reproduction)  divergence bounds (100, 1e4, 1e8)   divergence (-200); constraint_mode
                                                        "off"; 40 s
    ``predef_env/   ``Box(-1, 1, (1,))``: armature      ``-min(e^2, 1) - 0.01 (v0/24 V)^2
    QuantizedElec   voltage / 24 V (dawson1994 plant);  + 0.1 1[t >= T_j, |e| <= 0.05]`` in
    tromechRL-v0``  obs (10,) scaled to O(1), ``Box``   [-1.01, 0.1]; constraint_mode
                    +-(4, 2, 4, 1, 1, 1, 1, 13.6, 3,    "terminate": -0.1 max degree, -110
                    2) (x, y_r.., e, t/T_j, Q(u))       and terminated beyond 4.8 A or
                                                        26.7 rad/s; divergence -111; 40 s
    ``predef_env/   as RL-v0                            as RL-v0, with +-30 % parameters,
    QuantizedElec                                       noise, load disturbance with random
    tromechRL-                                          phase, switched references
    Robust-v0``
    ==============  ==================================  ===================================

    ``constraint_mode`` ("off", "penalize", "terminate") and the limits (``constraints``) are
    described in :mod:`predef_env.constraints`; with a mode other than "off", ``info`` holds
    ``constraint_current``, ``constraint_voltage``, ``constraint_speed`` (violation degrees in
    [0, 1], > 0 violated) and ``constraint_violated``. ``dead_time_steps`` = k delays Q(u) by k
    control periods (the plant gets the input quantized k periods earlier; zeros at first;
    the queue is not observed). ``action_units="supply_fraction"`` (needs ``v0_max``) makes
    the action v0 / v0_max, u = a v0_max / (M L) of the true plant.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 100}  # 1/dt at the default dt

    def __init__(self, config: EnvConfig | Mapping[str, Any] | None = None, **kwargs: Any):
        if isinstance(config, EnvConfig):
            if kwargs:
                config = dataclasses.replace(config, **kwargs)
        else:
            given = {**dict(config or {}), **kwargs}
            config = from_dict(EnvConfig, given, "QuantizedElectromechEnv")
            if "predefined_time" in given and "t_final" not in given:
                check_horizon(config)  # T_j beyond the default horizon
        self.config = cfg = config
        self.render_mode = cfg.render_mode
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / cfg.dt))}
        self._nominal_plant: StrictFeedbackPlant = make_plant(cfg.plant)
        self.plant = self._nominal_plant
        self.quantizer: Quantizer = make_quantizer(cfg.quantizer)
        self.reference: Reference = make_reference(cfg.reference)
        m = self.order = self.plant.order
        self.dt = cfg.dt
        self.n_steps = int(round(cfg.t_final / cfg.dt))
        self.T = cfg.predefined_time
        if cfg.param_randomization and not isinstance(self.plant, ElectromechanicalPlant):
            raise ConfigError("param_randomization needs the electromechanical plant")
        self._integrator = self._make_integrator(self.plant)

        if cfg.v0_max is not None:
            if not isinstance(self.plant, ElectromechanicalPlant):
                raise ConfigError("v0_max needs the electromechanical plant (u = v0/(M L))")
            self.u_max = self.plant.u_from_voltage(cfg.v0_max)
        else:
            self.u_max = 1e6 if cfg.u_max is None else cfg.u_max
        # supply_fraction: a in [-1, 1] is v0 / v0_max, so u = a v0_max / (M L) of the true
        # plant (per episode under randomisation); the obs entry q is then Q(u) in units of
        # the nominal plant (Q(u) M L / v0_max times u_max), i.e. the supply fraction applied.
        self._fraction = cfg.action_units == "supply_fraction"
        self._a_max = 1.0 if self._fraction else self.u_max
        self.action_space = spaces.Box(-self._a_max, self._a_max, (1,), np.float32)
        if cfg.constraint_mode != "off" and not isinstance(self.plant, ElectromechanicalPlant):
            raise ConfigError("constraint_mode needs the electromechanical plant (I = M x3)")
        self.constraint_mode = cfg.constraint_mode
        self.dead_time_steps = cfg.dead_time_steps
        self._set_episode_plant(self.plant)

        self.divergence_bound = _per_state("divergence_bound", cfg.divergence_bound, m,
                                           check_positive)
        self.x0_range = _per_state("x0_range", cfg.x0_range, m)
        for i, (r, b) in enumerate(zip(self.x0_range, self.divergence_bound)):
            if r > b:  # starts would lie outside the observation space (and diverge at once)
                raise ConfigError(f"x0_range[{i}] must be <= divergence_bound[{i}] = {b:g} (the "
                                  f"observation bound of x{i + 1}), got {r!r}")
        self.x0_fixed = None if cfg.x0 is None else self.check_x0(cfg.x0, "x0")
        self.noise_std = _per_state("measurement_noise", cfg.measurement_noise, m)
        self._noisy = any(self.noise_std)
        dist = dict(cfg.load_disturbance or {})
        self._dist_bias = _as_float("load_disturbance.bias", dist.get("bias", 0.0))
        self._dist_amp = _as_float("load_disturbance.amplitude", dist.get("amplitude", 0.0))
        self._dist_omega = check_nonnegative("load_disturbance.omega", dist.get("omega", 1.0))
        self._dist_random_phase = check_bool("load_disturbance.random_phase",
                                             dist.get("random_phase", False))
        self._dist_phase = 0.0
        self._disturbed = bool(self._dist_bias or self._dist_amp)

        names = ([f"x{i + 1}" for i in range(m)] + [f"yr{k}" for k in range(m + 1)]
                 + ["e", "t_over_T", "q"])
        self.obs_index = {name: i for i, name in enumerate(names)}
        x_scale = cfg.obs_scale_x if cfg.obs_scale_x is not None else [math.pi, 10.0, 100.0][:m]
        if not isinstance(x_scale, (Sequence, np.ndarray)) or isinstance(x_scale, str):
            raise ConfigError(f"obs_scale_x must be a list of {m} positive numbers, got {x_scale!r}")
        if len(x_scale) < m:
            x_scale = list(x_scale) + [100.0] * (m - len(x_scale))
        x_scale = _per_state("obs_scale_x", x_scale, m, check_positive)
        self.obs_scale = np.array(x_scale + [max(self.reference.bound(k), 1e-12)
                                             for k in range(m + 1)]
                                  + [1.0, 1.0, cfg.reward.effort_scale], dtype=np.float64)
        self._inv_scale = (1.0 / self.obs_scale).tolist() if cfg.normalize_obs else None
        # Finite bounds: every state inside the divergence bound (else the episode ends) and
        # the reference's own bounds; observations are clipped into them only on divergence
        # or with measurement noise.
        yr_bound = [self.reference.bound(k) for k in range(m + 1)]
        high = np.array(self.divergence_bound + yr_bound
                        + [self.divergence_bound[0] + yr_bound[0], cfg.t_final / self.T + 1.0,
                           2.0 * self.u_max + self.quantizer.u_min * self._max_q_factor() + 1.0])
        if cfg.normalize_obs:
            high = high / self.obs_scale
        self._obs_high = high.astype(np.float32)
        self.observation_space = spaces.Box(-self._obs_high, self._obs_high, (len(names),),
                                            np.float32)

        self.state = np.zeros(m)
        self._x = [0.0] * m
        self._k = 0
        self._q = 0.0
        self._queue = [0.0] * self.dead_time_steps  # Q(u) not yet applied (oldest first)
        self._episode_over = False  # set when an episode ends; step() then needs a reset()
        # Rendering only (never read by the dynamics): the last steps' (t, x1, e, u, q).
        self._trace = self._renderer = self._window = None
        if self.render_mode is not None:
            from predef_env.rendering import WINDOW_S, TraceBuffer

            self._trace = TraceBuffer(math.ceil(WINDOW_S / cfg.dt) + 2)

    # --- construction helpers --------------------------------------------------------------
    def _set_episode_plant(self, plant: StrictFeedbackPlant) -> None:
        """Per-episode constants of the true plant: M, L (constraints) and u per unit action."""
        params = plant.params if isinstance(plant, ElectromechanicalPlant) else None
        self._M, self._L, self._u_per_a, self._q_factor = episode_constants(
            params, self.config.v0_max, self.u_max, self._fraction)

    def _max_q_factor(self) -> float:
        """Largest ``_q_factor`` over the randomisation box (1 without randomisation).

        M L is monotone in each parameter (increasing in J, m, M0, L0, R0, L; decreasing in
        Kt), so its minimum over the box is at one corner.
        """
        f = self.config.param_randomization
        if not (self._fraction and f):
            return 1.0
        p = self._nominal_plant.params
        lo = p.replace(**{k: getattr(p, k) * ((1.0 + f) if k == "Kt" else (1.0 - f))
                          for k in ("J", "m", "M0", "L0", "R0", "L", "Kt")})
        return (p.M * p.L) / (lo.M * lo.L)

    def _make_integrator(self, plant: StrictFeedbackPlant) -> HeldInputIntegrator:
        return HeldInputIntegrator(plant, self.config.dt, self.config.substeps,
                                   self.config.integrator)

    def check_x0(self, x0: Any, name: str) -> list[float]:
        """x(0) as m floats; ConfigError (naming ``name``) unless finite and inside the bounds."""
        try:
            x0 = np.asarray(x0, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be {self.order} numbers, got {x0!r}") from None
        if x0.shape != (self.order,):
            raise ConfigError(f"{name} must have {self.order} entries, got shape {x0.shape}")
        if not np.all(np.isfinite(x0)):
            raise ConfigError(f"{name} must be finite, got {x0.tolist()}")
        outside = np.abs(x0) > np.asarray(self.divergence_bound)
        if outside.any():
            i = int(np.argmax(outside))
            raise ConfigError(f"{name}[{i}] = {x0[i]!r} lies outside the observation bounds "
                              f"(|x{i + 1}| <= divergence_bound[{i}] = "
                              f"{self.divergence_bound[i]:g})")
        return x0.tolist()

    @property
    def t(self) -> float:
        """Time of the current state (s)."""
        return self._k * self.dt

    @property
    def integrator(self) -> HeldInputIntegrator:
        """The held-input integrator of this episode's plant."""
        return self._integrator

    @property
    def action_bound(self) -> float:
        """The action bound a_max (float64): u_max, or 1 with action_units "supply_fraction"."""
        return self._a_max

    @property
    def disturbance(self) -> dict[str, Any]:
        """The load disturbance's settings: bias, amplitude (rad/s^2), omega (rad/s),
        random_phase (bool), and ``on`` (bias or amplitude nonzero)."""
        return {"bias": self._dist_bias, "amplitude": self._dist_amp, "omega": self._dist_omega,
                "random_phase": self._dist_random_phase, "on": self._disturbed}

    # --- Gymnasium API -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options is not None and not isinstance(options, Mapping):
            raise ConfigError(f"reset options must be a mapping (e.g. {{'x0': [...]}}), got "
                              f"{type(options).__name__} {options!r}")
        options = dict(options or {})
        unknown = sorted(set(options) - {"x0"})
        if unknown:
            raise ConfigError(f"unknown reset option(s) {unknown}; allowed: ['x0']")
        x0 = self._draw_episode(self.np_random, options)
        self.quantizer.reset()
        self._x = x0
        self.state = np.array(x0)
        self._k = 0
        self._q = 0.0
        self._queue = [0.0] * self.dead_time_steps
        self._episode_over = False
        yr = self.reference.derivatives_list(0.0, self.order)
        if self._trace is not None:
            self._trace.clear()
            self._trace.append(0.0, x0[0], x0[0] - yr[0], 0.0, 0.0)
            if self.render_mode == "human":
                self.render()
        return self._observation(yr), self._info(yr, 0.0, False, False)

    def _draw_episode(self, rng: np.random.Generator, options: Mapping[str, Any]) -> list[float]:
        """An episode's random start, drawn from ``rng`` in a fixed order; returns x(0).

        x(0) (options, config or U(-x0_range, x0_range)), then the plant's parameters, the
        reference's parameters and the disturbance phase. Sets ``plant``, ``_integrator``,
        the reference and ``_dist_phase``. The vector env's
        :class:`~predef_env.randomization.SubEnvRandomness` draws the same numbers in the
        same order from each sub-environment's generator (tests/test_vector.py checks it).
        """
        if "x0" in options:
            x0 = self.check_x0(options["x0"], "options['x0']")
        elif self.x0_fixed is not None:
            x0 = list(self.x0_fixed)
        else:
            x0 = [float(rng.uniform(-r, r)) for r in self.x0_range]
        if self.config.param_randomization:
            self._randomize_plant(rng)
        self.reference.reset(rng)
        if self._dist_random_phase:
            self._dist_phase = float(rng.uniform(0.0, 2.0 * math.pi))
        return x0

    def _randomize_plant(self, rng: np.random.Generator) -> None:
        f = self.config.param_randomization
        nominal = self._nominal_plant.params
        params = nominal.scaled(rng.uniform(1.0 - f, 1.0 + f, len(RANDOMIZED_PARAMS)))
        self.plant = ElectromechanicalPlant(params, preset=self._nominal_plant.preset)
        self._integrator = self._make_integrator(self.plant)
        self._set_episode_plant(self.plant)

    def step(self, action):
        if self._episode_over:
            raise gym.error.ResetNeeded("step() after the episode ended (terminated or truncated): "
                                        "call reset() first")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,):
            raise ValueError(f"action must have shape (1,), got {np.shape(action)}")
        u = float(a[0])
        if not math.isfinite(u):
            raise ValueError(f"action must be finite, got {u!r}")
        clipped = abs(u) > self._a_max
        if clipped:
            u = math.copysign(self._a_max, u)
        u *= self._u_per_a  # rad/s^3 (1 unless action_units is supply_fraction)
        q = self.quantizer(u)
        if self.dead_time_steps:  # the plant gets the input quantized k periods ago
            self._queue.append(q)
            q = self._queue.pop(0)
        x = self._advance(self._x, q)
        self._k += 1
        t = self._k * self.dt
        diverged = not all(math.isfinite(v) and abs(v) <= b
                           for v, b in zip(x, self.divergence_bound))
        self._x = x
        self.state = np.array(x)
        self._q = q
        yr = self.reference.derivatives_list(t, self.order)
        e = x[0] - yr[0] if math.isfinite(x[0]) else math.inf
        reward = self._reward(e, u, t, diverged)
        terminated = diverged
        info = self._info(yr, u, diverged, clipped)
        if self.constraint_mode != "off":
            reward, terminated = constrained_reward(reward, terminated, info,
                                                    self.constraint_mode, self.config.constraints)
            reward, terminated = float(reward), bool(terminated)
        truncated = self._k >= self.n_steps and not terminated
        self._episode_over = bool(terminated or truncated)
        obs = self._observation(yr, terminated)
        if self._trace is not None:
            self._trace.append(t, x[0], e, u, q)
            if self.render_mode == "human":
                self.render()
        return obs, reward, terminated, truncated, info

    def _advance(self, x: list[float], q: float) -> list[float]:
        if not self._disturbed:
            return self._integrator.advance_one(x, q)
        # The load disturbance (rad/s^2 on x2) is held over the period like Q(u).
        d = load_disturbance(self._k, self.dt, self._dist_bias, self._dist_amp, self._dist_omega,
                             self._dist_phase)
        return self._integrator.advance_one(x, q, d)

    def _reward(self, e: float, u: float, t: float, diverged: bool) -> float:
        return float(task_reward(e, u, t, diverged, self.config.reward, self.T))

    def _observation(self, yr: list[float], diverged: bool = False) -> np.ndarray:
        x = self._x
        if self._noisy:
            x = [v + s * float(self.np_random.normal()) if s else v
                 for v, s in zip(x, self.noise_std)]
        obs = observation_entries(x, yr, self._k * self.dt / self.T, self._q * self._q_factor)
        if self._inv_scale is not None:
            obs = [v * s for v, s in zip(obs, self._inv_scale)]
        out = np.array(obs, dtype=np.float32)
        if self._noisy or diverged:
            # diverged (or noisy) state: keep the observation finite and inside the space
            out = np.clip(np.nan_to_num(out, nan=0.0), -self._obs_high, self._obs_high)
        return out

    def _info(self, yr: list[float], u: float, diverged: bool, clipped: bool) -> dict[str, Any]:
        info = step_info(self._k * self.dt, u, self._q, self._x[0] - yr[0], yr[0],
                         self.quantizer.switches, diverged, clipped)
        if self.constraint_mode != "off":
            x = self._x
            degrees = monitor(x[1], x[2], u, self._M, self._L, self.config.constraints)
            info.update({k: (bool(v) if k == "constraint_violated" else float(v))
                         for k, v in degrees.items()})
        return info

    def render(self) -> np.ndarray | None:
        """The current frame (layout in :mod:`predef_env.rendering`); reads state only.

        ``"rgb_array"``: a uint8 (H, W, 3) array; ``"human"``: shows it in a window at
        ``metadata["render_fps"]`` (also after every reset and step) and returns None.
        Needs pygame (``pip install -e ".[render]"``; DependencyNotInstalled otherwise).
        """
        if self.render_mode is None:
            gym.logger.warn("You are calling render method without specifying any render mode. "
                            "You can specify the render_mode at initialization, e.g. gym.make("
                            f'"{self.spec.id if self.spec else "predef_env/..."}", '
                            'render_mode="rgb_array")')
            return None
        from predef_env import rendering

        if self._renderer is None:
            self._renderer = rendering.FrameRenderer(self.T, self.config.reward.band,
                                                     self.quantizer)
        frame = self._renderer.draw(self._trace, rendering.armature_voltage(self.plant, self._q))
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            self._window = rendering.HumanWindow(self.metadata["render_fps"])
        self._window.show(frame)
        return None

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None
        self._renderer = None
        super().close()

    def resolved_config(self) -> dict[str, Any]:
        """The config with every default filled in (written next to results)."""
        out = to_dict(self.config)
        out["plant_resolved"] = self.plant.describe()
        out["quantizer"] = self.quantizer.to_config()
        out["reference"] = self.reference.to_config()
        out["u_max_resolved"] = self.u_max
        out["substeps_resolved"] = self._integrator.substeps
        return out
