"""Theorem 1's bounds, evaluated: Delta of (60), the residual set and the settling-time bound.

Pure functions of the design constants (no simulation). With the paper's notation
(../shared/paper/NOTES.md; equation numbers are the paper's), the closed loop satisfies (61)

    V' <= -pi/(p T_j) (V^(1+p) + V^(1-p)) + Delta,

    Delta = sum_s (a_s^2 + eps_s^2)/2 + sum_s tau1/lambda_s^p eta_s^(2+2p)
            + sum_s tau2 eta_s^2/(2 lambda_s) + tau2 p (1-p)^((1-p)/p) + sum_s d_s     (60)

where eta_s = ||xi_s*||^2 (the ideal network weights) and eps_s (the approximation errors on
the compact set) are unknown. Lemma 1 then gives: V enters {V <= p T_j Delta/pi} by
T_r <= (2 T_j/pi) (arctan V(0)^p - arctan (p T_j Delta/pi)^p) <= T_j, and stays there, so
for t >= T_j (Theorem 1)

    |y - y_r| = |chi_1| <= sqrt(2 V) <= sqrt(2 p T_j Delta / pi).

(49) bounds chi_m K(t) <= chi_m^2/2 + u_min^2/2 (Lemma 7, |K| <= u_min); the printed (60)
drops the u_min^2/2 term. :func:`theorem1_bound` adds it to ``delta`` (the derivation's
Delta) and reports the printed Delta beside it. The eta_s^(2+2p) term is taken as printed
(its Lemma 2 factor (1+2p)/(2+2p) < 1 is not applied), as is the single (not m-fold)
Lemma 5 constant tau2 p (1-p)^((1-p)/p) of (58).

``predef bound --config RUN.yaml`` (:func:`bound_for_run`) prints the result as JSON for the
run config's controller; ``--measure`` adds the run's own max |e| after T_j and settling time.

Units: T_j and times in s, tau1, tau2 in 1/s, e in rad; V and Delta as the paper's (rad^2
for the chi_1 part, 1/s for Delta).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from predef_env.config import ConfigError

__all__ = ["delta_terms", "residual_bound", "reaching_time_bound", "theorem1_bound",
           "bound_for_run"]

_SOURCE_UNKNOWN = ("unknown: the paper gives no value (eta_s = ||xi_s*||^2 of the ideal "
                   "weights on the compact set); 0 makes Delta as small as (60) allows, so the "
                   "bound is a lower bound on Theorem 1's")
_SOURCE_EPS_UNKNOWN = ("unknown: the paper gives no value (approximation error on the compact "
                       "set); 0 makes Delta as small as (60) allows")


def _per_step(name: str, value: Sequence[float] | None, m: int) -> np.ndarray:
    if value is None:
        return np.zeros(m)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != m:
        raise ConfigError(f"{name} must have m = {m} entries (one per step), got {arr.size}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"{name} must be finite and >= 0 (allowed range [0, inf)), "
                          f"got {arr.tolist()}")
    return arr


def delta_terms(p: float, predefined_time: float, a: Sequence[float], d: Sequence[float],
                lam: Sequence[float], eta_star: Sequence[float] | None = None,
                approx_error: Sequence[float] | None = None, u_min: float = 0.0
                ) -> dict[str, float]:
    """The terms of Delta (60), each summed over the m steps, plus (49)'s u_min^2/2.

    Returns ``a_sq`` (sum a_s^2/2), ``eps_sq`` (sum eps_s^2/2), ``eta_power`` (sum
    tau1/lambda_s^p eta_s^(2+2p)), ``eta_sq`` (sum tau2 eta_s^2/(2 lambda_s)), ``lemma5``
    (tau2 p (1-p)^((1-p)/p)), ``d_sum`` (sum d_s), ``u_min_sq`` (u_min^2/2), ``tau1``,
    ``tau2`` (1/s), ``delta_printed`` (all but ``u_min_sq``) and ``delta`` (all).
    """
    if not 0.0 < p < 0.5:
        raise ConfigError(f"p must lie in (0, 0.5), got {p!r}")
    if not (math.isfinite(predefined_time) and predefined_time > 0):
        raise ConfigError(f"predefined_time must be > 0, got {predefined_time!r}")
    a, d, lam = (np.asarray(v, dtype=float) for v in (a, d, lam))
    m = a.size
    eta = _per_step("eta_star", eta_star, m)
    eps = _per_step("approx_error", approx_error, m)
    tau2 = math.pi / (p * predefined_time)
    tau1 = (2.0 * m) ** p * tau2
    terms = {
        "a_sq": float(np.sum(a**2) / 2.0),
        "eps_sq": float(np.sum(eps**2) / 2.0),
        "eta_power": float(np.sum(tau1 / lam**p * eta ** (2.0 + 2.0 * p))),
        "eta_sq": float(np.sum(tau2 * eta**2 / (2.0 * lam))),
        "lemma5": tau2 * p * (1.0 - p) ** ((1.0 - p) / p),
        "d_sum": float(np.sum(d)),
        "u_min_sq": float(u_min) ** 2 / 2.0,
    }
    printed = sum(v for k, v in terms.items() if k != "u_min_sq")
    terms.update(tau1=tau1, tau2=tau2, delta_printed=printed, delta=printed + terms["u_min_sq"])
    return terms


def residual_bound(p: float, predefined_time: float, delta: float) -> float:
    """Theorem 1: |y - y_r| <= sqrt(2 p T_j Delta / pi) for t >= T_j (rad)."""
    return math.sqrt(2.0 * p * predefined_time * delta / math.pi)


def reaching_time_bound(p: float, predefined_time: float, delta: float, v0: float) -> float:
    """Lemma 1's bound on the time to enter {V <= p T_j Delta/pi} from V(0) = v0 (s).

    T_r <= (2 T_j/pi) (arctan v0^p - arctan V_res^p), 0 if v0 <= V_res; always <= T_j.
    """
    v_res = p * predefined_time * delta / math.pi
    if v0 <= v_res:
        return 0.0
    return 2.0 * predefined_time / math.pi * (math.atan(v0**p) - math.atan(v_res**p))


def theorem1_bound(config: Any, u_min: float | None, eta_star: Sequence[float] | None = None,
                   approx_error: Sequence[float] | None = None,
                   chi0: Sequence[float] | None = None) -> dict[str, Any]:
    """Theorem 1's residual bound and settling-time bound for a predefined-time controller.

    Args:
        config: the controller's design (attributes ``m``, ``p``, ``predefined_time``, ``a``,
            ``d``, ``lam``, ``eta_hat0``, ``epsilon``), e.g. a ``BacksteppingConfig``.
        u_min: the quantizer's smallest level (None: no quantizer, the term is 0).
        eta_star: eta_s = ||xi_s*||^2 per step (default 0, see ``assumptions``).
        approx_error: eps_s per step (default 0).
        chi0: chi_s(0) of the start state (then the x0-dependent reaching-time bound of
            Lemma 1 is added, with V(0) = sum chi_s^2/2 + sum (eta_s - eta_hat_s(0))^2/(2 lambda_s)).

    Returns a JSON-ready dict: ``delta`` (with (49)'s u_min^2/2), ``delta_as_printed``,
    ``residual_bound`` and ``residual_bound_as_printed`` (rad), ``settling_time_bound`` (s,
    = T_j, Lemma 1 for any start), ``terms`` (the parts of Delta), ``constants`` (p, T_j,
    tau1, tau2, the per-step a, d, lambda), ``assumptions`` (each unknown constant: value
    and source) and, with ``chi0``, ``v0`` and ``settling_time_bound_from_x0`` (s).
    """
    m, p, T = int(config.m), float(config.p), float(config.predefined_time)
    umin = 0.0 if u_min is None else float(u_min)
    terms = delta_terms(p, T, config.a, config.d, config.lam, eta_star, approx_error, umin)
    eta = _per_step("eta_star", eta_star, m)
    eps = _per_step("approx_error", approx_error, m)
    out: dict[str, Any] = {
        "delta": terms["delta"],
        "delta_as_printed": terms["delta_printed"],
        "residual_bound": residual_bound(p, T, terms["delta"]),
        "residual_bound_as_printed": residual_bound(p, T, terms["delta_printed"]),
        "settling_time_bound": T,
        "terms": {k: terms[k] for k in ("a_sq", "eps_sq", "eta_power", "eta_sq", "lemma5",
                                        "d_sum", "u_min_sq")},
        "constants": {"m": m, "p": p, "predefined_time": T, "tau1": terms["tau1"],
                      "tau2": terms["tau2"], "a": list(map(float, config.a)),
                      "d": list(map(float, config.d)), "lambda": list(map(float, config.lam)),
                      "u_min": umin},
        "assumptions": {
            "eta_star": {"value": eta.tolist(),
                         "source": "given" if eta_star is not None else _SOURCE_UNKNOWN},
            "approx_error": {"value": eps.tolist(),
                             "source": "given" if approx_error is not None else _SOURCE_EPS_UNKNOWN},
            "u_min_term": {"value": terms["u_min_sq"],
                           "source": ("u_min^2/2 from (49) (chi_m K <= chi_m^2/2 + u_min^2/2, "
                                      "|K| <= u_min by Lemma 7); the printed (60) drops it: "
                                      "included in delta, left out of delta_as_printed"
                                      if u_min is not None else "no quantizer: 0")},
            "eta_power_factor": "tau1/lambda^p eta^(2+2p) as printed in (30), (60); Lemma 2's "
                                "factor (1+2p)/(2+2p) not applied",
            "lemma5_term": "tau2 p (1-p)^((1-p)/p) once, as printed in (58), (60)",
            "compact_set": "Theorem 1 needs the network inputs X_s to stay in the compact set "
                           "where eps_s holds; the bound says nothing about runs that leave it",
            "settling_time_bound": "Lemma 1: V reaches {V <= p T_j Delta/pi} by T_j from any "
                                   "start; the residual bound holds from then on",
        },
    }
    if chi0 is not None:
        chi = np.asarray(chi0, dtype=float).reshape(-1)
        eta0 = np.asarray(config.eta_hat0, dtype=float)
        lam = np.asarray(config.lam, dtype=float)
        v0 = float(np.sum(chi**2) / 2.0 + np.sum((eta - eta0) ** 2 / (2.0 * lam)))
        out["v0"] = v0
        out["settling_time_bound_from_x0"] = reaching_time_bound(p, T, terms["delta"], v0)
    return out


# ---------------------------------------------------------------------------------- run configs


def bound_for_run(config: str | Any, eta_star: Sequence[float] | None = None,
                  approx_error: Sequence[float] | None = None,
                  measure: bool = False) -> dict[str, Any]:
    """:func:`theorem1_bound` for the controller of a run config (path or RunConfig).

    u_min is the environment quantizer's (None without one); chi0 comes from the run
    config's x0 and the controller's eta_hat0 at t = 0. With ``measure``, one episode from
    x0 adds ``measured``: ``max_abs_error_after_T`` (rad), ``settling_time`` (s, band of the
    run config), ``band``, ``diverged`` and ``bound_holds`` (max |e| after T_j <=
    residual_bound). Raises ConfigError when the controller is not the predefined-time one.
    """
    from agents.experiments.rollout import run_episode  # noqa: PLC0415  (lazy: the math above is pure)
    from agents.run_config import (  # noqa: PLC0415
        RunConfig,
        controller_dict,
        load_run_config,
        make_controller,
        make_env,
    )

    run_cfg = config if isinstance(config, RunConfig) else load_run_config(config)
    kind = controller_dict(run_cfg).get("kind", "predefined_time")
    if kind != "predefined_time":
        raise ConfigError(f"bound needs a predefined-time controller (kind predefined_time); "
                          f"the run config's controller has kind {kind!r}")
    env = make_env(run_cfg)
    ctl = make_controller(run_cfg, env)
    chi0 = None
    if run_cfg.x0 is not None:
        obs, _ = env.reset(seed=run_cfg.seed, options={"x0": list(run_cfg.x0)})
        m = ctl.m
        _, _, diag = ctl.control_law(0.0, np.asarray(run_cfg.x0, dtype=float), ctl.eta_hat0,
                                     np.asarray(obs[m:2 * m + 1], dtype=float))
        chi0 = diag["chi"]
    out = theorem1_bound(ctl.config, getattr(env.quantizer, "u_min", None), eta_star,
                         approx_error, chi0)
    out["config"] = None if isinstance(config, RunConfig) else str(config)
    if measure:
        traj = run_episode(env, ctl, seed=run_cfg.seed,
                           x0=None if run_cfg.x0 is None else list(run_cfg.x0))
        met = traj.metrics(run_cfg.band)
        err = float(met["max_abs_error_after_T"])
        out["measured"] = {"x0": None if run_cfg.x0 is None else list(map(float, run_cfg.x0)),
                           "max_abs_error_after_T": err,
                           "settling_time": float(met["settling_time"]),
                           "band": run_cfg.band, "diverged": bool(traj.diverged),
                           "bound_holds": bool(err <= out["residual_bound"])}
    return out
