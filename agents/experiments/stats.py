"""Aggregate statistics of learned and analytic policies with rliable.

Every function takes *score matrices* of shape (runs, strata), rliable's (runs, tasks): a row
per training seed (one row for a deterministic analytic controller) and a column per
stratum, the same for every policy on a task: the evaluation episodes (seeded start states
and references, :func:`agents.experiments.evaluate.episode_seeds`) or the Monte Carlo starts.

* :func:`interval_estimates`: a point estimate and a 95 % stratified-bootstrap interval for
  each policy (``rliable.library.get_interval_estimates`` with ``task_bootstrap=True``: runs
  resampled within each stratum and the strata resampled, so that a one-run analytic row still
  gets the interval of its start states). Aggregates: :data:`AGGREGATES` (``iqm``: the
  interquartile mean of all entries; ``iqm_of_run_means``: the IQM over runs of each run's
  mean over strata, the one for 0/1 entries such as "settled by T_j", whose interval
  resamples whole runs (a single run: its strata); ``mean``).
* :func:`probability_of_improvement`: P(X > Y) of rliable (the Mann-Whitney statistic per
  stratum, averaged over strata) with its bootstrap interval.
* :func:`performance_profiles`: the fraction of entries above each tau, with intervals.
* :func:`learning_curve`: the IQM over runs at each evaluation of a learning curve, with a
  bootstrap band over runs.

Bootstraps are seeded (``seed``), so a rerun gives the same intervals. rliable is reached
lazily (``pip install "predef-env[stats]"``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from predef_env.config import ConfigError

__all__ = ["AGGREGATES", "Estimate", "interval_estimates", "probability_of_improvement",
           "performance_profiles", "learning_curve", "stack_runs", "iqm"]

REPS = 2000  # bootstrap replications (rliable's default for profiles; its IQM default is 50000)


def _rliable():
    import warnings

    # arch (rliable's bootstrap) warns that RandomState is deprecated; it is what rliable passes
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    try:
        from rliable import library, metrics
    except ImportError as exc:  # pragma: no cover - dev installs have it
        raise ConfigError('statistics need rliable: pip install "predef-env[stats]"') from exc
    return library, metrics


@contextlib.contextmanager
def _seeded(seed: int):
    """rliable's task resampling draws from numpy's global state: seed it, then restore it."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield np.random.RandomState(seed)
    finally:
        np.random.set_state(state)


def iqm(matrix: np.ndarray) -> float:
    """Interquartile mean of all entries (rliable's ``aggregate_iqm``)."""
    return float(_rliable()[1].aggregate_iqm(np.asarray(matrix, dtype=float)))


def _iqm_of_run_means(matrix: np.ndarray) -> float:
    return float(_rliable()[1].aggregate_iqm(np.asarray(matrix, dtype=float).mean(axis=1)))


def _mean(matrix: np.ndarray) -> float:
    return float(np.mean(matrix))


#: name -> aggregate of a (runs, strata) matrix
AGGREGATES: dict[str, Callable[[np.ndarray], float]] = {
    "iqm": iqm, "iqm_of_run_means": _iqm_of_run_means, "mean": _mean}


class Estimate(tuple):
    """(point, low, high): a point estimate and its 95 % interval."""

    __slots__ = ()

    def __new__(cls, point: float, low: float, high: float):
        return super().__new__(cls, (float(point), float(low), float(high)))

    point = property(lambda self: self[0])
    low = property(lambda self: self[1])
    high = property(lambda self: self[2])

    def format(self, fmt: str = ".3g") -> str:
        """``point [low, high]``."""
        return f"{self.point:{fmt}} [{self.low:{fmt}}, {self.high:{fmt}}]"


def stack_runs(per_run: Sequence[Sequence[float]], name: str = "scores") -> np.ndarray:
    """(runs, strata) float matrix from one sequence per run; every run the same strata."""
    rows = [np.asarray(r, dtype=float).ravel() for r in per_run]
    if not rows or any(r.size == 0 for r in rows):
        raise ValueError(f"{name}: need at least one run with at least one value")
    if len({r.size for r in rows}) != 1:
        raise ValueError(f"{name}: runs have different numbers of strata "
                         f"{sorted({r.size for r in rows})}")
    return np.stack(rows)


def _check(matrix: Any, name: str) -> np.ndarray:
    m = np.asarray(matrix, dtype=float)
    if m.ndim != 2 or m.size == 0:
        raise ValueError(f"{name}: expected a non-empty (runs, strata) matrix, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name}: non-finite entries (replace a diverged run's value first)")
    return m


def interval_estimates(scores: Mapping[str, Any], aggregate: str = "iqm", reps: int = REPS,
                       seed: int = 0) -> dict[str, Estimate]:
    """Point estimate and 95 % stratified-bootstrap interval of each policy's matrix."""
    if aggregate not in AGGREGATES:
        raise ConfigError(f"aggregate must be one of {sorted(AGGREGATES)}, got {aggregate!r}")
    library, _ = _rliable()
    mats = {k: _check(v, k) for k, v in scores.items()}
    func = AGGREGATES[aggregate]
    out = {}
    for k, m in mats.items():  # one call per policy: each gets the same seeded resamples
        f, task_bootstrap = func, m.shape[1] > 1
        if aggregate == "iqm_of_run_means":
            # a run's mean needs the run whole: resample runs (rows) of the run means; a single
            # run gets the interval of its mean over resampled strata
            if m.shape[0] > 1:
                m, f, task_bootstrap = m.mean(axis=1, keepdims=True), iqm, False
            else:
                f = _mean
        with _seeded(seed) as rs:
            points, cis = library.get_interval_estimates(
                {k: m}, lambda x, f=f: np.array([f(x)]), reps=reps, task_bootstrap=task_bootstrap,
                random_state=rs)
        out[k] = Estimate(points[k][0], cis[k][0, 0], cis[k][1, 0])
    return out


def probability_of_improvement(x: Any, y: Any, reps: int = REPS, seed: int = 0) -> Estimate:
    """P(X > Y) (higher scores better) over matched strata, with its bootstrap interval.

    The statistic is rliable's (``metrics.probability_of_improvement``: the Mann-Whitney
    U / (n m) per stratum, averaged over strata). rliable's bootstrap of a pair resamples runs
    only (its ``task_bootstrap`` is for single arrays), which gives a one-run row no interval;
    so the strata are resampled here as in :func:`interval_estimates`, the same draw for X
    and Y (they are matched), and the runs of each within every drawn stratum.
    """
    _, metrics = _rliable()
    x, y = _check(x, "x"), _check(y, "y")
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y need the same strata, got {x.shape[1]} and {y.shape[1]}")
    n = x.shape[1]
    rs = np.random.RandomState(seed)
    draws = np.empty(reps)
    for k in range(reps):
        t = rs.randint(0, n, n) if n > 1 else np.zeros(1, dtype=int)
        xi = x[rs.randint(0, x.shape[0], (x.shape[0], n)), t]
        yi = y[rs.randint(0, y.shape[0], (y.shape[0], n)), t]
        draws[k] = _improvement(xi, yi)
    low, high = np.percentile(draws, [2.5, 97.5])
    return Estimate(metrics.probability_of_improvement(x, y), low, high)


def _improvement(x: np.ndarray, y: np.ndarray) -> float:
    """rliable's ``probability_of_improvement`` without a scipy call per stratum.

    Its per-stratum Mann-Whitney U / (n m) is #(x > y) + #(x == y) / 2 over all run pairs,
    divided by n m (a multiple of 1/(2 n m), so exact; rliable's 0.5 for equal columns is the
    same number), then averaged over strata in the same order: equal to rliable's result bit
    for bit (tests/experiments/test_stats.py), about 800x faster per call in the bootstrap loop.
    """
    gt = (x[:, None, :] > y[None, :, :]).sum(axis=(0, 1))
    eq = (x[:, None, :] == y[None, :, :]).sum(axis=(0, 1))
    per_stratum = (gt + 0.5 * eq) / (x.shape[0] * y.shape[0])
    return float(np.mean(per_stratum))


def performance_profiles(scores: Mapping[str, Any], taus: Sequence[float], reps: int = REPS,
                         seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Fraction of entries > tau for each tau, and its (2, n_tau) bootstrap interval."""
    library, _ = _rliable()
    mats = {k: _check(v, k) for k, v in scores.items()}
    strata = min(m.shape[1] for m in mats.values())
    with _seeded(seed):
        return library.create_performance_profile(mats, np.asarray(taus, dtype=float), reps=reps,
                                                  task_bootstrap=strata > 1)


def learning_curve(curves: Any, reps: int = REPS, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """IQM over runs at each evaluation of (runs, evaluations) curves, and a (2, n) band."""
    library, metrics = _rliable()
    m = _check(curves, "curves")
    frames = m[:, None, :]  # (runs, 1 task, evaluations)
    with _seeded(seed) as rs:
        points, cis = library.get_interval_estimates(
            {"curve": frames},
            lambda s: np.array([metrics.aggregate_iqm(s[..., j]) for j in range(s.shape[-1])]),
            reps=reps, random_state=rs)
    return points["curve"], cis["curve"]
