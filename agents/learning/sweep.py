"""Experiment grids on an Optuna study: ``predef sweep``, run by any number of workers.

``predef sweep --grid configs/sweeps/NAME.yaml [--storage URL] [--out DIR] [--status]``. The
grid YAML is :mod:`agents.learning.grid`'s (its docstring shows every key).

Engine: each grid point is one trial of the study, added once as a WAITING trial by the
worker that creates the study (the study's ``predef`` user attr records the grid's hash: a
study made for another grid is refused). A worker claims a point by moving a WAITING trial
to RUNNING, a transition the storage makes atomically (as ``Study.ask`` does), so no two
workers run the same point; this replaces GridSampler, which samples a running point again
when workers race. While a point trains, a heartbeat is recorded (RDB storages: Optuna's
``heartbeat_interval``; the journal file: a ``heartbeat`` system attr). A point whose worker
stopped (Optuna's stale-trial check on RDB; on any storage a dead pid on this host or a
heartbeat older than 3 intervals) is failed and re-queued by
:class:`optuna.storages.RetryHeartbeatStaleTrialCallback`; so is a point whose training
raised (including Ctrl-C), up to 3 retries. A re-run point resumes from its last checkpoint
(``train(resume=True)``, :mod:`agents.learning.checkpoints`) when its run directory is on this
machine.

Written per finished point: its run directory (``train`` files + ``sweep_point.json``, with
the equivalent ``predef train`` command) and its row (trial user attr ``row``; the objective
value is the last EvalCallback mean return). Each worker rewrites ``OUT/results.csv`` from the
study: one row per finished point, exactly once. ``--status`` prints done/running/left.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import shlex
import socket
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.learning._queue import Heartbeat, claim, reap_stale
from agents.learning._storage import LOCAL_STUDY_FILE, import_optuna, open_storage, open_study
from agents.learning.grid import BASES, Grid, GridPoint, load_grid
from agents.outputs import write_json
from agents.paths import PROJECT_ROOT, rel_path
from predef_env.config import ConfigError

# BASES, GridPoint and load_grid are re-exported: they were public here before agents.learning.grid
__all__ = ["BASES", "GridPoint", "load_grid", "sweep", "sweep_status"]

MAX_RETRY = 3
POINT_PARAM = "point"


# --- study ------------------------------------------------------------------------------------
def _open(grid: Grid, storage: str | None, create: bool):
    """(study, storage) of the grid; the creating worker queues every point once."""
    optuna = import_optuna()
    retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
    if storage is None:
        if not (grid.out / LOCAL_STUDY_FILE).is_file() and not create:
            raise ConfigError(f"no sweep in {grid.out} yet (run predef sweep --grid {grid.path})")
        grid.out.mkdir(parents=True, exist_ok=True)
    store = open_storage(storage, grid.out / LOCAL_STUDY_FILE, grid.heartbeat, retry)
    record = {"command": "sweep", "grid": grid.digest, "n_points": len(grid.points)}
    study, created = open_study(store, grid.study, record, create=create)
    if created:
        keys = [p.key for p in grid.points]
        dist = optuna.distributions.CategoricalDistribution(keys)
        for p in grid.points:
            study.add_trial(optuna.trial.create_trial(
                state=optuna.trial.TrialState.WAITING, params={POINT_PARAM: p.key},
                distributions={POINT_PARAM: dist}, user_attrs={"point": dataclasses.asdict(p)}))
        study.set_user_attr("queued", True)
    else:
        for _ in range(600):  # the creator is still queueing
            if study.user_attrs.get("queued"):
                break
            time.sleep(0.1)
    return study, store, retry


def queue_rank(grid: Grid):
    """Sort key of WAITING trials: the point's place in the grid, then the trial number, so a
    point re-queued after a failure (a new trial, numbered last) runs in its grid place."""
    position = {p.key: i for i, p in enumerate(grid.points)}

    def rank(t: Any) -> tuple[int, int]:
        return position.get(t.params.get(POINT_PARAM), len(position)), t.number

    return rank


# --- running -------------------------------------------------------------------------------------
def sweep(grid_path: str | Path, storage: str | None = None, out: str | Path | None = None,
          max_points: int | None = None, wait: bool = False) -> dict[str, Any]:
    """Run points of the grid until none is left (or ``max_points`` ran); returns the status.

    Args:
        grid_path: the grid YAML.
        storage: an SQLAlchemy URL shared by workers on many machines (None: ``OUT/study.log``).
        out: replaces the grid's ``out``.
        max_points: stop after this many points in this worker.
        wait: while other workers' points run, keep polling (to re-run one whose worker dies).
    """
    from optuna.trial import TrialState

    from agents.learning.training import train

    grid = load_grid(grid_path, out)
    study, _, retry = _open(grid, storage, create=True)
    points = {p.key: p for p in grid.points}
    grid_order = queue_rank(grid)
    done = 0
    while max_points is None or done < max_points:
        reap_stale(study, retry, grid.heartbeat)
        trial = claim(study, grid_order)
        if trial is None:
            running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if wait and running:
                time.sleep(min(grid.heartbeat, 10))
                continue
            break
        key = study._storage.get_trial(trial._trial_id).params[POINT_PARAM]
        trial.set_user_attr("worker", {"host": socket.gethostname(), "pid": os.getpid()})
        if _finished_elsewhere(study, key, trial.number):
            study.tell(trial, state=TrialState.FAIL)  # a duplicate queue entry: the point is done
            continue
        point, run_dir = points[key], grid.out / key
        try:
            with Heartbeat(study, trial._trial_id, grid.heartbeat):
                summary = train(point.algo, residual=point.residual, config_path=point.config,
                                timesteps=point.timesteps, seed=point.seed, out=run_dir,
                                run_config=PROJECT_ROOT / point.run_config,
                                controller=PROJECT_ROOT / point.controller if point.controller else None,
                                env_overrides=point.env, overrides=point.overrides,
                                progress_bar=False, resume=True)
        except BaseException as exc:
            trial.set_user_attr("error", f"{type(exc).__name__}: {exc}"[:500])
            study.tell(trial, state=TrialState.FAIL)
            retry(study, study._storage.get_trial(trial._trial_id))
            raise
        row = _row(point, summary, run_dir, trial.number)
        write_json({"point": dataclasses.asdict(point), "row": row,
                    "train_command": shlex.join(point.train_command(run_dir))}, run_dir / "sweep_point.json")
        trial.set_user_attr("row", row)
        study.tell(trial, row["last_eval_return"])
        write_results(study, grid.out / "results.csv")
        done += 1
    status = sweep_status(grid_path, storage, out, study=study)
    write_results(study, grid.out / "results.csv")
    return status


def _finished_elsewhere(study: Any, key: str, number: int) -> bool:
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING)):
        if t.number != number and t.params.get(POINT_PARAM) == key and (
                t.state == TrialState.COMPLETE or t.number < number):
            return True
    return False


def _row(point: GridPoint, summary: Mapping[str, Any], run_dir: Path, number: int) -> dict[str, Any]:
    from predef_env.tasks import normalized_score, reference_returns

    ev = np.load(run_dir / "evaluations.npz")
    means = ev["results"].mean(axis=1)
    row: dict[str, Any] = {
        "point": point.key, "group": point.group, "agent": point.agent, "algo": point.algo,
        "base": point.base, "task": point.task, "seed": point.seed, "budget": point.timesteps,
        "timesteps": int(summary["timesteps"]), "wall_clock_s": float(summary["wall_clock_s"]),
        "resumed_from_steps": summary.get("resumed_from_steps"),
        "last_eval_return": float(means[-1]), "best_eval_return": float(means.max()),
        "n_evaluations": int(len(means)), "trial": number, "run_dir": rel_path(run_dir)}
    if point.task in reference_returns()["tasks"]:
        row["last_eval_score"] = normalized_score(point.task, row["last_eval_return"])
    return row


def write_results(study: Any, path: Path) -> list[dict[str, Any]]:
    """``results.csv``: the row of every finished point, once each (the first to finish)."""
    from optuna.trial import TrialState

    rows: dict[str, dict[str, Any]] = {}
    for t in sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)),
                    key=lambda t: t.number):
        row = t.user_attrs.get("row")
        if row is not None:
            rows.setdefault(row["point"], row)
    table = [rows[k] for k in sorted(rows)]
    if table:
        fields = list(dict.fromkeys(k for r in table for k in r))
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with tmp.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields)
            w.writeheader()
            w.writerows(table)
        tmp.replace(path)
    return table


def sweep_status(grid_path: str | Path, storage: str | None = None, out: str | Path | None = None,
                 study: Any = None) -> dict[str, Any]:
    """Points done, running (with their workers) and left, and failed attempts."""
    from optuna.trial import TrialState

    grid = load_grid(grid_path, out)
    if study is None:
        study, _, _ = _open(grid, storage, create=False)
    by_state: dict[str, list[str]] = {"done": [], "running": []}
    workers: dict[str, Any] = {}
    failed = 0
    for t in study.get_trials(deepcopy=False):
        key = t.params.get(POINT_PARAM)
        if t.state == TrialState.COMPLETE:
            by_state["done"].append(key)
        elif t.state == TrialState.RUNNING:
            by_state["running"].append(key)
            workers[key] = t.user_attrs.get("worker")
        elif t.state == TrialState.FAIL:
            failed += 1
    done, running = set(by_state["done"]), set(by_state["running"]) - set(by_state["done"])
    left = [p.key for p in grid.points if p.key not in done and p.key not in running]
    return {"study": grid.study, "out": str(grid.out), "points": len(grid.points), "done": len(done),
            "running": len(running), "left": len(left), "failed_attempts": failed,
            "running_points": {k: workers.get(k) for k in sorted(running)}, "left_points": left}
