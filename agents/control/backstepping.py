"""The adaptive predefined-time neural backstepping controller of Zhang & Yu (2024), Section 3.

Notation follows the project's paper notes (``../shared/paper/NOTES.md``, beside the checkout)
and the paper itself; equation numbers are the paper's:

    chi_1 = x_1 - y_r,   chi_s = x_s - nu_{s-1}                                       (18)
    Gamma_s = chi_s / (2 a_s^2) * eta^_s * Phi_s^T Phi_s
    zeta_s = Gamma_s + tau1/2^(1+p) sig^(1+2p)(chi_s) + tau2/2^(1-p) sig^(1-2p)(chi_s)
             if |chi_s| >= epsilon, else Gamma_s                           (24), (40), (52)
    nu_s = -chi_s zeta_s^2 / sqrt(chi_s^2 zeta_s^2 + d_s^2),   s = 1..m-1       (23), (39)
    u = -chi_m zeta_m^2 / ((1 - kappa) sqrt(chi_m^2 zeta_m^2 + d_m^2))                 (51)
    eta^_s' = lambda_s chi_s^2/(2 a_s^2) Phi_s^T Phi_s
              - tau1/lambda_s^p eta^_s^(1+2p) - tau2 eta^_s                  (25), (41), (54)

with tau2 = pi/(p T_j), tau1 = (2m)^p tau2, kappa = (1 - rho)/(1 + rho) (Lemma 7; 0 without
quantizer) and sig^a(v) = |v|^a sgn(v): the paper prints chi^(1+-2p), which is real for
chi < 0 only as this odd extension. No derivative of any nu_s is needed (Remark 5).

Network inputs (Section 3 and 4, 6 centres per input on [-2, 2], width 2):
X_1 = [x_1, y_r, y_r'] as printed (``x1_includes_eta`` appends eta^_1), and
X_s = [x_1..x_s, y_r..y_r^(s), eta^_1..eta^_s] for s >= 2. Phi_s^T Phi_s is computed exactly
by the tensor-grid factorisation of :mod:`agents.control.rbf`; the per-input factors are shared by
all steps, so the whole law costs O(m * n_centres) exponentials.

Units (DC-motor example): x_1 rad, x_2 rad/s, x_3 = I/M rad/s^2, u = v0/(M L) rad/s^3, t and
T_j in s, y_r^(k) in rad/s^k; eta^_s, a_s, lambda_s are dimensionless design values.

Numerical safety: for every finite input the law returns finite values. Inside the law
|chi_s| and eta^_s are saturated at ``CAP`` = 1e75 (eta^_s is also projected onto [0, inf),
its admissible set by Lemma 3), |zeta_s| at ``CAP`` and the terms of eta^_s' at 1e300, so
u saturates at CAP / (1 - kappa) instead of overflowing. In any physical run these bounds
are never reached.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.control._common import plant_order
from agents.control.backstepping_config import BacksteppingConfig
from agents.control.rbf import phi_sq_factors
from predef_env.config import ConfigError
from predef_env.reference import Reference, make_reference

__all__ = ["BacksteppingConfig", "PredefinedTimeBackstepping", "CAP"]

CAP = 1e75  # saturation of |chi|, |zeta|, eta^ inside the law (so chi*zeta and its square fit)
_BIG = 1e300  # saturation of each term of eta^'
_F32_MAX = float(np.finfo(np.float32).max)


class PredefinedTimeBackstepping:
    """The paper's controller as a pure law plus a :class:`~agents.policy.Policy` wrapper.

    The only state is eta_hat (shape (m,), or (n_envs, m) after a batched :meth:`predict`),
    initialised to ``config.eta_hat0`` (paper: (4, 2, 3)). :meth:`control_law` is pure.
    """

    kind = "predefined_time"

    def __init__(self, config: BacksteppingConfig | Mapping[str, Any] | None = None):
        if not isinstance(config, BacksteppingConfig):
            config = BacksteppingConfig.from_dict(config)
        self.config = cfg = config
        self.m = m = cfg.m
        self.tau1, self.tau2, self.kappa = cfg.tau1, cfg.tau2, cfg.kappa
        self.reference: Reference = make_reference(cfg.reference)
        p = cfg.p
        # Constants as Python floats (scalar path) and arrays (batched path).
        self._p, self._eps, self._dt = p, cfg.epsilon, cfg.dt
        self._e1, self._e2 = 1.0 + 2.0 * p, 1.0 - 2.0 * p
        self._k1 = self.tau1 / 2.0 ** (1.0 + p)
        self._k2 = self.tau2 / 2.0 ** (1.0 - p)
        self._inv1mk = 1.0 / (1.0 - self.kappa)
        self._inv2a2 = tuple(1.0 / (2.0 * a * a) for a in cfg.a)
        self._lam2a2 = tuple(lam / (2.0 * a * a) for lam, a in zip(cfg.lam, cfg.a))
        self._k3 = tuple(self.tau1 / lam**p for lam in cfg.lam)
        self._dd = tuple(d * d for d in cfg.d)
        self._switch = tuple([True] * (m - 1) + [cfg.zeta_m_switch])
        # Hook for variants of the same structure (agents.control.classical.ClassicalBackstepping sets
        # these with _e1, _e2, _k3, _switch): per-step gains of the two sig^(.) terms of zeta_s
        # and the rate of the linear decay of eta^_s' (here tau2 for every step).
        self._k1s = (self._k1,) * m
        self._k2s = (self._k2,) * m
        self._sig = (self.tau2,) * m
        self._centres_arr = cfg.rbf.centres
        self._centres = tuple(self._centres_arr.tolist())
        self._width = cfg.rbf.width
        self._kneg = -2.0 / (self._width * self._width)
        self._x1_eta = cfg.x1_includes_eta
        self._semi = cfg.eta_scheme == "semi_implicit"
        self._eta0 = np.array(cfg.eta_hat0, dtype=float)
        self.eta_hat: np.ndarray = self._eta0.copy()
        self.last_diagnostics: dict[str, Any] | None = None

    # --- construction ------------------------------------------------------------------
    @classmethod
    def from_config(cls, path: str | Path) -> PredefinedTimeBackstepping:
        """Controller from a YAML file or a shipped name (``"tuned"``, from any directory)."""
        return cls(BacksteppingConfig.from_yaml(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None) -> PredefinedTimeBackstepping:
        """Controller from a plain mapping (YAML key names)."""
        return cls(BacksteppingConfig.from_dict(data))

    @classmethod
    def for_env(cls, data: Mapping[str, Any], env: Any = None) -> PredefinedTimeBackstepping:
        """Controller from a config mapping, for ``env`` (its plant order must equal m)."""
        ctrl = cls.from_dict(data)
        order = plant_order(env)
        if order is not None and ctrl.m != order:
            raise ConfigError(f"{cls.kind} controller: m = {ctrl.m} but the plant has order {order}")
        return ctrl

    @property
    def eta_hat0(self) -> np.ndarray:
        return self._eta0.copy()

    # --- the law -----------------------------------------------------------------------
    def reference_derivatives(self, t: float | np.ndarray) -> np.ndarray:
        """y_r..y_r^(m) of the configured reference at t: shape shape(t) + (m+1,)."""
        return np.moveaxis(self.reference.derivatives(t, self.m), 0, -1)

    def control_law(
        self,
        t: float | np.ndarray,
        x: np.ndarray,
        eta_hat: np.ndarray,
        yr: np.ndarray | None = None,
    ) -> tuple[float | np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Evaluate (18)-(54) once; pure (no state is changed).

        Parameters
        ----------
        t : time in s; only used when ``yr`` is None (then y_r..y_r^(m) come from the
            configured reference at t).
        x : (..., m) states x_1..x_m.
        eta_hat : (..., m) estimates eta^_1..eta^_m.
        yr : (..., m+1) y_r, y_r', ..., y_r^(m), or None.

        Returns
        -------
        u : control (51) (float when unbatched, array (...) when batched).
        eta_hat_dot : (..., m) right-hand sides of (25), (41), (54).
        diagnostics : dict with ``chi`` (..., m), ``nu`` (..., m-1), ``zeta`` (..., m),
            ``phi_sq`` (..., m) = Phi_s^T Phi_s, ``eta_growth`` (..., m) =
            lambda_s chi_s^2/(2 a_s^2) Phi_s^T Phi_s (the non-negative part of eta^_s').

        Leading dimensions of x, eta_hat, yr broadcast. All three 1-D takes a scalar fast
        path (plain ``math``) that matches the batched numpy path to rounding.
        """
        if yr is None:
            yr = self.reference_derivatives(t)
        if _ndim(x) == 1 and _ndim(eta_hat) == 1 and _ndim(yr) == 1:
            res = self._law_scalar(_floats(x), _floats(eta_hat), _floats(yr))
            u, eta_dot, growth, chi, nu, zeta, phi_sq = res
            u = float(u)
        else:
            u, eta_dot, growth, chi, nu, zeta, phi_sq = self._law_array(x, eta_hat, yr)
        diag = {"chi": np.asarray(chi, dtype=float), "nu": np.asarray(nu, dtype=float),
                "zeta": np.asarray(zeta, dtype=float), "phi_sq": np.asarray(phi_sq, dtype=float),
                "eta_growth": np.asarray(growth, dtype=float)}
        return u, np.asarray(eta_dot, dtype=float), diag

    def _law_scalar(self, x: list[float], eta: list[float], yr: list[float]) -> tuple:
        """Unbatched law in plain Python floats; mirrors :meth:`_law_array` operation by op."""
        m = self.m
        if len(x) != m or len(eta) != m or len(yr) != m + 1:
            raise ValueError(f"expected x ({m},), eta_hat ({m},), yr ({m + 1},); got "
                             f"{len(x)}, {len(eta)}, {len(yr)}")
        exp, copysign, sqrt = math.exp, math.copysign, math.sqrt
        cs, kn = self._centres, self._kneg

        def factor(v: float) -> float:  # sum_c exp(-2 (v - c)^2 / w^2), see agents.control.rbf
            s = 0.0
            for c in cs:
                dv = v - c
                s += exp(kn * (dv * dv))
            return s

        fx = [factor(v) for v in x]
        fy = [factor(v) for v in yr]
        fe = [factor(v) for v in eta]
        p1 = fx[0] * fy[0] * fy[1]
        run = p1 * fe[0]
        phi_sq = [run if self._x1_eta else p1]
        for s in range(1, m):
            run = run * fx[s] * fy[s + 1] * fe[s]
            phi_sq.append(run)

        eps, e1, e2, k1s, k2s, sig = self._eps, self._e1, self._e2, self._k1s, self._k2s, self._sig
        chis, nus, zetas, growths, etadots = [], [], [], [], []
        chi = x[0] - yr[0]
        chi = CAP if chi > CAP else (-CAP if chi < -CAP else chi)
        v = 0.0
        for s in range(m):
            P = phi_sq[s]
            e = eta[s]
            ee = 0.0 if e < 0.0 else (CAP if e > CAP else e)
            g = ee * P * self._inv2a2[s]
            if g > CAP:
                g = CAP
            zeta = chi * g  # Gamma_s
            ac = abs(chi)
            if ac >= eps or not self._switch[s]:
                zeta = zeta + k1s[s] * copysign(ac**e1, chi) + k2s[s] * copysign(ac**e2, chi)
            zeta = CAP if zeta > CAP else (-CAP if zeta < -CAP else zeta)
            A = chi * zeta
            v = -zeta * (A / sqrt(A * A + self._dd[s]))
            growth = chi * chi * P * self._lam2a2[s]
            if growth > _BIG:
                growth = _BIG
            ec = CAP if e > CAP else (-CAP if e < -CAP else e)
            decay1 = self._k3[s] * ee**e1
            if decay1 > _BIG:
                decay1 = _BIG
            decay2 = sig[s] * ec
            decay2 = _BIG if decay2 > _BIG else (-_BIG if decay2 < -_BIG else decay2)
            chis.append(chi)
            zetas.append(zeta)
            growths.append(growth)
            etadots.append(growth - decay1 - decay2)
            if s < m - 1:
                nus.append(v)
                chi = x[s + 1] - v
                chi = CAP if chi > CAP else (-CAP if chi < -CAP else chi)
        u = v * self._inv1mk
        return u, etadots, growths, chis, nus, zetas, phi_sq

    def _law_array(self, x: Any, eta: Any, yr: Any) -> tuple:
        """Batched law over leading dims with numpy broadcasting (same ops as the scalar path)."""
        m = self.m
        x = np.asarray(x, dtype=float)
        eta = np.asarray(eta, dtype=float)
        yr = np.asarray(yr, dtype=float)
        if x.shape[-1:] != (m,) or eta.shape[-1:] != (m,) or yr.shape[-1:] != (m + 1,):
            raise ValueError(f"expected x (..., {m}), eta_hat (..., {m}), yr (..., {m + 1}); "
                             f"got {x.shape}, {eta.shape}, {yr.shape}")
        lead = np.broadcast_shapes(x.shape[:-1], eta.shape[:-1], yr.shape[:-1])
        x = np.broadcast_to(x, lead + (m,))
        eta = np.broadcast_to(eta, lead + (m,))
        yr = np.broadcast_to(yr, lead + (m + 1,))
        eps, e1, e2, k1s, k2s, sig = self._eps, self._e1, self._e2, self._k1s, self._k2s, self._sig
        with np.errstate(over="ignore"):
            fx = phi_sq_factors(x, self._centres_arr, self._width)
            fy = phi_sq_factors(yr, self._centres_arr, self._width)
            fe = phi_sq_factors(eta, self._centres_arr, self._width)
            p1 = fx[..., 0] * fy[..., 0] * fy[..., 1]
            run = p1 * fe[..., 0]
            phi_sq = [run if self._x1_eta else p1]
            for s in range(1, m):
                run = run * fx[..., s] * fy[..., s + 1] * fe[..., s]
                phi_sq.append(run)

            chis, nus, zetas, growths, etadots = [], [], [], [], []
            chi = np.clip(x[..., 0] - yr[..., 0], -CAP, CAP)
            v = np.zeros(lead)
            for s in range(m):
                P = phi_sq[s]
                e = eta[..., s]
                ee = np.clip(e, 0.0, CAP)
                g = np.minimum(ee * P * self._inv2a2[s], CAP)
                gamma = chi * g
                ac = np.abs(chi)
                if self._switch[s]:
                    on = ac >= eps
                else:
                    on = np.ones(lead, dtype=bool)
                full = (gamma + k1s[s] * np.copysign(ac**e1, chi)
                        + k2s[s] * np.copysign(ac**e2, chi))
                zeta = np.clip(np.where(on, full, gamma), -CAP, CAP)
                A = chi * zeta
                v = -zeta * (A / np.sqrt(A * A + self._dd[s]))
                growth = np.minimum(chi * chi * P * self._lam2a2[s], _BIG)
                decay1 = np.minimum(self._k3[s] * ee**e1, _BIG)
                decay2 = np.clip(sig[s] * np.clip(e, -CAP, CAP), -_BIG, _BIG)
                chis.append(chi)
                zetas.append(zeta)
                growths.append(growth)
                etadots.append(growth - decay1 - decay2)
                if s < m - 1:
                    nus.append(v)
                    chi = np.clip(x[..., s + 1] - v, -CAP, CAP)
        u = v * self._inv1mk

        def stack(vals: list) -> np.ndarray:
            return np.stack(vals, axis=-1) if vals else np.zeros(lead + (0,))

        return (u, stack(etadots), stack(growths), stack(chis), stack(nus), stack(zetas),
                stack(phi_sq))

    # --- adaptive-law integration ------------------------------------------------------
    def advance_eta(self, eta_hat: np.ndarray, eta_growth: np.ndarray,
                    eta_hat_dot: np.ndarray, dt: float | None = None) -> np.ndarray:
        """eta^ after one control period ``dt`` (default config.dt, s); pure, any shape.

        "semi_implicit" (default) treats the decay of (25), (41), (54) implicitly with its
        coefficient frozen at eta_k:

            eta_{k+1} = (eta_k + dt phi_k) / (1 + dt (tau1/lambda^p eta_k^(2p) + tau2)),
            phi_k = lambda chi_k^2/(2 a^2) Phi^T Phi >= 0.

        It is first-order consistent with the ODE (eta_{k+1} - eta_k = dt eta^'(t_k) + O(dt^2))
        and keeps eta^ >= 0 for every dt > 0, as the continuous law does (Lemma 3).
        "euler" is explicit Euler, eta_{k+1} = max(eta_k + dt eta^'_k, 0).
        """
        dt = self._dt if dt is None else dt
        ee = np.clip(np.asarray(eta_hat, dtype=float), 0.0, CAP)
        if self._semi:
            k3 = np.asarray(self._k3)
            sig = np.asarray(self._sig)
            new = (ee + dt * eta_growth) / (1.0 + dt * (k3 * ee ** (2.0 * self._p) + sig))
        else:
            new = ee + dt * np.asarray(eta_hat_dot)
        return np.clip(new, 0.0, CAP)

    def _advance_scalar(self, eta: list[float], growth: list[float],
                        etadot: list[float]) -> list[float]:
        dt, out = self._dt, []
        for e, g, ed, k3, sig in zip(eta, growth, etadot, self._k3, self._sig):
            ee = 0.0 if e < 0.0 else (CAP if e > CAP else e)
            if self._semi:
                new = (ee + dt * g) / (1.0 + dt * (k3 * ee ** (2.0 * self._p) + sig))
            else:
                new = ee + dt * ed
            out.append(0.0 if new < 0.0 else (CAP if new > CAP else new))
        return out

    # --- Policy interface --------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Restore eta_hat to eta_hat0 (the controller is deterministic; seed is ignored)."""
        self.eta_hat = self._eta0.copy()
        self.last_diagnostics = None

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """One control period: u from the observation, then eta_hat advanced by ``dt``.

        Reads x_1..x_m = obs[0:m] and y_r..y_r^(m) = obs[m:2m+1] of the raw (unnormalised)
        observation; never the time entry. The action u (51) is computed with the current
        eta_hat, then eta_hat is advanced once (see :meth:`advance_eta`).

        Returns ``(action, state)``: action float32 of shape (1,) for an observation of shape
        (obs_dim,), or (n_envs, 1) for (n_envs, obs_dim) (then eta_hat becomes (n_envs, m));
        ``state`` is passed through unchanged (the controller keeps eta_hat itself).
        ``episode_start`` (bool, (n_envs,)) resets eta_hat of the flagged rows to eta_hat0.
        The action is clipped to the finite float32 range.
        """
        m = self.m
        obs = np.asarray(observation, dtype=float)
        if obs.shape[-1] < 2 * m + 1 or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape (obs_dim,) or (n_envs, obs_dim) with "
                             f"obs_dim >= {2 * m + 1}, got {obs.shape}")
        if obs.ndim == 1:
            if episode_start is not None and np.any(episode_start):
                self.reset()
            eta = self.eta_hat
            if eta.ndim == 2:
                if eta.shape[0] != 1:
                    raise ValueError("eta_hat holds a batch; call reset() before unbatched use")
                eta = eta[0]
            eta_l = eta.tolist()
            u, etadot, growth, chi, nu, zeta, phi_sq = self._law_scalar(
                obs[:m].tolist(), eta_l, obs[m:2 * m + 1].tolist())
            new_eta = np.array(self._advance_scalar(eta_l, growth, etadot))
            action = np.array([min(max(u, -_F32_MAX), _F32_MAX)], dtype=np.float32)
        else:
            n = obs.shape[0]
            eta = self.eta_hat
            if eta.ndim == 1:
                eta = np.broadcast_to(eta, (n, m)).copy()
            elif eta.shape[0] != n:
                raise ValueError(f"eta_hat holds {eta.shape[0]} rows but the observation "
                                 f"{n}; call reset() when the number of envs changes")
            else:
                eta = eta.copy()
            if episode_start is not None:
                eta[np.asarray(episode_start, dtype=bool).reshape(n)] = self._eta0
            u, etadot, growth, chi, nu, zeta, phi_sq = self._law_array(
                obs[:, :m], eta, obs[:, m:2 * m + 1])
            new_eta = self.advance_eta(eta, growth, etadot)
            action = np.clip(u, -_F32_MAX, _F32_MAX).astype(np.float32).reshape(n, 1)
        self.last_diagnostics = {
            "u": u, "eta_hat": np.asarray(eta, dtype=float), "eta_hat_dot": np.asarray(etadot),
            "chi": np.asarray(chi), "nu": np.asarray(nu), "zeta": np.asarray(zeta),
            "phi_sq": np.asarray(phi_sq), "eta_growth": np.asarray(growth)}
        self.eta_hat = new_eta
        return action, state


def _ndim(a: Any) -> int:
    return a.ndim if isinstance(a, np.ndarray) else np.ndim(a)


def _floats(a: Any) -> list[float]:
    if isinstance(a, np.ndarray):
        return (a if a.dtype == np.float64 else a.astype(float)).tolist()
    return [float(v) for v in a]

