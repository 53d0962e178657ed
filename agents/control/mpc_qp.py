"""The condensed quadratic program of the MPC controller (:mod:`agents.control.mpc`), batched.

Reads, per row of a batch (n closed loops) and for a horizon of N periods: the measured
state x0 (n, 3), the reference states x_r,0..N (n, N+1, 3), the reference inputs
q_ff,0..N-1 (n, N) and an input sequence q̄ (n, N) to linearise about (all in the
environment's raw units: rad, rad/s, rad/s^2 = I/M, rad/s^3). Writes the QP in the scaled
input z = q / :data:`U_REF` plus one slack per soft constraint (:class:`QPBuilder`, one
CasADi function for the whole batch), and solves it: first in closed form for every row at
once (:meth:`CondensedQP.unconstrained`), then, for the rows whose unconstrained optimum
breaks a constraint, one by one with a CasADi ``conic`` solver (:class:`QPSolver`).

**Prediction**. The nominal sampled model of
:func:`agents.control._common.sampled_model`, x_{k+1} = Ad x_k + Bd q_k + Gd w(mu_k),
mu = x1 + x2 dt/2, w = -a sin mu, is linearised about the trajectory x̄ it follows from x0
under q̄ (one real-time iteration: x̄_0 = x0 is exact): w(mu) ~ w(mū_k) + J_k (mu - mū_k),
J_k = -a cos mū_k, so x_{k+1} = A_k x_k + Bd q_k + d_k with A_k = Ad + Gd J_k [1, dt/2, 0]
and d_k = Gd (w(mū_k) - J_k mū_k). Condensed: x_k = f_k + T_k z (f_k: 3, T_k: 3 x N),
exact at z = q̄/U_REF.

**Cost** sum_{k=1}^{N-1} |x_k - x_r,k|^2_W + |x_N - x_r,N|^2_P + rho sum_k (z_k - z_ff,k)^2
+ sum_j (c1 s_j + c2 s_j^2): W = diag(weights), P the terminal weight (the discrete Riccati
solution of the linearised error model, so that without active constraints the MPC is the
infinite-horizon LQR), z_ff = q_ff/U_REF.

**Constraints**: the input (the voltage) hard, |z_k| <= u_lim/U_REF; the current and the
speed soft, |x3_k| <= x3_lim (1 + s_I) and |x2_k| <= x2_lim (1 + s_w) for k = 1..N, with
slacks s >= 0 in fractions of the limit (a constraint set to ``None`` has no rows and no slack).
With the slacks the QP is always feasible; the input box is its only hard constraint.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from predef_env.config import ConfigError

__all__ = ["U_REF", "QP_SOLVERS", "CondensedQP", "QPBuilder", "QPSolver"]

#: input scale (rad/s^3): z = q / U_REF is O(1) (14953 rad/s^3 is the 24 V supply on dawson1994)
U_REF = 1.0e4

#: the CasADi conic plugins the controller may use: their options for an iteration limit n
QP_SOLVERS: dict[str, Any] = {
    "daqp": lambda n: {"daqp": {"iter_limit": n}},
    "qpoases": lambda n: {"printLevel": "none", "sparse": False, "nWSR": n},
    "osqp": lambda n: {"osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7,
                                "polish": True, "max_iter": n}, "warm_start_primal": True},
    "qrqp": lambda n: {"print_iter": False, "print_header": False, "print_info": False,
                       "max_iter": n},
}


@dataclasses.dataclass
class CondensedQP:
    """The QP of every row: min 1/2 v^T H v + g^T v, lba <= A v <= uba, lbx <= v <= ubx.

    v = (z_0..z_{N-1}, slacks); ``Hz`` (n, N, N) and ``gz`` (n, N) are its input block,
    ``rows`` (n, nc, N) and ``bound`` (n, nc) the soft constraints without their slack
    (rows z <= bound, each |x| <= lim written as two rows over the limit), ``slack_of``
    (nc,) the slack index of each row, ``z_max`` the input bound, ``slack_cost`` (c1, c2);
    ``z_free`` (n, N) the unconstrained minimiser -Hz^-1 gz and ``free_ok`` (n,) whether it
    meets every constraint.
    """

    Hz: np.ndarray
    gz: np.ndarray
    rows: np.ndarray
    bound: np.ndarray
    slack_of: np.ndarray
    n_slack: int
    z_max: float
    slack_cost: tuple[float, float]
    z_free: np.ndarray
    free_ok: np.ndarray

    def unconstrained(self) -> tuple[np.ndarray, np.ndarray]:
        """The unconstrained minimiser z (n, N) of every row, and whether it is the QP's optimum.

        A row's z is optimal (with zero slacks) when it satisfies every constraint, the input
        box and the soft rows without slack: the QP is convex, and z then meets its KKT
        conditions with no constraint active (the slacks' cost rises from 0 at s = 0).
        """
        return self.z_free, self.free_ok

    def dense(self, i: int) -> dict[str, np.ndarray]:
        """Row ``i`` as CasADi ``conic`` inputs (h, g, a, lba, uba, lbx, ubx) over v = (z, s)."""
        N, ns = self.Hz.shape[1], self.n_slack
        nv = N + ns
        H = np.zeros((nv, nv))
        H[:N, :N] = self.Hz[i]
        H[N:, N:] = 2.0 * self.slack_cost[1] * np.eye(ns)
        g = np.concatenate([self.gz[i], np.full(ns, self.slack_cost[0])])
        nc = self.rows.shape[1]
        A = np.zeros((nc, nv))
        A[:, :N] = self.rows[i]
        A[np.arange(nc), N + self.slack_of] = -1.0  # row z - s <= bound
        lbx = np.concatenate([np.full(N, -self.z_max), np.zeros(ns)])
        ubx = np.concatenate([np.full(N, self.z_max), np.full(ns, np.inf)])
        return {"h": H, "g": g, "a": A, "lba": np.full(nc, -np.inf), "uba": self.bound[i],
                "lbx": lbx, "ubx": ubx}


class _Buffered:
    """A CasADi function evaluated in place on numpy arrays (``Function.buffer``): no argument
    conversion per call, which costs ten times the evaluation of these small functions.

    ``args``/``res`` map the function's input/output names to float64 arrays of their
    nonzeros (column-major); write the inputs into ``args``, call, read ``res``.
    """

    def __init__(self, fn: Any):
        self.fn = fn
        self._buf, self._eval = fn.buffer()
        self.args = {name: np.zeros(fn.nnz_in(i)) for i, name in enumerate(fn.name_in())}
        self.res = {name: np.zeros(fn.nnz_out(i)) for i, name in enumerate(fn.name_out())}
        for i, name in enumerate(fn.name_in()):
            self._buf.set_arg(i, memoryview(self.args[name]))
        for i, name in enumerate(fn.name_out()):
            self._buf.set_res(i, memoryview(self.res[name]))

    def __call__(self) -> None:
        self._eval()

    def stats(self) -> dict[str, Any]:
        """The statistics of the last call (a solver's ``success``, ``return_status``)."""
        return self._buf.stats()


def _casadi():
    try:
        import casadi  # noqa: PLC0415  (optional: the control extra)
    except ImportError as exc:
        raise ConfigError("controller kind 'mpc' needs CasADi: pip install "
                          "'predef-env[control]'") from exc
    return casadi


class QPBuilder:
    """The condensed QP of a batch of rows (see the module docstring), built by one CasADi
    function: its expression graph (prediction, linearisation, cost and constraint rows) is
    made once, symbolically, and evaluated in CasADi's virtual machine for every row
    (``Function.map`` for a batch), so a period costs one call, not hundreds of numpy ones.

    Args:
        model: the nominal :class:`~agents.control._common.SampledModel`.
        horizon: N, in periods.
        weights: W, the stage weights of (x1, x2, x3) errors (3,).
        P: terminal weight (3, 3).
        input_weight: rho, the weight of (z - z_ff)^2.
        u_lim: the input bound (rad/s^3).
        x3_lim, x2_lim: the current (as x3 = I/M, rad/s^2) and speed (rad/s) limits, or None.
        slack_cost: (c1, c2), the linear and quadratic cost of each slack.
    """

    def __init__(self, model: Any, horizon: int, weights: np.ndarray, P: np.ndarray,
                 input_weight: float, u_lim: float, x3_lim: float | None,
                 x2_lim: float | None, slack_cost: tuple[float, float]):
        ca = _casadi()
        m, N = model, horizon
        self.N, self.z_max, self.slack_cost = N, u_lim / U_REF, slack_cost
        limits = [(i, lim) for i, lim in ((2, x3_lim), (1, x2_lim)) if lim is not None]
        self.n_slack = len(limits)
        self.slack_of = np.repeat(np.arange(self.n_slack), 2 * N)
        self.n_con = 2 * N * self.n_slack
        x0 = ca.SX.sym("x0", 3)
        xr = ca.SX.sym("xr", 3, N + 1)
        q_ff = ca.SX.sym("q_ff", N)
        q_bar = ca.SX.sym("q_bar", N)
        # structural zeros stay out of the expression graph (sparse DM/SX), so T_k's columns
        # j >= k cost nothing
        Ad, Bd, Gd = (ca.sparsify(ca.DM(v)) for v in (m.Ad, m.Bd, m.Gd))
        cmu = ca.sparsify(ca.DM([[1.0, 0.5 * m.dt, 0.0]]))
        W, Pm = ca.sparsify(ca.DM(np.diag(weights))), ca.DM(P)
        f, T, xbar = x0, ca.SX(3, N), x0
        H = 2.0 * input_weight * ca.DM.eye(N)
        g = -2.0 * input_weight * q_ff / U_REF
        a = {i: [] for i, _ in limits}  # per constrained state: its rows over k, + bounds
        b = {i: [] for i, _ in limits}
        for k in range(N):
            mu = ca.mtimes(cmu, xbar)
            J, w = -m.a * ca.cos(mu), -m.a * ca.sin(mu)
            Ak = Ad + ca.mtimes(Gd, cmu) * J
            f = ca.mtimes(Ak, f) + Gd * (w - J * mu)
            ek = ca.DM(1, N)
            ek[k] = U_REF
            T = ca.mtimes(Ak, T) + ca.mtimes(Bd, ek)
            xbar = ca.mtimes(Ad, xbar) + Bd * q_bar[k] + Gd * w  # SampledModel.step
            Q = Pm if k == N - 1 else W
            QT = ca.mtimes(Q, T)
            H += 2.0 * ca.mtimes(T.T, QT)
            g += 2.0 * ca.mtimes(QT.T, f - xr[:, k + 1])
            for i, lim in limits:  # x_i,k+1 / lim = f_i/lim + (T_i/lim) z, within +-1
                a[i].append(T[i, :] / lim)
                b[i].append(f[i] / lim)
        A_rows, B_rows = [], []
        for i, _ in limits:  # each |x_i| <= lim as two one-sided rows: +a z <= 1 - b, -a z <= 1 + b
            A_rows += a[i] + [-v for v in a[i]]
            B_rows += [1.0 - v for v in b[i]] + [1.0 + v for v in b[i]]
        # H is symmetric: rebuilt from its upper triangle, so that the graph drops the products
        # of the lower one (CasADi keeps only what an output needs)
        H = ca.triu(H) + ca.triu(H, False).T
        # the unconstrained minimiser (H = 2 rho I + sum T^T Q T is positive definite: by its
        # Cholesky factor, a quarter of the instructions of a general solve), and its largest
        # violation (<= 0: it is the QP's optimum)
        R = ca.chol(H)  # R^T R = H, R upper triangular
        z = -ca.solve(R, ca.solve(R.T, g))
        viol = ca.mmax(ca.fabs(z)) - self.z_max
        outs = [ca.vec(H), g]
        if A_rows:
            A_m, b_m = ca.vertcat(*A_rows), ca.vertcat(*B_rows)
            viol = ca.fmax(viol, ca.mmax(ca.mtimes(A_m, z) - b_m))
            outs += [ca.vec(A_m), b_m]
        outs += [z, viol]
        p = ca.vertcat(x0, ca.vec(xr), q_ff, q_bar)
        self._f = ca.Function("mpc_condensed_qp", [p], [ca.densify(ca.vertcat(*outs))], ["p"], ["qp"])
        self._maps: dict[int, _Buffered] = {}

    def build(self, x0: np.ndarray, xr: np.ndarray, q_ff: np.ndarray,
              q_bar: np.ndarray) -> CondensedQP:
        """The QP of every row from x0 (n, 3), x_r,0..N (n, N+1, 3), q_ff and q̄ (n, N)."""
        n, N, nc = x0.shape[0], self.N, self.n_con
        fn = self._maps.get(n)
        if fn is None:  # one function per batch size, its buffers reused
            fn = self._maps[n] = _Buffered(self._f if n == 1 else self._f.map(n))
        # the (n_p, n) input, column-major: row i's p = (x0, vec(xr) = x_r,0, x_r,1, .., q_ff, q̄)
        np.concatenate([x0, xr.reshape(n, -1), q_ff, q_bar], axis=1, out=fn.args["p"].reshape(n, -1))
        fn()
        out = fn.res["qp"].reshape(n, -1)  # (n, n_out), each row in CasADi's (column-major) order
        i = 0
        Hz = out[:, i:i + N * N].reshape(n, N, N)  # symmetric: either order
        i += N * N
        gz = out[:, i:i + N]
        i += N
        rows = out[:, i:i + nc * N].reshape(n, N, nc).transpose(0, 2, 1)  # column-major vec
        i += nc * N
        bound = out[:, i:i + nc]
        i += nc
        z, viol = out[:, i:i + N], out[:, i + N]
        return CondensedQP(Hz=Hz, gz=gz, rows=rows, bound=bound, slack_of=self.slack_of,
                           n_slack=self.n_slack, z_max=self.z_max, slack_cost=self.slack_cost,
                           z_free=z, free_ok=(viol <= 0.0) & np.all(np.isfinite(z), axis=1))


class QPSolver:
    """One CasADi ``conic`` solver for the dense QP of one row, warm-started from a guess.

    Args:
        solver: a key of :data:`QP_SOLVERS` (a plugin shipped with CasADi's wheels).
        n_var: number of variables (N + slacks).
        n_con: number of constraint rows.
        max_iter: the solver's iteration limit (active-set changes, ADMM steps); a QP that
            needs more is a failure.

    Raises:
        ConfigError: CasADi missing (names the ``control`` extra) or the plugin unavailable.
    """

    def __init__(self, solver: str, n_var: int, n_con: int, max_iter: int = 1000):
        casadi = _casadi()
        if not casadi.has_conic(solver):
            raise ConfigError(f"solver {solver!r}: this CasADi has no such QP plugin")
        opts = {"error_on_fail": False, **QP_SOLVERS[solver](int(max_iter))}
        self.name = solver
        self._conic = casadi.conic("mpc_qp", solver, {"h": casadi.Sparsity.dense(n_var, n_var),
                                                     "a": casadi.Sparsity.dense(n_con, n_var)}, opts)
        self._call = _Buffered(self._conic)

    def solve(self, qp: dict[str, np.ndarray], x0: np.ndarray) -> np.ndarray | None:
        """The solution v of ``qp`` (:meth:`CondensedQP.dense`) from the guess ``x0``, or None
        when the solver reports failure, raises, or returns a non-finite point."""
        args = self._call.args
        for name, value in qp.items():  # dense matrices: their nonzeros column-major
            args[name][:] = value.ravel(order="F")
        args["x0"][:] = x0
        try:
            self._call()
        except RuntimeError:
            return None
        if not self._call.stats().get("success", False):
            return None
        v = self._call.res["x"].copy()
        return v if np.all(np.isfinite(v)) and math.isfinite(self._call.res["cost"][0]) else None
