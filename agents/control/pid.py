"""The engineering baseline: cascaded discrete PID with feed-forward.

``kind: pid`` -- :class:`CascadedPID` (configs/controller/pid.yaml)
    The engineering baseline: three nested discrete PID loops at the control period dt,
    position -> velocity reference (with y_r' feed-forward), velocity -> x3 = I/M reference
    (with the gravity feed-forward (N/M) sin x1 of a *nominal* preset), x3 -> u. Clamping
    anti-windup on every loop. Tuning: see :class:`PIDConfig` and the YAML.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from agents.control._common import (
    ElectromechController,
    batch_obs,
    check_bool,
    check_rho,
    electromech_plant,
    env_u_max,
    float32_action,
)
from predef_env.config import ConfigError, check_nonnegative, check_positive, reject_unknown, to_dict
from predef_env.config import from_dict as _config_from_dict

__all__ = ['LoopGains', 'PIDConfig', 'CascadedPID']


@dataclass
class LoopGains:
    """One discrete PID loop: out = ff + kp err + ki integral(err) + kd D, clamped to +-limit.

    Units: err in the loop's measured quantity (rad, rad/s, rad/s^2); out in the next loop's
    reference (rad/s, rad/s^2) or u (rad/s^3); ki in out/(err s), kd in out s/err.
    D is the derivative of -measurement (no kick on reference changes) through a first-order
    filter with time constant ``derivative_filter`` (s).
    """

    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    derivative_filter: float = 0.02
    limit: float = 1e6

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            setattr(self, name, check_nonnegative(name, getattr(self, name)))
        self.derivative_filter = check_nonnegative("derivative_filter", self.derivative_filter)
        self.limit = check_positive("limit", self.limit)


def _default_loops() -> dict[str, LoopGains]:
    """The tuned gains of configs/controller/pid.yaml (dawson1994, dt = 0.01 s)."""
    return {"position": LoopGains(kp=10.0, ki=20.0, limit=20.0),
            "velocity": LoopGains(kp=80.0, ki=800.0, limit=500.0),
            "current": LoopGains(kp=19.8, ki=13960.0, limit=5e4)}


@dataclass
class PIDConfig:
    """Cascaded PID (see :class:`CascadedPID`); the loops are mappings of :class:`LoopGains`.

    Attributes
    ----------
    plant : nominal plant of the gravity feed-forward: preset name, mapping of overrides,
        or "env" (the environment's nominal plant). Only N/M is used.
    position, velocity, current : the three loops (outer to inner); keys a mapping leaves
        out keep the tuned defaults (those of configs/controller/pid.yaml).
    velocity_feedforward : add y_r' to the velocity reference.
    gravity_feedforward : add (N/M) sin x1 to the x3 reference.
    dt : control period in s (set from the environment by the rollout).
    rho : accepted for interface uniformity (the rollout passes the env's); unused.
    """

    plant: Any = "dawson1994"
    # typed Any so that __post_init__ builds them and errors name the loop (pid.velocity.kp)
    position: Any = field(default_factory=lambda: _default_loops()["position"])
    velocity: Any = field(default_factory=lambda: _default_loops()["velocity"])
    current: Any = field(default_factory=lambda: _default_loops()["current"])
    velocity_feedforward: bool = True
    gravity_feedforward: bool = True
    dt: float = 0.01
    rho: float | None = None

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "current"):
            v = getattr(self, name)
            if isinstance(v, Mapping):
                try:
                    # keys left out keep the tuned defaults (an override {kp: 5} keeps ki, limit)
                    reject_unknown(f"pid.{name}", v, [f.name for f in dataclasses.fields(LoopGains)])
                    v = LoopGains(**{**dataclasses.asdict(_default_loops()[name]), **v})
                except ConfigError as exc:
                    msg = str(exc)
                    raise ConfigError(msg if msg.startswith("unknown") else f"pid.{name}.{msg}") from None
            if not isinstance(v, LoopGains):
                raise ConfigError(f"{name} must be a mapping of kp, ki, kd, derivative_filter, "
                                  f"limit; got {v!r}")
            setattr(self, name, v)
        for name in ("velocity_feedforward", "gravity_feedforward"):
            check_bool(name, getattr(self, name))
        self.dt = check_positive("dt", self.dt)
        self.rho = check_rho(self.rho)
        if not (isinstance(self.plant, str) and self.plant == "env"):
            electromech_plant(self.plant, None, "pid")  # validate now

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> PIDConfig:
        return _config_from_dict(cls, dict(data or {}), "pid controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "pid", **to_dict(self)}


class CascadedPID(ElectromechController):
    """Cascaded discrete PID with y_r' and gravity feed-forward, clamping anti-windup.

    Per control period (all quantities at t_k, rows of a batch independent)::

        v_ref = [y_r']   + PID_pos(y_r - x1)          clamped to +-position.limit  (rad/s)
        a_ref = [(N/M) sin x1] + PID_vel(v_ref - x2)  clamped to +-velocity.limit  (rad/s^2)
        u     =            PID_cur(a_ref - x3)        clamped to +-current.limit   (rad/s^3)

    N/M from the *nominal* plant of the config (not the simulated one). Integrals are
    backward-Euler sums (I_k = I_{k-1} + dt err_k); clamping anti-windup: a loop whose
    unclamped output exceeds its limit does not integrate an error that pushes further out.
    The state is (integral, filtered derivative, last measurement) per loop and row.

    Tuning (configs/controller/pid.yaml, for dawson1994 at dt = 0.01 s): the current loop by
    discrete pole placement on its zero-order-hold model (:meth:`current_loop_gains`,
    double pole at exp(-150 dt)); the velocity and position PI gains by a grid search of
    closed-loop simulations with the quantizer (max |e| over 5..20 s of y_r = sin t),
    restricted to gains whose linearised sampled cascade (:meth:`linearized_poles`) keeps a
    gain margin of 2 both ways in every loop and whose peak |u| stays below 2e4 rad/s^3.
    Result: max |e| 2.1e-4 rad after the transient. The gains do not carry over to the
    printed "paper" preset (c_R = 13 instead of 200 1/s; unstable), where the current loop
    must be re-placed with the same rule.
    """

    kind = "pid"
    state_shapes = {"integral": (3,), "deriv": (3,), "prev": (3,)}

    def __init__(self, config: PIDConfig | Mapping[str, Any] | None = None, env: Any = None):
        if not isinstance(config, PIDConfig):
            config = PIDConfig.from_dict(config)
        self.config = cfg = config
        self.plant = electromech_plant(cfg.plant, env, "pid")
        self.n_over_m = self.plant.params.N / self.plant.params.M
        self.dt = cfg.dt
        # The innermost limit never exceeds the environment's action bound, so the env does not
        # clip behind the anti-windup's back.
        current = dataclasses.replace(cfg.current, limit=min(cfg.current.limit, env_u_max(env)))
        self.loops = (cfg.position, cfg.velocity, current)
        self._init_state()

    def reset(self, seed: int | None = None) -> None:
        """Zero the integrators and derivative filters (deterministic; seed ignored)."""
        self._init_state()

    @staticmethod
    def current_loop_gains(c_R: float, dt: float, pole: float | None) -> tuple[float, float]:
        """(kp, ki) of the current-loop PI by discrete pole placement (the tuning rule).

        Model x3_{k+1} = a0 x3_k + b0 u_k under the zero-order hold, a0 = exp(-c_R dt),
        b0 = (1 - a0)/c_R (back-emf as a disturbance); PI with the backward-Euler integral.
        Closed-loop double pole z = exp(-pole dt) (pole in 1/s; None: deadbeat, z = 0):
        kp = (a0 - z^2)/b0, ki = ((1 + a0 - 2 z)/b0 - kp)/dt. kp < 0 is clipped to 0 (the
        pole is then slower than asked).
        """
        a0 = math.exp(-c_R * dt)
        b0 = (1.0 - a0) / c_R
        z = 0.0 if pole is None else math.exp(-pole * dt)
        kp = max((a0 - z * z) / b0, 0.0)
        return kp, ((1.0 + a0 - 2.0 * z) / b0 - kp) / dt

    def linearized_poles(self, plant: Any = None) -> np.ndarray:
        """Eigenvalues of the sampled closed loop linearised at x = 0, y_r = 0 (the tuning check).

        The plant (default: the nominal one) is discretised exactly under the zero-order hold
        with sin x1 ~ x1 (the worst case of the gravity term, cos x1 = 1); no quantizer, no
        saturation. The state is (x1, x2, x3, three integrals), plus the three derivative
        filters when kd > 0. All moduli < 1 means the cascade is stable at the sample rate.
        """
        pl = self.plant if plant is None else electromech_plant(plant, None, "pid")
        p, dt = pl.params, self.dt
        A = pl.A.copy()
        A[1, 0] -= p.N / p.M  # -(N/M) sin x1 linearised at 0
        big = np.zeros((4, 4))
        big[:3, :3], big[2, 3] = A, 1.0
        E = scipy.linalg.expm(big * dt)
        Ad, Bd = E[:3, :3], E[:3, 3]
        n = 12  # x (3), integrals (3), derivative filters (3), previous measurements (3)
        X = np.eye(n)  # row i of each quantity below: its coefficient on state i

        def coef(j: int) -> np.ndarray:
            return X[j]

        cfg = self.config
        new = np.zeros((n, n))
        ref = np.zeros(n)  # y_r = 0 (and y_r' = 0)
        gff = self.n_over_m if cfg.gravity_feedforward else 0.0
        ffs = (np.zeros(n), gff * coef(0), np.zeros(n))
        for s, g in enumerate(self.loops):
            meas = coef(s)
            err = ref - meas
            alpha = g.derivative_filter / (g.derivative_filter + dt)
            deriv = alpha * coef(6 + s) + (1.0 - alpha) * (-(meas - coef(9 + s)) / dt)
            integ = coef(3 + s) + dt * err
            out = ffs[s] + g.kp * err + g.ki * integ + g.kd * deriv
            new[3 + s], new[6 + s], new[9 + s] = integ, deriv, meas
            ref = out
        u = ref
        new[:3] = Ad @ X[:3] + np.outer(Bd, u)
        # An integral with ki = 0 (or a filter with kd = 0) feeds nothing back: leave it out.
        keep = ([0, 1, 2] + [3 + s for s, g in enumerate(self.loops) if g.ki > 0]
                + [j + s for s, g in enumerate(self.loops) if g.kd > 0 for j in (6, 9)])
        return np.linalg.eigvals(new[np.ix_(keep, keep)])

    def _loop(self, s: int, err: np.ndarray, meas: np.ndarray, ff: np.ndarray | float,
              st: dict[str, np.ndarray]) -> np.ndarray:
        g, dt = self.loops[s], self.dt
        started = st["started"]
        if g.kd > 0.0:
            rate = np.where(started, -(meas - st["prev"][:, s]) / dt, 0.0)
            alpha = g.derivative_filter / (g.derivative_filter + dt)
            deriv = np.where(started, alpha * st["deriv"][:, s] + (1.0 - alpha) * rate, 0.0)
        else:
            deriv = np.zeros_like(err)
        st["deriv"][:, s] = deriv
        st["prev"][:, s] = meas
        base = ff + g.kp * err + g.kd * deriv
        i_old = st["integral"][:, s]
        i_try = i_old + dt * err
        raw = base + g.ki * i_try
        windup = (np.abs(raw) > g.limit) & (np.sign(raw) == np.sign(err))
        i_new = np.where(windup, i_old, i_try)
        st["integral"][:, s] = i_new
        return np.clip(base + g.ki * i_new, -g.limit, g.limit)

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """u for an observation (obs_dim,) -> action (1,), or (n, obs_dim) -> (n, 1)."""
        obs, single = batch_obs(observation, 3)
        st = self._rows(obs.shape[0], episode_start)
        x1, x2, x3, yr, yr1 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3], obs[:, 4]
        cfg = self.config
        v_ref = self._loop(0, yr - x1, x1, yr1 if cfg.velocity_feedforward else 0.0, st)
        grav = self.n_over_m * np.sin(x1) if cfg.gravity_feedforward else 0.0
        a_ref = self._loop(1, v_ref - x2, x2, grav, st)
        u = self._loop(2, a_ref - x3, x3, 0.0, st)
        st["started"][:] = True
        return float32_action(u, single), state
