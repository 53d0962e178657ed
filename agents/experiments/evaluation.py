"""Evaluation harness: run any policy on seeded episodes, verify the settling-time claim by
Monte Carlo, and compare policies in one table.

Three library functions, each behind a thin ``predef`` subcommand:

* :func:`evaluate` (``predef evaluate``): one policy on ``episodes`` seeded episodes. The
  per-episode seeds come from ``numpy.random.SeedSequence(seed).spawn(episodes)``, and the
  environment draws each start state (and any random reference, parameter draw, noise) from
  its own documented distribution on ``reset(seed=...)``; so every policy evaluated with the
  same run config and seed meets the same start states and references. Writes
  ``episodes.csv`` (one row per episode: seed, x0, every metric) and ``summary.json`` (for each
  metric of :func:`agents.experiments.metrics.compute_metrics`: mean, std, median, worst, cvar10).
* :func:`montecarlo` (``predef montecarlo``): the closed loop stepped as one batch (vector
  environment and batched ``predict``) from many start states; ``summary.json`` holds the
  settling time of every run, the fraction settled by T_j and a verdict on the paper's claim
  (Theorem 1: |y - y_r| small for all t >= T_j whatever the initial state).
* :func:`compare` (``predef compare``): several policies on the same episodes; one table
  (Markdown and CSV) and overlaid plots of the first episode.

Policy specs (:func:`load_policy`), optionally prefixed by a label, ``LABEL=SPEC``:

* ``analytic``: the run config's controller (``controller`` and ``controller_overrides``);
* a controller YAML (any ``kind`` that :func:`agents.run_config.make_controller` knows), or a run
  config YAML (then its controller is used, on the evaluated run config's environment);
* a trained model directory or a residual-agent directory: loaded by
  ``agents.learning.training.load_policy_dir(path, env)``, which must return an object following
  :class:`agents.policy.Policy` that maps the *raw* observation of ``env`` to u (rad/s^3).

Units: t, T_j, settling times in s; e and the band in rad; u, Q(u) in rad/s^3 (u = v0/(M L)).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import command
from agents.experiments._io import write_json
from agents.experiments.metrics import settling_time_batch, summarize
from agents.experiments.rollout import Trajectory, run_episode
from agents.run_config import RunConfig, controller_dict, load_run_config, make_controller, make_env
from predef_env.config import ConfigError, load_yaml

__all__ = [
    "load_policy",
    "policy_label",
    "episode_seeds",
    "evaluate",
    "montecarlo",
    "montecarlo_start_states",
    "load_x0_file",
    "run_batch",
    "BatchResult",
    "compare",
    "COMPARE_COLUMNS",
    "compare_markdown",
    "format_value",
    "diverged_fraction",
    "TRUNCATED_METRICS",
]

# Metrics for which a *low* value is the bad one (summaries take the worst and CVaR there).
LOW_IS_WORSE = frozenset({"return", "settled_by_T"})
# Default Monte Carlo start-state distribution (see montecarlo_start_states).
NORM_RANGE = (1e-2, 3.0)  # ||x0||_2, log-uniform
ETA_RANGE = (0.0, 5.0)  # eta_hat0 per component, uniform


# ---------------------------------------------------------------------------------- policies


def _split_label(spec: str) -> tuple[str | None, str]:
    """``"LABEL=SPEC"`` -> (LABEL, SPEC); a spec without ``=`` before any ``/`` has no label."""
    head, sep, tail = str(spec).partition("=")
    if sep and head and "/" not in head and tail:
        return head, tail
    return None, str(spec)


def policy_label(spec: str) -> str:
    """The name a policy spec gets in tables: its label, ``analytic``, or the file/dir stem."""
    label, spec = _split_label(spec)
    if label:
        return label
    if spec == "analytic":
        return "analytic"
    path = Path(spec)
    return path.stem if path.suffix in (".yaml", ".yml") else path.name or spec


def load_policy(spec: str, run_cfg: RunConfig, env: Any) -> Any:
    """Resolve a POLICY spec (see the module docstring) to a Policy for ``env``.

    ``analytic`` applies the run config's ``controller_overrides``; a controller YAML is used
    as written (the run's overrides belong to the run's own controller); a run config YAML
    brings its own controller and overrides. Every controller is matched to ``env``'s dt and
    rho by :func:`agents.run_config.make_controller`.

    Raises :class:`~predef_env.config.ConfigError` for a spec that names nothing usable.
    """
    _, spec = _split_label(spec)
    if spec == "analytic":
        return make_controller(run_cfg, env)
    path = Path(spec)
    if path.is_dir():
        try:
            from agents.learning.training import load_policy_dir  # noqa: PLC0415  (lazy: pulls in SB3)
        except ImportError as exc:
            raise ConfigError(
                f"policy {spec!r} is a directory (a trained model or residual agent), which "
                f"needs agents.learning.training.load_policy_dir; it is not available ({exc})") from exc
        return load_policy_dir(path, env)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ConfigError(f"policy {spec!r}: controller config file not found")
        data = load_yaml(path)
        if "controller" in data and ("env" in data or "controller_overrides" in data):
            # a run config: use its controller (and overrides) on the evaluated environment
            other = load_run_config(path)
            return make_controller(other, env)
        # a controller config: the evaluated run's overrides do not apply to another controller
        return make_controller(dataclasses.replace(run_cfg, controller_overrides={}), env,
                               spec=str(path.resolve()))
    if path.exists():
        raise ConfigError(f"policy {spec!r} is neither a controller YAML nor a model directory")
    raise ConfigError(f"policy {spec!r} not found: expected 'analytic', a controller YAML path, or "
                      "a trained-model / residual-agent directory")


def _resolve_run(run_cfg: RunConfig | str | Path) -> tuple[RunConfig, str | None]:
    """A RunConfig and the path it came from (None when given as an object)."""
    if isinstance(run_cfg, RunConfig):
        return run_cfg, None
    return load_run_config(run_cfg), str(run_cfg)


def episode_seeds(seed: int, n: int) -> list[int]:
    """Per-episode seeds: the first word of each ``SeedSequence(seed).spawn(n)`` child.

    Prefix-stable: the first k seeds do not depend on n.
    """
    return [int(c.generate_state(1, np.uint32)[0]) for c in np.random.SeedSequence(seed).spawn(n)]


def _resolved(run_cfg: RunConfig, env: Any, config_path: str | None) -> dict[str, Any]:
    try:
        ctrl = controller_dict(run_cfg)
    except ConfigError:
        ctrl = None
    return {"config": config_path, "env": env.resolved_config(), "controller": ctrl,
            "band": run_cfg.band}


# ---------------------------------------------------------------------------------- evaluate


def _metric_direction(name: str) -> str:
    return "low" if name in LOW_IS_WORSE else "high"


def _summaries(rows: list[dict[str, Any]], names: Sequence[str]) -> dict[str, dict[str, float]]:
    return {k: summarize([float(r[k]) for r in rows], worst=_metric_direction(k)) for k in names}


def _run_episodes(spec: str, run_cfg: RunConfig, episodes: int, seed: int, fixed_x0: bool,
                  keep_first: bool) -> tuple[list[dict[str, Any]], list[str], Trajectory | None]:
    """Rows (seed, x0, metrics) of ``episodes`` seeded episodes, and the first trajectory."""
    if episodes < 1:
        raise ConfigError(f"episodes must be >= 1, got {episodes}")
    env = make_env(run_cfg)
    policy = load_policy(spec, run_cfg, env)
    x0 = None
    if fixed_x0:
        if run_cfg.x0 is None:
            raise ConfigError("fixed_x0 needs x0 in the run config")
        x0 = list(run_cfg.x0)
    rows, names, first = [], [], None
    for i, s in enumerate(episode_seeds(seed, episodes)):
        traj = run_episode(env, policy, seed=s, x0=x0)
        met = traj.metrics(run_cfg.band)
        names = list(met)
        row: dict[str, Any] = {"episode": i, "seed": s}
        row.update({f"x0_{j + 1}": float(v) for j, v in enumerate(traj.x[0])})
        row.update(met)
        rows.append(row)
        if keep_first and i == 0:
            first = traj
    return rows, names, first


def _write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v)
                        for k, v in r.items()})


def evaluate(policy_spec: str, run_cfg: RunConfig | str | Path, episodes: int = 20, seed: int = 0,
             out: str | Path | None = None, fixed_x0: bool = False) -> dict[str, Any]:
    """Evaluate one policy on seeded episodes; returns (and writes to ``out``) the summary.

    Args:
        policy_spec: see :func:`load_policy` (``analytic``, a YAML, a model directory).
        run_cfg: a :class:`RunConfig` or the path of a run config YAML.
        episodes: number of episodes (>= 1).
        seed: master seed S; episode i uses ``episode_seeds(S, episodes)[i]``.
        out: output folder for ``episodes.csv`` and ``summary.json`` (None: write nothing).
        fixed_x0: start every episode at the run config's ``x0`` instead of the env's random
            start-state distribution (references and parameter draws stay seeded).

    Returns the summary: ``{metric: {mean, std, median, worst, cvar10}}`` for every key of
    :meth:`Trajectory.metrics` (``iae``, ``rmse``, ``settling_time`` ...; booleans as 0/1, so
    the mean of ``settled_by_T`` is the settled fraction), plus ``n_episodes``, ``policy``,
    ``policy_spec``, ``config``, ``seed``, ``band`` (rad), ``metrics`` (the metric names),
    ``resolved_config``. Worst is the max except for ``return`` and ``settled_by_T`` (min).
    """
    run_cfg, path = _resolve_run(run_cfg)
    summary, rows, _ = _evaluate(policy_spec, run_cfg, episodes, seed, fixed_x0, path, False)
    if out is not None:
        out = Path(out)
        _write_csv(rows, out / "episodes.csv")
        write_json(summary, out / "summary.json")
    return summary


def _evaluate(spec: str, run_cfg: RunConfig, episodes: int, seed: int, fixed_x0: bool,
              path: str | None, keep_first: bool):
    rows, names, first = _run_episodes(spec, run_cfg, episodes, seed, fixed_x0, keep_first)
    summary: dict[str, Any] = {"policy": policy_label(spec), "policy_spec": _split_label(spec)[1],
                               "config": path, "n_episodes": episodes, "seed": seed,
                               "band": run_cfg.band, "fixed_x0": fixed_x0, "metrics": names}
    summary.update(_summaries(rows, names))
    summary["resolved_config"] = _resolved(run_cfg, make_env(run_cfg), path)
    return summary, rows, first


# ---------------------------------------------------------------------------------- Monte Carlo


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


class _SerialVectorEnv:
    """Fallback with the vector env's API (``reset(seed=[..], options={"x0": (N, m)})``,
    ``step(actions (N, 1))`` -> infos dict of arrays) over N single environments.

    Used only when :mod:`predef_env.vector` is not importable, and as its cross-check in the
    tests; a row that has ended is not stepped again (its outputs repeat).
    """

    def __init__(self, num_envs: int, **env_kwargs: Any):
        from predef_env import QuantizedElectromechEnv

        self.num_envs = num_envs
        self.envs = [QuantizedElectromechEnv(**env_kwargs) for _ in range(num_envs)]
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: Sequence[int] | None = None, options: Mapping[str, Any] | None = None):
        x0 = None if options is None else options.get("x0")
        out = [env.reset(seed=None if seed is None else int(seed[i]),
                         options=None if x0 is None else {"x0": np.asarray(x0)[i]})
               for i, env in enumerate(self.envs)]
        self._done[:] = False
        self._last = [(o, 0.0, False, False, info) for o, info in out]
        return np.stack([o for o, _ in out]), self._stack([info for _, info in out])

    def step(self, actions: np.ndarray):
        actions = np.asarray(actions).reshape(self.num_envs, -1)
        for i, env in enumerate(self.envs):
            if not self._done[i]:
                res = env.step(actions[i])
                self._last[i] = res
                self._done[i] = res[2] or res[3]
        obs, rew, term, trunc, infos = zip(*self._last)
        return (np.stack(obs), np.array(rew), np.array(term), np.array(trunc), self._stack(infos))

    @staticmethod
    def _stack(infos: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
        return {k: np.array([info[k] for info in infos]) for k in infos[0]}

    def close(self) -> None:
        pass


def _make_vector_env(run_cfg: RunConfig, n: int, vector: str = "auto"):
    """The batched environment: ``QuantizedElectromechVectorEnv`` or the serial fallback."""
    if vector not in ("auto", "vector", "serial"):
        raise ConfigError(f"vector must be 'auto', 'vector' or 'serial', got {vector!r}")
    if vector != "serial":
        try:
            from predef_env.vector import QuantizedElectromechVectorEnv  # noqa: PLC0415
        except ImportError:
            if vector == "vector":
                raise
            warnings.warn("predef_env.vector is not available: stepping the batch serially "
                          "(slow)", RuntimeWarning, stacklevel=3)
        else:
            return QuantizedElectromechVectorEnv(n, **dict(run_cfg.env)), "vector"
    return _SerialVectorEnv(n, **dict(run_cfg.env)), "serial"


@dataclasses.dataclass
class BatchResult:
    """Per-run results of a batched closed loop (row i = start state i).

    ``settling_time`` (n,) s (inf: never settles in the band), ``max_abs_error_after_T`` (n,)
    rad, ``iae`` (n,) rad s, ``peak_abs_u`` (n,) rad/s^3, ``control_energy`` (n,)
    (rad/s^3)^2 s, ``quantizer_switches`` (n,), ``diverged`` (n,) bool, ``t`` (n_steps,) s,
    ``e`` (n, n_steps) rad (the error after each step; inf after a run diverged), plus the
    backend used (``vector`` or ``serial``) and the wall time of the loop (s).
    """

    settling_time: np.ndarray
    max_abs_error_after_T: np.ndarray
    iae: np.ndarray
    peak_abs_u: np.ndarray
    control_energy: np.ndarray
    quantizer_switches: np.ndarray
    diverged: np.ndarray
    t: np.ndarray
    e: np.ndarray
    backend: str
    wall_s: float


def run_batch(run_cfg: RunConfig, x0: np.ndarray, eta_hat0: np.ndarray | None = None,
              seeds: Sequence[int] | None = None, policy_spec: str = "analytic",
              band: float | None = None, vector: str = "auto") -> BatchResult:
    """Step N closed loops together from start states ``x0`` (N, m) until t_final.

    The policy's ``predict`` gets the (N, obs_dim) observation; a policy with an ``eta_hat``
    attribute (the adaptive controllers) starts from ``eta_hat0`` (N, m) when given, else
    from its configured value. ``seeds`` seed each environment's reset (random references,
    parameter draws, noise). A run that ends early (diverged) has e = inf from then on.
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.shape[0]
    env1 = make_env(run_cfg)  # metadata (dt, horizon, T_j) and the policy's environment
    policy = load_policy(policy_spec, run_cfg, env1)
    band = run_cfg.band if band is None else float(band)
    n_steps, dt, T = env1.n_steps, env1.dt, env1.T
    venv, backend = _make_vector_env(run_cfg, n, vector)
    seeds = list(episode_seeds(0, n) if seeds is None else seeds)
    t0 = time.perf_counter()
    obs, _ = venv.reset(seed=seeds, options={"x0": x0})
    if hasattr(policy, "reset"):
        policy.reset()
    if eta_hat0 is not None and hasattr(policy, "eta_hat"):
        policy.eta_hat = np.array(eta_hat0, dtype=float).reshape(n, -1)
    E = np.full((n, n_steps), np.inf)
    peak = np.zeros(n)
    energy = np.zeros(n)
    switches = np.zeros(n, dtype=int)
    q_prev = None
    alive = np.ones(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    state = None
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            action, state = policy.predict(obs, state=state, episode_start=None, deterministic=True)
            action = np.asarray(action, dtype=np.float32).reshape(n, 1)
            obs, _, term, trunc, infos = venv.step(action)
            e = np.asarray(infos["e"], dtype=float)
            u = np.abs(np.asarray(infos["u"], dtype=float))
            q = np.asarray(infos["q"], dtype=float)
            E[alive, k] = e[alive]
            peak = np.where(alive, np.maximum(peak, np.where(np.isnan(u), np.inf, u)), peak)
            energy += np.where(alive, u * u * dt, 0.0)
            if q_prev is not None:
                switches += alive & (q != q_prev)
            q_prev = q
            diverged |= alive & np.asarray(infos["diverged"], dtype=bool)
            alive &= ~(np.asarray(term, dtype=bool) | np.asarray(trunc, dtype=bool))
            if not alive.any():
                break
    wall = time.perf_counter() - t0
    venv.close()
    t = (np.arange(n_steps) + 1) * dt
    after = t >= T
    absE = np.abs(E)
    absE[np.isnan(absE)] = np.inf
    return BatchResult(
        settling_time=settling_time_batch(t, E, band),
        max_abs_error_after_T=absE[:, after].max(axis=1) if after.any() else np.full(n, np.nan),
        iae=np.where(diverged, np.inf, np.sum(np.where(np.isfinite(absE), absE, 0.0), axis=1) * dt),
        peak_abs_u=peak, control_energy=energy, quantizer_switches=switches, diverged=diverged,
        t=t, e=E, backend=backend, wall_s=wall)


def _verdict(frac: float, n: int, n_div: int, T: float, band: float) -> str:
    if frac >= 1.0:
        return (f"HOLDS on this sample: all {n} runs stay within |e| <= {band:g} rad from "
                f"t = T_j = {T:g} s on")
    return (f"VIOLATED: {round((1.0 - frac) * n)} of {n} runs are not within |e| <= {band:g} rad "
            f"for all t >= T_j = {T:g} s ({n_div} diverged)")


def montecarlo(run_cfg: RunConfig | str | Path, n: int = 1000, seed: int = 0,
               x0_file: str | Path | None = None, out: str | Path | None = None,
               band: float | None = None, policy_spec: str = "analytic",
               norm_range: tuple[float, float] = NORM_RANGE,
               eta_range: tuple[float, float] | None = ETA_RANGE,
               vector: str = "auto", plots: bool = True) -> dict[str, Any]:
    """Monte Carlo check of the settling-time claim; returns (and writes) the summary.

    Start states: from ``x0_file`` (:func:`load_x0_file`, input order kept) or ``n`` draws
    of :func:`montecarlo_start_states` with ``seed`` (norms log-uniform on ``norm_range``,
    random directions, eta_hat0 ~ U(eta_range) per component). All runs are stepped together
    (:func:`run_batch`) to the run config's t_final.

    Summary keys: ``settling_times`` (s, one per start state, input order; ``Infinity`` =
    never settles), ``predefined_time`` (T_j, s), ``band`` (rad), ``fraction_settled_by_T``,
    ``norms`` (||x0||_2), ``diverged`` (count), ``n``, ``verdict``, ``max_abs_error_after_T``
    (rad, per run), ``settling_time_summary`` (mean/std/median/worst/cvar10), ``x0_source``,
    ``eta_hat0_source``, ``t_final``, ``policy``, ``config``, ``backend``. ``out`` also gets
    ``start_states.npy`` ((n, 2m): x0 then eta_hat0), ``timing.json`` (wall time, kept out of
    the summary so that it is deterministic), ``settling_vs_norm.png``, ``settling_hist.png``
    and ``maxerr_vs_norm.png`` (max |e| over t >= T_j against ||x0||).
    """
    run_cfg, path = _resolve_run(run_cfg)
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
    res = run_batch(run_cfg, x0, eta0, seeds, policy_spec, band, vector)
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
        "config": path,
        "backend": res.backend,
    }
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_json(summary, out / "summary.json")
        write_json({"wall_s": res.wall_s, "n": int(n), "n_steps": int(res.t.size),
                    "backend": res.backend}, out / "timing.json")
        cols = [x0] if eta0 is None else [x0, eta0]
        np.save(out / "start_states.npy", np.column_stack(cols))
        if plots:
            _plot_montecarlo(summary, env1.n_steps * env1.dt, out)
    return summary


# ---------------------------------------------------------------------------------- plots


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_montecarlo(summary: Mapping[str, Any], t_final: float, out: Path) -> None:
    plt = _plt()
    ts = np.asarray(summary["settling_times"], dtype=float)
    norms = np.asarray(summary["norms"], dtype=float)
    T, band = summary["predefined_time"], summary["band"]
    fin = np.isfinite(ts)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.scatter(norms[fin], ts[fin], s=8, alpha=0.6, label="settled (T_s)")
    if (~fin).any():
        ax.scatter(norms[~fin], np.full((~fin).sum(), t_final * 1.03), s=12, marker="x",
                   color="tab:red", label=f"never settles ({(~fin).sum()})")
    ax.axhline(T, color="k", ls="--", lw=1, label=f"T_j = {T:g} s")
    ax.set_xscale("log")
    ax.set_ylim(0, t_final * 1.08)
    ax.set_xlabel("||x(0)||_2")
    ax.set_ylabel(f"settling time T_s (band {band:g} rad) [s]")
    ax.set_title(f"Monte Carlo, n = {ts.size}: {summary['fraction_settled_by_T']:.1%} settled by T_j")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "settling_vs_norm.png", dpi=110)
    plt.close(fig)

    # max |e| over t >= T_j against the start norm (diverged runs: inf, drawn at the top)
    emax = np.asarray(summary["max_abs_error_after_T"], dtype=float)
    ok = np.isfinite(emax) & (emax > 0)
    if ok.any():
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        ax.scatter(norms[ok], emax[ok], s=8, alpha=0.6, label="max |e|, t >= T_j")
        top = emax[ok].max() * 2.0
        bad = ~np.isfinite(emax)
        if bad.any():
            ax.scatter(norms[bad], np.full(bad.sum(), top), s=12, marker="x", color="tab:red",
                       label=f"diverged ({bad.sum()})")
        ax.axhline(band, color="k", ls=":", lw=1, label=f"band {band:g} rad")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("||x(0)||_2")
        ax.set_ylabel("max |e(t)|, t >= T_j [rad]")
        ax.set_title("worst error after the predefined time")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "maxerr_vs_norm.png", dpi=110)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if fin.any():
        ax.hist(ts[fin], bins=40, range=(0, t_final))
    ax.axvline(T, color="k", ls="--", lw=1, label=f"T_j = {T:g} s")
    ax.set_xlabel("settling time T_s [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"{fin.sum()} settled, {(~fin).sum()} never settle (inf)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "settling_hist.png", dpi=110)
    plt.close(fig)


def _plot_compare(trajs: Mapping[str, Trajectory], band: float, out: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    T = None
    for label, tr in trajs.items():
        axes[0].plot(tr.t, tr.e, lw=0.9, label=label)
        axes[1].semilogy(tr.t, np.maximum(np.abs(tr.e), 1e-8), lw=0.9, label=label)
        T = tr.predefined_time
    axes[0].set_ylabel("e = y - y_r [rad]")
    axes[1].set_ylabel("|e| [rad]")
    axes[1].axhline(band, color="k", ls=":", lw=1, label=f"band {band:g} rad")
    for ax in axes:
        if T is not None:
            ax.axvline(T, color="k", ls="--", lw=1)
    axes[1].set_xlabel("t [s] (dashed: T_j)")
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title("tracking error, first episode")
    fig.tight_layout()
    fig.savefig(out / "error.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for label, tr in trajs.items():
        ax.plot(tr.t[:-1], tr.u, lw=0.8, label=label)
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u [rad/s^3] (symlog)")
    ax.set_title("control input before quantization, first episode")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(out / "control.png", dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------- compare

# (column, summary metric, statistic, format) of the compare table.
COMPARE_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("IAE [rad s]", "iae", "mean", ".4g"),
    ("RMSE [rad]", "rmse", "mean", ".4g"),
    ("max|e| t>=T_j [rad]", "max_abs_error_after_T", "mean", ".3g"),
    ("T_s median [s]", "settling_time", "median", ".4g"),
    ("settled by T_j", "settled_by_T", "mean", ".0%"),
    ("energy [(rad/s^3)^2 s]", "control_energy", "mean", ".3g"),
    ("peak|u| [rad/s^3]", "peak_abs_u", "mean", ".3g"),
    ("switches", "quantizer_switches", "mean", ".0f"),
    ("diverged", "diverged", "mean", ".0%"),
)


def format_value(v: float, f: str) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return format(v, f)


def compare(run_cfg: RunConfig | str | Path, policies: Sequence[str], out: str | Path | None = None,
            episodes: int = 10, seed: int = 0, fixed_x0: bool = False) -> list[dict[str, Any]]:
    """Evaluate several policies on the same seeded episodes; one table, overlaid plots.

    Writes ``table.md`` and ``table.csv`` (one row per policy: means over episodes of IAE,
    RMSE, max|e| after T_j, control energy, peak |u|, switches; median settling time; settled
    and diverged fractions), ``error.png`` and ``control.png`` (first episode, overlaid), and
    each policy's ``<label>/summary.json`` and ``<label>/episodes.csv``. Returns the rows
    (``policy`` plus the summary statistics, unformatted).
    """
    run_cfg, path = _resolve_run(run_cfg)
    if not policies:
        raise ConfigError("compare needs at least one policy")
    labels = [policy_label(p) for p in policies]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"policy labels must be unique, got {labels}; use LABEL=SPEC")
    rows, trajs = [], {}
    out = None if out is None else Path(out)
    for spec, label in zip(policies, labels):
        summary, ep_rows, first = _evaluate(spec, run_cfg, episodes, seed, fixed_x0, path, True)
        trajs[label] = first
        rows.append({"policy": label, "policy_spec": _split_label(spec)[1],
                     **{col: summary[key][stat] for col, key, stat, _ in COMPARE_COLUMNS},
                     "IAE cvar10": summary["iae"]["cvar10"]})
        if out is not None:
            _write_csv(ep_rows, out / label / "episodes.csv")
            write_json(summary, out / label / "summary.json")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(rows, out / "table.csv")
        (out / "table.md").write_text(compare_markdown(rows, episodes, seed, path, run_cfg.band))
        _plot_compare(trajs, run_cfg.band, out)
    return rows


def compare_markdown(rows: Sequence[Mapping[str, Any]], episodes: int, seed: int,
                     config: str | None, band: float) -> str:
    """The compare table as Markdown (columns of :data:`COMPARE_COLUMNS`).

    Time integrals and counts of a policy with diverged episodes are marked with a dagger:
    a diverged episode ends early, so they cover only the time until divergence.
    """
    head = ["policy"] + [c.replace("|", "\\|") for c, *_ in COMPARE_COLUMNS]
    lines = [f"<!-- config {config}, {episodes} episodes, seed {seed}, band {band:g} rad; means over "
             "episodes except T_s (median) -->",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    any_div = False
    for r in rows:
        div = diverged_fraction(r) > 0
        any_div |= div
        cells = [str(r["policy"]).replace("|", "\\|")]
        cells += [format_value(r[c], f) + ("†" if div and key in TRUNCATED_METRICS else "")
                  for c, key, _, f in COMPARE_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    if any_div:
        lines.append("")
        lines.append("† some episodes diverged (episode ended early): this value covers only the "
                     "time until divergence.")
    return "\n".join(lines) + "\n"


# Metrics summed over time (shorter after a divergence).
TRUNCATED_METRICS = frozenset({"iae", "rmse", "control_energy", "quantizer_switches"})


def diverged_fraction(row: Mapping[str, Any]) -> float:
    col = next(c for c, key, *_ in COMPARE_COLUMNS if key == "diverged")
    return float(row.get(col, 0.0))


# ---------------------------------------------------------------------------------- CLI


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, help="run config YAML (configs/*.yaml)")
    p.add_argument("--out", required=True, help="output folder")


def _add_evaluate(p: argparse.ArgumentParser) -> None:
    p.add_argument("--policy", default="analytic",
                   help="analytic | controller YAML | trained-model or residual-agent dir "
                        "(optionally LABEL=SPEC)")
    _add_common(p)
    p.add_argument("--episodes", type=int, default=20, help="number of seeded episodes")
    p.add_argument("--seed", type=int, default=0, help="master seed (SeedSequence)")
    p.add_argument("--fixed-x0", action="store_true",
                   help="start every episode at the run config's x0 (default: the env's draw)")


@command("evaluate", "evaluate a policy on seeded episodes: episodes.csv and summary.json")(_add_evaluate)
def _run_evaluate(args: argparse.Namespace) -> int:
    s = evaluate(args.policy, args.config, args.episodes, args.seed, args.out, args.fixed_x0)
    print(f"{s['policy']}: IAE mean {s['iae']['mean']:.4g} rad s, settled by T_j "
          f"{s['settled_by_T']['mean']:.0%} of {s['n_episodes']}; wrote {args.out}")
    return 0


def _add_montecarlo(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument("--n", type=int, default=1000, help="number of random start states")
    p.add_argument("--seed", type=int, default=0, help="seed of the start-state draw")
    p.add_argument("--x0-file", default=None,
                   help=".npy/.csv of shape (n, 3) (x0) or (n, 6) (x0, eta_hat0); replaces --n")
    p.add_argument("--band", type=float, default=None, help="settling band, rad (default: config)")
    p.add_argument("--policy", default="analytic", help="policy spec (batched predict needed)")
    p.add_argument("--norm-range", type=float, nargs=2, default=list(NORM_RANGE),
                   metavar=("LOW", "HIGH"), help="||x0|| range, log-uniform")
    p.add_argument("--eta-range", type=float, nargs=2, default=list(ETA_RANGE),
                   metavar=("LOW", "HIGH"), help="eta_hat0 range per component, uniform")
    p.add_argument("--no-plots", action="store_true", help="skip the PNGs")


@command("montecarlo", "Monte Carlo check of the predefined-time settling claim (batched)")(_add_montecarlo)
def _run_montecarlo(args: argparse.Namespace) -> int:
    s = montecarlo(args.config, args.n, args.seed, args.x0_file, args.out, band=args.band,
                   policy_spec=args.policy, norm_range=tuple(args.norm_range),
                   eta_range=tuple(args.eta_range), plots=not args.no_plots)
    timing = json.loads((Path(args.out) / "timing.json").read_text())
    print(f"{s['n']} runs in {timing['wall_s']:.1f} s ({s['backend']}): {s['verdict']}")
    return 0


def _add_compare(p: argparse.ArgumentParser) -> None:
    _add_common(p)
    p.add_argument("--policies", nargs="+", required=True, help="policy specs (LABEL=SPEC allowed)")
    p.add_argument("--episodes", type=int, default=10, help="number of seeded episodes")
    p.add_argument("--seed", type=int, default=0, help="master seed")
    p.add_argument("--fixed-x0", action="store_true", help="start at the run config's x0")


@command("compare", "compare policies on the same episodes: table.md/.csv and overlaid plots")(_add_compare)
def _run_compare(args: argparse.Namespace) -> int:
    rows = compare(args.config, args.policies, args.out, args.episodes, args.seed, args.fixed_x0)
    print(compare_markdown(rows, args.episodes, args.seed, args.config,
                           load_run_config(args.config).band), end="")
    return 0
