"""Experiment grids on an Optuna study: ``predef sweep``, run by any number of workers.

``predef sweep --grid studies/rl_baselines/grid.yaml [--storage URL] [--out DIR] [--status]``. The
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
machine, or, with ``--artifacts DIR`` (:mod:`agents.learning._artifacts`), from the newest
checkpoint its earlier worker uploaded, on any machine; a point whose run finished but whose
result never reached the study (the worker lost, the database gone) is not trained again.
``--fetch DEST`` downloads every finished point's run files from the artifact store.

Faults (docs/reliability.md): the storage rides out a database restart or outage up to
``--db-outage-limit`` seconds (:mod:`agents.learning._retry`), training goes on meanwhile,
and past the limit the worker stops with exit status 75, its point resumable; a full disk
stops it with exit status 74 (:mod:`agents.atomic`), its last checkpoint kept.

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

from agents.learning._artifacts import (
    CheckpointUploader,
    fetch_checkpoint,
    fetch_run,
    open_artifact_store,
    upload_run,
)
from agents.learning._queue import Heartbeat, claim, reap_stale
from agents.learning._storage import LOCAL_STUDY_FILE, import_optuna, open_storage, open_study
from agents.learning.grid import BASES, Grid, GridPoint, load_grid
from agents.outputs import write_json
from agents.paths import PROJECT_ROOT, rel_path
from predef_env.config import ConfigError

# BASES, GridPoint and load_grid are re-exported: they were public here before agents.learning.grid
__all__ = ["BASES", "GridPoint", "load_grid", "sweep", "sweep_status", "fetch"]

MAX_RETRY = 3
POINT_PARAM = "point"


# --- study ------------------------------------------------------------------------------------
def _open(grid: Grid, storage: str | None, create: bool, outage_limit: float | None = None):
    """(study, storage) of the grid; the creating worker queues every point once."""
    optuna = import_optuna()
    retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)
    if storage is None:
        if not (grid.out / LOCAL_STUDY_FILE).is_file() and not create:
            raise ConfigError(f"no sweep in {grid.out} yet (run predef sweep --grid {grid.path})")
        grid.out.mkdir(parents=True, exist_ok=True)
    store = open_storage(storage, grid.out / LOCAL_STUDY_FILE, grid.heartbeat, retry, outage_limit)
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
          max_points: int | None = None, wait: bool = False, artifacts: str | Path | None = None,
          db_outage_limit: float | None = None) -> dict[str, Any]:
    """Run points of the grid until none is left (or ``max_points`` ran); returns the status.

    Args:
        grid_path: the grid YAML.
        storage: an SQLAlchemy URL shared by workers on many machines (None: ``OUT/study.log``).
        out: replaces the grid's ``out``.
        max_points: stop after this many points in this worker.
        wait: while other workers' points run, keep polling (to re-run one whose worker dies).
        artifacts: the study's artifact store, a folder all workers share or ``s3://BUCKET``
            (:mod:`agents.learning._artifacts`); None: run files stay on the worker's machine.
        db_outage_limit: seconds a database outage is ridden out (URL storages; default
            :data:`agents.learning._retry.DEFAULT_OUTAGE_LIMIT`).

    Returns:
        The grid's status after this worker stops (:func:`sweep_status`).

    Raises:
        ConfigError: a bad grid, an unwritable artifact folder, a storage that does not
            answer or refuses the password, a study made for another grid (before training).
        StorageOutageError: the database stayed away longer than ``db_outage_limit``.
        DiskFullError: the disk filled up (the point's last complete checkpoint is kept).
    """
    from optuna.trial import TrialState

    from agents.learning._retry import StorageOutageError

    grid = load_grid(grid_path, out)
    store = open_artifact_store(artifacts) if artifacts is not None else None
    study, _, retry = _open(grid, storage, create=True, outage_limit=db_outage_limit)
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
        heartbeat = Heartbeat(study, trial._trial_id, grid.heartbeat)
        try:
            with heartbeat:
                summary = _run_point(study, trial, point, run_dir, store)
            row = _row(point, summary, run_dir, trial.number)
            write_json({"point": dataclasses.asdict(point), "row": row,
                        "train_command": shlex.join(point.train_command(run_dir))},
                       run_dir / "sweep_point.json")
            if store is not None:
                upload_run(study, trial._trial_id, store, run_dir)
        except StorageOutageError:
            raise  # nothing reaches the study now; the point is re-queued as stale later
        except KeyboardInterrupt:
            if heartbeat.lost is not None:  # the heartbeat met an outage over the limit
                raise heartbeat.lost from None
            _failed(study, trial, retry, "KeyboardInterrupt")
            raise
        except BaseException as exc:
            _failed(study, trial, retry, f"{type(exc).__name__}: {exc}")
            raise
        trial.set_user_attr("row", row)
        study.tell(trial, row["last_eval_return"])
        write_results(study, grid.out / "results.csv")
        done += 1
    status = sweep_status(grid_path, storage, out, study=study)
    write_results(study, grid.out / "results.csv")
    return status


def _run_point(study: Any, trial: Any, point: GridPoint, run_dir: Path, store: Any) -> dict[str, Any]:
    """Train ``point`` into ``run_dir`` (resuming), or take the run that already finished.

    Finished: ``run_dir/train_summary.json`` (written last by ``train``) for this point, or,
    with an artifact store, the run files an earlier attempt of the point uploaded. Else the
    newest checkpoint is the local one or the uploaded one, whichever is newer.
    """
    from agents.learning.training import train

    summary = _finished_run(point, run_dir)
    attrs = study._storage.get_trial_user_attrs(trial._trial_id)
    if summary is None and store is not None and fetch_run(attrs, store, run_dir) is not None:
        summary = _finished_run(point, run_dir)
    if summary is not None:
        return summary
    if store is not None:
        fetch_checkpoint(attrs, store, run_dir)
    kwargs = dict(residual=point.residual, config_path=point.config, timesteps=point.timesteps,
                  seed=point.seed, out=run_dir, run_config=PROJECT_ROOT / point.run_config,
                  controller=PROJECT_ROOT / point.controller if point.controller else None,
                  env_overrides=point.env, overrides=point.overrides, progress_bar=False, resume=True)
    if store is None:
        return train(point.algo, **kwargs)
    with CheckpointUploader(study, trial._trial_id, store, run_dir) as uploader:
        summary = train(point.algo, on_checkpoint=uploader.add, **kwargs)
        uploader.finish()  # the last checkpoint too, before the point is told finished
    return summary


def _finished_run(point: GridPoint, run_dir: Path) -> dict[str, Any] | None:
    """The train summary of a complete run of ``point`` in ``run_dir`` (None if there is none)."""
    from agents.outputs import read_json

    try:
        summary = read_json(run_dir / "train_summary.json")
    except (OSError, ValueError):
        return None
    same = (summary.get("algo"), summary.get("seed"), summary.get("timesteps_requested"),
            summary.get("residual")) == (point.algo, point.seed, point.timesteps, point.residual)
    return summary if same and (run_dir / "model.zip").is_file() else None


def _failed(study: Any, trial: Any, retry: Any, error: str) -> None:
    """Mark the point's attempt failed and re-queue it (Optuna's retry callback)."""
    from optuna.trial import TrialState

    trial.set_user_attr("error", error[:500])
    study.tell(trial, state=TrialState.FAIL)
    retry(study, study._storage.get_trial(trial._trial_id))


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


def fetch(grid_path: str | Path, dest: str | Path, artifacts: str | Path, storage: str | None = None,
          out: str | Path | None = None) -> dict[str, Any]:
    """Download every finished point's run files from the artifact store into ``dest``.

    ``dest/<point>/`` gets the files the point's worker uploaded (models, VecNormalize
    statistics, evaluations, summaries: :func:`agents.learning._artifacts.run_file_names`)
    and ``dest/results.csv`` the results table; an existing ``dest`` is updated.

    Returns:
        ``{"dest", "fetched": [point, ...], "not_uploaded": [point, ...]}`` (points that
        finished on a worker without ``--artifacts``).
    """
    from optuna.trial import TrialState

    from agents.outputs import check_run_dir

    grid = load_grid(grid_path, out)
    dest = check_run_dir(dest, overwrite=True, what="--fetch")
    store = open_artifact_store(artifacts)
    study, _, _ = _open(grid, storage, create=False)
    first: dict[str, Any] = {}
    for t in sorted(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)), key=lambda t: t.number):
        if t.user_attrs.get("row") is not None:
            first.setdefault(t.params[POINT_PARAM], t)
    fetched, missing = [], []
    for key in sorted(first):
        (fetched if fetch_run(first[key].user_attrs, store, dest / key) is not None else missing).append(key)
    write_results(study, dest / "results.csv")
    return {"dest": str(dest), "fetched": fetched, "not_uploaded": missing}


def sweep_status(grid_path: str | Path, storage: str | None = None, out: str | Path | None = None,
                 study: Any = None) -> dict[str, Any]:
    """Points done, running (with their workers) and left, and failed attempts.

    Args:
        grid_path: the grid YAML.
        storage: the study's SQLAlchemy URL (None: ``OUT/study.log``).
        out: replaces the grid's ``out``.
        study: an open Optuna study (None: opened from ``storage``).

    Returns:
        ``{"study", "out", "points", "done", "running", "left", "failed_attempts",
        "running_points", "left_points"}``.

    Raises:
        ConfigError: no sweep of this grid has started yet.
    """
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
