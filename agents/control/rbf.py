"""Gaussian RBF networks on a full tensor grid: the scalar Phi^T Phi, eqs. (13)-(17).

The paper's basis functions (15) are

    phi_k(X) = exp(-||X - c_k||^2 / w^2),   Phi(X) = [phi_1(X), ..., phi_l(X)]^T,

with the centres c_k on a full tensor grid (Section 4: 6 centres per input, evenly spaced on
[-2, 2], one width w = 2, hence 6^3, 6^7 and 6^10 nodes). The adaptive controller never uses
the weights, only the scalar Phi^T Phi (it estimates eta_s = ||xi_s||^2). Because
phi_k^2 = prod_j exp(-2 (X_j - c_kj)^2 / w^2) and the grid is a Cartesian product, the sum
over all nodes factorises exactly:

    Phi^T Phi = sum_k phi_k^2 = prod_{j=1..q} sum_{c in grid_j} exp(-2 (X_j - c)^2 / w^2),

which costs O(q * n_centres) instead of O(n_centres^q). :func:`phi_sq_sum` implements this;
:func:`phi_sq_sum_bruteforce` enumerates the nodes and exists for tests only.

Units: X has the units of the network inputs (rad, rad/s, ..., and the dimensionless
eta_hat); w has the same units; Phi^T Phi is dimensionless.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from predef_env.config import ConfigError, _as_float, check_positive

__all__ = ["RBFGrid", "phi_sq_factors", "phi_sq_sum", "phi_sq_sum_bruteforce"]


@dataclass
class RBFGrid:
    """One axis of a tensor grid, shared by every input: ``n_centres`` centres on [low, high].

    Section 4 of the paper: 6 centres per input, evenly spaced on [-2, 2], width 2.
    With ``n_centres == 1`` the single centre is the midpoint (low + high) / 2.
    """

    n_centres: int = 6
    low: float = -2.0
    high: float = 2.0
    width: float = 2.0

    def __post_init__(self) -> None:
        n = self.n_centres
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(
                f"rbf.n_centres must be an integer >= 1 (allowed range [1, inf)), got {n!r}"
            )
        self.n_centres = int(n)
        self.low = _as_float("rbf.low", self.low)
        self.high = _as_float("rbf.high", self.high)
        if not self.low < self.high:
            raise ConfigError(
                f"rbf.low must be < rbf.high, got low={self.low!r}, high={self.high!r}"
            )
        self.width = check_positive("rbf.width", self.width)

    @property
    def centres(self) -> np.ndarray:
        """The centres of one axis, shape (n_centres,)."""
        if self.n_centres == 1:
            return np.array([0.5 * (self.low + self.high)])
        return np.linspace(self.low, self.high, self.n_centres)


def phi_sq_factors(X: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Per-input factors f_j = sum_c exp(-2 (X_j - c)^2 / w^2), shape (..., q).

    ``centres`` is (n,) (the same axis for every input) or (q, n) (one axis per input).
    Phi^T Phi is the product of these over the last axis (see :func:`phi_sq_sum`).
    """
    X = np.asarray(X, dtype=float)
    centres = np.asarray(centres, dtype=float)
    k = -2.0 / (float(width) * float(width))
    with np.errstate(over="ignore"):  # (X - c)^2 -> inf for huge X gives exp(-inf) = 0
        diff = X[..., None] - centres
        return np.exp(k * (diff * diff)).sum(axis=-1)


def phi_sq_sum(X: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Phi^T Phi of a full tensor-grid Gaussian RBF network, exact by factorisation.

    Parameters
    ----------
    X : array (..., q)
        Network inputs; leading dimensions are a batch.
    centres : array (n,) or (q, n)
        Grid axis shared by all inputs, or one axis per input.
    width : float
        The common width w of (15) (same units as X).

    Returns
    -------
    array (...)
        sum_k phi_k(X)^2 over all n^q nodes; cost O(q n).
    """
    return np.prod(phi_sq_factors(X, centres, width), axis=-1)


def phi_sq_sum_bruteforce(X: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Phi^T Phi by enumerating all n^q nodes (tests only; memory O(batch * n^q * q)).

    Builds Phi(X) = [exp(-||X - c_k||^2 / w^2)]_k literally and returns Phi^T Phi.
    """
    X = np.asarray(X, dtype=float)
    q = X.shape[-1]
    centres = np.asarray(centres, dtype=float)
    axes = [centres] * q if centres.ndim == 1 else [centres[j] for j in range(q)]
    nodes = np.array(list(itertools.product(*axes)), dtype=float)  # (n^q, q)
    diff = X[..., None, :] - nodes  # (..., n^q, q)
    phi = np.exp(-(diff * diff).sum(axis=-1) / (float(width) ** 2))  # (..., n^q)
    return (phi * phi).sum(axis=-1)
