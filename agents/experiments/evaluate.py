"""``predef evaluate``: one policy on seeded episodes, summarised per metric.

:func:`evaluate` runs a policy (any spec of :func:`agents.policy.load_policy`) on
``episodes`` seeded episodes. The per-episode seeds come from
``numpy.random.SeedSequence(seed).spawn(episodes)`` (:func:`episode_seeds`), and the
environment draws each start state (and any random reference, parameter draw, noise) from
its own documented distribution on ``reset(seed=...)``; so every policy evaluated with the
same run config and seed meets the same start states and references. Writes
``episodes.csv`` (one row per episode: episode, seed, x0_1..x0_m, every metric) and
``summary.json`` (for each metric of :func:`agents.experiments.metrics.compute_metrics`:
mean, std, median, worst, cvar10; plus the policy, seed, band and the resolved config).
On an RL id (run config ``env_id``, e.g. ``configs/rl.yaml``) each episode also gets
``normalized_score`` (:func:`predef_env.normalized_score`: 0 zero-voltage, 100 oracle), and
analytic controllers act through :class:`agents.control.task_adapter.TaskAdapter`.

Units: t, T_j, settling times in s; e and the band in rad; u, Q(u) in rad/s^3 (u = v0/(M L)).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.experiments.batch import run_episodes_batched, solver_stats
from agents.experiments.metrics import summarize
from agents.experiments.rollout import Trajectory, run_episode
from agents.experiments.seeding import episode_seeds
from agents.outputs import run_directory, write_csv, write_json
from agents.policy import (
    load_policy,
    policy_label,
    policy_run_config,
    resolve_policy,
    split_label,
    task_run_config,
)
from agents.progress import progress_bar
from agents.provenance import portable_values
from agents.run_config import RunConfig, controller_dict, make_env, resolve_run_config
from predef_env.config import ConfigError
from predef_env.tasks import normalized_score, reference_returns

__all__ = ["episode_seeds", "evaluate", "evaluate_episodes", "LOW_IS_WORSE"]


# Metrics for which a *low* value is the bad one (summaries take the worst and CVaR there).
LOW_IS_WORSE = frozenset({"return", "settled_by_T", "normalized_score"})


def _resolved(run_cfg: RunConfig, env: Any, config_path: str | None) -> dict[str, Any]:
    try:
        ctrl = controller_dict(run_cfg)
    except ConfigError:
        ctrl = None
    return {"config": portable_values(config_path), "env": env.resolved_config(), "controller": ctrl,
            "band": run_cfg.band}


def _metric_direction(name: str) -> str:
    return "low" if name in LOW_IS_WORSE else "high"


def _summaries(rows: list[dict[str, Any]], names: Sequence[str]) -> dict[str, dict[str, float]]:
    return {k: summarize([float(r[k]) for r in rows], worst=_metric_direction(k)) for k in names}


def batched_by_default(spec: str) -> bool:
    """Whether ``spec`` is evaluated batched by default: trained models are (one vector env,
    one batched predict per step); analytic and YAML controllers keep the per-episode path
    of their recorded results."""
    return resolve_policy(spec).learned


def _run_episodes(spec: str, run_cfg: RunConfig, episodes: int, seed: int, fixed_x0: bool,
                  keep_first: bool, batched: bool | None = None, progress: bool = False
                  ) -> tuple[list[dict[str, Any]], list[str], Trajectory | None, dict | None]:
    """Rows (seed, x0, metrics) of ``episodes`` seeded episodes, the first trajectory, and the
    policy's ``solver_stats`` (an optimising controller's counts, e.g. the MPC's; else None).

    ``batched`` (None: :func:`batched_by_default`) steps all episodes in one vector env
    (:func:`agents.experiments.batch.run_episodes_batched`); otherwise one at a time
    (:func:`run_episode`). Both give the same rows (to 1e-9).
    """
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
    scored = run_cfg.env_id in reference_returns()["tasks"]
    full_s = env.unwrapped.n_steps * env.unwrapped.dt
    seeds = episode_seeds(seed, episodes)
    if batched if batched is not None else batched_by_default(spec):

        trajs = run_episodes_batched(run_cfg, policy, seeds, x0)
    else:
        trajs = (run_episode(env, policy, seed=s, x0=x0) for s in seeds)
    bar = progress_bar(total=episodes, desc=policy_label(spec), unit="episode", enabled=progress)
    for i, (s, traj) in enumerate(zip(seeds, trajs)):
        bar.update(1)
        met = traj.metrics(run_cfg.band)
        # an episode shorter than t_final ended at a physical limit (RL ids) or diverged: it
        # did not stay in the band to the end, whatever its record up to then shows
        met["ended_early"] = bool(met["duration"] < full_s - 1e-9)
        if met["ended_early"]:
            met["settled_by_T"] = False
        if scored:  # an RL id: the D4RL-style score of the episode return
            met["normalized_score"] = normalized_score(run_cfg.env_id, met["return"])
        names = list(met)
        row: dict[str, Any] = {"episode": i, "seed": s}
        row.update({f"x0_{j + 1}": float(v) for j, v in enumerate(traj.x[0])})
        row.update(met)
        rows.append(row)
        if keep_first and i == 0:
            first = traj
    bar.close()
    return rows, names, first, solver_stats(policy)


def evaluate(policy_spec: str, run_cfg: RunConfig | str | Path | None = None, episodes: int = 20,
             seed: int = 0, out: str | Path | None = None, fixed_x0: bool = False,
             batched: bool | None = None, overwrite: bool = False,
             progress: bool = False, env_id: str | None = None) -> dict[str, Any]:
    """Evaluate one policy on seeded episodes; returns (and writes to ``out``) the summary.

    Args:
        policy_spec: see :func:`agents.policy.load_policy` (``analytic``, a name such as
            ``tuned`` or ``best:<task>``, a YAML, a model directory, an rl_zoo3 folder, a zip).
        run_cfg: a :class:`RunConfig` or the path of a run config YAML; None for a policy
            that brings its own (a trained model directory: the run config it was trained
            on, with its evaluation settings; see :func:`default_run_config`).
        episodes: number of episodes (>= 1).
        seed: master seed S; episode i uses ``episode_seeds(S, episodes)[i]``.
        out: output folder for ``episodes.csv`` and ``summary.json`` (None: write nothing).
        fixed_x0: start every episode at the run config's ``x0`` instead of the env's random
            start-state distribution (references and parameter draws stay seeded).
        batched: all episodes in one vector env with one batched predict per step (None:
            for trained-model directories; see :func:`batched_by_default`). Same results.
        overwrite: replace an ``out`` that already holds files (else a ConfigError before
            running); ``out`` is written through :func:`agents.outputs.run_directory`.
        progress: a progress bar over episodes (on a terminal only).
        env_id: the registered id an SB3 zip was trained on (``--env``), which is then the
            evaluated environment (see :func:`default_run_config`).

    Returns:
        The summary: ``{metric: {mean, std, median, worst, cvar10}}`` for every key of
        :meth:`Trajectory.metrics` (``iae``, ``rmse``, ``settling_time`` ...; booleans as 0/1, so
        the mean of ``settled_by_T`` is the settled fraction) and ``ended_early`` (an episode
        shorter than t_final: ended at a physical limit or diverged; it counts as not settled),
        plus ``n_episodes``, ``policy``,
        ``policy_spec``, ``config``, ``seed``, ``band`` (rad), ``metrics`` (the metric names),
        ``resolved_config``, and for a policy that solves an optimisation problem per step (the
        MPC) ``solver_stats`` (its counts: steps, QP solves, failures, safe-input steps). Worst
        is the max except for ``return`` and ``settled_by_T`` (min).
    """
    run_cfg, path = default_run_config(run_cfg, [policy_spec], env_id)
    with (contextlib.nullcontext() if out is None else run_directory(out, overwrite, config=run_cfg)) as tmp:
        summary, rows, _ = evaluate_episodes(policy_spec, run_cfg, episodes, seed, fixed_x0, path,
                                             False, batched, progress)
        if tmp is not None:
            write_csv(rows, tmp / "episodes.csv")
            write_json(summary, tmp / "summary.json")
    return summary


def default_run_config(run_cfg: RunConfig | str | Path | None, specs: list[str],
                       env_id: str | None = None) -> tuple[RunConfig, str | None]:
    """The run config (and its path) of an evaluation: ``run_cfg`` if given, else that of the
    first policy among ``specs`` that brings one (:func:`agents.policy.policy_run_config`: a
    trained-model directory's ``resolved_config.yaml``, then the path is the directory's; an
    rl_zoo3 run's env id and ``env_kwargs``), else ``env_id``'s
    (:func:`agents.policy.task_run_config`).

    ``env_id`` (``--env``) is the registered id an SB3 zip was trained on; with ``run_cfg`` it
    must be the run config's.
    """
    if run_cfg is not None:
        run, path = resolve_run_config(run_cfg)
        if env_id is not None and run.env_id != env_id:
            raise ConfigError(f"--env {env_id!r} is not the env_id of --config "
                              f"({run.env_id!r}); give one of them")
        return run, path
    for spec in specs:
        found = policy_run_config(spec, env_id)
        if found is not None:
            return found
    if env_id is not None:
        return task_run_config(env_id), None
    raise ConfigError("--config is needed unless a policy brings its own environment (a "
                      "trained-model directory, an rl_zoo3 run folder) or --env names one")


def evaluate_episodes(spec: str, run_cfg: RunConfig, episodes: int, seed: int, fixed_x0: bool,
                      path: str | None, keep_first: bool, batched: bool | None = None,
                      progress: bool = False):
    rows, names, first, stats = _run_episodes(spec, run_cfg, episodes, seed, fixed_x0, keep_first,
                                              batched, progress)
    summary: dict[str, Any] = {"policy": policy_label(spec),
                               "policy_spec": portable_values(split_label(spec)[1]),
                               "config": portable_values(path), "n_episodes": episodes, "seed": seed,
                               "band": run_cfg.band, "fixed_x0": fixed_x0, "metrics": names}
    summary.update(_summaries(rows, names))
    if stats is not None:
        summary["solver_stats"] = stats
    summary["resolved_config"] = _resolved(run_cfg, make_env(run_cfg), path)
    return summary, rows, first
