"""``predef report``: the leaderboard and the verdict tables from committed results.

``predef report --results results/rl/verdict [--results DIR ...] --out docs/`` collects

* **learned runs**: the rows of ``DIR/results.csv`` (a ``predef sweep`` table; each also as
  "AGENT [best]", its EvalCallback best model copied to ``<run>/best/``), or, for a folder
  without one, every run directory below it (a ``predef train`` output: ``model.zip`` and
  ``resolved_config.yaml``);
* **analytic rows**: paper, tuned, classical, PID, oracle and MPC (``configs/controller/*.yaml``) on
  each RL task, through the task adapter (:mod:`agents.control.task_adapter`), stored under
  ``--analytic`` (default ``results/rl/analytic/<task>/<policy>/``).

Each policy's stored evaluation is ``<run>/evaluation/`` (``predef evaluate``: 20 episodes,
seed 0, so every policy meets the same start states and references) and
``<run>/montecarlo/summary.json`` (``predef montecarlo``: 1000 starts, norms 1e-2..3, seed 0).
A missing one is computed and stored first (``--no-compute``: an error instead), so a
report from committed results computes nothing and every number comes from this command.

Written: ``OUT/LEADERBOARD.md`` (every policy x task: normalised score, IAE, Monte Carlo
settled fraction as IQM with 95 % stratified-bootstrap intervals, the worst max |e| after
T_j, the probability of improving on the tuned controller), ``OUT/figures/rl/`` (performance
profiles, learning curves with IQM bands) and, in ``OUT/RL_RESULTS.md``, the part between
``<!-- predef report: begin -->`` and ``<!-- predef report: end -->`` (the same tables and,
with ``--targets FILE``, the verdicts of a study's targets: :func:`load_targets`);
``--best DIR`` copies each task's best learned run (fewest evaluation episodes ended
early, then the largest fraction of Monte Carlo starts run to the end, then the highest mean
normalised score: :func:`_best_key`) to ``DIR/<task>/``: its model directory, once
(``source.json`` names the run directory and which model, so an unchanged best keeps its
files), and its evaluation.
Statistics: :mod:`agents.experiments.stats`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.policy_runs import (
    ANALYTIC,
    EPISODES,
    FULL_EPISODE_S,
    IAE_CAP,
    MC_STARTS,
    RL_TASKS,
    SEED,
    PolicyRun,
    analytic_runs,
    eval_curve,
    find_runs,
    load_evaluation,
    rel_path,
    short_task,
)
from agents.paths import PROJECT_ROOT
from predef_env.config import ConfigError

__all__ = ["report", "load_targets", "run_interval", "Row", "MARK_BEGIN", "MARK_END"]


MARK_BEGIN, MARK_END = "<!-- predef report: begin -->", "<!-- predef report: end -->"
PROFILE_TAUS = np.linspace(0.0, 110.0, 111)


# --- aggregation ---------------------------------------------------------------------------------
@dataclasses.dataclass
class Row:
    """One leaderboard row: a policy (all its seeds) on a task."""

    task: str
    agent: str
    runs: list[PolicyRun]
    evals: list[dict[str, Any]]

    @property
    def learned(self) -> bool:
        return self.runs[0].learned

    def matrix(self, key: str) -> np.ndarray:
        m = np.stack([e["episodes"][key] for e in self.evals])
        if key == "iae":  # an episode that diverged or was ended by a limit: the cap, 40 s at pi rad
            full = np.stack([e["episodes"]["duration"] for e in self.evals]) >= FULL_EPISODE_S - 1e-9
            m = np.where(np.isfinite(m) & full, m, IAE_CAP)
        return m

    def settled(self) -> np.ndarray:
        return np.stack([e["mc_settled"] for e in self.evals])

    def worst_mc_error(self) -> float:
        return float(max(np.nanmax(np.where(np.isfinite(e["mc_max_error"]), e["mc_max_error"], np.inf))
                         for e in self.evals))

    def ended_early(self) -> int:
        return int(sum(np.sum(e["episodes"]["duration"] < FULL_EPISODE_S - 1e-9) for e in self.evals))


def _rows(runs: list[PolicyRun], compute: bool) -> list[Row]:
    groups: dict[tuple[str, str], list[PolicyRun]] = {}
    for r in runs:
        groups.setdefault((r.task, r.agent), []).append(r)
    return [Row(t, a, rs, [load_evaluation(r, compute) for r in rs]) for (t, a), rs in groups.items()]


def _stats(rows: list[Row], reps: int) -> dict[tuple[str, str], dict[str, Any]]:
    from agents.experiments import stats

    out = {}
    by_task: dict[str, list[Row]] = {}
    for r in rows:
        by_task.setdefault(r.task, []).append(r)
    for task, trs in by_task.items():
        score = stats.interval_estimates({r.agent: r.matrix("normalized_score") for r in trs}, "iqm", reps)
        iae = stats.interval_estimates({r.agent: r.matrix("iae") for r in trs}, "iqm", reps)
        settled = stats.interval_estimates({r.agent: r.settled() for r in trs}, "iqm_of_run_means", reps)
        tuned = next((r for r in trs if r.agent == "tuned"), None)
        mpc = next((r for r in trs if r.agent == "mpc"), None)
        for r in trs:
            poi = poi_mpc = None
            if tuned is not None and r.learned:
                poi = stats.probability_of_improvement(r.matrix("normalized_score"),
                                                       tuned.matrix("normalized_score"), reps)
            if mpc is not None and r.learned:  # the constraint-aware analytic baseline
                poi_mpc = stats.probability_of_improvement(r.matrix("normalized_score"),
                                                           mpc.matrix("normalized_score"), reps)
            out[(task, r.agent)] = {"score": score[r.agent], "iae": iae[r.agent],
                                    "settled": settled[r.agent], "poi": poi, "poi_mpc": poi_mpc}
    return out


def _order(rows: list[Row]) -> list[Row]:
    return sorted(rows, key=lambda r: (RL_TASKS.index(r.task) if r.task in RL_TASKS else 9,
                                       r.learned, r.agent if r.learned else ANALYTIC.index(r.agent)))


def _fmt(x: float) -> str:
    return "-" if x is None or math.isnan(x) else f"{x:.3g}"


def _table(rows: list[Row], st: dict, task: str) -> list[str]:
    lines = [f"### {short_task(task)}", "",
             "| policy | runs | env steps (budget; stopped by) | normalised score, IQM [95 % CI] | "
             "IAE (rad s), IQM [95 % CI] | settled by T_j (MC, 1000), IQM [95 % CI] | "
             "worst max\\|e\\| after T_j (MC, rad) | episodes ended early (of 20 x runs) | "
             "P(score > tuned) [95 % CI] | P(score > mpc) [95 % CI] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in _order([r for r in rows if r.task == task]):
        s = st[(task, r.agent)]
        if r.learned:
            steps = sorted({x.timesteps or 0 for x in r.runs})
            stops = sorted({x.stopped_by or "-" for x in r.runs})
            budgets = sorted({x.budget or 0 for x in r.runs})
            budget = f"{'/'.join(map(str, steps))} ({'/'.join(map(str, budgets))}; {'/'.join(stops)})"
        else:
            budget = "analytic"
        poi = s["poi"].format(".2f") if s["poi"] is not None else "-"
        poi_mpc = s["poi_mpc"].format(".2f") if s.get("poi_mpc") is not None else "-"
        lines.append(f"| {r.agent} | {len(r.runs)} | {budget} | {s['score'].format('.1f')} | "
                     f"{s['iae'].format('.3g')} | {s['settled'].format('.3f')} | "
                     f"{_fmt(r.worst_mc_error())} | {r.ended_early()} | {poi} | {poi_mpc} |")
    return lines + [""]


def run_interval(scores: np.ndarray, reps: int = 2000) -> Any:
    """IQM and 95 % bootstrap interval of one run's episode scores (its episodes resampled, as
    an analytic row's are); None where the run has a single episode."""
    from agents.experiments import stats

    if scores.size < 2:
        return None
    return stats.interval_estimates({"run": scores[None, :]}, "iqm", reps)["run"]


def _figures(rows: list[Row], fig_dir: Path, reps: int) -> list[str]:
    from agents.experiments import stats
    from agents.experiments.plots import plot_learning_curves, plot_performance_profiles

    fig_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for task in RL_TASKS:
        trs = _order([r for r in rows if r.task == task])
        if not trs:
            continue
        scores = {r.agent: r.matrix("normalized_score") for r in trs}
        prof, cis = stats.performance_profiles(scores, PROFILE_TAUS, reps=min(reps, 500))
        f = fig_dir / f"profile_{short_task(task)}.png"
        plot_performance_profiles(prof, cis, PROFILE_TAUS, f, f"{short_task(task)}: normalised score profile")
        files.append(f)
        curves = {}
        for r in trs:
            cs = [c for c in map(eval_curve, r.runs) if c is not None]
            if not cs:
                continue
            n = max(len(c[0]) for c in cs)
            t = next(c[0] for c in cs if len(c[0]) == n)
            # a run stopped by its plateau keeps its last evaluation (flat) to the longest run's end
            m = np.stack([np.pad(c[1], (0, n - len(c[1])), mode="edge") for c in cs])
            point, band = stats.learning_curve(m, reps=min(reps, 500))
            curves[f"{r.agent} ({len(cs)} runs)"] = (t, point, band)
        if curves:
            f = fig_dir / f"learning_curves_{short_task(task)}.png"
            plot_learning_curves(curves, f,
                                 f"{short_task(task)}: EvalCallback normalised score, IQM over runs")
            files.append(f)
    return [rel_path(f) for f in files]


def _best_key(e: dict) -> tuple[int, float, float]:
    """How ``--best`` ranks a run: (minus its evaluation episodes that ended early, the fraction
    of its Monte Carlo starts that ran to the end, its mean normalised score), largest first.

    An episode ended at a physical limit is a failure that the score alone can hide (a policy
    that ends 6 % of the Monte Carlo starts at the current limit may still score 100 on the 20
    evaluation episodes), so among the runs that never fail the score decides.
    """
    ended = int(np.sum(e["episodes"]["duration"] < FULL_EPISODE_S - 1e-9))
    return (-ended, float(np.mean(np.isfinite(e["mc_max_error"]))),
            float(np.mean(e["episodes"]["normalized_score"])))


def _model_source(run: PolicyRun) -> dict[str, str]:
    """``{"dir": RUN, "which": "best"|"final"}``: the run directory and which of its models (a
    best/ folder is the EvalCallback's best model of the run above it)."""
    if run.run_dir.name == "best":
        return {"dir": rel_path(run.run_dir.parent), "which": "best"}
    return {"dir": rel_path(run.run_dir), "which": "final"}


def _model_files(run: PolicyRun) -> list[tuple[Path, str]]:
    """(stored file, name in a model directory) of the run's model; missing ones left out."""
    src = _model_source(run)
    root = PROJECT_ROOT / src["dir"]
    files = [(run.run_dir / n, n) for n in ("model.zip", "vecnormalize.pkl", "resolved_config.yaml",
                                            "train_summary.json", "evaluations.npz")]
    if src["which"] == "best":  # the run's own files when its best/ copy is not stored
        files += [(root / "best_model.zip", "model.zip"),
                  (root / "vecnormalize_best.pkl", "vecnormalize.pkl"),
                  (root / "resolved_config.yaml", "resolved_config.yaml")]
    out: dict[str, Path] = {}
    for f, name in files:
        if name not in out and f.exists():
            out[name] = f
    return [(f, n) for n, f in out.items()]


def _copy_best(rows: list[Row], st: dict, best_root: Path) -> list[str]:
    from agents.outputs import read_json, write_json

    lines = []
    for task in RL_TASKS:
        cands = [_best_key(e) + (run,) for r in rows if r.task == task and r.learned
                 for run, e in zip(r.runs, r.evals)]
        if not cands:
            lines.append(f"* {short_task(task)}: no learned run yet")
            continue
        neg_ended, mc_full, score, run = max(cands, key=lambda c: c[:3])
        dest = best_root / short_task(task)
        source = _model_source(run)
        same = (dest / "source.json").is_file() and read_json(dest / "source.json") == source \
            and (dest / "model.zip").is_file()
        if not same:  # a new best model: its files, as one model directory
            files = _model_files(run)
            if "model.zip" not in {n for _, n in files}:
                raise ConfigError(f"the best learned run of {short_task(task)}, {rel_path(run.run_dir)}, "
                                  "has no stored model to copy to --best")
            if dest.exists():
                shutil.rmtree(dest)
            dest.mkdir(parents=True)
            for f, name in files:
                shutil.copy2(f, dest / name)
        for sub in ("evaluation", "montecarlo"):
            if (dest / sub).exists():
                shutil.rmtree(dest / sub)
            if (run.run_dir / sub).is_dir():
                shutil.copytree(run.run_dir / sub, dest / sub)
        if not (dest / "evaluation").is_dir() and run.store is not None:  # from the gathered table
            run.store.write_episodes(run.run_dir, dest / "evaluation" / "episodes.csv")
        write_json(source, dest / "source.json")
        lines.append(f"* {short_task(task)}: `{rel_path(dest)}` = `{rel_path(run.run_dir)}` "
                     f"({run.agent}, seed "
                     f"{run.seed}, {run.timesteps} env steps of a {run.budget} budget), mean "
                     f"normalised score {score:.1f} over the 20 evaluation episodes, {-neg_ended} "
                     f"of them ended early; {100 * mc_full:.1f} % of the Monte Carlo starts run to "
                     "the end")
    return lines


def load_targets(path: str | Path) -> Callable[[list[Row], dict], list[tuple[str, str, str]]]:
    """The ``targets(rows, stats)`` function a targets file defines.

    A targets file is a Python file (a study's question, e.g.
    ``studies/rl_leaderboard/targets.py``) whose ``targets(rows, stats)`` returns one
    ``(target, verdict, measurement)`` triple per target; ``rows`` are the report's
    :class:`Row` objects and ``stats`` its intervals keyed by ``(task, agent)``.

    Raises:
        ConfigError: the file is missing, does not import, or defines no callable ``targets``.
    """
    import importlib.util

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"--targets {os.fspath(path)!r}: no such file (a Python file defining "
                          "targets(rows, stats))")
    spec = importlib.util.spec_from_file_location(f"_predef_targets_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # a user's file: report what broke, in one line
        raise ConfigError(f"--targets {os.fspath(path)!r} does not import: "
                          f"{type(exc).__name__}: {exc}") from None
    fn = getattr(module, "targets", None)
    if not callable(fn):
        raise ConfigError(f"--targets {os.fspath(path)!r} defines no function targets(rows, stats)")
    return fn


def report(results: Sequence[str | Path], out: str | Path, analytic: str | Path | None = None,
           best: str | Path | None = None, compute: bool = True, reps: int = 2000,
           targets: str | Path | None = None) -> str:
    """Write the leaderboard, figures and RL_RESULTS.md section; returns the section text.

    Args:
        results: sweep folders (their ``results.csv``) or folders of train run directories.
        out: the docs folder (``LEADERBOARD.md``, ``RL_RESULTS.md``, ``figures/rl/``).
        analytic: the analytic rows' folder (default ``results/rl/analytic``).
        best: copy each task's best learned run to ``BEST/<task>/``.
        compute: compute a missing stored evaluation (False: a ConfigError instead).
        reps: bootstrap resamples.
        targets: a targets file (:func:`load_targets`); None: no targets table.
    """
    target_fn = load_targets(targets) if targets is not None else None
    out = Path(out)
    analytic = Path(analytic) if analytic is not None else PROJECT_ROOT / "results" / "rl" / "analytic"
    runs = analytic_runs(analytic) + find_runs(results)
    rows = _rows(runs, compute)
    st = _stats(rows, reps)
    cmd = ("predef report " + " ".join(f"--results {rel_path(Path(r))}" for r in results)
           + f" --out {rel_path(out)}" + (f" --best {rel_path(Path(best))}" if best else "")
           + (f" --targets {rel_path(Path(targets))}" if targets else ""))
    body = [f"Generated by `{cmd}` from the committed results (analytic rows: "
            f"`{rel_path(analytic)}`; each policy's `evaluation/` = `predef evaluate` {EPISODES} "
            f"episodes, seed {SEED}, and `montecarlo/` = `predef montecarlo --n {MC_STARTS} --seed "
            f"{SEED}`). IQM and 95 % stratified-bootstrap intervals (rliable, {reps} resamples; runs "
            "resampled within each start state and the start states resampled); the settled "
            "fraction is the IQM over runs of each run's fraction (its interval resamples whole "
            "runs; one run: its starts); P(score > tuned) and P(score > mpc) are rliable's "
            "probability of improvement over the tuned analytic controller and over the MPC "
            "(the constraint-aware analytic baseline) on the same episodes. "
            f"An episode ended early (a physical limit, divergence) counts at the IAE cap {IAE_CAP:.1f} "
            "rad s; its normalised score is the official one (`predef_env.normalized_score` of its "
            "return, with the RL ids' end penalty for the steps left).", ""]
    for task in RL_TASKS:
        if any(r.task == task for r in rows):
            body += _table(rows, st, task)
    lb = ["# Leaderboard: every policy on every RL task", ""] + body
    figs = _figures(rows, out / "figures" / "rl", reps)
    lb += ["Figures: " + ", ".join(f"`{f}`" for f in figs), ""]
    out.mkdir(parents=True, exist_ok=True)
    (out / "LEADERBOARD.md").write_text("\n".join(lb) + "\n")
    section = ["## Verdict tables", ""] + body
    if target_fn is not None:
        section += ["### Targets", "", "| target | verdict | measurement |", "|---|---|---|"]
        section += [f"| {t} | **{v}** | {m} |" for t, v, m in target_fn(rows, st)]
    section += ["", "Figures: " + ", ".join(f"`{f}`" for f in figs), ""]
    if best is not None:
        section += ["### Best learned policy of each task", ""] + _copy_best(rows, st, Path(best)) + [""]
    text = "\n".join(section)
    doc = out / "RL_RESULTS.md"
    old = doc.read_text() if doc.exists() else ""
    block = f"{MARK_BEGIN}\n{text}\n{MARK_END}"
    if MARK_BEGIN in old and MARK_END in old:
        head, rest = old.split(MARK_BEGIN, 1)
        new = head + block + rest.split(MARK_END, 1)[1]
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    doc.write_text(new)
    return text
