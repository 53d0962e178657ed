"""The ETDRK4 matrices of a stack of plants: the per-row integrator's per-reset work.

:func:`etd_matrices_batch` gives, for k matrices A (k, m, m) and steps h (k,), what
:func:`predef_env.dynamics.etd_matrices` gives for one (E = e^{hA}, E2 = e^{hA/2}, P, W1..W3,
F; see :mod:`predef_env.dynamics`), agreeing with it to rounding (tests/predef_env/test_vector.py).
Where every |hA|_1 <= ``TAYLOR_MAX_NORM`` (the paper plant: about 0.1 to 0.3) each matrix
is one fixed combination of the powers (hA)^j, j <= J, so they come from J stacked 3 x 3
products and one matrix product with the table of coefficients, at a sixth of the cost of
the general path: a scaling-and-squaring Pade :func:`expm_batch` of a 4m x 4m block.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import cache

import numpy as np

__all__ = ["expm_batch", "etd_matrices_batch", "TAYLOR_MAX_NORM"]

TAYLOR_MAX_NORM = 1.0  # largest |hA|_1 of the power series path (J <= 18 terms)
_TAYLOR_TOL = 1e-18  # |hA|^(J+1) / (J+1)! below this: the series' remainder is negligible


# Pade coefficients b_0..b_m and the 1-norm bounds theta_m of Higham (SIAM J. Matrix Anal.
# Appl. 26, 2005), Table 2.3 / eq. (2.2): degree m is accurate to unit roundoff below theta_m.
_PADE = {
    3: (0.01495585217958292, (120.0, 60.0, 12.0, 1.0)),
    5: (0.2539398330063230, (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0)),
    7: (0.9504178996162932, (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0,
                             56.0, 1.0)),
    9: (2.097847961257068, (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0,
                            30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0)),
    13: (5.371920351148152, (64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                             1187353796428800.0, 129060195264000.0, 10559470521600.0,
                             670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0,
                             16380.0, 182.0, 1.0)),
}


def expm_batch(X: np.ndarray) -> np.ndarray:
    """e^X for a stack of square matrices X (..., m, m), as stacked numpy operations.

    Scaling and squaring with a diagonal Pade approximant (Higham 2005): the degree is the
    smallest in (3, 5, 7, 9, 13) whose bound covers the largest 1-norm of the stack (13 with
    scaling beyond that); each matrix is scaled by its own 2^-s and squared s times. Agrees
    with ``scipy.linalg.expm`` (which loops over a stack in Python) to rounding.
    """
    X = np.asarray(X, dtype=float)
    if X.size == 0:
        return X.copy()
    eye = np.eye(X.shape[-1])
    norm = np.max(np.sum(np.abs(X), axis=-2), axis=-1)  # 1-norm of each matrix
    s = np.zeros(norm.shape, dtype=np.int64)
    degree = next((d for d in (3, 5, 7, 9) if norm.max() <= _PADE[d][0]), 13)
    if degree == 13:
        s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / _PADE[13][0]))).astype(np.int64)
        X = X / np.exp2(s)[..., None, None]
    b = _PADE[degree][1]
    X2 = X @ X
    if degree == 13:
        X4 = X2 @ X2
        X6 = X4 @ X2
        U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2)
                 + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
        V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 \
            + b[0] * eye
    else:
        powers = [eye, X2]
        for _ in range(2, degree // 2 + 1):
            powers.append(powers[-1] @ X2)
        U = X @ sum(b[2 * j + 1] * P for j, P in enumerate(powers))
        V = sum(b[2 * j] * P for j, P in enumerate(powers))
    R = np.linalg.solve(V - U, V + U)
    for j in range(int(s.max(initial=0))):
        R = np.where((s > j)[..., None, None], R @ R, R)
    return R


def etd_matrices_batch(A: np.ndarray, h: np.ndarray) -> dict[str, np.ndarray]:
    """The ETDRK4 matrices (module docstring) of A (k, m, m) with steps h (k,): (k, m, m) each."""
    A = np.asarray(A, dtype=float)
    k = A.shape[0]
    Y = np.moveaxis(A, 0, -1) * np.asarray(h, dtype=float).reshape(k)  # (m, m, k): hA
    nu = float(np.abs(Y).sum(axis=0).max(initial=0.0))
    if k == 0 or nu > TAYLOR_MAX_NORM:
        return _etd_pade(A, h)
    J = next(j for j in range(1, 64) if nu ** (j + 1) / math.factorial(j + 1) <= _TAYLOR_TOL)
    m = A.shape[-1]
    powers = np.empty((J + 1, m, m, k))
    powers[0] = np.eye(m)[:, :, None]
    powers[1] = Y
    for j in range(2, J + 1):  # (hA)^j = (hA)^(j-1) hA, the sum over the middle index
        out = powers[j]
        np.multiply(powers[j - 1][:, 0:1], Y[0:1], out=out)
        for b in range(1, m):
            out += powers[j - 1][:, b:b + 1] * Y[b:b + 1]
    mats = (_taylor_coefficients(J) @ powers.reshape(J + 1, -1)).reshape(7, m, m, k)
    mats[2:] *= np.asarray(h, dtype=float).reshape(k)  # P, F, W1..W3 carry a factor h
    return dict(zip(("E", "E2", "P", "F", "W1", "W2", "W3"), np.moveaxis(mats, -1, 1)))


@cache
def _taylor_coefficients(J: int) -> np.ndarray:
    """(7, J+1): the weight of (hA)^j in E, E2, P/h, F/h, W1/h, W2/h, W3/h.

    With phi_k(Y) = sum_j Y^j/(j+k)!: e^Y, e^{Y/2}, phi_1(Y/2)/2, phi_1(Y), and W1 = h (phi_1
    - 3 phi_2 + 4 phi_3), W2 = 2 h (phi_2 - 2 phi_3), W3 = h (4 phi_3 - phi_2), whose weights
    (j+1)^2/(j+3)!, 2 (j+1)/(j+3)! and (1-j)/(j+3)! are exact fractions (no cancellation).
    """
    f = math.factorial
    rows = [[Fraction(1, f(j)), Fraction(1, f(j) * 2**j), Fraction(1, 2 * f(j + 1) * 2**j),
             Fraction(1, f(j + 1)), Fraction((j + 1) ** 2, f(j + 3)),
             Fraction(2 * (j + 1), f(j + 3)), Fraction(1 - j, f(j + 3))] for j in range(J + 1)]
    return np.array(rows, dtype=float).T


def _etd_pade(A: np.ndarray, h: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`etd_matrices_batch` by one batched expm (any h |A|).

    With t = h/2, the exponential of the block matrix ``t [[A, I, 0, 0], [0, 0, I, 0],
    [0, 0, 0, I], [0, 0, 0, 0]]`` has the top block row ``[e^{tA}, t phi_1(tA), t^2 phi_2(tA),
    t^3 phi_3(tA)]`` (the half step: E2 and P), and its square that of 2t = h (the full
    step). The block's norm is about h |A|, so a low Pade degree suffices (no norm-1
    identity blocks as in :func:`~predef_env.dynamics.phi_functions`).
    """
    A = np.asarray(A, dtype=float)
    k, m = A.shape[0], A.shape[-1]
    h = np.asarray(h, dtype=float).reshape(k, 1, 1)
    t = h / 2
    big = np.zeros((k, 4 * m, 4 * m))
    big[:, :m, :m] = A * t
    for j in range(3):
        big[:, j * m:(j + 1) * m, (j + 1) * m:(j + 2) * m] = t * np.eye(m)
    R = expm_batch(big)
    top = R[:, :m, :] @ R  # top block row of e^{h block} = (e^{t block})^2
    H1, H2, H3 = (top[:, :, j * m:(j + 1) * m] for j in (1, 2, 3))  # h^j phi_j(hA)
    return {"E": top[:, :, :m], "E2": R[:, :m, :m], "P": R[:, :m, m:2 * m],
            "W1": H1 - 3 * H2 / h + 4 * H3 / h**2, "W2": 2 * H2 / h - 4 * H3 / h**2,
            "W3": 4 * H3 / h**2 - H2 / h, "F": H1}
