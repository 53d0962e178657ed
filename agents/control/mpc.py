"""Model predictive control with the drive's limits as constraints.

``kind: mpc`` -- :class:`MPCController` (configs/controller/mpc.yaml), config :class:`MPCConfig`
    A linear time-varying MPC on the nominal sampled plant, solved as a condensed QP every
    control period (:mod:`agents.control.mpc_qp`): tracking y_r over a horizon of N periods,
    the voltage as a hard input bound, the current and the speed as soft constraints, the
    quantizer as an input error it pre-compensates. The QP solver is a CasADi ``conic``
    plugin (DAQP by default; the ``control`` extra); a solver failure falls back to a safe
    input and is counted (:attr:`MPCController.solver_stats`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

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
    float_tuple,
    sampled_model,
)
from agents.control.mpc_qp import QP_SOLVERS, U_REF, QPBuilder, QPSolver
from agents.control.oracle import DiscreteFeedbackLinearization, OracleConfig
from predef_env.config import (
    ConfigError,
    _as_float,
    check_choice,
    check_int,
    check_nonnegative,
    check_positive,
    to_dict,
)
from predef_env.config import from_dict as _config_from_dict

__all__ = ["MPCConfig", "MPCController", "MAX_HORIZON"]

MAX_HORIZON = 200  # periods; the condensed QP grows as N^2 (2 s at dt = 0.01)


@dataclass
class MPCConfig:
    """Design of :class:`MPCController` (configs/controller/mpc.yaml says why each default).

    Attributes:
        plant: the prediction model: a preset name, a mapping of overrides, or "env" (the
            environment's nominal plant).
        horizon: N, the prediction horizon in control periods (an integer in [1, 200]).
        weights: W, stage weights of the (x1, x2, x3) tracking errors (rad, rad/s, rad/s^2),
            >= 0 each, the first > 0.
        input_weight: rho > 0, weight of ((q - q_ff)/U_REF)^2 per period (q_ff: the
            reference's flat-inverse input, U_REF = 1e4 rad/s^3).
        terminal_cost: weight the last predicted error with the discrete Riccati solution of
            the error model (then, while no constraint is active, the MPC is the
            infinite-horizon LQR); false: with W like the other stages.
        soft_penalty: (c1 > 0, c2 >= 0), the linear and quadratic cost of a slack (the
            fraction by which a predicted current or speed exceeds its limit); c1 large makes
            the penalty exact (no slack while the limit can be kept).
        current_limit: ``"auto"`` (the environment's hard current limit where it monitors one,
            times ``current_margin``, derated by 1 - f for a parameter randomisation of +-f),
            ``"off"``, or a current in A.
        current_margin: the fraction (0, 1] of the hard current limit kept to (``auto``).
        speed_limit: ``"auto"`` (the environment's speed limit times ``speed_margin`` where it
            monitors one), ``"off"``, or a speed in rad/s.
        speed_margin: the fraction (0, 1] of the hard speed limit kept to (``auto``).
        voltage_margin: the fraction (0, 1] of the supply the input may use where the
            environment monitors the limits (the RL ids): the monitor charges a soft degree
            from 90 % of each limit on, so 0.9 keeps the voltage out of it.
        quantizer_error_feedback: g in [0, 1]: the command is the planned input minus g times
            the last period's quantization error Q(u_{k-1}) - u_{k-1} (obs[9]).
        u_limit: the input bound (rad/s^3), capped at the environment's supply u_max.
        solver: the CasADi QP plugin, one of ``daqp``, ``qpoases``, ``osqp``, ``qrqp``.
        qp_max_iter: the solver's iteration limit (an integer >= 1); a QP that needs more
            counts as a solver failure (the safe input is applied).
        screen_unconstrained: take a row's unconstrained optimum without calling the solver
            when it meets every constraint (it is then the QP's solution); false solves every
            QP (for checking; same inputs to the solver's tolerance).
        dt: control period in s (set from the environment by the rollout).
        rho: accepted for interface uniformity (the rollout passes the env's); unused.
    """

    plant: Any = "env"
    horizon: int = 12
    weights: tuple[float, ...] = (1.0e4, 1.0, 1.0e-4)
    input_weight: float = 10.0
    terminal_cost: bool = True
    soft_penalty: tuple[float, ...] = (1.0e6, 1.0e6)
    current_limit: Any = "auto"
    current_margin: float = 0.85
    speed_limit: Any = "auto"
    speed_margin: float = 0.9
    voltage_margin: float = 0.9
    quantizer_error_feedback: float = 1.0
    u_limit: float = 1e6
    solver: str = "daqp"
    qp_max_iter: int = 1000
    screen_unconstrained: bool = True
    dt: float = 0.01
    rho: float | None = None

    def __post_init__(self) -> None:
        self.horizon = check_int("horizon", self.horizon)
        if not 1 <= self.horizon <= MAX_HORIZON:
            raise ConfigError(f"horizon must be an integer in [1, {MAX_HORIZON}] (control "
                              f"periods), got {self.horizon!r}")

        def nonneg(name: str, v: Any) -> float:
            return check_nonnegative(name, _as_float(name, v))

        self.weights = float_tuple("weights", self.weights, 3, nonneg)
        if not self.weights[0] > 0.0:
            raise ConfigError(f"weights[0] (the position error's) must be > 0, got {self.weights[0]!r}")
        self.input_weight = check_positive("input_weight", self.input_weight)
        check_bool("terminal_cost", self.terminal_cost)
        self.soft_penalty = float_tuple("soft_penalty", self.soft_penalty, 2, nonneg)
        if not self.soft_penalty[0] > 0.0:
            raise ConfigError(f"soft_penalty[0] (the linear cost of a slack) must be > 0, got "
                              f"{self.soft_penalty[0]!r}")
        self.current_limit = check_current_limit(self.current_limit)
        self.current_margin = check_current_margin(self.current_margin)
        self.speed_limit = _check_speed_limit(self.speed_limit)
        self.speed_margin = check_current_margin(self.speed_margin, "speed_margin")
        self.voltage_margin = check_current_margin(self.voltage_margin, "voltage_margin")
        g = _as_float("quantizer_error_feedback", self.quantizer_error_feedback)
        if not 0.0 <= g <= 1.0:
            raise ConfigError(f"quantizer_error_feedback must lie in [0, 1], got {g!r}")
        self.quantizer_error_feedback = g
        self.u_limit = check_positive("u_limit", self.u_limit)
        self.solver = check_choice("solver", self.solver, QP_SOLVERS)
        self.qp_max_iter = check_int("qp_max_iter", self.qp_max_iter, 1)
        check_bool("screen_unconstrained", self.screen_unconstrained)
        self.dt = check_positive("dt", self.dt)
        self.rho = check_rho(self.rho)
        if not (isinstance(self.plant, str) and self.plant == "env"):
            electromech_plant(self.plant, None, "mpc")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> MPCConfig:
        return _config_from_dict(cls, dict(data or {}), "mpc controller config")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "mpc", **to_dict(self)}


def _check_speed_limit(value: Any) -> str | float:
    """``"auto"``, ``"off"`` or a speed in rad/s (> 0); else a ConfigError naming speed_limit."""
    if isinstance(value, str) and value in ("auto", "off"):
        return value
    if isinstance(value, (str, bool)) or value is None:
        raise ConfigError(f"speed_limit must be 'auto', 'off' or a speed in rad/s (> 0), got {value!r}")
    return check_positive("speed_limit", value)


def _monitored(env: Any) -> Any:
    """The environment's constraint config where it monitors the limits, else None."""
    cfg = getattr(getattr(env, "unwrapped", env), "config", None)
    if cfg is None or getattr(cfg, "constraint_mode", "off") == "off":
        return None
    return cfg.constraints


class MPCController(ElectromechController):
    """Linear time-varying MPC of the sampled nominal plant, one condensed QP per period.

    *Model and QP*: :mod:`agents.control.mpc_qp` (the nominal plant of
    :func:`~agents.control._common.sampled_model`, linearised each period about the
    trajectory of the previous plan shifted by one period; the first plan is the
    reference's). The input the QP decides is the applied (quantized) input q.

    *Reference over the horizon*: the observation holds y_r..y_r''' at t_k only (no
    controller reads the time), so y_r(t_k + s) is its third-order Taylor polynomial in s
    (error y_r'''' s^4/24: 9e-6 rad at s = 0.12 s for sin t) and x_r, q_r follow from the
    flat inverse of :meth:`DiscreteFeedbackLinearization.reference_state`; the held
    feed-forward is q_ff,k = q_r,k + beta (q_r,k+1 - q_r,k)/dt, the oracle's slope correction.

    *Constraints*: voltage hard (|u| <= u_lim, the supply u_max = v0_max/(M L)); current
    |I| = M |x3| and speed |x2| soft at the sampling instants (the current relaxes
    monotonically within a period: L/R = 5 ms < dt), at ``current_margin`` / ``speed_margin``
    of the environment's hard limits (``auto``; the current also derated by 1 - f under a
    parameter randomisation of +-f, as the oracle's drive).

    *Quantizer as an input error*: the plant receives Q(u) = u + e with |e| <= kappa |u| +
    u_min (Lemma 7); the QP plans q and the command is u_k = q_k - g e_{k-1}, e_{k-1} =
    Q(u_{k-1}) - u_{k-1} read from the held Q in the observation (obs[9]), so the applied
    input is q_k + e_k - g e_{k-1}: first-order noise shaping, as the oracle's
    ``quantizer_error_feedback``. The margins cover what is left (e moves x3 by at most
    Bd_3 kappa u_max = 1.3 rad/s^2 = 0.08 A in a period on dawson1994).

    *Safe input*: when the solver fails (reports failure, raises, or returns a non-finite
    point), the row gets the oracle's law (:class:`DiscreteFeedbackLinearization`,
    configs/controller/oracle.yaml's poles) clamped to the current-limited window
    c x2 +- r I_lim/M (and the supply) with this controller's I_lim; it is counted in
    :attr:`solver_stats` and the next period plans afresh from the reference. The oracle is
    called from a fresh start (its only state is the previous q_r of its slope feed-forward,
    left out here), so it needs no bookkeeping between failures.

    ``solver_stats`` counts, over the controller's life (not reset per episode): the
    control steps (rows x periods), those solved in closed form (unconstrained optimum
    feasible), the QP solves, the solver failures and the steps that used the safe input.
    """

    kind = "mpc"

    def __init__(self, config: MPCConfig | Mapping[str, Any] | None = None, env: Any = None):
        if not isinstance(config, MPCConfig):
            config = MPCConfig.from_dict(config)
        self.config = cfg = config
        self.plant = electromech_plant(cfg.plant, env, "mpc")
        self.dt = cfg.dt
        self.model = sm = sampled_model(self.plant, cfg.dt)
        limits = _monitored(env)
        self.u_limit = min(cfg.u_limit, env_u_max(env) * (1.0 if limits is None else cfg.voltage_margin))
        self.i_limit = current_limit_amps(cfg.current_limit, cfg.current_margin, env)
        self.x3_limit = None if self.i_limit is None else self.i_limit / sm.M
        if cfg.speed_limit == "auto":
            self.x2_limit = None if limits is None else cfg.speed_margin * limits.speed_limit
        else:
            self.x2_limit = None if cfg.speed_limit == "off" else float(cfg.speed_limit)
        # the safe input (and the flat inverse of the reference): the oracle's law with this
        # controller's current limit; its quantizer compensation is this controller's
        self.safe = DiscreteFeedbackLinearization(OracleConfig(
            plant=cfg.plant, current_limit="off" if self.i_limit is None else self.i_limit,
            quantizer_error_feedback=0.0, u_limit=self.u_limit, dt=cfg.dt), env)
        self.weights = np.array(cfg.weights)
        self.terminal = self._terminal_weight() if cfg.terminal_cost else np.diag(self.weights)
        N = cfg.horizon
        self.state_shapes = {"plan": (N,), "u_prev": ()}
        self.qp = QPBuilder(self.model, N, self.weights, self.terminal, cfg.input_weight,
                            self.u_limit, self.x3_limit, self.x2_limit, cfg.soft_penalty)
        self.qp_solver = QPSolver(cfg.solver, N + self.qp.n_slack, self.qp.n_con, cfg.qp_max_iter)
        # Taylor coefficients s^j / j! of y_r(t + k dt), k = 0..N (N+1, 4)
        s = np.arange(N + 1)[:, None] * cfg.dt
        self._taylor = s ** np.arange(4) / np.array([math.factorial(j) for j in range(4)])
        self.solver_stats = {"solver": cfg.solver, "control_steps": 0, "unconstrained_optimum": 0,
                             "qp_solves": 0, "qp_failures": 0, "safe_input_steps": 0}
        self._init_state()

    def _terminal_weight(self) -> np.ndarray:
        """P of the discrete Riccati equation of the error model linearised at x1 = 0.

        Gravity enters the sampled model only through Gd (~dt e2), so one P serves every
        reference: the Riccati solutions over the slope J in [-a, a] differ from it by at
        most 3 % (dawson1994, the shipped weights)."""
        sm = self.model
        A = sm.Ad + np.outer(sm.Gd, [1.0, 0.5 * sm.dt, 0.0]) * (-sm.a)
        B = (sm.Bd * U_REF)[:, None]
        return scipy.linalg.solve_discrete_are(A, B, np.diag(self.weights),
                                               np.array([[self.config.input_weight]]))

    def reset(self, seed: int | None = None) -> None:
        """Forget the plans (deterministic; seed ignored). ``solver_stats`` is kept."""
        self._init_state()

    def safe_input(self, obs: np.ndarray) -> np.ndarray:
        """The safe input (n,) of raw observations (n, obs_dim): the oracle's law, clamped to
        the current-limited window, from a fresh start (no slope feed-forward)."""
        self.safe.reset()
        u, _ = self.safe.predict(obs)
        return np.asarray(u, dtype=float).reshape(-1)

    def horizon_reference(self, yr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_r,0..N (n, N+1, 3) and q_ff,0..N-1 (n, N) from y_r..y_r''' at t_k (n, 4)."""
        n, N = yr.shape[0], self.config.horizon
        ys = np.empty((n, N + 1, 4))
        for j in range(4):  # y^(j)(t + s) = sum_i y^(i) s^(i-j)/(i-j)!
            ys[:, :, j] = yr[:, j:] @ self._taylor[:, :4 - j].T
        xr, qr = self.safe.reference_state(ys.reshape(-1, 4))
        xr, qr = xr.reshape(n, N + 1, 3), qr.reshape(n, N + 1)
        q_ff = qr[:, :-1] + self.safe.beta * (qr[:, 1:] - qr[:, :-1]) / self.dt
        return xr, q_ff

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """u for an observation (obs_dim,) -> action (1,), or (n, obs_dim) -> (n, 1).

        Reads x = obs[0:3], y_r..y_r''' = obs[3:7] and the held Q(u_{k-1}) = obs[9].
        """
        cfg = self.config
        obs, single = batch_obs(observation, 3)
        if obs.shape[1] < 10:
            raise ValueError("the mpc controller needs the held Q(u) at obs[9]")
        n = obs.shape[0]
        st = self._rows(n, episode_start)
        started = st["started"]
        x = obs[:, 0:3]
        xr, q_ff = self.horizon_reference(obs[:, 3:7])
        plan = st["plan"]
        q_bar = np.where(started[:, None], np.concatenate([plan[:, 1:], q_ff[:, -1:]], axis=1), q_ff)
        q_bar = np.clip(q_bar, -self.u_limit, self.u_limit)
        qp = self.qp.build(x, xr, q_ff, q_bar)
        stats = self.solver_stats
        stats["control_steps"] += n
        if cfg.screen_unconstrained:
            z, ok = qp.unconstrained()
            stats["unconstrained_optimum"] += int(ok.sum())
        else:
            z, ok = np.zeros_like(q_bar), np.zeros(n, dtype=bool)
        safe = np.zeros(n, dtype=bool)
        ns = qp.n_slack
        for i in np.flatnonzero(~ok):
            stats["qp_solves"] += 1
            warm = np.concatenate([q_bar[i] / U_REF, np.zeros(ns)])
            v = self.qp_solver.solve(qp.dense(i), warm)
            if v is None:
                stats["qp_failures"] += 1
                safe[i] = True
            else:
                z[i] = v[:cfg.horizon]
        q_plan = z * U_REF
        q_cmd = q_plan[:, 0]
        if safe.any():
            stats["safe_input_steps"] += int(safe.sum())
            q_cmd = np.where(safe, self.safe_input(obs), q_cmd)
        # a fallback row plans afresh from the reference next period
        plan[:] = np.where(safe[:, None], q_ff, q_plan)
        if cfg.quantizer_error_feedback > 0.0:
            q_err = np.where(started, obs[:, 9] - st["u_prev"], 0.0)
            q_cmd = q_cmd - cfg.quantizer_error_feedback * q_err
        u = np.clip(q_cmd, -self.u_limit, self.u_limit)
        st["u_prev"][:] = u
        started[:] = True
        return float32_action(u, single), state
