"""The best-achievable reference row: exact-model feedback linearisation of the sampled plant.

``kind: oracle`` -- :class:`DiscreteFeedbackLinearization` (configs/controller/oracle.yaml)
    The best-achievable reference row: exact-model feedback linearisation designed for the
    sampled plant (zero-order hold at dt; poles of the sampled error loop at z = exp(s dt)),
    see that class. It knows the plant's parameters (a preset name in its config), reads
    y_r..y_r^(3) from the observation and, with ``quantizer_error_feedback`` (on in the
    YAML), the held Q(u) of the last period to cancel its quantization error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.control._common import (
    ElectromechController,
    batch_obs,
    check_bool,
    check_current_limit,
    check_current_margin,
    check_rho,
    current_limit_amps,
    electromech_plant,
    env_u_max,
    float32_action,
    sampled_model,
)
from predef_env.config import ConfigError, _as_float, check_positive, to_dict
from predef_env.config import from_dict as _config_from_dict

__all__ = ['OracleConfig', 'DiscreteFeedbackLinearization']


@dataclass
class OracleConfig:
    """Design of :class:`DiscreteFeedbackLinearization`.

    Attributes
    ----------
    plant : the model: preset name, mapping of overrides, or "env" (the environment's
        nominal plant). An oracle is exact only when this matches the simulated plant.
    poles : continuous-time closed-loop poles of the error dynamics (1/s, real < 0, 3
        entries), mapped to the sampled system by z = exp(s dt).
    discrete_poles : the discrete poles directly (|z| < 1, real), overriding ``poles``; e.g.
        [0, 0, 0] is deadbeat.
    slope_feedforward : correct the held feed-forward for the slope of q_r over the period
        (estimated from the previous period; first order in dt).
    u_limit : saturation of u (rad/s^3).
    current_limit : the drive's current limiting. ``"auto"`` (default): on when the
        environment monitors the physical limits (``constraint_mode`` not "off": the RL ids),
        at ``current_margin`` times its hard current limit, derated by ``1 - f`` where the
        environment draws each parameter within +-f of nominal (``param_randomization``; 0.3
        on -Robust-v0): the drive computes I from the nominal R, and the true current is
        I R_nom/R_true, up to 1/(1 - f) times that; off on the reproduction id, so its
        results do not move. ``"off"``: never. A number: that limit in A, always.
    current_margin : I_lim as a fraction of the environment's hard current limit (``auto``),
        below 1 so that the monitor's soft degree (from 90 % of the limit) stays low.
    dt : control period in s (set from the environment by the rollout).
    rho : accepted for interface uniformity (the rollout passes the env's); unused.
    """

    plant: Any = "dawson1994"
    poles: tuple[float, ...] = (-60.0, -60.0, -60.0)
    discrete_poles: tuple[float, ...] | None = None
    integral: bool = False
    slope_feedforward: bool = True
    quantizer_error_feedback: float = 0.0
    u_limit: float = 1e6
    current_limit: Any = "auto"
    current_margin: float = 0.7
    dt: float = 0.01
    rho: float | None = None

    def __post_init__(self) -> None:
        def neg(name: str, v: Any) -> float:
            v = _as_float(name, v)
            if not v < 0.0:
                raise ConfigError(f"{name} must be < 0 (a stable continuous pole, 1/s), got {v!r}")
            return v

        def inside(name: str, v: Any) -> float:
            v = _as_float(name, v)
            if not -1.0 < v < 1.0:
                raise ConfigError(f"{name} must lie in (-1, 1) (a stable discrete pole), got {v!r}")
            return v

        def poles(name: str, value: Any, check) -> tuple[float, ...]:
            if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)):
                raise ConfigError(f"{name} must be a list of numbers, got {value!r}")
            if len(value) != n:
                raise ConfigError(f"{name} must have {n} entries (3 error states"
                                  f"{' + the error sum' if self.integral else ''}), got {len(value)}")
            return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(value))

        check_bool("integral", self.integral)
        n = 4 if self.integral else 3
        if self.discrete_poles is None:
            self.poles = poles("poles", self.poles, neg)
        else:  # poles is then unused
            self.discrete_poles = poles("discrete_poles", self.discrete_poles, inside)
        check_bool("slope_feedforward", self.slope_feedforward)
        self.quantizer_error_feedback = _as_float("quantizer_error_feedback",
                                                  self.quantizer_error_feedback)
        if not 0.0 <= self.quantizer_error_feedback <= 1.0:
            raise ConfigError("quantizer_error_feedback must lie in [0, 1], got "
                              f"{self.quantizer_error_feedback!r}")
        self.u_limit = check_positive("u_limit", self.u_limit)
        self.current_limit = check_current_limit(self.current_limit)
        self.current_margin = check_current_margin(self.current_margin)
        self.dt = check_positive("dt", self.dt)
        self.rho = check_rho(self.rho)
        if not (isinstance(self.plant, str) and self.plant == "env"):
            electromech_plant(self.plant, None, "oracle")

    @property
    def z_poles(self) -> tuple[float, ...]:
        """The discrete poles used: discrete_poles, else exp(s dt) of poles."""
        if self.discrete_poles is not None:
            return self.discrete_poles
        return tuple(math.exp(s * self.dt) for s in self.poles)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> OracleConfig:
        return _config_from_dict(cls, dict(data or {}), "oracle controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "oracle", **to_dict(self)}


class DiscreteFeedbackLinearization(ElectromechController):
    """Exact-model tracking controller designed for the sampled, zero-order-hold plant.

    Plant (a = N/M, b = B/M, c = K_B/(M L), r = c_R): x' = A x + e3 q + e2 w(x1) with the
    constant linear part A and the gravity term w = -a sin x1 (docs/MODEL.md).

    *Reference (flat inverse).* y = x1 is a flat output, so the state and input that track
    y_r exactly are x_r = (y_r, y_r', y_r'' + b y_r' + a sin y_r) and
    q_r = x_r3' + c y_r' + r x_r3 with x_r3' = y_r''' + b y_r'' + a y_r' cos y_r.

    *Sampled model.* Over one period with q held, exactly x_{k+1} = Ad x_k + Bd q_k +
    int_0^dt e^{A(dt-s)} e2 w(x1(t_k+s)) ds; with w held at the midpoint value
    w(x1 + x2 dt/2) this is x_{k+1} = Ad x_k + Bd q_k + Gd w_k (Ad, Bd, Gd by one matrix
    exponential; the error is O(dt^2) and the same for plant and reference). The electrical
    pole (r dt = 2 on dawson1994) is thus handled exactly, which a continuous-time law held
    over the period is not.

    *Feedback linearisation.* The gravity mismatch is exactly linear in the error through
    the secant slope: w(mu) - w(mu_r) = J_k (mu - mu_r), J_k = -a cos((mu+mu_r)/2)
    sinc((mu-mu_r)/2), mu = x1 + x2 dt/2. The error eps = x - x_r therefore obeys
    eps_{k+1} = A_k eps_k + Bd (q_k - q_ff,k) + O(dt^2), A_k = Ad + Gd J_k [1, dt/2, 0], and
    the gain K_k of Ackermann's formula for (A_k, Bd) puts the closed-loop poles of
    A_k - Bd K_k at z_i = exp(s_i dt) (or at the given discrete poles) at every sample:

        u_k = q_ff,k - K_k (x_k - x_r,k),   q_ff,k = q_r,k + beta (q_r,k - q_r,k-1)/dt,

    beta = <Bd, Bd1>/<Bd, Bd> with Bd1 = int_0^dt e^{A(dt-s)} e3 s ds (the least-squares
    correction for q_r changing over the period; off with ``slope_feedforward: false`` and
    on the first sample). Without quantizer the remaining model error is O(dt^2): 6e-5 rad
    on dawson1994 at dt = 0.01 (1.4e-5 at dt = 0.005).

    Options: ``integral`` appends the error sum sigma_{k+1} = sigma_k + dt eps1_k to the
    error model (4 poles, clamping anti-windup); ``quantizer_error_feedback`` g subtracts
    g (Q(u_{k-1}) - u_{k-1}), the last period's quantization error read from the held Q in
    the observation (first-order noise shaping: the applied Q_k = v_k + e_k - g e_{k-1}).
    The quantizer itself is the environment's, the same for every controller. u is clamped
    to +-u_limit, itself capped at the environment's u_max (so the environment never
    clips and Q - u is the quantization error alone).

    *Current limiting* (``current_limit``, on by default on the RL ids). The electrical time
    constant L/R (5 ms on dawson1994) is below the period, so over a period with v held the
    current I = M x3 relaxes towards (v - K_B x2)/R. A drive that keeps that below I_lim,
    v in [K_B x2 - R I_lim, K_B x2 + R I_lim] (with the supply's +-v0_max, the u_max clamp),
    keeps |I| <= I_lim up to the change of x2 over the period; in u = v/(M L) units
    u in [c x2 - r I_lim/M, c x2 + r I_lim/M] with the model's c, r, M. The clamp acts on the
    command after the feedback law (the error-feedback and anti-windup states see the applied
    u), so tracking degrades gracefully where the reference asks for more torque than I_lim.
    """

    kind = "oracle"
    state_shapes = {"q_prev": (), "u_prev": (), "sigma": ()}

    def __init__(self, config: OracleConfig | Mapping[str, Any] | None = None, env: Any = None):
        if not isinstance(config, OracleConfig):
            config = OracleConfig.from_dict(config)
        self.config = cfg = config
        self.plant = electromech_plant(cfg.plant, env, "oracle")
        self.dt = cfg.dt
        self.model = sm = sampled_model(self.plant, cfg.dt)
        self.a, self.b, self.c, self.r = sm.a, sm.b, sm.c, sm.r
        self.A, self.Ad, self.Bd, self.Gd, self.Bd1 = sm.A, sm.Ad, sm.Bd, sm.Gd, sm.Bd1
        # Never above the env's action bound: the env then never clips, and Q(u) - u in the
        # quantizer error feedback is the quantization error alone (bounded by Lemma 7).
        self.u_limit = min(cfg.u_limit, env_u_max(env))
        self.i_limit = current_limit_amps(cfg.current_limit, cfg.current_margin, env)
        # x3 at I_lim (I = M x3), in the model's units
        self.x3_limit = None if self.i_limit is None else self.i_limit / sm.M
        self.beta = float(self.Bd @ self.Bd1 / (self.Bd @ self.Bd)) if cfg.slope_feedforward else 0.0
        self.z_poles = cfg.z_poles
        self.char_poly = np.real(np.poly(self.z_poles))  # z^3 + c2 z^2 + c1 z + c0
        self._init_state()

    def reset(self, seed: int | None = None) -> None:
        """Forget the previous q_r (deterministic; seed ignored)."""
        self._init_state()

    def reference_state(self, yr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_r (n, 3) and q_r (n,) from y_r..y_r''' (n, 4) (the flat inverse, exact)."""
        y0, y1, y2, y3 = yr[:, 0], yr[:, 1], yr[:, 2], yr[:, 3]
        xr3 = y2 + self.b * y1 + self.a * np.sin(y0)
        xr3_dot = y3 + self.b * y2 + self.a * y1 * np.cos(y0)
        qr = xr3_dot + self.c * y1 + self.r * xr3
        return np.stack([y0, y1, xr3], axis=1), qr

    def gains(self, x: np.ndarray, xr: np.ndarray,
              char_poly: np.ndarray | None = None) -> np.ndarray:
        """K_k (n, 3 or 4) placing the poles of the sampled error loop at z_poles (Ackermann).

        The error model is (A_k, Bd) (see the class docstring), augmented with the error sum
        sigma_{k+1} = sigma_k + dt eps1_k when ``integral`` is on. ``char_poly`` (n, nz + 1),
        highest power first with leading 1, places row i's poles at its roots instead (a
        time-varying gain); None: the configured poles.
        """
        dt, nz = self.dt, len(self.z_poles)
        mu, mur = x[:, 0] + 0.5 * dt * x[:, 1], xr[:, 0] + 0.5 * dt * xr[:, 1]
        half = 0.5 * (mu - mur)
        J = -self.a * np.cos(0.5 * (mu + mur)) * np.sinc(half / np.pi)  # secant of -a sin
        n = x.shape[0]
        Ak = np.zeros((n, nz, nz))
        Ak[:, :3, :3] = self.Ad + J[:, None, None] * np.outer(self.Gd, [1.0, 0.5 * dt, 0.0])
        if nz == 4:
            Ak[:, 3, 0], Ak[:, 3, 3] = dt, 1.0
        B = np.zeros(nz)
        B[:3] = self.Bd
        cp = (np.broadcast_to(self.char_poly, (n, nz + 1)) if char_poly is None
              else np.asarray(char_poly, dtype=float))
        # Controllability columns A^i B and phi(A) = sum_i c_i A^i (c_nz = 1), in one pass.
        cols, power = [], np.broadcast_to(np.eye(nz), Ak.shape)
        phi = cp[:, nz, None, None] * power
        for i in range(1, nz + 1):
            cols.append(power @ B)
            power = power @ Ak
            phi = phi + cp[:, nz - i, None, None] * power
        C = np.stack(cols, axis=2)  # (n, nz, nz)
        e_last = np.zeros((n, nz, 1))
        e_last[:, -1, 0] = 1.0
        w = np.linalg.solve(np.swapaxes(C, 1, 2), e_last)[..., 0]  # w^T = e_n^T C^-1
        return np.einsum("ni,nij->nj", w, phi)

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """u for an observation (obs_dim,) -> action (1,), or (n, obs_dim) -> (n, 1).

        Reads x = obs[0:3], y_r..y_r^(3) = obs[3:7] and, for the quantizer error feedback,
        the held Q(u_{k-1}) = obs[9].
        """
        obs, single = batch_obs(observation, 3)
        return float32_action(self.command(obs, obs[:, 3:7], episode_start), single), state

    def command(self, obs: np.ndarray, yr: np.ndarray, episode_start: np.ndarray | None = None,
                char_poly: np.ndarray | None = None) -> np.ndarray:
        """u (n,) in rad/s^3 tracking ``yr`` (n, 4) = y_r..y_r''' from raw observations (n, obs_dim).

        The law of :meth:`predict` with the reference given apart from the observation (a
        shaped reference) and, optionally, per-row closed-loop poles (``char_poly``, see
        :meth:`gains`). Advances the per-row state (q_r and u of this period, the error sum).
        """
        cfg = self.config
        st = self._rows(obs.shape[0], episode_start)
        started = st["started"]
        x = obs[:, 0:3]
        xr, qr = self.reference_state(yr)
        slope = np.where(started, (qr - st["q_prev"]) / self.dt, 0.0)
        q_ff = qr + self.beta * slope
        err = x - xr
        K = self.gains(x, xr, char_poly)
        u = q_ff - np.einsum("ni,ni->n", K[:, :3], err)
        if cfg.integral:
            u = u - K[:, 3] * st["sigma"]
        if cfg.quantizer_error_feedback > 0.0:
            if obs.shape[1] < 10:
                raise ValueError("quantizer_error_feedback needs the held Q(u) at obs[9]")
            q_err = np.where(started, obs[:, 9] - st["u_prev"], 0.0)
            u = u - cfg.quantizer_error_feedback * q_err
        lo, hi = -self.u_limit, self.u_limit
        if self.x3_limit is not None:  # current-limited drive (see the class docstring)
            back_emf = self.c * x[:, 1]
            lo = np.maximum(lo, back_emf - self.r * self.x3_limit)
            hi = np.minimum(hi, back_emf + self.r * self.x3_limit)
            hi = np.maximum(hi, lo)  # beyond the supply's reach (|c x2| > u_max + r x3_lim)
        sat = (u < lo) | (u > hi)
        u = np.clip(u, lo, hi)
        if cfg.integral:  # clamping anti-windup: no summation while u saturates
            st["sigma"][:] = np.where(sat, st["sigma"], st["sigma"] + self.dt * err[:, 0])
        st["q_prev"][:] = qr
        st["u_prev"][:] = u
        started[:] = True
        return u
