"""One numerical kernel: advance plant states over one control period with the input held.

The plant is ``x' = A x + N(x)`` with ``N(x) = n(x) + b q + e_d d`` (see
:mod:`predef_env.plant`): A constant, n the nonlinear remainder, q = Q(u) and the load
disturbance d held over the period (zero-order hold). The default scheme is the
exponential time-differencing Runge-Kutta method ETDRK4 of Cox & Matthews (J. Comput. Phys.
176, 2002) in phi-function form, with phi_k = phi_k(hA), P = phi_1(hA/2)::

    a   = e^{hA/2} x + h/2 P N(x)
    b   = e^{hA/2} x + h/2 P N(a)
    c   = e^{hA/2} a + h/2 P (2 N(b) - N(x))
    x+  = e^{hA} x + h [(phi_1 - 3 phi_2 + 4 phi_3) N(x) + 2 (phi_2 - 2 phi_3) (N(a) + N(b))
                       + (4 phi_3 - phi_2) N(c)]

It is exact for the linear part and for the held inputs (constant N), so the dawson1994
electrical pole near -200 1/s costs no sub-steps and is unconditionally stable, and fourth
order in h for n. The phi-functions come from one matrix exponential of a block matrix
(no inverse of A, which is singular here). ``method="rk4"`` is classic RK4 on the whole
right-hand side, for cross-checks.

Sub-steps: ``substeps=None`` picks ``ceil(dt * rate / 0.05)`` (at least 1) with ``rate`` the
plant's declared stiffness of n (for the electromechanical plant sqrt(N/M), the small-angle
pendulum frequency) and, for ``rk4``, the largest |eigenvalue| of A as well. Measured
accuracy against ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-13) is in the tests.

Two entry points share the matrices: :meth:`HeldInputIntegrator.advance` for a batch of
states (arrays, the vector environment) and :meth:`HeldInputIntegrator.advance_one` for one
state as plain floats (the single environment; numpy overhead dominates at n = 1).
:class:`PerRowIntegrator` is the same scheme with one electromechanical plant per row (the
vector environment with parameter randomisation): its matrices come from
:func:`predef_env.etd_batch.etd_matrices_batch` once per batch of resets, and its step is
:meth:`~HeldInputIntegrator.advance_one`'s arithmetic on (n,) columns, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from predef_env.config import check_choice, check_positive
from predef_env.etd_batch import etd_matrices_batch, expm_batch
from predef_env.plant import (
    ElectromechanicalPlant,
    ElectromechParams,
    StrictFeedbackPlant,
    electromech_linear_part,
)

__all__ = ["HeldInputIntegrator", "PerRowIntegrator", "phi_functions", "etd_matrices",
           "auto_substeps"]

_H_RATE_TARGET = 0.05  # h * rate per sub-step: 1e-6 relative accuracy with margin (tests)


def phi_functions(X: np.ndarray, k_max: int = 3) -> list[np.ndarray]:
    """[e^X, phi_1(X), .., phi_kmax(X)], phi_k(X) = sum_j X^j/(j+k)!, from one block expm.

    X is (m, m) (``scipy.linalg.expm``) or a stack (..., m, m) (:func:`expm_batch`).
    """
    m = X.shape[-1]
    big = np.zeros(X.shape[:-2] + ((k_max + 1) * m,) * 2)
    big[..., :m, :m] = X
    for k in range(k_max):
        big[..., k * m:(k + 1) * m, (k + 1) * m:(k + 2) * m] = np.eye(m)
    top = (expm(big) if X.ndim == 2 else expm_batch(big))[..., :m, :]
    return [top[..., k * m:(k + 1) * m] for k in range(k_max + 1)]


def etd_matrices(A: np.ndarray, h: float | np.ndarray) -> dict[str, np.ndarray]:
    """The ETDRK4 matrices for x' = A x + N with step h (module docstring).

    A (m, m) or (..., m, m), h a float or an array broadcasting against A (e.g. (n, 1, 1)).
    Returns E = e^{hA}, E2 = e^{hA/2}, P = h/2 phi_1(hA/2), the weights W1, W2, W3 of N(x),
    N(a) + N(b) and N(c), and F = h phi_1(hA) (the exact response to held inputs).
    """
    E, p1, p2, p3 = phi_functions(A * h)
    E2, p1_half = phi_functions(A * h / 2, 1)
    return {"E": E, "E2": E2, "P": (h / 2) * p1_half, "W1": h * (p1 - 3 * p2 + 4 * p3),
            "W2": h * 2 * (p2 - 2 * p3), "W3": h * (4 * p3 - p2), "F": h * p1}


def auto_substeps(dt: float, rate: float | np.ndarray) -> int | np.ndarray:
    """Sub-steps per period for a stiffness ``rate`` (1/s): ceil(dt rate / 0.05), at least 1.

    ``rate`` a float (returns an int) or an array (returns an int64 array).
    """
    if np.ndim(rate):
        return np.maximum(1, np.ceil(dt * np.asarray(rate) / _H_RATE_TARGET)).astype(np.int64)
    return max(1, math.ceil(dt * rate / _H_RATE_TARGET))


class HeldInputIntegrator:
    """Advance x over one control period ``dt`` with q held, in ``substeps`` fixed steps."""

    def __init__(self, plant: StrictFeedbackPlant, dt: float, substeps: int | None = None,
                 method: str = "etdrk4"):
        self.plant = plant
        self.dt = check_positive("dt", dt)
        self.method = check_choice("integrator", method, ("etdrk4", "rk4"))
        if substeps is None:
            rate = plant.stiffness
            if method == "rk4":
                rate = max(rate, float(np.max(np.abs(np.linalg.eigvals(plant.A)))))
            substeps = auto_substeps(self.dt, rate)
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.substeps = int(substeps)
        self.h = h = self.dt / self.substeps
        m = plant.order
        # A held load disturbance d enters the mechanical equation x_2 (x_1 for m = 1).
        self.disturbance_index = 1 if m >= 2 else 0
        self.e_d = np.zeros(m)
        self.e_d[self.disturbance_index] = 1.0
        mats = etd_matrices(plant.A, h)
        self.E, self.E2, self.P = mats["E"], mats["E2"], mats["P"]  # P = h/2 phi_1(hA/2)
        self.W1, self.W2, self.W3 = mats["W1"], mats["W2"], mats["W3"]
        self.F = mats["F"]  # exact response to the held inputs
        # Scalar fast path for the electromechanical plant: N(x) = (0, -N/M sin x1 + d, q).
        self._electromech = isinstance(plant, ElectromechanicalPlant)
        if self._electromech:
            self._c = plant.n_over_m
            self._mats = [[list(map(float, r)) for r in M]
                          for M in (self.E, self.E2, self.P, self.W1, self.W2, self.W3, self.F)]

    # --- batch ----------------------------------------------------------------------------
    def _forcing(self, q: np.ndarray, d: np.ndarray | None) -> np.ndarray:
        f = np.multiply.outer(q, self.plant.b)
        if d is not None:
            f = f + np.multiply.outer(d, self.e_d)
        return f

    def advance(self, x: np.ndarray, q: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
        """States after one period: x (n, m), q (n,), held disturbance d (n,) -> (n, m)."""
        x = np.array(x, dtype=float, copy=True)
        f = self._forcing(np.asarray(q, dtype=float), d)
        step = self._etd_step if self.method == "etdrk4" else self._rk4_step
        for _ in range(self.substeps):
            x = step(x, f)
        return x

    def _etd_step(self, x, f):
        n = self.plant.nonlinear
        E2, P = self.E2.T, self.P.T  # row-vector convention: x @ M.T
        Nu = n(x) + f
        e2x = x @ E2
        a = e2x + Nu @ P
        Na = n(a) + f
        Nb = n(e2x + Na @ P) + f
        Nc = n(a @ E2 + (2.0 * Nb - Nu) @ P) + f
        return x @ self.E.T + Nu @ self.W1.T + (Na + Nb) @ self.W2.T + Nc @ self.W3.T

    def _rk4_step(self, x, f):
        h, A = self.h, self.plant.A

        def F(z):  # the whole right-hand side, the held inputs (q, d) in f
            return z @ A.T + self.plant.nonlinear(z) + f

        k1 = F(x)
        k2 = F(x + (h / 2) * k1)
        k3 = F(x + (h / 2) * k2)
        k4 = F(x + h * k3)
        return x + (h / 6) * (k1 + 2.0 * (k2 + k3) + k4)

    # --- one state, plain floats ----------------------------------------------------------
    def advance_one(self, x: list[float] | tuple[float, ...], q: float,
                    d: float = 0.0) -> list[float]:
        """Same as :meth:`advance` for one state, with Python floats (fast at n = 1)."""
        if not (self._electromech and self.method == "etdrk4"):
            dd = None if d == 0.0 else np.array([d])
            return self.advance(np.asarray(x, dtype=float)[None], np.array([q]), dd)[0].tolist()
        E, E2, P, W1, W2, W3, F = self._mats
        c, sin = self._c, math.sin
        # Exact response to the held inputs over one sub-step: F (0, d, q).
        f0 = F[0][1] * d + F[0][2] * q
        f1 = F[1][1] * d + F[1][2] * q
        f2 = F[2][1] * d + F[2][2] * q
        pq0 = P[0][1] * d + P[0][2] * q
        pq1 = P[1][1] * d + P[1][2] * q
        pq2 = P[2][1] * d + P[2][2] * q
        (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E
        _, (g10, g11, g12), (g20, g21, g22) = E2
        p01, p11, p21 = P[0][1], P[1][1], P[2][1]
        w01, w11, w21 = W1[0][1], W1[1][1], W1[2][1]
        v01, v11, v21 = W2[0][1], W2[1][1], W2[2][1]
        z01, z11, z21 = W3[0][1], W3[1][1], W3[2][1]
        g00, g01, g02 = E2[0]
        x0, x1, x2 = x
        for _ in range(self.substeps):
            # N(z) = (0, s(z) + d, q) with s(z) = -c sin z_0: only column 1 of each matrix
            # meets the nonlinearity; the constant (d, q) parts are in f and pq.
            su = -c * sin(x0)
            e2x0 = g00 * x0 + g01 * x1 + g02 * x2
            a0 = e2x0 + p01 * su + pq0
            a1 = g10 * x0 + g11 * x1 + g12 * x2 + p11 * su + pq1
            a2 = g20 * x0 + g21 * x1 + g22 * x2 + p21 * su + pq2
            sa = -c * sin(a0)
            sb = -c * sin(e2x0 + p01 * sa + pq0)
            sc = -c * sin(g00 * a0 + g01 * a1 + g02 * a2 + p01 * (2.0 * sb - su) + pq0)
            sab = sa + sb
            x0, x1, x2 = (e00 * x0 + e01 * x1 + e02 * x2 + w01 * su + v01 * sab + z01 * sc + f0,
                          e10 * x0 + e11 * x1 + e12 * x2 + w11 * su + v11 * sab + z11 * sc + f1,
                          e20 * x0 + e21 * x1 + e22 * x2 + w21 * su + v21 * sab + z21 * sc + f2)
        return [x0, x1, x2]


class PerRowIntegrator:
    """:class:`HeldInputIntegrator` with its own electromechanical plant in each of n rows.

    The vector environment's plants under parameter randomisation. :meth:`set_plants` gives
    rows new parameters (a batch from :meth:`ElectromechParams.scaled
    <predef_env.plant.ElectromechParams.scaled>`): their sub-step counts (automatic as in
    :class:`HeldInputIntegrator`, per row, unless ``substeps`` is given) and matrices (one
    :func:`~predef_env.etd_batch.etd_matrices_batch` for the batch). :meth:`advance` steps
    all rows: for ETDRK4 the arithmetic of :meth:`HeldInputIntegrator.advance_one` on (n,)
    columns (the same numbers as advance_one with these matrices; they agree with each row's
    own integrator's to rounding), for RK4 the batched RK4 with per-row A. Rows with fewer
    sub-steps than others keep their state on the extra ones.

    Args:
        n: number of rows.
        dt: control period (s).
        substeps: sub-steps per period for every row, or None (automatic, per row).
        method: ``"etdrk4"`` or ``"rk4"``.
    """

    def __init__(self, n: int, dt: float, substeps: int | None = None, method: str = "etdrk4"):
        self.n = int(n)
        self.dt = check_positive("dt", dt)
        self.method = check_choice("integrator", method, ("etdrk4", "rk4"))
        if substeps is not None and (int(substeps) != substeps or substeps < 1):
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        self._fixed_substeps = None if substeps is None else int(substeps)
        self.substeps = np.ones(self.n, dtype=np.int64)
        self.n_over_m = np.zeros(self.n)
        self.A = np.zeros((self.n, 3, 3))
        # ETDRK4 coefficients as (matrix row, column, n), each plant's entries along the
        # last axis. Of P, W1..W3 and F only the columns that meet N = (0, s(x) + d, q)
        # (column 1: s and d; column 2: q). GP = [E2 | P col 1] acts on (x, s(x)), and
        # EW = [E | W1 W2 W3 col 1] on (x, s(x), s(a) + s(b), s(c)).
        self._GP = np.zeros((3, 4, self.n))
        self._EW = np.zeros((3, 6, self.n))
        # The held inputs' columns: [F | P][:, :, (1, 2)], so (f, pq) = H (d, q) in one einsum.
        self._H = np.zeros((2, 3, 2, self.n))
        self._neg_c = np.zeros(self.n)  # -N/M: s(z) = -N/M sin z_0
        self._n_all = self._n_sub = 1  # fewest and most sub-steps of a row
        self._tails: list | None = None

    def set_plants(self, rows: np.ndarray, params: ElectromechParams) -> None:
        """Give ``rows`` (k,) the plants of ``params`` (fields (k,) arrays, or floats)."""
        rows = np.asarray(rows)
        k = rows.size
        c = np.broadcast_to(params.N / params.M, (k,))
        A = np.broadcast_to(np.diag(np.ones(2), k=1) + electromech_linear_part(params), (k, 3, 3))
        if self._fixed_substeps is not None:
            sub = np.full(k, self._fixed_substeps, dtype=np.int64)
        else:
            rate = np.sqrt(c)  # the plant's stiffness, as ElectromechanicalPlant declares it
            if self.method == "rk4":
                rate = np.maximum(rate, np.max(np.abs(np.linalg.eigvals(A)), axis=-1))
            sub = auto_substeps(self.dt, rate)
        self.substeps[rows] = sub
        self._n_all, self._n_sub = int(self.substeps.min()), int(self.substeps.max())
        self._tails = None  # rows with extra sub-steps, gathered again on the next advance
        self.n_over_m[rows] = c
        self._neg_c[rows] = -c
        self.A[rows] = A
        if self.method == "etdrk4" and k:
            mats = etd_matrices_batch(A, self.dt / sub)
            self._GP[:, :3, rows] = np.moveaxis(mats["E2"], 0, -1)
            self._GP[:, 3, rows] = mats["P"][:, :, 1].T
            self._EW[:, :3, rows] = np.moveaxis(mats["E"], 0, -1)
            for j, key in enumerate(("W1", "W2", "W3")):
                self._EW[:, 3 + j, rows] = mats[key][:, :, 1].T
            for j in (0, 1):
                self._H[0, :, j, rows] = mats["F"][:, :, 1 + j]
                self._H[1, :, j, rows] = mats["P"][:, :, 1 + j]

    def advance(self, x: np.ndarray, q: np.ndarray, d: np.ndarray | None = None) -> np.ndarray:
        """States after one period: x (n, m), q (n,), held disturbance d (n,) -> (n, m).

        For ETDRK4 the result is a transposed view of a fresh (m, n) array (its columns
        contiguous).
        """
        x = np.asarray(x, dtype=float)
        q = np.asarray(q, dtype=float)
        n_all, n_sub = self._n_all, self._n_sub
        if self.method == "rk4":
            return self._rk4(x, q, d, n_sub, n_all != n_sub)
        Z = np.empty((6, x.shape[0]))  # x, s(x), s(a) + s(b), s(c): see _etd_substep
        Z[:3] = x.T
        coef = (self._GP, self._EW, self._neg_c)
        f, pq = _held_inputs(self._H, q, d)
        for _ in range(n_all):
            _etd_substep(Z, coef, f, pq)
        # Rows with more sub-steps: the extra ones on those rows only (their held inputs
        # and states gathered; rows 3.. of Z are rewritten by each sub-step).
        if n_all < n_sub:
            if self._tails is None:
                self._tails = [self._rows_coef(np.flatnonzero(self.substeps > s))
                               for s in range(n_all, n_sub)]
            for live, sub_coef in self._tails:
                Zl = np.empty((6, live.size))
                Zl[:3] = Z[:3, live]
                sub = (np.ascontiguousarray(v[:, live]) for v in (f, pq))
                _etd_substep(Zl, sub_coef, *sub)
                Z[:3, live] = Zl[:3]
        return Z[:3].T

    def _rows_coef(self, live: np.ndarray) -> tuple[np.ndarray, tuple]:
        """The ETDRK4 coefficients of rows ``live`` (for the rows with extra sub-steps).

        C-contiguous, as every operand of _etd_substep: einsum's loop order follows the
        operands' memory layout, and only with n innermost does it sum left to right.
        """
        return live, tuple(np.ascontiguousarray(v[..., live])
                           for v in (self._GP, self._EW, self._neg_c))

    def _rk4(self, x, q, d, n_sub, ragged):
        h = (self.dt / self.substeps)[:, None]
        forcing = np.zeros_like(x)
        forcing[:, 2] = q
        if d is not None:
            forcing[:, 1] = d
        A, c = self.A, self.n_over_m

        def F(z):  # the whole right-hand side, per-row A, the held inputs in forcing
            out = np.einsum("nij,nj->ni", A, z) + forcing
            out[:, 1] -= c * np.sin(z[:, 0])
            return out

        for s in range(n_sub):
            k1 = F(x)
            k2 = F(x + (h / 2) * k1)
            k3 = F(x + (h / 2) * k2)
            k4 = F(x + h * k3)
            y = x + (h / 6) * (k1 + 2.0 * (k2 + k3) + k4)
            x = np.where((s < self.substeps)[:, None], y, x) if ragged else y
        return x


def _held_inputs(H: np.ndarray, q: np.ndarray, d: np.ndarray | None) -> np.ndarray:
    """(f, pq) (2, 3, n): f = F (0, d, q), pq = P (0, d, q), as advance_one (d = 0: no d term).

    H (2, 3, 2, n) holds columns 1 and 2 of F and of P; a sum of two products is the same
    in either order, so the einsum gives advance_one's numbers.
    """
    if d is None:
        return H[:, :, 1] * q
    dq = np.empty((2, q.size))
    dq[0], dq[1] = d, q
    return np.einsum("oijn,jn->oin", H, dq)


def _etd_substep(Z: np.ndarray, coef: tuple, f: np.ndarray, pq: np.ndarray) -> None:
    """One ETDRK4 sub-step of :class:`PerRowIntegrator`, in place on Z[:3] (the states).

    advance_one's arithmetic in its order, one row per state; einsum sums a row of a
    coefficient matrix times Z left to right, as advance_one's expressions do. Z (6, n) holds
    x, then s(x), s(a) + s(b) and s(c) (s(z) = -N/M sin z_0), which EW = [E | W1 W2 W3] and
    GP = [E2 | P] multiply.
    """
    if Z.shape[1] == 1:  # einsum sums over j in another order for one column: use two
        Z2 = np.repeat(Z, 2, axis=1)
        _etd_substep(Z2, tuple(np.repeat(v, 2, axis=-1) for v in coef),
                     np.repeat(f, 2, axis=-1), np.repeat(pq, 2, axis=-1))
        Z[:3] = Z2[:3, :1]
        return
    GP, EW, neg_c = coef
    sin, einsum = np.sin, np.einsum
    X, su = Z[:3], Z[3]
    G0, p01, pq0 = GP[0, :3], GP[0, 3], pq[0]
    np.multiply(neg_c, sin(X[0]), out=su)
    a = einsum("ijn,jn->in", GP, Z[:4]) + pq
    sa = neg_c * sin(a[0])
    sb = neg_c * sin(einsum("jn,jn->n", G0, X) + p01 * sa + pq0)
    np.add(sa, sb, out=Z[4])
    np.multiply(neg_c, sin(einsum("jn,jn->n", G0, a) + p01 * (2.0 * sb - su) + pq0), out=Z[5])
    X[...] = einsum("ijn,jn->in", EW, Z) + f
