"""``predef min-time``: the physical limit, the shortest settling time any admissible input allows.

For each start state, :func:`min_time` solves the time-optimal problem on the run config's
plant with CasADi and IPOPT: the smallest T_min = N dt such that some input sequence brings
the output error into the band at sample N and keeps it there (|x1_k - y_r(t_k)| <= band for
every k >= N to the end of the horizon; N >= 1, since the settling time is measured on the
samples after the start, so T_min >= dt as every measured T_s is), subject to

* the sampled plant of this episode (:func:`agents.control._common.sampled_model`: exact
  zero-order hold of the linear part, gravity at the period's midpoint, O(dt^2) from the
  simulated one), its parameters as the environment drew them;
* the supply: |Q(u_k)| <= (1 + kappa) u_max + u_min (Lemma 7's bound on the quantizer's
  output for |u| <= u_max; u_max = v0_max/(M L) on the RL ids, the action bound elsewhere);
* where the environment monitors limits (the RL ids), |M x3_k| <= current limit and
  |x2_k| <= speed limit at every sample k >= 1, as the constraint monitor checks them.

Formulation: multiple shooting over K = (t_max + hold)/dt periods (states and inputs are the
variables, the dynamics equality constraints), the band as an elastic constraint
|e_k| <= band + s_k with s_k >= 0 for k >= N, minimising sum s_k (plus 1e-6 of the mean
squared input, which makes the optimum unique). N is feasible when max s_k <= ``SLACK_TOL``
(1e-4 rad, 0.2 % of the band). Feasibility is monotone in N (a trajectory settled at N is
settled at N + 1), so N is found by doubling from 1 and then bisection, each solve warm-started
from the last feasible trajectory. A horizon counts as feasible only on a certificate (the
solution's inputs, simulated on the model, stay in the band and the limits), as infeasible
only when IPOPT converged with a positive excess; near the boundary IPOPT may decide neither,
and T_min is then the lower end of the undecided samples (``min_times_upper`` the upper; they
differ by one dt at most in the measurements here). The result is exact on the sample grid
where IPOPT finds the global optimum of each feasibility problem.

T_min is a *lower bound* on the settling time of every controller on the same start, for
three relaxations, each of which can only lower it: the quantizer's levels are replaced by
the interval they lie in, the limits are imposed at the samples (as the monitor checks them),
and the band is held to t_max + hold instead of the episode's end. The load disturbance and
measurement noise of the Robust id are left out (a known disturbance would move T_min either
way); a dead time is refused.

Writes ``summary.json`` (``min_times`` s per start, input order, inf where not reachable
within t_max, NaN where the solver failed; ``status`` per start; the summary statistics;
``solver_failures``; settings) and ``min_time.csv`` (start, seed, x0, T_min, status).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.control._common import SampledModel, sampled_model
from agents.experiments.metrics import summarize
from agents.experiments.montecarlo import NORM_RANGE, load_x0_file, montecarlo_start_states
from agents.experiments.seeding import episode_seeds
from agents.outputs import check_run_dir, run_directory, write_csv, write_json
from agents.progress import progress_bar
from agents.run_config import RunConfig, make_env, resolve_run_config
from predef_env.config import ConfigError, check_positive
from predef_env.plant import ElectromechanicalPlant

__all__ = ["min_time", "min_times", "MinTimeSolver", "Limits", "episode_problem", "SLACK_TOL",
           "STATUS"]

SLACK_TOL = 1e-4  # rad: a horizon N is feasible when every band slack is below this
REGULARISATION = 1e-6  # weight of the mean squared normalised input in the objective

# status of one start: its meaning in the summary
STATUS = {
    "ok": "T_min found",
    "unreachable": "not in the band by t_max under the limits (T_min > t_max, reported as inf)",
    "solver_failed": "IPOPT did not converge (T_min NaN; counted in solver_failures)",
}


def _casadi():
    try:
        import casadi  # noqa: PLC0415
    except ImportError as exc:  # an optional extra
        raise ConfigError("min-time needs CasADi: pip install 'predef-env[control]'") from exc
    return casadi


@dataclass(frozen=True)
class Limits:
    """Bounds of the time-optimal problem: |q| <= q_max (rad/s^3), |x2| <= x2_max (rad/s),
    |x3| <= x3_max (rad/s^2, the current limit over M); inf where not limited."""

    q_max: float
    x2_max: float = math.inf
    x3_max: float = math.inf


class MinTimeSolver:
    """The feasibility NLP for K periods at period dt, built once and solved for many starts.

    Args:
        K: periods of the horizon (t_max + hold over dt).
        dt: control period (s).
        max_iter: IPOPT's iteration limit per solve.

    Parameters of each solve: the start x0 (3,), the reference y_r(t_k) (K + 1,), the mask
    of the samples that must lie in the band (K + 1,) and the sampled model (Ad, Bd, Gd, a);
    the bounds carry the band and the :class:`Limits`.
    """

    def __init__(self, K: int, dt: float, max_iter: int = 300):
        ca = _casadi()
        self.K, self.dt = int(K), float(dt)
        K = self.K
        # scaled variables: x = xs * z, u = us * v (us, xs set per solve through the model)
        Z = ca.MX.sym("z", 3, K + 1)
        V = ca.MX.sym("v", 1, K)
        S = ca.MX.sym("s", 1, K + 1)
        P = ca.MX.sym("p", K + 1 + K + 1 + 9 + 3 + 3 + 1 + 3 + 1)
        i = 0
        yr = P[i:i + K + 1].T; i += K + 1  # noqa: E702
        mask = P[i:i + K + 1].T; i += K + 1  # noqa: E702
        Ad = ca.reshape(P[i:i + 9], 3, 3); i += 9  # noqa: E702  (column-major)
        Bd = P[i:i + 3]; i += 3  # noqa: E702
        Gd = P[i:i + 3]; i += 3  # noqa: E702
        a = P[i]; i += 1  # noqa: E702
        xs = P[i:i + 3]; i += 3  # noqa: E702
        us = P[i]
        X = ca.diag(xs) @ Z
        U = us * V
        W = -a * ca.sin(X[0, :K] + 0.5 * dt * X[1, :K])
        nxt = Ad @ X[:, :K] + Bd @ U + Gd @ W
        dyn = ca.reshape((X[:, 1:] - nxt) / ca.repmat(xs, 1, K), -1, 1)
        e = X[0, :] - yr
        g = ca.vertcat(dyn, (e - S).T, (e + S).T)
        f = ca.sum2(mask * S) + REGULARISATION * ca.sumsqr(V) / K
        w = ca.vertcat(ca.reshape(Z, -1, 1), V.T, S.T)
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
                "ipopt.max_iter": int(max_iter), "ipopt.tol": 1e-9,
                "ipopt.acceptable_tol": 1e-7, "ipopt.mu_strategy": "adaptive"}
        self.solver = ca.nlpsol("min_time", "ipopt", {"x": w, "f": f, "g": g, "p": P}, opts)
        self.n_dyn = 3 * K
        self.nz, self.nv, self.ns = 3 * (K + 1), K, K + 1

    def solve(self, N: int, x0: np.ndarray, yr: np.ndarray, model: SampledModel,
              limits: Limits, band: float, init: np.ndarray | None = None
              ) -> tuple[float, bool, np.ndarray, str]:
        """One feasibility problem: settled from sample ``N`` on.

        Returns (the band excess of the solution's inputs, :meth:`check`, in rad; whether
        IPOPT converged; the solution vector; IPOPT's return status).
        """
        K = self.K
        xs = np.array([1.0, max(1.0, min(limits.x2_max, 30.0)), max(1.0, min(limits.x3_max, 100.0))])
        us = limits.q_max if math.isfinite(limits.q_max) else 1e4
        mask = (np.arange(K + 1) >= max(N, 1)).astype(float)
        p = np.concatenate([yr, mask, model.Ad.reshape(-1, order="F"), model.Bd,
                            model.Gd, [model.a], xs, [us]])
        big = 1e20
        lbz = np.tile([-big, -limits.x2_max / xs[1], -limits.x3_max / xs[2]], K + 1)
        ubz = -lbz
        lbz[:3] = ubz[:3] = np.asarray(x0, dtype=float) / xs
        qv = limits.q_max / us if math.isfinite(limits.q_max) else big
        lbx = np.concatenate([np.nan_to_num(lbz, neginf=-big), np.full(K, -qv), np.zeros(K + 1)])
        ubx = np.concatenate([np.nan_to_num(ubz, posinf=big), np.full(K, qv), np.full(K + 1, big)])
        lbg = np.concatenate([np.zeros(self.n_dyn), np.full(K + 1, -big), np.full(K + 1, -band)])
        ubg = np.concatenate([np.zeros(self.n_dyn), np.full(K + 1, band), np.full(K + 1, big)])
        if init is None:
            init = self.initial_guess(x0, yr, xs)
        init = np.clip(init, lbx, ubx)
        sol = self.solver(x0=init, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = self.solver.stats()
        status = str(stats.get("return_status", ""))
        converged = bool(stats.get("success", False)) or status == "Solved_To_Acceptable_Level"
        w = np.asarray(sol["x"], dtype=float).ravel()
        u = np.clip(w[self.nz:self.nz + self.nv], -qv, qv) * us
        return self.check(N, x0, u, yr, model, limits, band), converged, w, status

    def check(self, N: int, x0: np.ndarray, u: np.ndarray, yr: np.ndarray,
              model: SampledModel, limits: Limits, band: float) -> float:
        """The worst band excess (rad) over samples k >= N of the inputs ``u`` (K,) simulated
        from ``x0`` on the model; inf where they break a state limit (beyond 1e-6 of it).

        The certificate of feasibility: a trajectory is accepted on this simulation, not on
        the solver's report (IPOPT may stop without converging near the feasibility
        boundary while its point is feasible).
        """
        x = np.empty((self.K + 1, 3))
        x[0] = x0
        for k in range(self.K):
            x[k + 1] = model.step(x[k], u[k])
        tol = 1e-6
        if (np.any(np.abs(x[1:, 1]) > limits.x2_max * (1 + tol))
                or np.any(np.abs(x[1:, 2]) > limits.x3_max * (1 + tol))):
            return math.inf
        excess = np.abs(x[:, 0] - yr) - band
        return float(max(0.0, excess[max(N, 1):].max()))

    def initial_guess(self, x0: np.ndarray, yr: np.ndarray, xs: np.ndarray) -> np.ndarray:
        """States moving linearly from x0 to the reference's position in the first tenth of
        the horizon, zero input, zero slack (scaled)."""
        K = self.K
        ramp = np.clip(np.arange(K + 1) / max(1, K // 10), 0.0, 1.0)
        z = np.zeros((K + 1, 3))
        z[:, 0] = (1.0 - ramp) * x0[0] + ramp * yr
        z[:, 1] = (1.0 - ramp) * x0[1] / xs[1]
        z[:, 2] = (1.0 - ramp) * x0[2] / xs[2]
        return np.concatenate([z.ravel(), np.zeros(K), np.zeros(K + 1)])

    def min_time(self, x0: np.ndarray, yr: np.ndarray, model: SampledModel, limits: Limits,
                 band: float, n_max: int) -> tuple[float, float, str, int]:
        """(T_min, T_min_upper in s, status, solves) for one start; N searched in [1, n_max].

        Each tried N is *feasible* (the solution's inputs simulate into the band: a
        certificate), *infeasible* (IPOPT converged with a positive excess) or *unknown*
        (neither, from the warm start and from the plain guess: IPOPT can stop near the
        feasibility boundary, where the feasible set shrinks to a point). T_min = (lo + 1) dt
        with lo the largest infeasible N below the smallest feasible one, hi; T_min_upper =
        hi dt; they differ only where unknowns lie between (the tolerance, mostly 0 or one dt).
        Status ``ok``, ``unreachable`` (n_max not feasible: inf, inf) or ``solver_failed``
        (no N resolved at all: NaN, NaN).
        """
        cache: dict[int, bool | None] = {}
        warm: dict[str, np.ndarray | None] = {"feasible": None, "last": None}
        solves = 0
        self.last_failure = ""

        def feasible(N: int) -> bool | None:
            nonlocal solves
            if N in cache:
                return cache[N]
            start = warm["feasible"] if warm["feasible"] is not None else warm["last"]
            verdict = None
            for init in ((start, None) if start is not None else (None,)):
                excess, ok, w, ipopt = self.solve(N, x0, yr, model, limits, band, init)
                solves += 1
                self.last_failure = f"IPOPT returned {ipopt} at the horizon N = {N} periods"
                if excess <= SLACK_TOL:
                    verdict = True
                elif ok:
                    verdict = False
                if verdict is not None:
                    warm["feasible" if verdict else "last"] = w
                    break
            cache[N] = verdict
            return verdict

        # The settling time is measured on the samples after the start (k >= 1, as
        # settling_time_batch sees them), so N >= 1 and T_min >= dt; N = 0 counts as infeasible.
        lo, hi, N = 0, None, 1
        while hi is None:
            f = feasible(N)
            if f:
                hi = N
            elif N >= n_max:
                if not any(v is not None for v in cache.values()):
                    return math.nan, math.nan, "solver_failed", solves
                return math.inf, math.inf, "unreachable", solves
            else:
                lo = N if f is False else lo
                N = min(2 * N, n_max)
        while True:  # bisection over the untried N in (lo, hi); unknowns are skipped
            open_ = [k for k in range(lo + 1, hi) if k not in cache]
            if not open_:
                break
            mid = open_[len(open_) // 2]
            f = feasible(mid)
            if f:
                hi = mid
            elif f is False:
                lo = mid
        return (lo + 1) * self.dt, hi * self.dt, "ok", solves


def _limits(env: Any, plant: ElectromechanicalPlant) -> Limits:
    """The admissible set of an episode of ``env`` with its (drawn) ``plant``."""
    cfg = env.config
    u_max = plant.u_from_voltage(cfg.v0_max) if cfg.v0_max is not None else float(env.u_max)
    q = env.quantizer
    q_max = (1.0 + float(q.kappa)) * u_max + float(q.u_min)
    if cfg.constraint_mode == "off":
        return Limits(q_max)
    c = cfg.constraints
    return Limits(q_max, float(c.speed_limit), float(c.current_limit) / plant.params.M)


def episode_problem(env: Any, seed: int, x0: np.ndarray, n_samples: int
                    ) -> tuple[SampledModel, Limits, np.ndarray]:
    """The model, limits and reference samples y_r(t_k), k < n_samples, of one episode.

    ``env`` is reset with ``seed`` and start ``x0`` (the parameter draw and reference of that
    episode, as ``predef montecarlo`` and ``evaluate`` meet them). ConfigError for a start
    beyond the limits (the problem is infeasible from the first sample).
    """
    base = env.unwrapped
    base.reset(seed=int(seed), options={"x0": np.asarray(x0, dtype=float)})
    plant = base.plant
    if not isinstance(plant, ElectromechanicalPlant):
        raise ConfigError("min-time needs the electromechanical plant")
    if base.config.dead_time_steps:
        raise ConfigError("min-time does not model a dead time (dead_time_steps must be 0)")
    limits = _limits(base, plant)
    x0 = np.asarray(x0, dtype=float)
    if abs(x0[1]) > limits.x2_max or abs(x0[2]) > limits.x3_max:
        raise ConfigError(
            f"start x0 = {x0.tolist()} is beyond the limits (speed {abs(x0[1]):.4g} of "
            f"{limits.x2_max:.4g} rad/s, current {abs(x0[2]) * plant.params.M:.4g} of "
            f"{limits.x3_max * plant.params.M:.4g} A): the time-optimal problem is infeasible")
    t = np.arange(n_samples) * base.dt
    yr = np.asarray(base.reference.derivatives(t, 0), dtype=float).reshape(-1)
    return sampled_model(plant, base.dt), limits, yr


def min_times(run_cfg: RunConfig, x0: np.ndarray, seeds: Sequence[int], band: float | None = None,
              t_max: float = 2.0, hold: float = 0.5, progress: bool = False
              ) -> tuple[np.ndarray, list[str], dict[str, Any]]:
    """T_min (s) of each start ``x0[i]`` in the episode of ``seeds[i]``.

    Args:
        run_cfg: the run config (environment: plant, limits, reference, dt).
        x0: start states (n, 3).
        seeds: the episodes' seeds (parameter draws and references).
        band: the settling band (rad; default the run config's).
        t_max: the longest T_min searched (s); beyond it a start is ``unreachable`` (inf).
        hold: how long past t_max the band must hold (s); every start holds it at least
            that long after T_min.
        progress: a progress bar (on a terminal only).

    Returns:
        (T_min (n,), status per start (:data:`STATUS`), statistics: ``solves``,
        ``solver_failures``, ``failures`` (one message per failed start, naming IPOPT's
        status), ``K`` and ``upper`` (n,): T_min_upper, see
        :meth:`MinTimeSolver.min_time`).

    Raises:
        ConfigError: bad t_max or hold, a start beyond the limits, CasADi missing.
    """
    t_max = check_positive("t_max", t_max)
    hold = check_positive("hold", hold)
    band = run_cfg.band if band is None else check_positive("band", band)
    x0 = np.asarray(x0, dtype=float).reshape(-1, 3)
    env = make_env(run_cfg)
    dt = env.dt
    n_max = max(1, int(round(t_max / dt)))
    K = n_max + max(1, int(round(hold / dt)))
    problems = [episode_problem(env, s, x, K + 1) for s, x in zip(seeds, x0)]  # all checked first
    solver = MinTimeSolver(K, dt)
    out = np.empty(len(problems))
    upper = np.empty(len(problems))
    status, solves, failures = [], 0, []
    bar = progress_bar(total=len(problems), desc="min-time", unit="start", enabled=progress)
    with bar:
        for i, ((model, limits, yr), x) in enumerate(zip(problems, x0)):
            out[i], upper[i], st, k = solver.min_time(x, yr, model, limits, band, n_max)
            status.append(st)
            solves += k
            if st == "solver_failed":
                failures.append(f"start {i} (x0 = {np.round(x, 4).tolist()}): the solver did "
                                f"not converge ({solver.last_failure}); its T_min is unknown "
                                "(NaN)")
            bar.update(1)
    stats = {"solves": solves, "solver_failures": len(failures), "failures": failures, "K": K,
             "upper": upper}
    return out, status, stats


def min_time(run_cfg: RunConfig | str | Path, n: int | None = 100, seed: int = 0,
             x0_file: str | Path | None = None, out: str | Path | None = None,
             band: float | None = None, t_max: float = 2.0, hold: float = 0.5,
             norm_range: tuple[float, float] = NORM_RANGE, overwrite: bool = False,
             progress: bool = False) -> dict[str, Any]:
    """The minimum settling time T_min of each start state; returns (and writes) the summary.

    Start states: from ``x0_file`` (:func:`~agents.experiments.montecarlo.load_x0_file`;
    eta_hat0 columns are ignored) or ``n`` draws of
    :func:`~agents.experiments.montecarlo.montecarlo_start_states` with ``seed``, the states
    ``predef montecarlo`` starts from; episode i has seed ``episode_seeds(seed, n)[i]`` as
    there (its parameter draw and reference).

    Args:
        run_cfg: run config (a RunConfig or a YAML path).
        n: number of random starts (ignored with ``x0_file``).
        seed: seed of the start-state draw and of the episodes.
        x0_file: .npy/.csv of start states, shape (n, 3) or (n, 6).
        out: folder for summary.json and min_time.csv (None: write nothing).
        band: settling band (rad; default the run config's).
        t_max: see :func:`min_times`.
        hold: see :func:`min_times`.
        norm_range: ||x0|| range of the draw (log-uniform).
        overwrite: replace an ``out`` that holds files.
        progress: a progress bar (on a terminal only).

    Returns:
        The summary: ``min_times`` (s per start; inf unreachable, NaN solver failure),
        ``min_times_upper`` (the smallest horizon found feasible; equal to T_min or one dt
        above where IPOPT could not decide the horizon between), ``tolerance_max`` (the
        largest difference, s), ``status``, ``min_time_summary`` (mean/std/median/worst/cvar10
        of the finite values), ``n``, ``unreachable``, ``solver_failures``, ``failures``
        (messages), ``solves``, ``band``, ``t_max``, ``hold``, ``dt``, ``slack_tolerance``,
        ``x0_source``, ``seed``, ``config``.
    """
    if out is not None:
        check_run_dir(out, overwrite)
    run_cfg, path = resolve_run_config(run_cfg)
    env = make_env(run_cfg)
    if x0_file is not None:
        x0, _ = load_x0_file(x0_file, env.order)
        source = str(x0_file)
    else:
        if isinstance(n, bool) or n is None or int(n) != n or n < 1:
            raise ConfigError(f"n must be an integer >= 1, got {n!r}")
        x0, _ = montecarlo_start_states(int(n), seed, env.order, norm_range, None)
        source = (f"norm log-uniform on [{norm_range[0]:g}, {norm_range[1]:g}], uniform "
                  f"direction, seed {seed}")
    seeds = episode_seeds(seed, x0.shape[0])
    band = run_cfg.band if band is None else float(band)
    tmin, status, stats = min_times(run_cfg, x0, seeds, band, t_max, hold, progress)
    finite = tmin[np.isfinite(tmin)]
    summary: dict[str, Any] = {
        "min_times": tmin.tolist(),
        "status": status,
        "min_times_upper": stats["upper"].tolist(),
        "tolerance_max": float(np.nanmax(np.where(np.isfinite(tmin), stats["upper"] - tmin, 0.0))
                               if tmin.size else 0.0),
        "min_time_summary": summarize(finite) if finite.size else None,
        "n": int(x0.shape[0]),
        "unreachable": status.count("unreachable"),
        "solver_failures": stats["solver_failures"],
        "failures": stats["failures"],
        "solves": stats["solves"],
        "status_meaning": STATUS,
        "band": band,
        "t_max": t_max,
        "hold": hold,
        "dt": env.dt,
        "slack_tolerance": SLACK_TOL,
        "x0_source": source,
        "seed": seed,
        "config": path,
    }
    if out is not None:
        rows = [{"start": i, "seed": s, **{f"x0_{j + 1}": float(v) for j, v in enumerate(x)},
                 "T_min": float(t), "T_min_upper": float(tu), "status": st}
                for i, (s, x, t, tu, st) in enumerate(zip(seeds, x0, tmin, stats["upper"], status))]
        with run_directory(out, overwrite, config=run_cfg) as tmp:
            write_json(summary, tmp / "summary.json")
            write_csv(rows, tmp / "min_time.csv")
    return summary
