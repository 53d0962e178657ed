"""A results folder's gathered tables, read: what ``predef report``, the policy runs and the studies read.

This module only reads the tables; :mod:`agents.experiments.gather_runs` writes them (its
:func:`~agents.experiments.gather_runs.gather`, ``python studies/gather_runs.py FOLDER``,
folds the per-model files of a results folder into them). A gathered results FOLDER (a
``predef sweep`` ``out:`` folder or a folder of ``predef train`` run directories) holds five
files beside its model folders, keyed by ``dir``, the model's folder relative to FOLDER
(``RL-v0/ppo_s0`` for a run's final model, ``RL-v0/ppo_s0/best`` for its EvalCallback best
model):

* ``runs.csv``: one row per model, the numbers a reader looks for (``run``, ``which`` =
  final|best, algorithm, seed, env steps, what stopped it, the evaluation's mean IAE and
  normalised score, the Monte Carlo settled fraction and worst max |e| after T_j);
* ``episodes.csv``: ``dir`` and then the columns of the model's ``episodes.csv`` as
  ``predef evaluate`` wrote them (one row per evaluation episode);
* ``montecarlo.csv.gz``: ``dir``, ``start``, ``settling_time`` (s) and
  ``max_abs_error_after_T`` (rad) of every Monte Carlo start (gzip: 1,000 rows per model);
* ``curves.csv``: ``dir``, ``timesteps`` and the EvalCallback's episode ``returns`` and
  ``lengths`` at that evaluation (space-separated, in ``evaluations.npz``'s dtypes);
* ``runs.json``: per ``dir`` what the small JSON/YAML files held: ``files`` (the per-model
  files that were stored), ``resolved_config``, ``train_summary``, ``sweep_point``,
  ``command``, ``evaluation`` and ``montecarlo`` (the summaries' scalars: policy, seed, n,
  predefined_time, band, diverged, ...) and ``montecarlo_timing``.

What is dropped is recomputed on reading: the evaluation summary's statistics
(:func:`agents.experiments.metrics.summarize` of the episodes, as ``predef evaluate`` makes
them), the Monte Carlo's ``norms`` and start states
(:func:`agents.experiments.montecarlo.montecarlo_start_states` of its n and seed, equal to the
stored ones to :data:`agents.experiments.gather_runs.START_ATOL`: numpy builds differ in the
last bit of the norm); :func:`~agents.experiments.gather_runs.gather` checks each of these
against the files before it writes anything. Floats are written by ``repr``, so
:class:`StoredRuns` gives back the values the files held, bit for bit. Model files
(``model.zip``, VecNormalize statistics) are not gathered: a kept model stays a model
directory that ``predef evaluate`` loads.
"""

from __future__ import annotations

import csv
import functools
import gzip
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from predef_env.config import ConfigError

__all__ = ["TABLES", "StoredRuns", "is_gathered", "open_stored"]

TABLES = ("runs.csv", "episodes.csv", "montecarlo.csv.gz", "curves.csv", "runs.json")



def is_gathered(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds the gathered tables (its ``runs.json``)."""
    return (Path(folder) / "runs.json").is_file()


@functools.lru_cache(maxsize=64)
def _open(folder: Path, mtime: float) -> StoredRuns:
    return StoredRuns(folder)


def open_stored(folder: str | os.PathLike) -> StoredRuns | None:
    """The gathered tables of ``folder`` (read once per process), or None if it has none."""
    folder = Path(folder).resolve()
    if not is_gathered(folder):
        return None
    return _open(folder, (folder / "runs.json").stat().st_mtime)


def _float(text: str) -> float:
    return float(text) if text != "" else math.nan


class StoredRuns:
    """The gathered tables of one results folder (see the module docstring).

    Args:
        folder: the results folder holding ``runs.json`` and the tables.

    Raises:
        ConfigError: when ``runs.json`` is missing.
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder).resolve()
        if not is_gathered(self.folder):
            raise ConfigError(f"{self.folder}: no runs.json (not a gathered results folder)")
        self.meta: dict[str, dict[str, Any]] = json.loads((self.folder / "runs.json").read_text())
        self._episodes: dict[str, list[dict[str, str]]] | None = None
        self._mc: dict[str, dict[str, np.ndarray]] | None = None
        self._curves: dict[str, dict[str, np.ndarray]] | None = None

    # -- keys
    def key(self, model_dir: str | os.PathLike) -> str:
        """The ``dir`` key of a model folder: a path inside this folder (absolute, or relative
        to the current directory), or a key itself."""
        p = Path(model_dir)
        try:
            return (p if p.is_absolute() else Path.cwd() / p).resolve().relative_to(self.folder).as_posix()
        except ValueError:
            if p.is_absolute():
                raise ConfigError(f"{model_dir} is not inside {self.folder}") from None
            return p.as_posix()

    def dirs(self) -> list[str]:
        """Every model folder's key, in the order of ``runs.json`` (sorted paths)."""
        return list(self.meta)

    def __contains__(self, model_dir: str | os.PathLike) -> bool:
        try:
            return self.key(model_dir) in self.meta
        except ConfigError:
            return False

    def has_file(self, model_dir: str | os.PathLike, name: str) -> bool:
        """Whether the model folder held ``name`` (e.g. ``model.zip``, ``evaluation/episodes.csv``)
        when it was gathered, or holds it now."""
        k = self.key(model_dir)
        return name in self.meta.get(k, {}).get("files", ()) or (self.folder / k / name).exists()

    def info(self, model_dir: str | os.PathLike) -> dict[str, Any]:
        """The ``runs.json`` record of a model folder (empty if it has none)."""
        return self.meta.get(self.key(model_dir), {})

    def train_summary(self, model_dir: str | os.PathLike) -> dict[str, Any]:
        return self.info(model_dir).get("train_summary") or {}

    def resolved_config(self, model_dir: str | os.PathLike) -> dict[str, Any] | None:
        """The model folder's resolved_config.yaml (a best/ copy of its run's: the run's)."""
        rec = self.info(model_dir)
        if "resolved_config_of" in rec:
            return self.meta[rec["resolved_config_of"]].get("resolved_config")
        return rec.get("resolved_config")

    # -- tables
    def episode_rows(self, model_dir: str | os.PathLike) -> list[dict[str, str]] | None:
        """The rows of the model's ``episodes.csv`` as written (strings), or None."""
        if self._episodes is None:
            self._episodes = {}
            path = self.folder / "episodes.csv"
            if path.is_file():
                with path.open(newline="") as fh:
                    for row in csv.DictReader(fh):
                        d = row.pop("dir")
                        self._episodes.setdefault(d, []).append(row)
        k = self.key(model_dir)
        rows = self._episodes.get(k)
        if rows is None:
            return None
        cols = self.info(k).get("evaluation", {}).get("columns") or list(rows[0])
        return [{c: r[c] for c in cols} for r in rows]

    def evaluation_summary(self, model_dir: str | os.PathLike) -> dict[str, Any] | None:
        """The model's evaluation ``summary.json`` as ``predef evaluate`` wrote it (its scalars
        and, per metric column, ``summarize`` of the episodes: mean, std, median, worst,
        cvar10), without the env's resolved config; None if it has no stored evaluation."""
        from agents.experiments.evaluate import LOW_IS_WORSE
        from agents.experiments.metrics import summarize

        rows = self.episode_rows(model_dir)
        if rows is None:
            return None
        out = {k: v for k, v in self.info(model_dir).get("evaluation", {}).items()
               if k not in ("folder", "columns")}
        for k in out.get("metrics") or [c for c in rows[0] if c not in ("episode", "seed")]:
            if k in rows[0]:
                out[k] = summarize([_float({"True": "1", "False": "0"}.get(r[k], r[k])) for r in rows],
                                   worst="low" if k in LOW_IS_WORSE else "high")
        return out

    def write_episodes(self, model_dir: str | os.PathLike, path: str | os.PathLike) -> None:
        """Write the model's ``episodes.csv`` again, as ``predef evaluate`` wrote it."""
        rows = self.episode_rows(model_dir)
        if rows is None:
            raise ConfigError(f"{model_dir}: no stored evaluation episodes")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with Path(path).open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    def montecarlo(self, model_dir: str | os.PathLike) -> dict[str, Any] | None:
        """The model's Monte Carlo summary: its scalars and the float arrays ``settling_times``
        and ``max_abs_error_after_T`` (one per start; NaN where the file held null), or None."""
        if self._mc is None:
            self._mc = {}
            path = self.folder / "montecarlo.csv.gz"
            if path.is_file():
                cols: dict[str, tuple[list[float], list[float]]] = {}
                with gzip.open(path, "rt", newline="") as fh:
                    for row in csv.DictReader(fh):
                        ts, err = cols.setdefault(row["dir"], ([], []))
                        ts.append(_float(row["settling_time"]))
                        err.append(_float(row["max_abs_error_after_T"]))
                self._mc = {d: {"settling_times": np.array(ts), "max_abs_error_after_T": np.array(e)}
                            for d, (ts, e) in cols.items()}
        k = self.key(model_dir)
        if k not in self._mc:
            return None
        return {**self.info(k).get("montecarlo", {}), **self._mc[k]}

    def curve(self, model_dir: str | os.PathLike) -> dict[str, np.ndarray] | None:
        """The run's ``evaluations.npz`` arrays (``timesteps``, ``results``, ``ep_lengths``), or None."""
        if self._curves is None:
            self._curves = {}
            path = self.folder / "curves.csv"
            if path.is_file():
                rows: dict[str, list[dict[str, str]]] = {}
                with path.open(newline="") as fh:
                    for row in csv.DictReader(fh):
                        rows.setdefault(row["dir"], []).append(row)
                for d, rs in rows.items():
                    dt = self.meta[d]["curve_dtypes"]
                    self._curves[d] = {
                        "timesteps": np.array([int(r["timesteps"]) for r in rs], dtype=dt["timesteps"]),
                        "results": np.array([[float(v) for v in r["returns"].split()] for r in rs],
                                            dtype=dt["results"]),
                        "ep_lengths": np.array([[int(v) for v in r["lengths"].split()] for r in rs],
                                               dtype=dt["ep_lengths"])}
        return self._curves.get(self.key(model_dir))
