"""The runs ``predef report`` reads: learned run folders, analytic rows and their stored evaluations.

A :class:`PolicyRun` is one policy on one RL task: a learned run (a ``predef sweep`` row of
``DIR/results.csv``, its EvalCallback best model as "AGENT [best]", or a ``predef train`` run
directory below ``DIR``) or an analytic controller (``configs/controller/<name>.yaml`` through
the task adapter, stored under ``results/rl/analytic/<task>/<name>/``).
:func:`load_evaluation` reads ``<run>/evaluation/`` (``predef evaluate``: ``EPISODES`` episodes,
seed ``SEED``) and ``<run>/montecarlo/summary.json`` (``predef montecarlo``: ``MC_STARTS``
starts), computing and storing a missing one first unless ``compute=False``.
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

from agents.paths import CONFIG_DIR, PROJECT_ROOT, rel_path
from predef_env.config import ConfigError

__all__ = ["RL_TASKS", "ANALYTIC", "EPISODES", "MC_STARTS", "SEED", "FULL_EPISODE_S", "IAE_CAP",
           "PolicyRun", "find_runs", "analytic_runs", "load_evaluation", "read_episodes", "eval_curve",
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
    import yaml

    runs = []
    folders = list(map(Path, results))
    for folder in folders:
        if not folder.is_dir():
            raise ConfigError(f"--results {folder}: no such folder")
    # with two sweep tables or more, a row's agent is tagged with its folder (e.g. "ppo
    # (verdict2)"), so that the same grid point of two studies stays two rows
    tagged = sum((f / "results.csv").exists() for f in folders) > 1
    for folder in folders:
        table = folder / "results.csv"
        if table.exists():
            with table.open() as fh:
                for row in csv.DictReader(fh):
                    run_dir = PROJECT_ROOT / row["run_dir"]
                    s = _train_summary(run_dir)
                    agent = f"{row['agent']} ({folder.name})" if tagged else row["agent"]
                    runs.append(PolicyRun(row["task"], agent, int(row["seed"]), run_dir,
                                          str(run_dir), None, int(row["budget"]),
                                          int(row["timesteps"]), s.get("stopped_by")))
                    best = _best_model_dir(run_dir)
                    if best is not None:  # the EvalCallback's best model, a row of its own
                        runs.append(dataclasses.replace(runs[-1], agent=f"{agent} [best]",
                                                        run_dir=best, policy_spec=str(best)))
            continue
        # outside a sweep table every run is its own row, named by its budget and folder
        for cfg_file in sorted(folder.rglob("resolved_config.yaml")):
            run_dir = cfg_file.parent
            if not (run_dir / "model.zip").exists():
                continue
            resolved = yaml.safe_load(cfg_file.read_text())
            task = (resolved.get("run_config_resolved") or {}).get("env_id")
            if task not in RL_TASKS:
                continue
            s = _train_summary(run_dir)
            name = f"{_agent_name(resolved)}@{int(resolved['timesteps']) // 1000}k:{run_dir.name}"
            runs.append(PolicyRun(task, name, int(resolved["seed"]), run_dir,
                                  str(run_dir), None, int(resolved["timesteps"]),
                                  s.get("timesteps"), s.get("stopped_by")))
    return runs


def analytic_runs(root: str | Path, tasks: Sequence[str] = RL_TASKS) -> list[PolicyRun]:
    """The analytic rows of each task, stored under ``root/<task>/<name>/``."""
    from agents.learning.tune import TASK_RUN_CONFIGS

    return [PolicyRun(task, name, None, Path(root) / short_task(task) / name,
                      str(CONFIG_DIR / "controller" / f"{name}.yaml"), str(TASK_RUN_CONFIGS[task]))
            for task in tasks for name in ANALYTIC]


def read_episodes(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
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
    mc = read_json(mc_dir / "summary.json")
    ts = np.array(mc["settling_times"], dtype=float)
    maxerr = np.array(mc["max_abs_error_after_T"], dtype=float)
    from predef_env import normalized_score

    episodes = read_episodes(ev_dir / "episodes.csv")
    # from the stored returns and today's reference returns (a new anchor needs no re-evaluation)
    episodes["normalized_score"] = np.array([normalized_score(run.task, r) for r in episodes["return"]])
    return {"episodes": episodes,
            "mc_settled": (ts <= float(mc["predefined_time"])).astype(float),
            "mc_max_error": maxerr, "mc_diverged": int(mc["diverged"]), "mc_n": int(mc["n"])}


def eval_curve(run: PolicyRun) -> tuple[np.ndarray, np.ndarray] | None:
    from predef_env import normalized_score

    f = run.run_dir / "evaluations.npz"
    if not run.learned or not f.exists():
        return None
    d = np.load(f)
    return d["timesteps"], np.array([normalized_score(run.task, r) for r in d["results"].mean(axis=1)])
