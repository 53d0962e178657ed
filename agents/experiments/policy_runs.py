"""The runs ``predef report`` reads: learned run folders, analytic rows and their stored evaluations.

A :class:`PolicyRun` is one policy on one RL task: a learned run (a ``predef sweep`` row of
``DIR/results.csv``, its EvalCallback best model as "AGENT [best]", or a ``predef train`` run
directory below ``DIR``) or an analytic controller (``configs/controller/<name>.yaml`` through
the task adapter, stored under ``results/rl/analytic/<task>/<name>/``).
:func:`load_evaluation` reads ``<run>/evaluation/`` (``predef evaluate``: ``EPISODES`` episodes,
seed ``SEED``) and ``<run>/montecarlo/summary.json`` (``predef montecarlo``: ``MC_STARTS``
starts), computing and storing a missing one first unless ``compute=False``. A results folder
whose per-model files were gathered into tables (:mod:`agents.experiments.stored_runs`) is read
from those: the same runs, names and numbers.
Aggregation, tables and figures: :mod:`agents.experiments.report`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments import stored_runs
from agents.paths import CONFIG_DIR, PROJECT_ROOT, rel_path
from predef_env.config import ConfigError

__all__ = ["RL_TASKS", "ANALYTIC", "EPISODES", "MC_STARTS", "SEED", "FULL_EPISODE_S", "IAE_CAP",
           "PolicyRun", "find_runs", "analytic_runs", "load_evaluation", "read_episodes",
           "episodes_from_rows", "eval_curve",
           "short_task", "rel_path"]

RL_TASKS = ("predef_env/QuantizedElectromechRL-v0", "predef_env/QuantizedElectromechRL-Robust-v0")
ANALYTIC = ("paper", "tuned", "classical", "pid", "oracle", "mpc")
EPISODES, MC_STARTS, SEED = 20, 1000, 0
FULL_EPISODE_S = 40.0  # the RL ids' episode length
IAE_CAP = FULL_EPISODE_S * math.pi  # rad s: what an episode ended early (limit, divergence) counts


@dataclasses.dataclass
class PolicyRun:
    """One trained run or one analytic controller on one task."""

    task: str  # registered id
    agent: str  # ppo, sac_res_tuned, ..., or an analytic name
    seed: int | None
    run_dir: Path  # where its evaluation/ and montecarlo/ are stored
    policy_spec: str  # for predef evaluate --policy
    run_config: str | None  # None: the model directory's own
    budget: int | None = None
    timesteps: int | None = None
    stopped_by: str | None = None
    store: stored_runs.StoredRuns | None = None  # the gathered tables that hold its files

    @property
    def learned(self) -> bool:
        return self.agent not in ANALYTIC


def short_task(task: str) -> str:
    return task.split("/")[-1]


def _agent_name(resolved: dict[str, Any]) -> str:
    algo = resolved["algo"]
    if not resolved.get("residual_agent"):
        return algo
    ctrl = Path(str(resolved.get("controller") or "paper")).stem
    return f"{algo}_res" + ("" if ctrl == "paper" else f"_{ctrl}")


def _train_summary(run_dir: Path) -> dict[str, Any]:
    from agents.outputs import read_json

    f = run_dir / "train_summary.json"
    return read_json(f) if f.exists() else {}


def _best_model_dir(run_dir: Path) -> Path | None:
    """``run_dir/best/``: the EvalCallback's best model as a model directory (``model.zip`` =
    ``best_model.zip``, its VecNormalize statistics, the run's resolved config), made once."""
    src = run_dir / "best_model.zip"
    if not src.exists():
        return None
    best = run_dir / "best"
    if not (best / "model.zip").exists():
        best.mkdir(exist_ok=True)
        shutil.copy2(src, best / "model.zip")
        if (run_dir / "vecnormalize_best.pkl").exists():
            shutil.copy2(run_dir / "vecnormalize_best.pkl", best / "vecnormalize.pkl")
        shutil.copy2(run_dir / "resolved_config.yaml", best / "resolved_config.yaml")
    return best


def find_runs(results: Sequence[str | Path]) -> list[PolicyRun]:
    """Learned runs of each ``results`` folder (its results.csv, else the run dirs below it)."""
    runs = []
    folders = list(map(Path, results))
    for folder in folders:
        if not folder.is_dir():
            raise ConfigError(f"--results {folder}: no such folder")
    # with two sweep tables or more, a row's agent is tagged with its folder (e.g. "ppo
    # (verdict2)"), so that the same grid point of two studies stays two rows
    tagged = sum((f / "results.csv").exists() for f in folders) > 1
    for folder in folders:
        store = stored_runs.open_stored(folder)
        table = folder / "results.csv"
        if table.exists():
            with table.open() as fh:
                for row in csv.DictReader(fh):
                    run_dir = PROJECT_ROOT / row["run_dir"]
                    s = store.train_summary(run_dir) if store else _train_summary(run_dir)
                    agent = f"{row['agent']} ({folder.name})" if tagged else row["agent"]
                    runs.append(PolicyRun(row["task"], agent, int(row["seed"]), run_dir,
                                          str(run_dir), None, int(row["budget"]),
                                          int(row["timesteps"]), s.get("stopped_by"), store))
                    best = (run_dir / "best" if store.has_file(run_dir, "best_model.zip") else None
                            ) if store else _best_model_dir(run_dir)
                    if best is not None:  # the EvalCallback's best model, a row of its own
                        runs.append(dataclasses.replace(runs[-1], agent=f"{agent} [best]",
                                                        run_dir=best, policy_spec=str(best)))
            continue
        # outside a sweep table every run is its own row, named by its budget and folder
        for run_dir, resolved in _resolved_configs(folder, store):
            task = (resolved.get("run_config_resolved") or {}).get("env_id")
            if task not in RL_TASKS:
                continue
            s = store.train_summary(run_dir) if store else _train_summary(run_dir)
            name = f"{_agent_name(resolved)}@{int(resolved['timesteps']) // 1000}k:{run_dir.name}"
            runs.append(PolicyRun(task, name, int(resolved["seed"]), run_dir,
                                  str(run_dir), None, int(resolved["timesteps"]),
                                  s.get("timesteps"), s.get("stopped_by"), store))
    return runs


def _resolved_configs(folder: Path, store: stored_runs.StoredRuns | None):
    """(run dir, resolved config) of every model folder below ``folder`` holding a model.zip
    and a resolved_config.yaml, in the order of the sorted config paths."""
    import yaml

    if store is not None:
        found = [(folder / d / "resolved_config.yaml", d) for d in store.dirs()
                 if store.has_file(d, "resolved_config.yaml")]
        for cfg_file, d in sorted(found):
            if store.has_file(d, "model.zip"):
                yield cfg_file.parent, store.resolved_config(d)
        return
    for cfg_file in sorted(folder.rglob("resolved_config.yaml")):
        if (cfg_file.parent / "model.zip").exists():
            yield cfg_file.parent, yaml.safe_load(cfg_file.read_text())


def analytic_runs(root: str | Path, tasks: Sequence[str] = RL_TASKS) -> list[PolicyRun]:
    """The analytic rows of each task, stored under ``root/<task>/<name>/``."""
    from agents.learning.tune import TASK_RUN_CONFIGS

    return [PolicyRun(task, name, None, Path(root) / short_task(task) / name,
                      str(CONFIG_DIR / "controller" / f"{name}.yaml"), str(TASK_RUN_CONFIGS[task]))
            for task in tasks for name in ANALYTIC]


def read_episodes(path: Path) -> dict[str, np.ndarray]:
    """The report's columns of an ``episodes.csv`` (``predef evaluate``) as float arrays."""
    with path.open() as fh:
        return episodes_from_rows(list(csv.DictReader(fh)))


def episodes_from_rows(rows: Sequence[dict[str, str]]) -> dict[str, np.ndarray]:
    """The report's columns of episode rows as written (strings; booleans 1/0, "" NaN)."""
    keys = ("return", "normalized_score", "iae", "max_abs_error_after_T", "settled_by_T", "duration")
    out = {}
    for k in keys:
        vals = []
        for r in rows:
            v = r.get(k, "nan")
            vals.append(float({"True": 1, "False": 0}.get(v, v)) if v != "" else math.nan)
        out[k] = np.array(vals)
    return out


def load_evaluation(run: PolicyRun, compute: bool = True) -> dict[str, Any]:
    """The stored evaluation and Monte Carlo of ``run`` (computed first when missing)."""
    from agents.experiments.evaluate import evaluate
    from agents.experiments.montecarlo import montecarlo
    from agents.outputs import read_json

    ev_dir, mc_dir = run.run_dir / "evaluation", run.run_dir / "montecarlo"
    stored = _stored_evaluation(run)
    if stored is not None:
        return stored
    if not (ev_dir / "episodes.csv").exists():
        if not compute:
            raise ConfigError(f"{rel_path(ev_dir)} is missing (run without --no-compute to make it)")
        evaluate(run.policy_spec, run.run_config, episodes=EPISODES, seed=SEED, out=ev_dir,
                 overwrite=True)
    if not (mc_dir / "summary.json").exists():
        if not compute:
            raise ConfigError(f"{rel_path(mc_dir)} is missing (run without --no-compute to make it)")
        montecarlo(run.run_config, n=MC_STARTS, seed=SEED, out=mc_dir, policy_spec=run.policy_spec,
                   plots=False, overwrite=True)
    return _evaluation(run, read_json(mc_dir / "summary.json"), read_episodes(ev_dir / "episodes.csv"))


def _stored_evaluation(run: PolicyRun) -> dict[str, Any] | None:
    """``load_evaluation`` from the gathered tables (None where they do not hold both parts:
    the files are read, or computed, as for a folder that was never gathered)."""
    if run.store is None or run.run_dir not in run.store:
        return None
    mc, rows = run.store.montecarlo(run.run_dir), run.store.episode_rows(run.run_dir)
    if mc is None or rows is None:
        return None
    return _evaluation(run, mc, episodes_from_rows(rows))


def _evaluation(run: PolicyRun, mc: dict[str, Any], episodes: dict[str, np.ndarray]) -> dict[str, Any]:
    from predef_env import normalized_score

    ts = np.array(mc["settling_times"], dtype=float)
    maxerr = np.array(mc["max_abs_error_after_T"], dtype=float)
    # from the stored returns and today's reference returns (a new anchor needs no re-evaluation)
    episodes["normalized_score"] = np.array([normalized_score(run.task, r) for r in episodes["return"]])
    return {"episodes": episodes,
            "mc_settled": (ts <= float(mc["predefined_time"])).astype(float),
            "mc_max_error": maxerr, "mc_diverged": int(mc["diverged"]), "mc_n": int(mc["n"])}


def eval_curve(run: PolicyRun) -> tuple[np.ndarray, np.ndarray] | None:
    from predef_env import normalized_score

    f = run.run_dir / "evaluations.npz"
    if not run.learned:
        return None
    if run.store is not None and run.run_dir in run.store and not f.exists():
        d = run.store.curve(run.run_dir)
        if d is None:
            return None
    elif not f.exists():
        return None
    else:
        d = np.load(f)
    return d["timesteps"], np.array([normalized_score(run.task, r) for r in d["results"].mean(axis=1)])
