"""Controllers to compare the paper's design against, behind the same :class:`~agents.policy.Policy`.

Three baselines, each built by :func:`make_baseline` from a controller YAML whose ``kind`` is
not ``predefined_time`` (``agents.experiments.rollout.make_controller`` dispatches here):

``kind: classical`` -- :class:`ClassicalBackstepping` (configs/controller/classical.yaml)
    The paper's adaptive neural backstepping with the predefined-time terms removed: the
    infinite-time design the paper improves on. Same virtual controls and networks as
    :class:`~agents.control.backstepping.PredefinedTimeBackstepping` (it *is* that class, with the
    per-step coefficients of its law replaced)::

        chi_1 = x_1 - y_r,  chi_s = x_s - nu_{s-1}
        Gamma_s = chi_s / (2 a_s^2) eta^_s Phi_s^T Phi_s
        zeta_s  = Gamma_s + k_s chi_s                       (no sig^(1+-2p), no epsilon switch)
        nu_s    = -chi_s zeta_s^2 / sqrt(chi_s^2 zeta_s^2 + d_s^2)            (s < m)
        u       = -chi_m zeta_m^2 / ((1 - kappa) sqrt(chi_m^2 zeta_m^2 + d_m^2))
        eta^_s' = lambda_s chi_s^2 / (2 a_s^2) Phi_s^T Phi_s - sigma_s eta^_s   (Remark 6)

    k_s (1/s) are linear gains, sigma_s (1/s) the sigma-modification of Remark 6.

``kind: pid`` -- :class:`CascadedPID` (configs/controller/pid.yaml)
    The engineering baseline: three nested discrete PID loops at the control period dt,
    position -> velocity reference (with y_r' feed-forward), velocity -> x3 = I/M reference
    (with the gravity feed-forward (N/M) sin x1 of a *nominal* preset), x3 -> u. Clamping
    anti-windup on every loop. Tuning: see :class:`PIDConfig` and the YAML.

``kind: oracle`` -- :class:`DiscreteFeedbackLinearization` (configs/controller/oracle.yaml)
    The best-achievable reference row: exact-model feedback linearisation designed for the
    sampled plant (zero-order hold at dt; poles of the sampled error loop at z = exp(s dt)),
    see that class. It knows the plant's parameters (a preset name in its config), reads
    y_r..y_r^(3) from the observation and, with ``quantizer_error_feedback`` (on in the
    YAML), the held Q(u) of the last period to cancel its quantization error.

Left out: the Figure 3 comparator, the predefined-time fuzzy controller of Zhang, Chadli,
Xiang, "Predefined-Time Adaptive Fuzzy Control for a Class of Nonlinear Systems with Output
Hysteresis", IEEE TFS 31(8), 2522-2531, 2023 (ref. [45] of Zhang & Yu). Zhang & Yu do not
restate its law, and no public source of it was available to this project (a search of the
stored public pages and documentation found only the citation), so it cannot be implemented
faithfully; an invented approximation would misrepresent the comparison.

Every controller here reads only the raw observation (``obs[0:m]`` = x, ``obs[m:2m+1]`` =
y_r..y_r^(m), ``obs[2m+3]`` = held Q; never the time entry) and its own state, and steps N
closed loops together when ``predict`` gets an (N, obs_dim) batch (one row per closed loop;
``episode_start`` resets flagged rows). Units as in the environment: x1 rad, x2 rad/s,
x3 = I/M rad/s^2, u rad/s^3, t and dt in s.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from agents.control.backstepping import (
    BacksteppingConfig,
    PredefinedTimeBackstepping,
    _float_tuple,
)
from agents.control.rbf import RBFGrid
from predef_env.config import (
    ConfigError,
    _as_float,
    check_choice,
    check_nonnegative,
    check_open_interval,
    check_positive,
    reject_unknown,
    to_dict,
)
from predef_env.config import from_dict as _config_from_dict
from predef_env.plant import ElectromechanicalPlant, make_plant

__all__ = [
    "ClassicalConfig",
    "ClassicalBackstepping",
    "LoopGains",
    "PIDConfig",
    "CascadedPID",
    "OracleConfig",
    "DiscreteFeedbackLinearization",
    "BASELINE_KINDS",
    "make_baseline",
]

_F32_MAX = float(np.finfo(np.float32).max)


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return value


def _check_rho(value: Any) -> float | None:
    return None if value is None else check_open_interval("rho", value, 0.0, 1.0)


def _electromech(spec: Any, env: Any, who: str) -> ElectromechanicalPlant:
    """The nominal plant a model-based baseline designs with.

    ``spec`` is a preset name, a mapping of overrides (as for the environment's ``plant``), or
    ``"env"``: the environment's nominal plant (needs ``env``).
    """
    if isinstance(spec, str) and spec == "env":
        if env is None:
            raise ConfigError(f"{who}: plant 'env' needs the environment (make_baseline(..., env))")
        base = getattr(env, "unwrapped", env)
        plant = getattr(base, "_nominal_plant", getattr(base, "plant", None))
    else:
        plant = make_plant(spec)
    if not isinstance(plant, ElectromechanicalPlant):
        raise ConfigError(f"{who}: plant must be the electromechanical plant (a preset name, a "
                          f"mapping of overrides or 'env'), got {spec!r}")
    return plant


def _env_u_max(env: Any) -> float:
    """The environment's action bound u_max (rad/s^3), inf without an environment."""
    base = getattr(env, "unwrapped", env)
    return float(getattr(base, "u_max", math.inf)) if base is not None else math.inf


def _batch_obs(observation: Any, m: int) -> tuple[np.ndarray, bool]:
    """Observation as (n, obs_dim) float64 and whether it came unbatched."""
    obs = np.asarray(observation, dtype=float)
    if obs.ndim not in (1, 2) or obs.shape[-1] < 2 * m + 1:
        raise ValueError(f"observation must have shape (obs_dim,) or (n_envs, obs_dim) with "
                         f"obs_dim >= {2 * m + 1}, got {obs.shape}")
    return (obs[None, :], True) if obs.ndim == 1 else (obs, False)


def _action(u: np.ndarray, single: bool) -> np.ndarray:
    """float32 action (1,) or (n, 1), clipped to the finite float32 range."""
    a = np.clip(np.nan_to_num(u, nan=0.0), -_F32_MAX, _F32_MAX).astype(np.float32).reshape(-1, 1)
    return a[0] if single else a


class _StatefulBatch:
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


# ===========================================================================================
# 1. Classical adaptive neural backstepping (infinite-time design, Remark 6)
# ===========================================================================================
@dataclass
class ClassicalConfig:
    """Design parameters of :class:`ClassicalBackstepping`; YAML key ``lambda`` for :attr:`lam`.

    Attributes
    ----------
    m : order of the strict-feedback system (11).
    k : linear gains k_s of zeta_s = Gamma_s + k_s chi_s (1/s), length m, > 0.
    sigma : sigma-modification sigma_s of eta^_s' (Remark 6), 1/s, length m, > 0.
    a, d, lam, eta_hat0, rbf, x1_includes_eta, eta_scheme, reference : as in
        :class:`~agents.control.backstepping.BacksteppingConfig` (the paper's values by default).
    rho : quantization density (sets kappa in u), set from the environment by the rollout.
    dt : control period in s (set from the environment by the rollout).

    Default gains: k_s = tau1/2^(1+p) + tau2/2^(1-p) = 2.39 1/s, the paper's two power
    terms at |chi_s| = 1 (p = 0.07, T_j = 20 s), and sigma_s = tau2 = pi/(p T_j) = 2.24 1/s,
    the paper's linear decay rate: the classical law is then the paper's law with only the
    predefined-time (fractional-power) terms removed.
    """

    m: int = 3
    k: tuple[float, ...] = (2.39, 2.39, 2.39)
    sigma: tuple[float, ...] = (2.244, 2.244, 2.244)
    a: tuple[float, ...] = (1.0, 2.0, 2.0)
    d: tuple[float, ...] = (0.001, 0.01, 0.01)
    lam: tuple[float, ...] = (1.0, 0.07, 0.01)
    eta_hat0: tuple[float, ...] = (4.0, 2.0, 3.0)
    rho: float | None = 0.96
    rbf: RBFGrid = field(default_factory=RBFGrid)
    dt: float = 0.01
    reference: Any = None
    x1_includes_eta: bool = False
    eta_scheme: str = "semi_implicit"

    def __post_init__(self) -> None:
        m = self.m
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
            raise ConfigError(f"m must be an integer >= 1 (allowed range [1, inf)), got {m!r}")
        self.m = m = int(m)
        self.k = _float_tuple("k", self.k, m, check_positive)
        self.sigma = _float_tuple("sigma", self.sigma, m, check_positive)
        if isinstance(self.rbf, Mapping):
            self.rbf = _config_from_dict(RBFGrid, self.rbf, "rbf")
        # Everything shared with the paper's controller is validated by its config.
        self.backstepping_config()

    def backstepping_config(self) -> BacksteppingConfig:
        """The paper-controller config with the shared fields (p, T_j unused placeholders)."""
        return BacksteppingConfig(m=self.m, a=self.a, d=self.d, lam=self.lam,
                                  eta_hat0=self.eta_hat0, rho=self.rho, rbf=self.rbf, dt=self.dt,
                                  reference=self.reference, x1_includes_eta=self.x1_includes_eta,
                                  eta_scheme=self.eta_scheme)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ClassicalConfig:
        """Build from a mapping (YAML key ``lambda``); unknown keys are a ConfigError."""
        data = dict(data or {})
        allowed = ["lambda" if f.name == "lam" else f.name for f in dataclasses.fields(cls)]
        reject_unknown("classical controller config", data, allowed)
        if "lambda" in data:
            data["lam"] = data.pop("lambda")
        return _config_from_dict(cls, data, "classical controller config")

    def to_dict(self) -> dict[str, Any]:
        out = {("lambda" if f.name == "lam" else f.name): to_dict(getattr(self, f.name))
               for f in dataclasses.fields(self)}
        return {"kind": "classical", **out}


class ClassicalBackstepping(PredefinedTimeBackstepping):
    """Adaptive neural backstepping with linear gains and the Remark 6 adaptive law.

    A :class:`~agents.control.backstepping.PredefinedTimeBackstepping` whose per-step coefficients are
    replaced: the exponents 1 +- 2p become 1, the two power-term gains become (k_s, 0), the
    epsilon switch is off (a linear term has no singularity at chi = 0, Remark 5), and
    eta^_s' loses its eta^^(1+2p) term and decays at sigma_s instead of tau2. Networks,
    chi_s/nu_s/u, the batched law, the eta^ update schemes and the Policy interface are the
    paper controller's code.
    """

    def __init__(self, config: ClassicalConfig | Mapping[str, Any] | None = None):
        if not isinstance(config, ClassicalConfig):
            config = ClassicalConfig.from_dict(config)
        super().__init__(config.backstepping_config())
        self.config = config  # type: ignore[assignment]
        m = self.m
        self.tau1 = self.tau2 = 0.0  # no predefined-time terms
        self._e1 = self._e2 = 1.0
        self._k1s = tuple(config.k)
        self._k2s = (0.0,) * m
        self._k3 = (0.0,) * m
        self._sig = tuple(config.sigma)
        self._switch = (False,) * m

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> ClassicalBackstepping:
        return cls(ClassicalConfig.from_dict(data))

    @classmethod
    def from_config(cls, path: Any) -> ClassicalBackstepping:
        from predef_env.config import load_yaml

        data = load_yaml(path)
        data.pop("kind", None)
        return cls.from_dict(data)


# ===========================================================================================
# 2. Cascaded PID with gravity feed-forward
# ===========================================================================================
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
            _check_bool(name, getattr(self, name))
        self.dt = check_positive("dt", self.dt)
        self.rho = _check_rho(self.rho)
        if not (isinstance(self.plant, str) and self.plant == "env"):
            _electromech(self.plant, None, "pid")  # validate now

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> PIDConfig:
        return _config_from_dict(cls, dict(data or {}), "pid controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "pid", **to_dict(self)}


class CascadedPID(_StatefulBatch):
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

    state_shapes = {"integral": (3,), "deriv": (3,), "prev": (3,)}

    def __init__(self, config: PIDConfig | Mapping[str, Any] | None = None, env: Any = None):
        if not isinstance(config, PIDConfig):
            config = PIDConfig.from_dict(config)
        self.config = cfg = config
        self.plant = _electromech(cfg.plant, env, "pid")
        self.n_over_m = self.plant.params.N / self.plant.params.M
        self.dt = cfg.dt
        # The innermost limit never exceeds the environment's action bound, so the env does not
        # clip behind the anti-windup's back.
        current = dataclasses.replace(cfg.current, limit=min(cfg.current.limit, _env_u_max(env)))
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
        pl = self.plant if plant is None else _electromech(plant, None, "pid")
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
        obs, single = _batch_obs(observation, 3)
        st = self._rows(obs.shape[0], episode_start)
        x1, x2, x3, yr, yr1 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3], obs[:, 4]
        cfg = self.config
        v_ref = self._loop(0, yr - x1, x1, yr1 if cfg.velocity_feedforward else 0.0, st)
        grav = self.n_over_m * np.sin(x1) if cfg.gravity_feedforward else 0.0
        a_ref = self._loop(1, v_ref - x2, x2, grav, st)
        u = self._loop(2, a_ref - x3, x3, 0.0, st)
        st["started"][:] = True
        return _action(u, single), state


# ===========================================================================================
# 3. Model-based oracle: discrete-time exact feedback linearisation
# ===========================================================================================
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

        _check_bool("integral", self.integral)
        n = 4 if self.integral else 3
        if self.discrete_poles is None:
            self.poles = poles("poles", self.poles, neg)
        else:  # poles is then unused
            self.discrete_poles = poles("discrete_poles", self.discrete_poles, inside)
        _check_bool("slope_feedforward", self.slope_feedforward)
        self.quantizer_error_feedback = _as_float("quantizer_error_feedback",
                                                  self.quantizer_error_feedback)
        if not 0.0 <= self.quantizer_error_feedback <= 1.0:
            raise ConfigError("quantizer_error_feedback must lie in [0, 1], got "
                              f"{self.quantizer_error_feedback!r}")
        self.u_limit = check_positive("u_limit", self.u_limit)
        self.dt = check_positive("dt", self.dt)
        self.rho = _check_rho(self.rho)
        if not (isinstance(self.plant, str) and self.plant == "env"):
            _electromech(self.plant, None, "oracle")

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


class DiscreteFeedbackLinearization(_StatefulBatch):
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
    """

    state_shapes = {"q_prev": (), "u_prev": (), "sigma": ()}

    def __init__(self, config: OracleConfig | Mapping[str, Any] | None = None, env: Any = None):
        if not isinstance(config, OracleConfig):
            config = OracleConfig.from_dict(config)
        self.config = cfg = config
        self.plant = _electromech(cfg.plant, env, "oracle")
        p = self.plant.params
        self.a, self.b = p.N / p.M, p.B / p.M
        self.c, self.r = p.K_B / (p.M * p.L), p.c_R
        self.dt = dt = cfg.dt
        # Never above the env's action bound: the env then never clips, and Q(u) - u in the
        # quantizer error feedback is the quantization error alone (bounded by Lemma 7).
        self.u_limit = min(cfg.u_limit, _env_u_max(env))
        A = np.array([[0.0, 1.0, 0.0], [0.0, -self.b, 1.0], [0.0, -self.c, -self.r]])
        self.A = A
        # One exponential gives Ad, Bd (held q), Gd (held w), Bd1 (q ramping as s).
        big = np.zeros((6, 6))
        big[:3, :3] = A
        big[2, 3] = 1.0  # q
        big[1, 4] = 1.0  # w
        big[3, 5] = 1.0  # q' : q(s) = q0 + s q'
        E = scipy.linalg.expm(big * dt)
        self.Ad, self.Bd, self.Gd, self.Bd1 = E[:3, :3], E[:3, 3], E[:3, 4], E[:3, 5]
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

    def gains(self, x: np.ndarray, xr: np.ndarray) -> np.ndarray:
        """K_k (n, 3 or 4) placing the poles of the sampled error loop at z_poles (Ackermann).

        The error model is (A_k, Bd) (see the class docstring), augmented with the error sum
        sigma_{k+1} = sigma_k + dt eps1_k when ``integral`` is on.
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
        # Controllability columns A^i B and phi(A) = sum_i c_i A^i (c_nz = 1), in one pass.
        cols, power = [], np.broadcast_to(np.eye(nz), Ak.shape)
        phi = self.char_poly[nz] * power
        for i in range(1, nz + 1):
            cols.append(power @ B)
            power = power @ Ak
            phi = phi + self.char_poly[nz - i] * power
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
        cfg = self.config
        obs, single = _batch_obs(observation, 3)
        st = self._rows(obs.shape[0], episode_start)
        started = st["started"]
        x, yr = obs[:, 0:3], obs[:, 3:7]
        xr, qr = self.reference_state(yr)
        slope = np.where(started, (qr - st["q_prev"]) / self.dt, 0.0)
        q_ff = qr + self.beta * slope
        err = x - xr
        K = self.gains(x, xr)
        u = q_ff - np.einsum("ni,ni->n", K[:, :3], err)
        if cfg.integral:
            u = u - K[:, 3] * st["sigma"]
        if cfg.quantizer_error_feedback > 0.0:
            if obs.shape[1] < 10:
                raise ValueError("quantizer_error_feedback needs the held Q(u) at obs[9]")
            q_err = np.where(started, obs[:, 9] - st["u_prev"], 0.0)
            u = u - cfg.quantizer_error_feedback * q_err
        sat = np.abs(u) > self.u_limit
        u = np.clip(u, -self.u_limit, self.u_limit)
        if cfg.integral:  # clamping anti-windup: no summation while u saturates
            st["sigma"][:] = np.where(sat, st["sigma"], st["sigma"] + self.dt * err[:, 0])
        st["q_prev"][:] = qr
        st["u_prev"][:] = u
        started[:] = True
        return _action(u, single), state


# ===========================================================================================
# Factory
# ===========================================================================================
BASELINE_KINDS = ("classical", "pid", "oracle")


def make_baseline(kind: str, data: Mapping[str, Any] | None, env: Any = None):
    """Build the baseline ``kind`` from its config mapping (without the ``kind`` key).

    ``data`` usually comes from a controller YAML with ``dt`` and ``rho`` set from the
    environment (agents.experiments.rollout). Unknown keys raise :class:`ConfigError` naming the key. With
    ``env``, the controller's order is checked against the plant's, and a model-based
    baseline whose nominal plant differs from the environment's warns (model mismatch).
    """
    check_choice("controller kind", kind, ("predefined_time",) + BASELINE_KINDS)
    data = dict(data or {})
    data.pop("kind", None)
    base = getattr(env, "unwrapped", env) if env is not None else None
    order = getattr(base, "order", None)
    if kind == "predefined_time":
        return PredefinedTimeBackstepping.from_dict(data)
    if kind == "classical":
        ctrl = ClassicalBackstepping.from_dict(data)
        if order is not None and ctrl.m != order:
            raise ConfigError(f"classical controller: m = {ctrl.m} but the plant has order {order}")
        return ctrl
    if order is not None and order != 3:
        raise ConfigError(f"{kind} controller needs the order-3 electromechanical plant, got "
                          f"order {order}")
    cls = CascadedPID if kind == "pid" else DiscreteFeedbackLinearization
    ctrl = cls(data, env=env)
    nominal = getattr(base, "_nominal_plant", None)
    if isinstance(nominal, ElectromechanicalPlant) and nominal.params != ctrl.plant.params:
        warnings.warn(f"{kind} controller designed for plant {ctrl.config.plant!r}, but the "
                      f"environment simulates preset {nominal.preset!r} with other parameters "
                      "(model mismatch)", stacklevel=2)
    return ctrl
