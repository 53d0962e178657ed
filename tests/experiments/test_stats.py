"""rliable statistics of agents.experiments.stats on small synthetic score matrices."""

from __future__ import annotations

import numpy as np
import pytest

from agents.experiments import stats
from predef_env.config import ConfigError

REPS = 200


def test_iqm_is_the_mean_of_the_middle_half():
    m = np.arange(8.0).reshape(2, 4)  # 0..7: middle half 2..5
    assert stats.iqm(m) == pytest.approx(3.5)
    est = stats.interval_estimates({"a": m, "b": m + 10.0}, "iqm", reps=REPS)
    assert est["a"].point == pytest.approx(3.5) and est["b"].point == pytest.approx(13.5)
    for e in est.values():
        assert e.low <= e.point <= e.high


def test_intervals_are_seeded_and_shrink_with_more_runs():
    rng = np.random.default_rng(0)
    few, many = rng.normal(0, 1, (3, 10)), rng.normal(0, 1, (30, 10))
    a = stats.interval_estimates({"few": few, "many": many}, reps=REPS, seed=1)
    b = stats.interval_estimates({"few": few, "many": many}, reps=REPS, seed=1)
    assert a == b
    assert a["many"].high - a["many"].low < a["few"].high - a["few"].low


def test_one_run_rows_get_the_interval_of_their_strata():
    row = np.array([[0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0]])  # a deterministic policy, 8 starts
    est = stats.interval_estimates({"analytic": row}, "iqm_of_run_means", reps=REPS)["analytic"]
    assert est.point == pytest.approx(0.75)
    assert est.low < 0.75 < est.high
    const = stats.interval_estimates({"c": np.ones((1, 1))}, reps=REPS)["c"]
    assert tuple(const) == (1.0, 1.0, 1.0)


def test_iqm_of_run_means_resamples_whole_runs():
    # 5 runs: two never settle, three settle 95-100 %; the IQM of run means drops one each side
    m = np.array([[0.0] * 10, [0.0] * 10, [1.0] * 9 + [0.0], [1.0] * 10, [1.0] * 10])
    est = stats.interval_estimates({"a": m}, "iqm_of_run_means", reps=REPS)["a"]
    assert est.point == pytest.approx((0.0 + 0.9 + 1.0) / 3)
    assert est.low <= est.point <= est.high


def test_probability_of_improvement_of_a_dominating_policy():
    y = np.zeros((1, 6))
    assert stats.probability_of_improvement(y + 1.0, y, reps=REPS).point == pytest.approx(1.0)
    assert stats.probability_of_improvement(y, y, reps=REPS).point == pytest.approx(0.5)
    assert stats.probability_of_improvement(y - 1.0, y, reps=REPS).point == pytest.approx(0.0)
    with pytest.raises(ValueError, match="same strata"):
        stats.probability_of_improvement(np.zeros((2, 3)), y)


def test_performance_profile_is_the_fraction_above_tau():
    m = np.array([[10.0, 20.0, 30.0, 40.0]])
    prof, cis = stats.performance_profiles({"a": m}, [0.0, 15.0, 35.0, 50.0], reps=REPS)
    np.testing.assert_allclose(prof["a"], [1.0, 0.75, 0.25, 0.0])
    assert cis["a"].shape == (2, 4)


def test_learning_curve_band_contains_the_iqm():
    rng = np.random.default_rng(2)
    curves = np.cumsum(rng.normal(1, 0.3, (5, 7)), axis=1)
    point, band = stats.learning_curve(curves, reps=REPS)
    assert point.shape == (7,) and band.shape == (2, 7)
    assert np.all(band[0] <= point + 1e-12) and np.all(point <= band[1] + 1e-12)
    np.testing.assert_allclose(point[-1], stats.iqm(curves[:, -1:]))


def test_bad_inputs_are_named():
    with pytest.raises(ConfigError, match="aggregate"):
        stats.interval_estimates({"a": np.ones((2, 2))}, "median")
    with pytest.raises(ValueError, match="non-finite"):
        stats.interval_estimates({"a": np.array([[1.0, np.inf]])})
    with pytest.raises(ValueError, match="different numbers"):
        stats.stack_runs([[1.0, 2.0], [1.0]])


def test_bootstrap_improvement_is_rliables_statistic_bit_for_bit():
    """The bootstrap loop's vectorised P(X > Y) equals rliable's per-stratum Mann-Whitney
    version exactly, with ties, equal columns and one-run rows."""
    from rliable import metrics

    from agents.experiments.stats import _improvement

    rs = np.random.RandomState(0)
    for k in range(300):
        rx, ry, n = rs.randint(1, 6), rs.randint(1, 6), rs.randint(1, 21)
        if k % 2:  # ties
            x, y = rs.randint(0, 3, (rx, n)).astype(float), rs.randint(0, 3, (ry, n)).astype(float)
        else:
            x, y = rs.randn(rx, n), rs.randn(ry, n)
        if k % 5 == 0 and rx == ry:
            y = x.copy()
        assert _improvement(x, y) == metrics.probability_of_improvement(x, y)
