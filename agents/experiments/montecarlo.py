"""``predef montecarlo``: the settling-time claim checked from many start states at once.

:func:`montecarlo` draws start states (:func:`montecarlo_start_states`: ||x0||_2
log-uniform on ``NORM_RANGE`` = 1e-2..3 with uniform directions, eta_hat0 uniform on
``ETA_RANGE`` = [0, 5] per component) or reads them (:func:`load_x0_file`), steps all the
closed loops together (:func:`agents.experiments.batch.run_batch`) and writes
``summary.json`` (the settling time of every run in s, the fraction settled by T_j, a
verdict on the paper's claim, Theorem 1: |y - y_r| small for all t >= T_j whatever the
initial state), ``start_states.npy``, ``timing.json`` and three PNGs
(:func:`agents.experiments.plots.plot_montecarlo`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.batch import run_batch
from agents.experiments.evaluate import default_run_config
from agents.experiments.metrics import summarize
from agents.experiments.plots import plot_montecarlo
from agents.experiments.seeding import episode_seeds
from agents.outputs import check_run_dir, run_directory, write_json
from agents.policy import policy_label
from agents.provenance import portable_values
from agents.run_config import RunConfig, make_env
from predef_env.config import ConfigError

__all__ = ["montecarlo", "montecarlo_start_states", "load_x0_file", "NORM_RANGE", "ETA_RANGE"]


# Default Monte Carlo start-state distribution (see montecarlo_start_states).
NORM_RANGE = (1e-2, 3.0)  # ||x0||_2, log-uniform
ETA_RANGE = (0.0, 5.0)  # eta_hat0 per component, uniform


def montecarlo_start_states(n: int, seed: int, m: int = 3,
                            norm_range: tuple[float, float] = NORM_RANGE,
                            eta_range: tuple[float, float] | None = ETA_RANGE
                            ) -> tuple[np.ndarray, np.ndarray | None]:
    """Random start states spanning decades of norm, and random adaptive estimates.

    ``||x0||_2`` is log-uniform on ``norm_range`` (default 1e-2 .. 3), the direction uniform
    on the unit sphere of R^m (a normalised standard normal); ``eta_hat0`` is uniform on
    ``eta_range`` per component (default [0, 5], covering the paper's (4, 2, 3)), or None
    (the controller's own eta_hat0). Drawn in that order from
    ``default_rng(SeedSequence(seed))``. Returns x0 (n, m) and eta_hat0 (n, m) or None.
    """
    if n < 1:
        raise ConfigError(f"n must be >= 1, got {n}")
    lo, hi = map(float, norm_range)
    if not 0.0 < lo <= hi:
        raise ConfigError(f"norm_range must satisfy 0 < low <= high, got {norm_range}")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    norms = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    d = rng.standard_normal((n, m))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x0 = d * norms[:, None]
    eta0 = None
    if eta_range is not None:
        a, b = map(float, eta_range)
        if not 0.0 <= a <= b:
            raise ConfigError(f"eta_range must satisfy 0 <= low <= high, got {eta_range}")
        eta0 = rng.uniform(a, b, (n, m))
    return x0, eta0


def load_x0_file(path: str | Path, m: int = 3) -> tuple[np.ndarray, np.ndarray | None]:
    """Start states from ``.npy`` or ``.csv`` (comma separated, '#' comments, optional header).

    Shape (n, m): x0 only (the controller keeps its configured eta_hat0); (n, 2m): x0 then
    eta_hat0 (>= 0) per row. A 1-D array of length m is one start state.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"x0 file not found: {path}")
    if path.suffix == ".npy":
        arr = np.load(path, allow_pickle=False)
    elif path.suffix in (".csv", ".txt"):
        with path.open() as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
        if lines and any(c.isalpha() and c not in "eE" for c in lines[0]):
            lines = lines[1:]  # a header row
        try:
            arr = np.loadtxt(lines, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise ConfigError(f"x0 file {path}: not a numeric CSV ({exc})") from exc
    else:
        raise ConfigError(f"x0 file {path}: expected .npy or .csv")
    arr = np.asarray(arr, dtype=float)
    if arr.ndim == 1 and arr.shape[0] in (m, 2 * m):
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] not in (m, 2 * m) or arr.shape[0] < 1:
        raise ConfigError(f"x0 file {path}: expected shape (n, {m}) or (n, {2 * m}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"x0 file {path}: entries must be finite")
    if arr.shape[1] == m:
        return arr, None
    if np.any(arr[:, m:] < 0):
        raise ConfigError(f"x0 file {path}: eta_hat0 columns must be >= 0")
    return arr[:, :m].copy(), arr[:, m:].copy()


def _verdict(frac: float, n: int, n_div: int, T: float, band: float) -> str:
    if frac >= 1.0:
        return (f"HOLDS on this sample: all {n} runs stay within |e| <= {band:g} rad from "
                f"t = T_j = {T:g} s on")
    return (f"VIOLATED: {round((1.0 - frac) * n)} of {n} runs are not within |e| <= {band:g} rad "
            f"for all t >= T_j = {T:g} s ({n_div} diverged)")


def montecarlo(run_cfg: RunConfig | str | Path | None, n: int = 1000, seed: int = 0,
               x0_file: str | Path | None = None, out: str | Path | None = None,
               band: float | None = None, policy_spec: str = "analytic",
               norm_range: tuple[float, float] = NORM_RANGE,
               eta_range: tuple[float, float] | None = ETA_RANGE,
               vector: str = "auto", plots: bool = True, overwrite: bool = False,
               progress: bool = False, env_id: str | None = None) -> dict[str, Any]:
    """Monte Carlo check of the settling-time claim; returns (and writes) the summary.

    Start states: from ``x0_file`` (:func:`load_x0_file`, input order kept) or ``n`` draws
    of :func:`montecarlo_start_states` with ``seed`` (norms log-uniform on ``norm_range``,
    random directions, eta_hat0 ~ U(eta_range) per component). All runs are stepped together
    (:func:`run_batch`) to the run config's t_final.

    Args:
        run_cfg: a run config or its YAML path; None: the trained-model ``policy_spec``'s own.
        n: number of start states drawn (ignored with ``x0_file``).
        seed: seed of the draw.
        x0_file: start states to use instead (``.npy`` or ``.csv``).
        out: output folder (None: write nothing).
        band: settling band in rad (default: the run config's).
        policy_spec: a POLICY spec (:func:`agents.policy.load_policy`).
        norm_range: ||x0||_2 range of the draw.
        eta_range: eta_hat0 range of the draw (None: the controller's own eta_hat0).
        vector: ``"vector"`` (one batched vector env), ``"serial"`` (single envs) or ``"auto"``.
        plots: write the three figures.
        overwrite: replace an ``out`` that already holds files.
        progress: a progress bar over the steps (on a terminal only).
        env_id: the registered id an SB3 zip was trained on (as for
            :func:`~agents.experiments.evaluate.evaluate`).

    Returns:
        The summary. Its keys: ``settling_times`` (s, one per start state, input order; ``Infinity`` =
        never settles), ``predefined_time`` (T_j, s), ``band`` (rad), ``fraction_settled_by_T``,
        ``norms`` (||x0||_2), ``diverged`` (count), ``n``, ``verdict``, ``max_abs_error_after_T``
        (rad, per run), ``settling_time_summary`` (mean/std/median/worst/cvar10), ``x0_source``,
        ``eta_hat0_source``, ``t_final``, ``policy``, ``config``, ``backend``, and for an
        optimising policy (the MPC) ``solver_stats``. ``out`` also gets
        ``start_states.npy`` ((n, 2m): x0 then eta_hat0), ``timing.json`` (wall time, kept out of
        the summary so that it is deterministic), ``settling_vs_norm.png``, ``settling_hist.png``
        and ``maxerr_vs_norm.png`` (max |e| over t >= T_j against ||x0||). ``run_cfg`` None: a
        trained-model ``policy_spec`` directory's own run config
        (:func:`~agents.experiments.evaluate.default_run_config`); learned policies run batched
        like the analytic one (one ``predict`` on all N observations per step).
    """
    if out is not None:
        check_run_dir(out, overwrite)  # refused before computing
    run_cfg, path = default_run_config(run_cfg, [policy_spec], env_id)  # env_id: --env
    env1 = make_env(run_cfg)
    m, T = env1.order, env1.T
    band = run_cfg.band if band is None else float(band)
    if x0_file is not None:
        x0, eta0 = load_x0_file(x0_file, m)
        x0_source = str(x0_file)
        n = x0.shape[0]
    else:
        x0, eta0 = montecarlo_start_states(n, seed, m, norm_range, eta_range)
        x0_source = (f"norm log-uniform on [{norm_range[0]:g}, {norm_range[1]:g}], uniform "
                     f"direction, seed {seed}")
    eta_source = ("controller eta_hat0" if eta0 is None else
                  "x0 file columns" if x0_file is not None else
                  f"uniform [{eta_range[0]:g}, {eta_range[1]:g}] per component")
    seeds = episode_seeds(seed, n)
    res = run_batch(run_cfg, x0, eta0, seeds, policy_spec, band, vector, progress=progress)
    ts = res.settling_time
    frac = float(np.mean(ts <= T))
    n_div = int(res.diverged.sum())
    summary: dict[str, Any] = {
        "settling_times": ts.tolist(),
        "predefined_time": T,
        "band": band,
        "fraction_settled_by_T": frac,
        "norms": np.linalg.norm(x0, axis=1).tolist(),
        "diverged": n_div,
        "n": int(n),
        "verdict": _verdict(frac, n, n_div, T, band),
        "max_abs_error_after_T": res.max_abs_error_after_T.tolist(),
        "settling_time_summary": summarize(ts),
        "fraction_never_settled": float(np.mean(~np.isfinite(ts))),
        "x0_source": x0_source,
        "eta_hat0_source": eta_source,
        "seed": seed,
        "t_final": env1.n_steps * env1.dt,
        "policy": policy_label(policy_spec),
        "config": portable_values(path),
        "backend": res.backend,
    }
    if res.solver_stats is not None:
        summary["solver_stats"] = res.solver_stats
    if out is not None:
        with run_directory(out, overwrite, config=run_cfg) as out:
            _write_montecarlo(out, summary, res, x0, eta0, env1.n_steps * env1.dt, plots)
    return summary


def _write_montecarlo(out: Path, summary: dict[str, Any], res: Any, x0: np.ndarray,
                      eta0: np.ndarray | None, t_final: float, plots: bool) -> None:
    """Write the Monte Carlo files into ``out`` (see :func:`montecarlo`)."""
    n = summary["n"]
    write_json(summary, out / "summary.json")
    write_json({"wall_s": res.wall_s, "n": int(n), "n_steps": int(res.t.size),
                "backend": res.backend}, out / "timing.json")
    cols = [x0] if eta0 is None else [x0, eta0]
    np.save(out / "start_states.npy", np.column_stack(cols))
    if plots:
        plot_montecarlo(summary, t_final, out)
