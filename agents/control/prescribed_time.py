"""A controller that keeps a settling time set in advance: the error shaped to vanish by T_j.

``kind: prescribed_time`` -- :class:`PrescribedTimeTracking` (configs/controller/prescribed_time.yaml)
    A time-base generator shapes the tracking error to reach 0 at T_b = ``base_fraction`` T_j
    (Becerra, Hernandez-Gonzalez, Basin, IEEE TCST 2018), the sampled feedback-linearising law
    of the oracle (:class:`~agents.control.oracle.DiscreteFeedbackLinearization`) tracks the
    shaped reference, and its closed-loop poles are scaled by the time-varying gain of Song,
    Wang, Holloway and Krstic (Automatica 83, 2017), capped and held from T_b on (a bounded
    variant valid over the whole time axis, as Ye and Song's). See the class docstring and
    docs/prescribed_time.md for each choice.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial

from agents.control._common import (
    ElectromechController,
    batch_obs,
    check_rho,
    float32_action,
)
from agents.control.oracle import DiscreteFeedbackLinearization, OracleConfig
from predef_env.config import ConfigError, _as_float, check_choice, check_positive, to_dict
from predef_env.config import from_dict as _config_from_dict

__all__ = ["PrescribedTimeConfig", "PrescribedTimeTracking", "PROFILES", "MIN_BASE_PERIODS",
           "shaping_profile", "time_varying_gain"]

# Smooth steps xi(tau) on [0, 1], xi(0) = 0, xi(1) = 1 (highest power last). "quintic" has
# xi' = xi'' = 0 at both ends (the shaped acceleration, hence the current, is continuous; its
# jerk jumps, i.e. u jumps, which a sampled drive does anyway) and the lowest peak
# acceleration of the polynomial C2 steps, max xi'' = 10/sqrt(3) = 5.77; "septic" also has
# xi''' = 0 at the ends (u continuous too), at a peak of 7.51. Bang-bang acceleration, the
# time-optimal shape, needs 4.
PROFILES: dict[str, Polynomial] = {
    "quintic": Polynomial([0, 0, 0, 10, -15, 6]),
    "septic": Polynomial([0, 0, 0, 0, 35, -84, 70, -20]),
}

# The shaping horizon T_b must span at least this many control periods: below it the sampled
# loop (its poles settle in about 8 periods at the default -60 1/s, dt = 0.01 s) cannot follow
# the shaped error, and T_j is not a setting the sampling allows.
MIN_BASE_PERIODS = 10


def shaping_profile(name: str, t: np.ndarray, t_base: float) -> np.ndarray:
    """1 - xi(t/T_b) and its first three time derivatives, (4, n) for times ``t`` (n,) in s.

    Zero (with its derivatives) from ``t >= t_base`` on; 1 before t = 0 is not used.
    """
    xi = PROFILES[name]
    tau = np.clip(np.asarray(t, dtype=float) / t_base, 0.0, 1.0)
    out = np.empty((4,) + tau.shape)
    out[0] = 1.0 - xi(tau)
    d = xi
    for j in range(1, 4):
        d = d.deriv()
        out[j] = -d(tau) / t_base**j
    out[:, tau >= 1.0] = 0.0
    return out


def time_varying_gain(t: np.ndarray, t_base: float, exponent: float, cap: float) -> np.ndarray:
    """mu(t) = min((T_b/(T_b - t))^h, cap) for t < T_b, cap from T_b on (Song et al.'s
    scaling function, bounded)."""
    t = np.asarray(t, dtype=float)
    with np.errstate(divide="ignore"):
        mu = (t_base / np.maximum(t_base - t, 0.0)) ** exponent
    return np.where(t < t_base, np.minimum(mu, cap), cap)


def _char_poly_rows(z: np.ndarray) -> np.ndarray:
    """Monic characteristic polynomials (n, m + 1), highest power first, with roots z (n, m)."""
    n, m = z.shape
    c = np.zeros((n, m + 1))
    c[:, 0] = 1.0
    for j in range(m):  # multiply by (x - z_j)
        c[:, 1:j + 2] = c[:, 1:j + 2] - z[:, j:j + 1] * c[:, 0:j + 1]
    return c


@dataclass
class PrescribedTimeConfig:
    """Design of :class:`PrescribedTimeTracking`.

    Attributes
    ----------
    predefined_time : T_j in s, or ``"env"`` (default): the environment's T_j, the one its
        metrics judge. T_b = base_fraction T_j must span ``MIN_BASE_PERIODS`` periods.
    base_fraction : T_b / T_j in (0, 1]: the shaped error is 0 at T_b; the margin to T_j
        absorbs the loop's own lag (quantizer, model error, current clamp).
    profile : the smooth step of the time-base generator (:data:`PROFILES`).
    gain_exponent : h of the time-varying gain mu(t) = (T_b/(T_b - t))^h (> 0).
    gain_cap : the gain's ceiling (>= 1; 1 turns the time-varying gain off); mu is held at
        it from T_b on, so the law after T_b is the fixed-gain oracle with poles cap x poles.
    tracking : the tracking law, an oracle controller config (keys of
        configs/controller/oracle.yaml: plant, poles, current_limit, ...), its poles the
        gain's base; dt and rho come from this config (the environment's).
    dt : control period in s (set from the environment by the rollout).
    rho : the quantizer's rho (set from the environment by the rollout); unused.
    """

    predefined_time: Any = "env"
    base_fraction: float = 0.9
    profile: str = "quintic"
    gain_exponent: float = 2.0
    gain_cap: float = 5.0
    tracking: Any = field(default_factory=dict)
    dt: float = 0.01
    rho: float | None = None

    def __post_init__(self) -> None:
        self.dt = check_positive("dt", self.dt)
        self.rho = check_rho(self.rho)
        self.base_fraction = _as_float("base_fraction", self.base_fraction)
        if not 0.0 < self.base_fraction <= 1.0:
            raise ConfigError(f"base_fraction must lie in (0, 1] (T_b / T_j), got "
                              f"{self.base_fraction!r}")
        check_choice("profile", self.profile, PROFILES)
        self.gain_exponent = check_positive("gain_exponent", self.gain_exponent)
        self.gain_cap = _as_float("gain_cap", self.gain_cap)
        if not self.gain_cap >= 1.0:
            raise ConfigError(f"gain_cap must be >= 1 (1: no time-varying gain), got "
                              f"{self.gain_cap!r}")
        if isinstance(self.tracking, OracleConfig):
            self.tracking = {k: v for k, v in self.tracking.to_dict().items()
                             if k not in ("kind", "dt", "rho")}
        if not isinstance(self.tracking, Mapping):
            raise ConfigError(f"tracking must be a mapping of oracle settings, got {self.tracking!r}")
        for key in ("kind", "dt", "rho"):
            if key in self.tracking:
                raise ConfigError(f"tracking.{key} is not set here (dt and rho are the "
                                  "controller's, from the environment)")
        self.tracking = dict(self.tracking)
        if self.tracking.get("discrete_poles") is not None:
            raise ConfigError("tracking.discrete_poles is not supported here: the time-varying "
                              "gain scales the continuous poles (tracking.poles, 1/s)")
        self.tracking_config()  # validate now
        if not (isinstance(self.predefined_time, str) and self.predefined_time == "env"):
            if isinstance(self.predefined_time, str):
                raise ConfigError("predefined_time must be a time in s (> 0) or 'env', got "
                                  f"{self.predefined_time!r}")
            self.predefined_time = self.check_tj(self.predefined_time)

    def check_tj(self, tj: Any, what: str = "predefined_time") -> float:
        """T_j as a float; ConfigError if T_b = base_fraction T_j spans fewer than
        :data:`MIN_BASE_PERIODS` control periods (what the sampling allows)."""
        tj = check_positive(what, tj)
        lowest = MIN_BASE_PERIODS * self.dt / self.base_fraction
        if tj < lowest * (1.0 - 1e-9):
            raise ConfigError(
                f"{what} (T_j) must be >= {lowest:.4g} s at dt = {self.dt:g} s: the shaping "
                f"horizon T_b = {self.base_fraction:g} T_j must span at least {MIN_BASE_PERIODS} "
                f"control periods; got {tj!r}")
        return tj

    def tracking_config(self) -> OracleConfig:
        """The oracle config of the tracking law (with this config's dt and rho)."""
        try:
            return OracleConfig.from_dict({**self.tracking, "dt": self.dt, "rho": self.rho})
        except ConfigError as exc:
            raise ConfigError(f"tracking: {exc}") from None

    @property
    def plant(self) -> Any:
        """The tracking law's plant spec (the model the controller designs with)."""
        return self.tracking_config().plant

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> PrescribedTimeConfig:
        return _config_from_dict(cls, dict(data or {}), "prescribed_time controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "prescribed_time", **to_dict(self)}


class PrescribedTimeTracking(ElectromechController):
    """Tracking y_r with the error brought into the band by a T_j set in advance.

    The paper's design promises settling by T_j but, as measured by ``predef sweep-tj``,
    settles in 0.3-0.9 s whatever T_j. This controller makes T_j the settling time: the
    worst T_s over the starts lies between 0.5 T_j and T_j. Choices, each adapted to this
    benchmark (tracking, the quantizer (12), sampling at dt):

    *Time-base generator (shaping).* At the episode's first sample the controller records
    the output error e_0 = x1(0) - y_r(0) and tracks the shaped reference
    y_d(t) = y_r(t) + e_0 (1 - xi(t/T_b)), T_b = ``base_fraction`` T_j, with the smooth step
    xi of ``profile`` (:data:`PROFILES`), y_d..y_d''' exactly (the flat inverse needs
    them). So |y - y_r| follows |e_0| (1 - xi) down to 0 at T_b: it enters the band
    |e| <= b when 1 - xi(tau) = b/|e_0|, at tau = 0.88 for |e_0| = 3 rad, b = 0.05 rad
    (quintic), and T_j sets T_s. Only the position error is shaped: the initial velocity
    and acceleration mismatch is removed by the tracking loop within ~0.1 s (shaping it
    over T_b would make the shaped error coast at the initial speed for T_b, a large
    excursion for long T_j).

    *Tracking law.* The oracle's sampled feedback linearisation
    (:class:`~agents.control.oracle.DiscreteFeedbackLinearization`, configured by
    ``tracking``): exact zero-order-hold model, gravity through its secant slope, poles of
    the sampled error loop placed every period, the quantizer's last error fed back, the
    drive's current clamp on the RL ids. Its model is nominal (``tracking.plant``): with
    +-30 % parameter errors the feed-forward is wrong and the time-varying gain is what
    brings the residual error down by T_b.

    *Time-varying gain (Song et al. 2017).* The error loop's continuous poles s_i are
    scaled by mu(t) = (T_b/(T_b - t))^h (``gain_exponent`` h), the scaling function of
    prescribed-time regulation, which grows without bound as t -> T_b. Sampling makes an
    unbounded gain meaningless (poles beyond ~ -1/dt are deadbeat at best, and the
    quantizer error is amplified), so mu is capped at ``gain_cap`` and held there from T_b
    on: after T_b the law is the fixed-gain oracle with poles ``gain_cap`` s_i, valid over
    the whole time axis. The sampled poles are z_i = exp(mu s_i dt).

    *Time.* The controller counts its own periods since the episode start (the
    observation's time entry is not read, as for every controller here); ``episode_start``
    restarts the count.

    *Safe input.* A non-finite command (a non-finite observation) is replaced by
    u = c x2, v = K_B x2, the voltage that drives the current to 0 (0 V where x2 is not
    finite); :attr:`solver_stats` counts such periods (``safe_input_steps``) beside the
    ``control_steps`` (rows x periods) over the controller's life, and ``evaluate`` and
    ``montecarlo`` copy it into their summaries as they do the MPC's.

    T_j below ``MIN_BASE_PERIODS`` dt / base_fraction is refused (ConfigError).
    """

    kind = "prescribed_time"
    state_shapes = {"k": (), "e0": ()}

    def __init__(self, config: PrescribedTimeConfig | Mapping[str, Any] | None = None,
                 env: Any = None):
        if not isinstance(config, PrescribedTimeConfig):
            config = PrescribedTimeConfig.from_dict(config)
        self.config = cfg = config
        self.tracker = DiscreteFeedbackLinearization(cfg.tracking_config(), env)
        self.plant = self.tracker.plant
        self.dt = cfg.dt
        if cfg.predefined_time == "env":
            base = getattr(env, "unwrapped", env)
            tj = getattr(base, "T", None)
            if tj is None:
                raise ConfigError("predefined_time 'env' needs the environment (its T_j); "
                                  "give T_j in s without one")
            self.T_j = cfg.check_tj(tj, "the environment's predefined_time")
        else:
            self.T_j = float(cfg.predefined_time)
        self.T_b = cfg.base_fraction * self.T_j
        self.base_poles = np.asarray(self.tracker.config.poles, dtype=float)
        self.solver_stats = {"control_steps": 0, "safe_input_steps": 0}
        self._init_state()

    def reset(self, seed: int | None = None) -> None:
        """Forget every row's episode (deterministic; seed ignored); ``solver_stats`` is kept."""
        self._init_state()
        self.tracker.reset(seed)

    def gain(self, t: np.ndarray) -> np.ndarray:
        """mu(t) (:func:`time_varying_gain`) for times t since the episode start (s)."""
        cfg = self.config
        return time_varying_gain(t, self.T_b, cfg.gain_exponent, cfg.gain_cap)

    def shaped_reference(self, yr: np.ndarray, e0: np.ndarray, t: np.ndarray) -> np.ndarray:
        """y_d..y_d''' (n, 4) = y_r..y_r''' + e_0 d^j/dt^j (1 - xi(t/T_b))."""
        shape = shaping_profile(self.config.profile, t, self.T_b)  # (4, n)
        return yr + e0[:, None] * shape.T

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """u for an observation (obs_dim,) -> action (1,), or (n, obs_dim) -> (n, 1).

        Reads x = obs[0:3], y_r..y_r''' = obs[3:7] and (quantizer error feedback of the
        tracking law) the held Q(u_{k-1}) = obs[9].
        """
        obs, single = batch_obs(observation, 3)
        st = self._rows(obs.shape[0], episode_start)
        yr = obs[:, 3:7]
        first = ~st["started"]
        st["e0"][:] = np.where(first, obs[:, 0] - yr[:, 0], st["e0"])
        t = st["k"] * self.dt
        yd = self.shaped_reference(yr, st["e0"], t)
        z = np.exp(self.gain(t)[:, None] * self.base_poles[None, :] * self.dt)
        with np.errstate(invalid="ignore", over="ignore"):
            u = self.tracker.command(obs, yd, episode_start, _char_poly_rows(z))
        bad = ~np.isfinite(u)
        if bad.any():
            safe = self.tracker.c * obs[:, 1]
            u = np.where(bad, np.where(np.isfinite(safe), safe, 0.0), u)
            self.solver_stats["safe_input_steps"] += int(bad.sum())
        self.solver_stats["control_steps"] += obs.shape[0]
        st["k"] += 1.0
        st["started"][:] = True
        return float32_action(u, single), state

