"""``predef report``: the leaderboard and the verdict tables from committed results (issue 12).

``predef report --results results/rl/verdict [--results DIR ...] --out docs/`` collects

* **learned runs**: the rows of ``DIR/results.csv`` (a ``predef sweep`` table; each also as
  "AGENT [best]", its EvalCallback best model copied to ``<run>/best/``), or, for a folder
  without one, every run directory below it (a ``predef train`` output: ``model.zip`` and
  ``resolved_config.yaml``);
* **analytic rows**: paper, tuned, classical, PID and oracle (``configs/controller/*.yaml``) on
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
``<!-- predef report: begin -->`` and ``<!-- predef report: end -->`` (the same tables and the
issue-12 target verdicts); ``--best DIR`` copies each task's best learned run (fewest
evaluation episodes ended early, then the largest fraction of Monte Carlo starts run to the
end, then the highest mean normalised score: :func:`_best_key`) to ``DIR/<task>/`` with its
evaluation.
Statistics: :mod:`agents.experiments.stats`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.cli import command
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

__all__ = ["report", "targets", "MARK_BEGIN", "MARK_END"]


MARK_BEGIN, MARK_END = "<!-- predef report: begin -->", "<!-- predef report: end -->"
MAX_ERROR_TARGET = 0.01  # rad, issue 12 item 5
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
        for r in trs:
            poi = None
            if tuned is not None and r.learned:
                poi = stats.probability_of_improvement(r.matrix("normalized_score"),
                                                       tuned.matrix("normalized_score"), reps)
            out[(task, r.agent)] = {"score": score[r.agent], "iae": iae[r.agent],
                                    "settled": settled[r.agent], "poi": poi}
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
             "P(score > tuned) [95 % CI] |",
             "|---|---|---|---|---|---|---|---|---|"]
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
        lines.append(f"| {r.agent} | {len(r.runs)} | {budget} | {s['score'].format('.1f')} | "
                     f"{s['iae'].format('.3g')} | {s['settled'].format('.3f')} | "
                     f"{_fmt(r.worst_mc_error())} | {r.ended_early()} | {poi} |")
    return lines + [""]


def targets(rows: list[Row], st: dict) -> list[tuple[str, str, str]]:
    """The issue-12 targets: (target, verdict, measurement)."""
    out = []
    v0, robust = RL_TASKS
    learned = [r for r in rows if r.task == v0 and r.learned]
    t1 = ("RL-v0: best learned policy settles 100 % of 1000 MC starts, worst max|e| after T_j <= "
          "0.01 rad")
    if not learned:
        out.append((t1, "not yet measured", "no learned run on RL-v0"))
    else:
        # a policy is one run (one seed's model): the best over every run of every row
        runs_ok = [(r.agent, x.seed, float(np.mean(e["mc_settled"])), float(np.nanmax(e["mc_max_error"])))
                   for r in learned for x, e in zip(r.runs, r.evals)]
        top = max(runs_ok, key=lambda t: (t[2], -t[3]))
        met = top[2] == 1.0 and top[3] <= MAX_ERROR_TARGET
        out.append((t1, "met" if met else "not met",
                    f"best run {top[0]} seed {top[1]}: {100 * top[2]:.1f} % settled, worst "
                    f"max|e| after T_j {top[3]:.3g} rad"))
    tuned = next((r for r in rows if r.task == v0 and r.agent == "tuned"), None)
    res = [r for r in rows if r.task == v0 and r.learned and "_res_tuned" in r.agent]
    t2 = "RL-v0: a residual on the tuned controller cuts its IAE by >= 50 % at 100 % settled"
    if tuned is None or not res:
        out.append((t2, "not yet measured", "no residual-on-tuned run on RL-v0 finished"))
    else:
        t2_verdict, t2_text = _residual_target(res, tuned, st, v0)
        out.append((t2, t2_verdict, t2_text))
    t3 = "Robust-v0: best learned IQM normalised score above every analytic controller's"
    learned_r = [r for r in rows if r.task == robust and r.learned]
    analytic_r = [r for r in rows if r.task == robust and not r.learned]
    if not learned_r or not analytic_r:
        out.append((t3, "not yet measured", "no learned run on Robust-v0"))
    else:
        from agents.experiments.stats import iqm, probability_of_improvement

        # a policy is one run: its IQM over its own episodes; the analytic rows are one run each
        runs = [(r.agent, x.seed, iqm(m), m)
                for r in learned_r for x, m in zip(r.runs, r.matrix("normalized_score"))]
        top_run = max(runs, key=lambda t: t[2])
        top = max(analytic_r, key=lambda r: st[(robust, r.agent)]["score"].point)
        a_iqm = iqm(top.matrix("normalized_score"))
        best = max(learned_r, key=lambda r: st[(robust, r.agent)]["score"].point)
        b, a = st[(robust, best.agent)]["score"], st[(robust, top.agent)]["score"]
        run_ci = _run_interval(top_run[3])
        overlaps = run_ci is not None and run_ci.low <= a.high and a.low <= run_ci.high
        overlap = "; the run's interval overlaps the analytic one's: no clear difference" if overlaps else ""
        if top_run[3].size >= 2:  # rliable's P(X > Y) on the same episodes: 0.5 is a tie
            poi = probability_of_improvement(top_run[3][None, :], top.matrix("normalized_score"), 2000)
            p_text = f"P(run's score > {top.agent}'s) {poi.format('.2f')}"
            if overlaps and not poi.low <= 0.5 <= poi.high:
                overlap = f"; the IQM intervals overlap, but {p_text} excludes a tie (0.5)"
            else:
                overlap += f"; {p_text}"
        out.append((t3, "met" if top_run[2] > a_iqm else "not met",
                    f"best run {top_run[0]} seed {top_run[1]}: IQM "
                    f"{run_ci.format('.2f') if run_ci is not None else f'{top_run[2]:.2f}'} against "
                    f"the best analytic ({top.agent}) {a_iqm:.2f} [{a.low:.2f}, {a.high:.2f}]{overlap}; "
                    f"best row {best.agent} {b.format('.1f')}"))
    return out


def _run_interval(scores: np.ndarray, reps: int = 2000) -> Any:
    """IQM and 95 % bootstrap interval of one run's episode scores (its episodes resampled, as
    an analytic row's are); None where the run has a single episode."""
    from agents.experiments import stats

    if scores.size < 2:
        return None
    return stats.interval_estimates({"run": scores[None, :]}, "iqm", reps)["run"]


def _residual_target(res: list[Row], tuned: Row, st: dict, task: str) -> tuple[str, str]:
    """Target 2 per policy (one run) and per row: each run's IQM IAE over its 20 episodes against
    the tuned controller's, with the run's own Monte Carlo settled fraction."""
    from agents.experiments.stats import iqm

    t_iae = iqm(tuned.matrix("iae"))
    runs = [(r.agent, x.seed, 1 - iqm(m) / t_iae, float(np.mean(e["mc_settled"])))
            for r in res for x, e, m in zip(r.runs, r.evals, r.matrix("iae"))]
    ok = [c for c in runs if c[2] >= 0.5 and c[3] == 1.0]
    # the run closest to the target: a >= 50 % cut first, then the settled fraction, then the cut
    best = max(ok or runs, key=lambda c: (c[2] >= 0.5, c[3], c[2]))
    row = next(r for r in res if r.agent == best[0])
    n_ok = sum(c[0] == best[0] for c in ok)
    s = st[(task, row.agent)]
    text = (f"best run {best[0]} seed {best[1]}: IQM IAE {100 * best[2]:.1f} % below tuned's "
            f"{t_iae:.3g}, {100 * best[3]:.1f} % settled; {n_ok} of the row's {len(row.runs)} runs "
            f"meet it (row IQM: IAE {100 * (1 - s['iae'].point / t_iae):.1f} % below, "
            f"{100 * s['settled'].point:.1f} % settled)")
    return ("met" if ok else "not met"), text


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


def _copy_best(rows: list[Row], st: dict, best_root: Path) -> list[str]:
    lines = []
    for task in RL_TASKS:
        cands = [_best_key(e) + (run,) for r in rows if r.task == task and r.learned
                 for run, e in zip(r.runs, r.evals)]
        if not cands:
            lines.append(f"* {short_task(task)}: no learned run yet")
            continue
        neg_ended, mc_full, score, run = max(cands, key=lambda c: c[:3])
        dest = best_root / short_task(task)
        if dest.exists():
            shutil.rmtree(dest)
        dest.mkdir(parents=True)
        for name in ("model.zip", "vecnormalize.pkl", "resolved_config.yaml", "train_summary.json",
                     "evaluations.npz"):
            if (run.run_dir / name).exists():
                shutil.copy2(run.run_dir / name, dest / name)
        for sub in ("evaluation", "montecarlo"):
            shutil.copytree(run.run_dir / sub, dest / sub)
        lines.append(f"* {short_task(task)}: `{rel_path(dest)}` = `{rel_path(run.run_dir)}` "
                     f"({run.agent}, seed "
                     f"{run.seed}, {run.timesteps} env steps of a {run.budget} budget), mean "
                     f"normalised score {score:.1f} over the 20 evaluation episodes, {-neg_ended} "
                     f"of them ended early; {100 * mc_full:.1f} % of the Monte Carlo starts run to "
                     "the end")
    return lines


def report(results: Sequence[str | Path], out: str | Path, analytic: str | Path | None = None,
           best: str | Path | None = None, compute: bool = True, reps: int = 2000) -> str:
    """Write the leaderboard, figures and RL_RESULTS.md section; returns the section text."""
    out = Path(out)
    analytic = Path(analytic) if analytic is not None else PROJECT_ROOT / "results" / "rl" / "analytic"
    runs = analytic_runs(analytic) + find_runs(results)
    rows = _rows(runs, compute)
    st = _stats(rows, reps)
    cmd = ("predef report " + " ".join(f"--results {rel_path(Path(r))}" for r in results)
           + f" --out {rel_path(out)}" + (f" --best {rel_path(Path(best))}" if best else ""))
    body = [f"Generated by `{cmd}` from the committed results (analytic rows: "
            f"`{rel_path(analytic)}`; each policy's `evaluation/` = `predef evaluate` {EPISODES} "
            f"episodes, seed {SEED}, and `montecarlo/` = `predef montecarlo --n {MC_STARTS} --seed "
            f"{SEED}`). IQM and 95 % stratified-bootstrap intervals (rliable, {reps} resamples; runs "
            "resampled within each start state and the start states resampled); the settled "
            "fraction is the IQM over runs of each run's fraction (its interval resamples whole "
            "runs; one run: its starts); P(score > tuned) is rliable's "
            "probability of improvement over the tuned analytic controller on the same episodes. "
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
    section = ["## Verdict tables (issue 12)", ""] + body
    section += ["### Targets (issue 12, item 5)", "", "| target | verdict | measurement |", "|---|---|---|"]
    section += [f"| {t} | **{v}** | {m} |" for t, v, m in targets(rows, st)]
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


def _add_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("--results", action="append", required=True,
                   help="a sweep folder (its results.csv) or a folder of train run dirs (repeatable)")
    p.add_argument("--out", required=True, help="docs folder (LEADERBOARD.md, RL_RESULTS.md, figures/rl/)")
    p.add_argument("--analytic", default=None, help="analytic rows' folder (default results/rl/analytic)")
    p.add_argument("--best", default=None, help="copy each task's best learned run to BEST/<task>/")
    p.add_argument("--no-compute", action="store_true",
                   help="refuse to compute a missing evaluation (check that all are committed)")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")


@command("report", "leaderboard and verdict tables (rliable IQM, intervals) from results")(_add_report)
def _run_report(args: argparse.Namespace) -> int:
    if args.reps < 10:
        raise ConfigError(f"--reps must be >= 10, got {args.reps}")
    report(args.results, args.out, args.analytic, args.best, not args.no_compute, args.reps)
    print(f"wrote {Path(args.out) / 'LEADERBOARD.md'} and the report section of "
          f"{Path(args.out) / 'RL_RESULTS.md'}")
    return 0
