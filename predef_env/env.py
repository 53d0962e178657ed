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
                       band = 0.05 rad, w_d = 100
                       (:class:`~predef_env.env_config.RewardConfig`); t is the time at
                       the end of the step.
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
                       a trajectory. Needs ``pip install "predef-env[render]"`` (pygame).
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
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from predef_env.config import ConfigError, from_dict, to_dict
from predef_env.constraints import constrained_reward, monitor
from predef_env.dynamics import HeldInputIntegrator
from predef_env.env_config import (
    RENDER_MODES,
    U_MAX_LIMIT,
    EnvConfig,
    check_horizon,
    check_state,
    disturbance_settings,
    state_settings,
)
from predef_env.plant import (
    RANDOMIZED_PARAMS,
    ElectromechanicalPlant,
    StrictFeedbackPlant,
    make_plant,
)
from predef_env.quantizer import Quantizer, make_quantizer
from predef_env.reference import Reference, make_reference
from predef_env.step_terms import (
    clip_entries,
    end_penalty,
    episode_constants,
    load_disturbance,
    max_q_factor,
    noisy_state,
    observation_entries,
    observation_names,
    out_of_bounds,
    scalar_action,
    step_info,
    task_reward,
    worst_step_cost,
)

__all__ = ["QuantizedElectromechEnv"]


class QuantizedElectromechEnv(gym.Env):
    """Gymnasium environment; keyword arguments are the fields of
    :class:`~predef_env.env_config.EnvConfig`.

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
                    +-(4, 2, 4, 1, 1, 1, 1, 13.6, 3,    "terminate": -0.1 max degree, and
                    2) (x, y_r.., e, t/T_j, Q(u))       terminated beyond 4.8 A or 26.7
                                                        rad/s; 40 s. Ending early (a limit,
                                                        divergence) costs the steps left x
                                                        the worst step cost 1.11
                                                        (``"remaining"``, below)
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

    End penalties ``reward.divergence_penalty`` (default 100) and
    ``constraints.termination_penalty`` (110): a number, or ``"remaining"`` (the RL ids): the
    steps left to ``t_final`` x :attr:`worst_step_cost`, so ending early never pays
    (:func:`predef_env.step_terms.end_penalty`, table in :mod:`predef_env.step_terms`).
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
            if not self.u_max <= U_MAX_LIMIT:
                v_limit = self.plant.voltage_from_u(U_MAX_LIMIT)
                raise ConfigError(f"v0_max must lie in (0, {v_limit:.7g}] V for this plant (u_max = "
                                  f"v0_max / (M L) <= {U_MAX_LIMIT:.7g} rad/s^3), got {cfg.v0_max!r}")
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

        states = state_settings(cfg, m)
        self.divergence_bound, self.x0_range = states.divergence_bound, states.x0_range
        self.x0_fixed, self.noise_std = states.x0, states.noise_std
        self._noisy = any(self.noise_std)
        dist = disturbance_settings(cfg.load_disturbance)
        self._dist_bias, self._dist_amp, self._dist_omega = (dist["bias"], dist["amplitude"],
                                                             dist["omega"])
        self._dist_random_phase, self._disturbed = dist["random_phase"], dist["on"]
        self._dist_phase = 0.0

        names = observation_names(m)
        self.obs_index = {name: i for i, name in enumerate(names)}
        yr_bound = [self.reference.bound(k) for k in range(m + 1)]
        self.obs_scale = np.array(states.obs_scale_x + [max(b, 1e-12) for b in yr_bound]
                                  + [1.0, 1.0, cfg.reward.effort_scale], dtype=np.float64)
        self._inv_scale = (1.0 / self.obs_scale).tolist() if cfg.normalize_obs else None
        # Finite bounds: every state inside the divergence bound (else the episode ends) and
        # the reference's own bounds; observations are clipped into them only on divergence
        # or with measurement noise.
        q_max = (max_q_factor(self._nominal_plant.params, cfg.param_randomization)
                 if self._fraction else 1.0)
        high = np.array(self.divergence_bound + yr_bound
                        + [self.divergence_bound[0] + yr_bound[0], cfg.t_final / self.T + 1.0,
                           2.0 * self.u_max + self.quantizer.u_min * q_max + 1.0])
        if cfg.normalize_obs:
            high = high / self.obs_scale
        self._obs_high = high.astype(np.float32)
        self._high_list = self._obs_high.tolist()
        # The most a step that does not end the episode costs (step_terms.worst_step_cost): the
        # end penalties "remaining" charge it for every step left to t_final.
        self.worst_step_cost: float = worst_step_cost(
            cfg.reward, self.u_max * q_max,
            cfg.constraints.penalty if self.constraint_mode != "off" else 0.0)
        self.observation_space = spaces.Box(-self._obs_high, self._obs_high, (len(names),),
                                            np.float32)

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

    def _make_integrator(self, plant: StrictFeedbackPlant) -> HeldInputIntegrator:
        return HeldInputIntegrator(plant, self.config.dt, self.config.substeps,
                                   self.config.integrator)

    def check_x0(self, x0: Any, name: str) -> list[float]:
        """x(0) as m floats; ConfigError (naming ``name``) unless finite and inside the bounds."""
        return check_state(x0, name, self.divergence_bound)

    @property
    def t(self) -> float:
        """Time of the current state (s)."""
        return self._k * self.dt

    @property
    def state(self) -> np.ndarray:
        """The plant state x (a fresh (m,) float64 array; rad, rad/s, rad/s^2)."""
        return np.array(self._x)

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
        """Start an episode: draw (or take) the start state, reset the quantizer and redraw the
        episode's random reference, parameters and disturbance.

        Args:
            seed: seeds ``self.np_random`` (as every Gymnasium env); None keeps the generator.
            options: ``{"x0": [x1, x2, x3]}`` (rad, rad/s, rad/s^2) for a fixed start state;
                otherwise x_i(0) ~ U(-x0_range_i, x0_range_i).

        Returns:
            ``(observation, info)``: the first observation and the info dict of
            :meth:`step` for t = 0.

        Raises:
            ConfigError: ``options`` is not a mapping, has a key other than ``x0``, or ``x0``
                has the wrong length or lies outside the divergence bounds.
        """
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
        same order from each sub-environment's generator (tests/predef_env/test_vector.py checks it).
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
        """Apply u (clipped to the action bound), quantize it, hold Q(u) over one control period.

        Args:
            action: u, a scalar or shape-(1,) array: rad/s^3, or a supply fraction in [-1, 1]
                on the RL ids (``action_units="supply_fraction"``).

        Returns:
            ``(observation, reward, terminated, truncated, info)``; ``terminated`` on
            divergence (``info["diverged"]``) or beyond a hard constraint limit,
            ``truncated`` at ``t_final``. ``info`` holds ``t``, ``u``, ``q``, ``e``, ``yr``,
            ``quantizer_switches``, ``diverged``, ``action_clipped`` and, with a constraint
            mode, the violation degrees.

        Raises:
            gymnasium.error.ResetNeeded: the episode has ended and :meth:`reset` was not called.
            ValueError: the action is not finite.
        """
        if self._episode_over:
            raise gym.error.ResetNeeded("step() after the episode ended (terminated or truncated): "
                                        "call reset() first")
        u = scalar_action(action)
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
        diverged = out_of_bounds(x, self.divergence_bound)
        self._x, self._q = x, q
        yr = self.reference.derivatives_list(t, self.order)
        e = x[0] - yr[0] if math.isfinite(x[0]) else math.inf
        steps_left = self.n_steps - self._k
        reward = self._reward(e, u, t, diverged, steps_left)
        terminated = diverged
        info = self._info(yr, u, diverged, clipped)
        if self.constraint_mode != "off":
            cc = self.config.constraints
            reward, terminated = constrained_reward(
                reward, terminated, info, self.constraint_mode, cc,
                end_penalty(cc.termination_penalty, steps_left, self.worst_step_cost))
            reward, terminated = float(reward), bool(terminated)
        truncated = self._k >= self.n_steps and not terminated
        self._episode_over = terminated or truncated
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

    def _reward(self, e: float, u: float, t: float, diverged: bool, steps_left: int) -> float:
        rc = self.config.reward
        return float(task_reward(e, u, t, diverged, rc, self.T,
                                 end_penalty(rc.divergence_penalty, steps_left,
                                             self.worst_step_cost)))

    def _observation(self, yr: list[float], diverged: bool = False) -> np.ndarray:
        x = self._x
        if self._noisy:
            x = noisy_state(x, self.noise_std, self.np_random)
        obs = observation_entries(x, yr, self._k * self.dt / self.T, self._q * self._q_factor)
        if self._inv_scale is not None:
            obs = [v * s for v, s in zip(obs, self._inv_scale)]
        if self._noisy or diverged:  # keep the observation finite and inside the space
            obs = clip_entries(obs, self._high_list)
        return np.array(obs, dtype=np.float32)

    def _info(self, yr: list[float], u: float, diverged: bool, clipped: bool) -> dict[str, Any]:
        info = step_info(self._k * self.dt, u, self._q, self._x[0] - yr[0], yr[0],
                         self.quantizer.switches, diverged, clipped)
        if self.constraint_mode != "off":
            x = self._x
            info.update(monitor(x[1], x[2], u, self._M, self._L, self.config.constraints))
        return info

    def render(self) -> np.ndarray | None:
        """The current frame (layout in :mod:`predef_env.rendering`); reads state only.

        Needs pygame (``pip install "predef-env[render]"``).

        Returns:
            ``"rgb_array"``: a uint8 (400, 640, 3) frame; ``"human"``: None (the frame is shown
            in a window at ``metadata["render_fps"]``, also after every reset and step);
            no render mode: None, with a warning.

        Raises:
            gymnasium.error.DependencyNotInstalled: pygame is missing.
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
        """Close the render window, if one is open."""
        if self._window is not None:
            self._window.close()
            self._window = None
        self._renderer = None
        super().close()

    def resolved_config(self) -> dict[str, Any]:
        """The config with every default filled in (written next to results).

        Returns:
            The :class:`~predef_env.env_config.EnvConfig` fields as a dict, plus the resolved
            plant parameters, quantizer, reference, u_max and integrator substeps.
        """
        out = to_dict(self.config)
        out["plant_resolved"] = self.plant.describe()
        out["quantizer"] = self.quantizer.to_config()
        out["reference"] = self.reference.to_config()
        out["u_max_resolved"] = self.u_max
        out["substeps_resolved"] = self._integrator.substeps
        return out
