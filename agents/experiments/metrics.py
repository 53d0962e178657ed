"""Tracking-performance metrics on sampled trajectories.

All functions are pure and work on numpy arrays. A trajectory is sampled at a fixed control
period ``dt`` (s):

* ``t``  (n,) sample times in s,
* ``e``  (n,) tracking error ``y - y_r`` in rad,
* ``u``  (n,) control before quantisation, in the paper's input units (``u = v0/(M L)``),
* ``q``  (n,) quantised control ``Q(u)``, same units as ``u``.

Conventions:

* Integrals use the rectangle rule over the samples: ``integral f dt ~= sum_k f_k * dt``.
  So a trajectory of ``n`` samples covers a duration ``T = n * dt``.
* Sums and means propagate NaN (a NaN sample gives a NaN result). Max-type metrics
  (:func:`max_abs_error_after`, :func:`peak_abs`) count NaN as ``+inf``: a NaN sample signals a
  blown-up simulation, and ``nan`` is kept to mean "no samples".
* :func:`settling_time` counts non-finite errors as outside the band.
* Overflow (e.g. squaring 1e200) silently gives ``inf``; no RuntimeWarnings are emitted.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "rmse",
    "iae",
    "ise",
    "itae",
    "max_abs_error_after",
    "settling_time",
    "settling_time_batch",
    "control_energy",
    "quantizer_switches",
    "peak_abs",
    "compute_metrics",
    "cvar",
    "summarize",
]

Worst = Literal["high", "low"]


# --------------------------------------------------------------------------- validation helpers


def _as_1d(x: ArrayLike, name: str, *, allow_empty: bool = False) -> NDArray[np.float64]:
    """Convert to a 1-D float array, raising ValueError naming ``name`` otherwise."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    if not allow_empty and arr.size == 0:
        raise ValueError(f"{name} must be non-empty")
    return arr


def _same_length(**arrays: NDArray[np.float64]) -> None:
    """Raise ValueError if the named 1-D arrays differ in length."""
    lengths = {name: a.shape[0] for name, a in arrays.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"len({k})={v}" for k, v in lengths.items())
        raise ValueError(f"mismatched lengths: {desc}")


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    return dt


def _check_band(band: float) -> float:
    band = float(band)
    if not band > 0.0:  # also rejects NaN
        raise ValueError(f"band must be > 0, got {band!r}")
    return band


def _abs_nan_as_inf(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """|x| with NaN replaced by +inf."""
    a = np.abs(x)
    a[np.isnan(a)] = np.inf
    return a


# --------------------------------------------------------------------------- error integrals


def rmse(e: ArrayLike) -> float:
    """Root-mean-square tracking error ``sqrt(mean(e^2))`` in rad."""
    e = _as_1d(e, "e")
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sqrt(np.mean(e * e)))


def iae(e: ArrayLike, dt: float) -> float:
    """Integral of absolute error in rad*s, rectangle rule: ``sum(|e|) * dt``."""
    e = _as_1d(e, "e")
    dt = _check_dt(dt)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sum(np.abs(e)) * dt)


def ise(e: ArrayLike, dt: float) -> float:
    """Integral of squared error in rad^2*s, rectangle rule: ``sum(e^2) * dt``."""
    e = _as_1d(e, "e")
    dt = _check_dt(dt)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sum(e * e) * dt)


def itae(t: ArrayLike, e: ArrayLike, dt: float) -> float:
    """Integral of time-weighted absolute error in rad*s^2: ``sum(t * |e|) * dt``.

    ``t`` is used as given (absolute time, not ``t - t[0]``); trajectories normally start at 0.
    """
    t = _as_1d(t, "t")
    e = _as_1d(e, "e")
    _same_length(t=t, e=e)
    dt = _check_dt(dt)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sum(t * np.abs(e)) * dt)


def max_abs_error_after(t: ArrayLike, e: ArrayLike, t_from: float) -> float:
    """Maximum ``|e|`` (rad) over samples with ``t >= t_from`` (s).

    Returns ``nan`` if no sample has ``t >= t_from``. NaN errors count as ``+inf``.
    """
    t = _as_1d(t, "t", allow_empty=True)
    e = _as_1d(e, "e", allow_empty=True)
    _same_length(t=t, e=e)
    mask = t >= float(t_from)
    if not np.any(mask):
        return math.nan
    return float(np.max(_abs_nan_as_inf(e[mask])))


# --------------------------------------------------------------------------- settling time


def settling_time(t: ArrayLike, e: ArrayLike, band: float = 0.05) -> float:
    """Settling time ``T_s(band) = inf{t_k : |e(s)| <= band for all samples s >= t_k}`` in s.

    ``band`` is in rad and inclusive. Returns ``t[0]`` if every sample is inside the band and
    ``math.inf`` if the last sample is outside (the trajectory never settles). Non-finite
    errors (NaN, +-inf) count as outside.
    """
    t = _as_1d(t, "t")
    e = _as_1d(e, "e")
    _same_length(t=t, e=e)
    band = _check_band(band)
    outside = ~(np.abs(e) <= band)  # NaN compares False -> outside
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(t[0])
    last = int(idx[-1])
    if last == t.shape[0] - 1:
        return math.inf
    return float(t[last + 1])


def settling_time_batch(t: ArrayLike, E: ArrayLike, band: float = 0.05) -> NDArray[np.float64]:
    """Vectorised :func:`settling_time` over runs: ``E`` has shape (n_runs, n); returns (n_runs,).

    Same semantics as :func:`settling_time` for each row (s; ``inf`` = never settles).
    """
    t = _as_1d(t, "t")
    E = np.asarray(E, dtype=float)
    if E.ndim != 2:
        raise ValueError(f"E must be 2-D (n_runs, n), got shape {E.shape}")
    if E.shape[1] != t.shape[0]:
        raise ValueError(f"mismatched lengths: len(t)={t.shape[0]}, E.shape[1]={E.shape[1]}")
    band = _check_band(band)
    n = t.shape[0]
    outside = ~(np.abs(E) <= band)
    any_out = outside.any(axis=1)
    # index of the last outside sample per row (garbage where any_out is False)
    last = n - 1 - np.argmax(outside[:, ::-1], axis=1)
    nxt = np.minimum(last + 1, n - 1)
    out = np.where(last == n - 1, np.inf, t[nxt])
    return np.where(any_out, out, t[0]).astype(float)


# --------------------------------------------------------------------------- control effort


def control_energy(u: ArrayLike, dt: float) -> float:
    """Control energy ``sum(u^2) * dt`` (rectangle rule), in (input units)^2 * s."""
    u = _as_1d(u, "u")
    dt = _check_dt(dt)
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.sum(u * u) * dt)


def quantizer_switches(q: ArrayLike) -> int:
    """Number of samples ``k >= 1`` with ``q[k] != q[k-1]`` (level changes of ``Q(u)``).

    NaN never equals anything, so a NaN sample counts as a switch on both sides.
    """
    q = _as_1d(q, "q", allow_empty=True)
    if q.size < 2:
        return 0
    return int(np.count_nonzero(q[1:] != q[:-1]))


def peak_abs(u: ArrayLike) -> float:
    """Peak magnitude ``max |u|`` in the units of ``u``; NaN counts as ``+inf``."""
    u = _as_1d(u, "u")
    return float(np.max(_abs_nan_as_inf(u)))


def _var(x: NDArray[np.float64], ddof: int) -> float:
    if x.size <= ddof:
        return math.nan
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.var(x, ddof=ddof))


def _mean(x: NDArray[np.float64]) -> float:
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.mean(x))


# --------------------------------------------------------------------------- all-in-one


def compute_metrics(
    t: ArrayLike,
    e: ArrayLike,
    u: ArrayLike,
    q: ArrayLike,
    dt: float,
    predefined_time: float,
    band: float = 0.05,
    diverged: bool = False,
) -> dict[str, float]:
    """All per-trajectory metrics as a JSON-serialisable dict of plain Python scalars.

    Args:
        t: sample times (s), shape (n,).
        e: tracking error ``y - y_r`` (rad), shape (n,).
        u: control before quantisation (paper's input units), shape (n,).
        q: quantised control ``Q(u)``, shape (n,).
        dt: control period (s), > 0.
        predefined_time: the predefined time ``T_j`` (s).
        band: settling band (rad), > 0.
        diverged: whether the simulation was flagged as diverged (passed through).

    Keys: ``rmse`` (rad), ``iae`` (rad s), ``ise`` (rad^2 s), ``itae`` (rad s^2),
    ``max_abs_error_after_T`` (rad, max |e| for t >= T_j; nan if the run ends before T_j),
    ``settling_time`` (s, inf if never), ``settled_by_T`` (bool, settling_time <= T_j),
    ``control_energy`` (sum u^2 dt), ``u_mean``, ``u_var``, ``q_mean``, ``q_var``,
    ``u_var_ddof1``, ``q_var_ddof1``, ``quantizer_switches`` (int), ``peak_abs_u``,
    ``diverged`` (bool), ``duration`` (s, ``n * dt``, consistent with the rectangle rule).

    ``u_var``/``q_var`` are population variances (``np.var``, ddof=0); the paper's Table 2
    does not say which estimator it used, so the sample variances (ddof=1; nan if n < 2) are
    reported too. Infinite values stay ``float('inf')``.
    """
    t = _as_1d(t, "t")
    e = _as_1d(e, "e")
    u = _as_1d(u, "u")
    q = _as_1d(q, "q")
    _same_length(t=t, e=e, u=u, q=q)
    dt = _check_dt(dt)
    band = _check_band(band)
    T = float(predefined_time)
    if math.isnan(T):
        raise ValueError("predefined_time must not be NaN")

    ts = settling_time(t, e, band)
    return {
        "rmse": rmse(e),
        "iae": iae(e, dt),
        "ise": ise(e, dt),
        "itae": itae(t, e, dt),
        "max_abs_error_after_T": max_abs_error_after(t, e, T),
        "settling_time": ts,
        "settled_by_T": bool(ts <= T),
        "control_energy": control_energy(u, dt),
        "u_mean": _mean(u),
        "u_var": _var(u, 0),
        "q_mean": _mean(q),
        "q_var": _var(q, 0),
        "u_var_ddof1": _var(u, 1),
        "q_var_ddof1": _var(q, 1),
        "quantizer_switches": quantizer_switches(q),
        "peak_abs_u": peak_abs(u),
        "diverged": bool(diverged),
        "duration": float(t.shape[0] * dt),
    }


# --------------------------------------------------------------------------- across-run summaries


def _check_worst(worst: str) -> None:
    if worst not in ("high", "low"):
        raise ValueError(f"worst must be 'high' or 'low', got {worst!r}")


def _prep_values(values: ArrayLike, worst: str) -> NDArray[np.float64]:
    """1-D float array with NaN mapped to the worst value (+inf for 'high', -inf for 'low')."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("values must be non-empty")
    v = v.copy()
    v[np.isnan(v)] = np.inf if worst == "high" else -np.inf
    return v


def cvar(values: ArrayLike, alpha: float = 0.1, worst: Worst = "high") -> float:
    """Conditional value at risk: mean of the worst ``alpha`` fraction of ``values``.

    The tail holds ``k = max(1, ceil(alpha * n))`` samples (``alpha * n`` is rounded to 9
    decimals first, so 0.3 * 10 gives 3, not 4). ``worst="high"`` takes the largest values
    (e.g. errors, settling times), ``"low"`` the smallest. NaN counts as the worst value.
    ``alpha`` must lie in (0, 1]; ``alpha = 1`` gives the plain mean.
    """
    _check_worst(worst)
    alpha = float(alpha)
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha must be in (0, 1], got {alpha!r}")
    v = np.sort(_prep_values(values, worst))
    k = max(1, math.ceil(round(alpha * v.size, 9)))
    tail = v[-k:] if worst == "high" else v[:k]
    with np.errstate(over="ignore", invalid="ignore"):
        return float(np.mean(tail))


def summarize(values: ArrayLike, worst: Worst = "high") -> dict[str, float]:
    """Across-run summary: ``mean``, ``std`` (ddof=0), ``median``, ``worst``, ``cvar10``.

    ``worst`` is the max (``"high"``) or min (``"low"``); ``cvar10`` is
    :func:`cvar` with alpha 0.1. Inf-aware: if any value is infinite, ``mean`` and ``worst``
    are that infinity and ``std`` is inf; NaN counts as the worst value. Emits no warnings.
    """
    _check_worst(worst)
    v = _prep_values(values, worst)
    finite = np.isfinite(v)
    with np.errstate(over="ignore", invalid="ignore"):
        if finite.all():
            mean, std = float(np.mean(v)), float(np.std(v))
        else:
            mean = float(np.mean(v))  # +inf / -inf (nan only if both signs present)
            std = math.inf
        med = float(np.median(v))
    return {
        "mean": mean,
        "std": std,
        "median": med,
        "worst": float(np.max(v) if worst == "high" else np.min(v)),
        "cvar10": cvar(v, 0.1, worst),
    }
