"""Phi^T Phi by factorisation against the literal sum over all tensor-grid nodes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.control.rbf import RBFGrid, phi_sq_factors, phi_sq_sum, phi_sq_sum_bruteforce
from predef_env.config import ConfigError


@pytest.mark.parametrize("q", [1, 2, 3, 4])
@pytest.mark.parametrize("n_centres", [1, 2, 3, 6])
@pytest.mark.parametrize("width", [0.5, 2.0])
def test_factorisation_matches_bruteforce(q: int, n_centres: int, width: float) -> None:
    rng = np.random.default_rng(100 * q + n_centres)
    centres = RBFGrid(n_centres=n_centres, width=width).centres
    # inside the grid, near it, and far outside (down to underflow)
    X = np.concatenate([rng.uniform(-2, 2, (20, q)), rng.normal(0, 4, (20, q)),
                        rng.uniform(-40, 40, (5, q))])
    fast = phi_sq_sum(X, centres, width)
    slow = phi_sq_sum_bruteforce(X, centres, width)
    assert fast.shape == slow.shape == (X.shape[0],)
    np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-290)
    assert np.all(fast >= 0.0) and np.all(np.isfinite(fast))


def test_per_input_centres() -> None:
    rng = np.random.default_rng(1)
    centres = np.stack([np.linspace(-1, 1, 4), np.linspace(0, 3, 4), np.linspace(-5, 0, 4)])
    X = rng.normal(0, 2, (10, 3))
    np.testing.assert_allclose(phi_sq_sum(X, centres, 1.5),
                               phi_sq_sum_bruteforce(X, centres, 1.5), rtol=1e-12)


def test_hand_value_single_input() -> None:
    # q = 1, centres {-2, 2}, w = 2, X = 0: phi_k = exp(-4/4), Phi^T Phi = 2 exp(-2)
    val = phi_sq_sum(np.array([0.0]), np.array([-2.0, 2.0]), 2.0)
    assert val == pytest.approx(2.0 * math.exp(-2.0), rel=1e-15)


def test_batched_shapes() -> None:
    centres = RBFGrid().centres
    X = np.random.default_rng(2).normal(size=(4, 5, 3))
    out = phi_sq_sum(X, centres, 2.0)
    assert out.shape == (4, 5)
    assert phi_sq_factors(X, centres, 2.0).shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, 3], phi_sq_sum(X[2, 3], centres, 2.0), rtol=1e-15)
    np.testing.assert_allclose(out, phi_sq_sum_bruteforce(X, centres, 2.0), rtol=1e-11)
    assert np.ndim(phi_sq_sum(np.zeros(3), centres, 2.0)) == 0


def test_huge_inputs_underflow_to_zero_without_warnings() -> None:
    centres = RBFGrid().centres
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        out = phi_sq_sum(np.array([[1e300, 0.0, -1e300], [1e6, 1e6, 1e6]]), centres, 2.0)
    np.testing.assert_array_equal(out, [0.0, 0.0])


def test_grid_centres_and_validation() -> None:
    np.testing.assert_allclose(RBFGrid().centres, [-2.0, -1.2, -0.4, 0.4, 1.2, 2.0])
    assert RBFGrid(n_centres=1).centres.tolist() == [0.0]
    with pytest.raises(ConfigError, match="n_centres"):
        RBFGrid(n_centres=0)
    with pytest.raises(ConfigError, match="n_centres"):
        RBFGrid(n_centres=2.5)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="width"):
        RBFGrid(width=0.0)
    with pytest.raises(ConfigError, match="low"):
        RBFGrid(low=1.0, high=1.0)
