"""Known-answer tests for agents.experiments.metrics on synthetic signals."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from agents.experiments import metrics as m

DT = 0.01
N = 1000  # T = N * DT = 10 s
T_GRID = np.arange(N) * DT


# --------------------------------------------------------------------------- integrals


@pytest.mark.parametrize("c", [0.0, 0.3, -2.5])
def test_constant_error(c: float) -> None:
    e = np.full(N, c)
    T = N * DT
    assert m.rmse(e) == pytest.approx(abs(c))
    assert m.iae(e, DT) == pytest.approx(abs(c) * T)
    assert m.ise(e, DT) == pytest.approx(c * c * T)
    # ITAE = |c| * sum(t_k) * dt = |c| * dt^2 * N(N-1)/2
    assert m.itae(T_GRID, e, DT) == pytest.approx(abs(c) * DT**2 * N * (N - 1) / 2)


def test_iae_exp_decay_rectangle_rule() -> None:
    e = np.exp(-T_GRID)
    exact = 1.0 - math.exp(-N * DT)  # integral_0^T exp(-t) dt
    # left rectangle rule overestimates a decreasing function by at most f(0) * dt
    got = m.iae(e, DT)
    assert exact <= got <= exact + DT
    # closed form of the geometric sum
    assert got == pytest.approx(DT * (1 - math.exp(-N * DT)) / (1 - math.exp(-DT)))
    # ISE of exp(-t) ~ 1/2, ITAE of exp(-t) ~ 1
    assert m.ise(e, DT) == pytest.approx(0.5, abs=DT)
    assert m.itae(T_GRID, e, DT) == pytest.approx(1.0, abs=2 * DT)


def test_rmse_sine() -> None:
    t = np.arange(0, 2 * np.pi, 2 * np.pi / 1000)
    assert m.rmse(np.sin(t)) == pytest.approx(1 / math.sqrt(2))


def test_control_energy_and_peak() -> None:
    u = np.array([1.0, -2.0, 3.0, -4.0])
    assert m.control_energy(u, 0.5) == pytest.approx(30.0 * 0.5)
    assert m.peak_abs(u) == 4.0
    assert m.peak_abs([1.0, np.nan]) == math.inf


def test_nan_propagates_in_sums() -> None:
    e = np.array([0.0, np.nan, 1.0])
    assert math.isnan(m.rmse(e))
    assert math.isnan(m.iae(e, DT))


def test_overflow_no_warning() -> None:
    e = np.array([1e200, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert m.ise(e, DT) == math.inf
        assert m.rmse(e) == math.inf


# --------------------------------------------------------------------------- max after t_from


def test_max_abs_error_after() -> None:
    e = np.array([5.0, -4.0, 0.1, -0.3, 0.2])
    t = np.arange(5.0)
    assert m.max_abs_error_after(t, e, 2.0) == pytest.approx(0.3)
    assert m.max_abs_error_after(t, e, 0.0) == 5.0
    assert m.max_abs_error_after(t, e, 4.0) == pytest.approx(0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(m.max_abs_error_after(t, e, 10.0))
        assert math.isnan(m.max_abs_error_after([], [], 0.0))
    # NaN in the window counts as +inf
    assert m.max_abs_error_after(t, [0, 0, 0, np.nan, 0], 1.0) == math.inf


# --------------------------------------------------------------------------- settling time


def test_settling_time_known_exit() -> None:
    e = np.full(N, 0.01)
    e[:300] = 1.0
    e[450] = -0.2  # last excursion outside the band at sample 450
    assert m.settling_time(T_GRID, e, 0.05) == pytest.approx(T_GRID[451])


def test_settling_time_band_is_inclusive() -> None:
    t = np.arange(4.0)
    assert m.settling_time(t, [1.0, 0.05, 0.05, 0.0], 0.05) == 1.0


def test_settling_time_never_and_always() -> None:
    t = np.arange(5.0) + 2.0
    assert m.settling_time(t, [0, 0, 0, 0, 1.0], 0.05) == math.inf
    assert m.settling_time(t, [0.0] * 5, 0.05) == 2.0  # t[0], not 0
    assert m.settling_time(t, [1.0] * 5, 0.05) == math.inf


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_settling_time_nonfinite_is_outside(bad: float) -> None:
    t = np.arange(6.0)
    assert m.settling_time(t, [0, 0, bad, 0, 0, 0], 0.05) == 3.0
    assert m.settling_time(t, [0, 0, 0, 0, 0, bad], 0.05) == math.inf


def test_settling_time_batch_equals_loop() -> None:
    rng = np.random.default_rng(0)
    n = 200
    t = np.arange(n) * DT
    decay = np.exp(-t / 0.3)
    E = rng.uniform(0.5, 2.0, (50, 1)) * decay + rng.normal(0, 0.01, (50, n))
    E[3, -1] = 1.0  # never settles
    E[4] = 0.0  # always inside
    E[5, 100] = np.nan  # NaN outside
    E[6, 0] = np.inf
    for band in (0.02, 0.05, 0.2):
        got = m.settling_time_batch(t, E, band)
        want = np.array([m.settling_time(t, row, band) for row in E])
        assert got.shape == (50,)
        np.testing.assert_array_equal(got, want)
    assert m.settling_time_batch(t, E, 0.05)[3] == math.inf
    assert m.settling_time_batch(t, E, 0.05)[4] == t[0]


def test_settling_time_batch_single_sample_and_empty() -> None:
    t = np.array([1.5])
    np.testing.assert_array_equal(
        m.settling_time_batch(t, [[0.0], [1.0], [np.nan]], 0.05), [1.5, np.inf, np.inf]
    )
    assert m.settling_time_batch(t, np.empty((0, 1)), 0.05).shape == (0,)


@settings(max_examples=200, deadline=None)
@given(
    e=arrays(
        np.float64,
        st.integers(1, 40),
        elements=st.floats(-2, 2, allow_nan=False) | st.just(np.nan),
    ),
    b1=st.floats(1e-6, 3.0),
    b2=st.floats(1e-6, 3.0),
)
def test_settling_time_monotone_in_band(e: np.ndarray, b1: float, b2: float) -> None:
    lo, hi = sorted((b1, b2))
    t = np.arange(e.size) * DT
    assert m.settling_time(t, e, hi) <= m.settling_time(t, e, lo)
    # batch agrees with the scalar version
    got = m.settling_time_batch(t, e[None, :], lo)[0]
    assert got == m.settling_time(t, e, lo)


# --------------------------------------------------------------------------- quantizer


def test_quantizer_switches() -> None:
    q = [0, 0, 1, 1, 1, -1, -1, 0, 0, 0, 2]
    assert m.quantizer_switches(q) == 4
    assert m.quantizer_switches([3.0]) == 0
    assert m.quantizer_switches([]) == 0
    assert m.quantizer_switches([1.0] * 10) == 0


# --------------------------------------------------------------------------- compute_metrics

KEYS = {
    "rmse", "iae", "ise", "itae", "max_abs_error_after_T", "settling_time", "settled_by_T",
    "control_energy", "u_mean", "u_var", "q_mean", "q_var", "quantizer_switches", "peak_abs_u",
    "diverged", "duration", "u_var_ddof1", "q_var_ddof1",
}  # fmt: skip


def test_compute_metrics_keys_types_values() -> None:
    t = np.arange(N) * DT
    e = np.where(t < 3.0, 1.0, 0.01)
    u = np.sin(t) * 10
    q = np.round(u)
    out = m.compute_metrics(t, e, u, q, DT, predefined_time=5.0)
    assert set(out) == KEYS
    json.dumps(out)  # JSON-serialisable
    for k, v in out.items():
        if k in ("settled_by_T", "diverged"):
            assert type(v) is bool
        elif k == "quantizer_switches":
            assert type(v) is int
        else:
            assert type(v) is float, k
    assert out["settling_time"] == pytest.approx(3.0)
    assert out["settled_by_T"] is True
    assert out["max_abs_error_after_T"] == pytest.approx(0.01)
    assert out["duration"] == pytest.approx(10.0)
    assert out["u_var"] == pytest.approx(np.var(u))
    assert out["u_var_ddof1"] == pytest.approx(np.var(u, ddof=1))
    assert out["q_mean"] == pytest.approx(np.mean(q))
    assert out["quantizer_switches"] == m.quantizer_switches(q)
    assert out["peak_abs_u"] == pytest.approx(np.max(np.abs(u)))
    assert out["diverged"] is False


def test_compute_metrics_never_settles() -> None:
    t = np.arange(10) * DT
    e = np.ones(10)
    out = m.compute_metrics(t, e, e, e, DT, predefined_time=0.05, diverged=True)
    assert out["settling_time"] == math.inf
    assert out["settled_by_T"] is False
    assert out["diverged"] is True
    assert out["quantizer_switches"] == 0


def test_compute_metrics_single_sample_no_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = m.compute_metrics([0.0], [0.0], [1.0], [1.0], DT, 1.0)
    assert math.isnan(out["u_var_ddof1"])
    assert out["u_var"] == 0.0


# --------------------------------------------------------------------------- cvar / summarize


def test_cvar_known() -> None:
    v = np.arange(1, 11, dtype=float)
    assert m.cvar(v, 0.1) == 10.0
    assert m.cvar(v, 0.3) == pytest.approx(9.0)  # mean(8, 9, 10)
    assert m.cvar(v, 0.3, worst="low") == pytest.approx(2.0)  # mean(1, 2, 3)
    assert m.cvar(v, 1.0) == pytest.approx(5.5)
    assert m.cvar(v, 0.01) == 10.0  # at least one sample
    assert m.cvar(v[::-1], 0.2) == pytest.approx(9.5)  # order-independent


def test_cvar_inf_and_nan() -> None:
    assert m.cvar([1.0, 2.0, math.inf], 0.1) == math.inf
    assert m.cvar([1.0, 2.0, np.nan], 0.1) == math.inf  # NaN counts as worst


def test_summarize() -> None:
    v = np.arange(1, 11, dtype=float)
    s = m.summarize(v)
    assert set(s) == {"mean", "std", "median", "worst", "cvar10"}
    assert s["mean"] == pytest.approx(5.5)
    assert s["std"] == pytest.approx(np.std(v))
    assert s["median"] == pytest.approx(5.5)
    assert s["worst"] == 10.0
    assert s["cvar10"] == 10.0
    assert m.summarize(v, worst="low")["worst"] == 1.0


def test_summarize_inf_no_warnings() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = m.summarize([1.0, 2.0, 3.0, math.inf])
    assert s["mean"] == math.inf
    assert s["worst"] == math.inf
    assert s["cvar10"] == math.inf
    assert s["median"] == pytest.approx(2.5)
    json.dumps(s)


# --------------------------------------------------------------------------- bad inputs


def test_errors() -> None:
    t = np.arange(5.0)
    e = np.zeros(5)
    with pytest.raises(ValueError, match="dt"):
        m.iae(e, 0.0)
    with pytest.raises(ValueError, match="dt"):
        m.ise(e, -1.0)
    with pytest.raises(ValueError, match="dt"):
        m.control_energy(e, math.nan)
    with pytest.raises(ValueError, match="band"):
        m.settling_time(t, e, 0.0)
    with pytest.raises(ValueError, match="band"):
        m.settling_time(t, e, -0.1)
    with pytest.raises(ValueError, match="band"):
        m.settling_time_batch(t, e[None], math.nan)
    with pytest.raises(ValueError, match="len"):
        m.settling_time(t, e[:3])
    with pytest.raises(ValueError, match="len"):
        m.itae(t, e[:4], DT)
    with pytest.raises(ValueError, match="len"):
        m.max_abs_error_after(t, e[:4], 0.0)
    with pytest.raises(ValueError, match="len"):
        m.settling_time_batch(t, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="E"):
        m.settling_time_batch(t, e)
    with pytest.raises(ValueError, match="len"):
        m.compute_metrics(t, e, e[:4], e, DT, 1.0)
    with pytest.raises(ValueError, match="dt"):
        m.compute_metrics(t, e, e, e, 0.0, 1.0)
    with pytest.raises(ValueError, match="band"):
        m.compute_metrics(t, e, e, e, DT, 1.0, band=0.0)
    with pytest.raises(ValueError, match="e"):
        m.rmse([])
    for alpha in (0.0, -0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="alpha"):
            m.cvar([1.0, 2.0], alpha)
    with pytest.raises(ValueError, match="worst"):
        m.cvar([1.0], 0.1, worst="mid")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="values"):
        m.summarize([])
