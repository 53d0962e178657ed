"""The vector env's batched kernels give their reference's numbers bit for bit.

- ``HysteresisQuantizer.interval_batch`` (a bucket table over the float's bits) = the scalar
  ``interval`` (bisect on the same thresholds), at and next to every threshold;
- ``PerRowIntegrator.advance`` (ETDRK4) = ``HeldInputIntegrator.advance_one`` with the same
  matrices, for ragged sub-step counts, one-row tails and n = 1;
- ``etd_batch.etd_matrices_batch``: its power-series path and its Pade path agree with
  ``etd_matrices`` (scipy) to rounding;
- ``SubEnvRandomness.noise_columns`` = the noisy columns of ``noise``, value for value.
"""

from __future__ import annotations

import numpy as np
import pytest

from predef_env import dynamics
from predef_env.dynamics import HeldInputIntegrator, PerRowIntegrator
from predef_env.etd_batch import TAYLOR_MAX_NORM, _etd_pade, etd_matrices_batch
from predef_env.plant import PRESETS, ElectromechanicalPlant
from predef_env.quantizer import HysteresisQuantizer


@pytest.mark.parametrize("rho, u_min", [(0.96, 0.99), (0.5, 0.1), (0.9, 1e-300), (0.3, 1e200),
                                        (0.999, 2.0)])
def test_interval_batch_equals_scalar_interval(rho, u_min):
    q = HysteresisQuantizer(rho, u_min)
    thr = q._thr[np.isfinite(q._thr)]
    a = np.concatenate([thr, np.nextafter(thr, 0.0), np.nextafter(thr, np.inf), -thr,
                        [0.0, -0.0, thr[0] / 2], np.random.default_rng(0).uniform(0, thr[-1], 500)])
    a = a[a <= q._thr[-1]]  # interval_batch grows the table beyond; the scalar form too
    np.testing.assert_array_equal(q.interval_batch(a), [q.interval(float(v)) for v in a])
    if rho == 0.96:  # the paper's quantizer takes the table path
        assert q._thr_index is not None


def test_interval_batch_grows_the_thresholds():
    q = HysteresisQuantizer()
    a = np.array([1e3, 5.0, 0.5])
    got = q.interval_batch(a)
    np.testing.assert_array_equal(got, [q.interval(float(v)) for v in a])
    assert q._thr_index is not None and q._thr[-1] >= 1e3


def _row_integrators(params_rows, h_rows, monkeypatch):
    """Each row's HeldInputIntegrator built on the batch's matrices for that row."""
    singles = []
    for i, p in enumerate(params_rows):
        plant = ElectromechanicalPlant(p)
        mats = etd_matrices_batch(plant.A[None], np.array([h_rows[i]]))
        monkeypatch.setattr(dynamics, "etd_matrices",
                            lambda A, h, mats=mats: {k: v[0] for k, v in mats.items()})
        singles.append(HeldInputIntegrator(plant, 0.01))
    monkeypatch.undo()
    return singles


@pytest.mark.parametrize("pick", ["ragged", "one_tail_row", "single_row", "all_short"])
def test_per_row_integrator_is_advance_one_bit_for_bit(pick, monkeypatch):
    nominal = PRESETS["paper"]
    rng = np.random.default_rng(3)
    pool = rng.uniform(0.8, 1.2, (400, 10))
    probe = PerRowIntegrator(len(pool), 0.01)
    probe.set_plants(np.arange(len(pool)), nominal.scaled(pool))
    short, long = np.flatnonzero(probe.substeps == 2), np.flatnonzero(probe.substeps == 3)
    assert short.size and long.size
    rows = {"ragged": np.r_[short[:20], long[:12]], "one_tail_row": np.r_[short[:6], long[:1]],
            "single_row": long[:1], "all_short": short[:9]}[pick]
    factors = pool[rows]
    n = len(rows)
    ints = PerRowIntegrator(n, 0.01)
    ints.set_plants(np.arange(n), nominal.scaled(factors))
    singles = _row_integrators([nominal.scaled(f) for f in factors], 0.01 / ints.substeps,
                               monkeypatch)
    assert [s.substeps for s in singles] == ints.substeps.tolist()
    x = rng.uniform(-2.0, 2.0, (n, 3))
    q, d = rng.uniform(-50.0, 50.0, n), rng.uniform(-1.0, 1.0, n)
    for dist in (None, d):
        got = np.asarray(ints.advance(x, q, dist))
        want = [s.advance_one(list(xi), qi, 0.0 if dist is None else di)
                for s, xi, qi, di in zip(singles, x.tolist(), q.tolist(), d.tolist())]
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("preset, taylor", [("paper", True), ("dawson1994", False)])
def test_etd_matrices_batch_paths_match_scipy(preset, taylor):
    rng = np.random.default_rng(5)
    A = np.stack([ElectromechanicalPlant(PRESETS[preset].scaled(f)).A
                  for f in rng.uniform(0.7, 1.3, (24, 10))])
    h = 0.01 / rng.integers(1, 4, 24)
    assert (np.abs(A * h[:, None, None]).sum(axis=1).max() <= TAYLOR_MAX_NORM) == taylor
    got, pade = etd_matrices_batch(A, h), _etd_pade(A, h)
    for i in range(24):
        want = dynamics.etd_matrices(A[i], h[i])
        for key, value in want.items():
            tol = 1e-13 * np.abs(value).max()
            np.testing.assert_allclose(got[key][i], value, rtol=0, atol=tol, err_msg=key)
            if not taylor:  # beyond the series' norm: the Pade path itself
                np.testing.assert_array_equal(got[key][i], pade[key][i])
    assert etd_matrices_batch(A[:0], h[:0])["E"].shape == (0, 3, 3)


def test_noise_columns_are_the_noisy_columns_of_noise():
    from predef_env.vector import QuantizedElectromechVectorEnv

    kw = dict(measurement_noise=[1e-3, 0.0, 1e-2], max_episode_steps=50)
    a, b = (QuantizedElectromechVectorEnv(12, backend="arrays", **kw) for _ in range(2))
    a.reset(seed=4)
    b.reset(seed=4)
    ra, rb = a._rows.random, b._rows.random
    np.testing.assert_array_equal(ra.noise_cols, [0, 2])
    skip = np.arange(12) % 4 == 1
    for rows, sk in ((None, None), (np.array([3, 7, 1]), None), (None, skip)):
        cols = ra.noise_columns(rows, sk)
        full = rb.noise(rows, sk)
        np.testing.assert_array_equal(cols, full[:, [0, 2]].T)
        np.testing.assert_array_equal(full[:, 1], 0.0)
