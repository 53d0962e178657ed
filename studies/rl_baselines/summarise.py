#!/usr/bin/env python
"""Evaluation and report of the RL experiments of docs/RL_RESULTS.md (training: ``predef sweep``).

    predef sweep --grid studies/rl_baselines/grid.yaml           # train every run (any workers)
    python studies/rl_baselines/summarise.py evaluate                 # = predef evaluate + montecarlo
    python studies/rl_baselines/summarise.py report                   # results/rl/: table, curves
    python studies/rl_baselines/summarise.py commands                 # print the exact commands

The runs are the points of the grid studies/rl_baselines/grid.yaml (conditions nominal,
v24, nominal_long; run directories ``runs/rl/<condition>/<agent>_s<seed>``); the sweep resumes
where it stopped and ``predef sweep --grid ... --status`` says what is left. ``evaluate``
evaluates every finished run (and its EvalCallback-best model, ``<run>/best/``) in this process,
skipping those already evaluated; ``report`` copies the small files (final model + VecNormalize
if < 2 MB, configs, summaries, EvalCallback logs) to ``results/rl/`` and writes
``results/rl/table.md``, ``summary.csv`` and learning curves. Without ``runs/rl/`` (a fresh
clone) ``report`` reads the same numbers from ``results/rl/<condition>/``'s gathered tables
(:mod:`agents.experiments.stored_runs`) and copies nothing.
"""

from __future__ import annotations

import argparse
import csv
import math
import shlex
import shutil
import sys
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from agents.outputs import read_json

ROOT = Path(__file__).resolve().parents[2]
GRID = ROOT / "studies" / "rl_baselines" / "grid.yaml"
RUNS = ROOT / "runs" / "rl"  # the grid's out
RESULTS = ROOT / "results" / "rl"
TUNED_CONTROLLER = "configs/controller/tuned.yaml"  # the analytic_tuned rows
EVAL_EPISODES = 5  # predef evaluate: seeded episodes (SeedSequence(0)), full 40 s
MC_N = 100  # predef montecarlo: random start states and eta_hat0 (seed 0)
MAX_COMMIT_BYTES = 2_000_000


@dataclass(frozen=True)
class Run:
    condition: str
    algo: str
    residual: bool
    seed: int
    base: str  # "none", "paper" or "tuned"
    agent: str
    out: Path
    run_config: str

    @property
    def name(self) -> str:
        return f"{self.agent}_s{self.seed}"


@cache
def runs() -> tuple[Run, ...]:
    """Every run of the grid, in its order."""
    from agents.learning.sweep import load_grid

    grid = load_grid(GRID)
    return tuple(Run(p.group, p.algo, p.residual, p.seed, p.base, p.agent, grid.out / p.key,
                     p.run_config) for p in grid.points)


def conditions() -> dict[str, str]:
    """condition -> run config (env + analytic controller) of its runs."""
    out: dict[str, str] = {}
    for r in runs():
        out.setdefault(r.condition, r.run_config)
    return out


def baselines() -> list[tuple[str, str, str]]:
    """(condition, label, policy spec) of the analytic rows."""
    rows = []
    for cond in conditions():
        rows.append((cond, "analytic", "analytic"))
        rows.append((cond, "analytic_tuned", TUNED_CONTROLLER))
    return rows


def make_best_view(out: Path) -> None:
    """``out/best/``: the EvalCallback's best model as a run directory of its own (model.zip,
    vecnormalize.pkl, resolved_config.yaml), so the harness can load it like the final one.

    "Best" is chosen on the EvalCallback's held-out seeds (100000..), which are not the
    harness's evaluation seeds (SeedSequence(0)) nor its Monte Carlo set.
    """
    pairs = [("best_model.zip", "model.zip"), ("vecnormalize_best.pkl", "vecnormalize.pkl"),
             ("resolved_config.yaml", "resolved_config.yaml")]
    if not all((out / a).is_file() for a, _ in pairs):
        return
    (out / "best").mkdir(exist_ok=True)
    for a, b in pairs:
        shutil.copy2(out / a, out / "best" / b)


def eval_commands(policy: str, cfg: str, out: Path) -> list[list[str]]:
    rel = str(out.relative_to(ROOT))
    return [
        ["predef", "evaluate", "--policy", policy, "--config", cfg, "--episodes", str(EVAL_EPISODES),
         "--seed", "0", "--out", f"{rel}/eval", "--overwrite"],
        ["predef", "montecarlo", "--policy", policy, "--config", cfg, "--n", str(MC_N), "--seed", "0",
         "--out", f"{rel}/mc", "--no-plots", "--overwrite"],
    ]


def evaluate_one(policy: str, cfg: str, out: Path) -> int:
    """``predef evaluate`` and ``predef montecarlo`` of one policy, in this process (the same
    library calls as the commands of :func:`eval_commands`, without two interpreter starts)."""
    from agents.experiments.evaluate import evaluate
    from agents.experiments.montecarlo import montecarlo

    rel = str(out.relative_to(ROOT))
    for cmd in eval_commands(policy, cfg, out):
        with (RUNS / "commands.log").open("a") as fh:
            fh.write(shlex.join(cmd) + "\n")
    t0 = time.time()  # a folder without its summary.json is unfinished: replaced (--overwrite)
    if not (out / "eval" / "summary.json").is_file():
        evaluate(policy, ROOT / cfg, episodes=EVAL_EPISODES, seed=0, out=ROOT / rel / "eval",
                 overwrite=True)
    t1 = time.time()
    if not (out / "mc" / "summary.json").is_file():
        montecarlo(ROOT / cfg, n=MC_N, seed=0, out=ROOT / rel / "mc", policy_spec=policy, plots=False,
                   overwrite=True)
    t2 = time.time()
    print(f"[{time.strftime('%H:%M:%S')}] evaluated {rel}: evaluate {t1 - t0:.0f} s, "
          f"montecarlo {t2 - t1:.0f} s", flush=True)
    return 0


def eval_items() -> list[tuple[str, str, Path]]:
    items = [(spec, conditions()[cond], RUNS / cond / label) for cond, label, spec in baselines()]
    for r in runs():
        if (r.out / "train_summary.json").is_file():
            make_best_view(r.out)
        for out in (r.out, r.out / "best"):
            if (out / "model.zip").is_file() and (r.out / "train_summary.json").is_file():
                items.append((str(out.relative_to(ROOT)), r.run_config, out))
    return items


def do_evaluate() -> None:
    """Evaluate every finished run in this process (one broken run does not stop the others)."""
    import torch

    torch.set_num_threads(1)
    RUNS.mkdir(parents=True, exist_ok=True)
    for item in eval_items():
        try:
            evaluate_one(*item)
        except Exception as exc:  # noqa: BLE001
            print(f"FAILED {item[0]}: {exc!r}", flush=True)


# --- report ----------------------------------------------------------------------------------
METRICS = [  # (column, source, key): eval = predef evaluate summary mean; mc = montecarlo
    ("IAE (rad s)", "eval", "iae"),
    ("max|e| after T_j (rad)", "eval", "max_abs_error_after_T"),
    ("control energy ((rad/s^3)^2 s)", "eval", "control_energy"),
    ("quantizer switches", "eval", "quantizer_switches"),
    ("settled by T_j (eval)", "eval", "settled_by_T"),
    ("settled by T_j (MC)", "mc", "fraction_settled_by_T"),
    ("diverged (MC)", "mc", "diverged"),
]


def _load(path: Path) -> dict | None:
    """A summary under RUNS: the file, else the same record from results/rl/'s tables."""
    if path.is_file():
        return read_json(path)
    from agents.experiments.stored_runs import open_stored

    rel = path.relative_to(RUNS).parts
    store = open_stored(RESULTS / rel[0])
    sub = [i for i, part in enumerate(rel) if part in ("eval", "mc", "train_summary.json")]
    if store is None or not sub:
        return None
    key = "/".join(rel[1:sub[0]])
    if key not in store:
        return None
    if rel[sub[0]] == "eval":
        return store.evaluation_summary(key)
    if rel[sub[0]] == "mc":
        return store.montecarlo(key)
    return store.train_summary(key) or None


def _curve(run_out: Path) -> dict | None:
    """A run's evaluations.npz: the file under RUNS, else results/rl/'s tables."""
    f = run_out / "evaluations.npz"
    if f.is_file():
        return np.load(f)
    from agents.experiments.stored_runs import open_stored

    rel = run_out.relative_to(RUNS).parts
    store = open_stored(RESULTS / rel[0])
    key = "/".join(rel[1:])
    return store.curve(key) if store is not None and key in store else None


def _row_values(out: Path, train_dir: Path | None = None) -> dict[str, float] | None:
    ev, mc = _load(out / "eval" / "summary.json"), _load(out / "mc" / "summary.json")
    if ev is None or mc is None:
        return None
    vals = {}
    for col, src, key in METRICS:
        v = ev[key]["mean"] if src == "eval" else mc[key]
        vals[col] = float(v)
    ts = _load((train_dir or out) / "train_summary.json")
    vals["timesteps"] = float(ts["timesteps"]) if ts else 0.0
    vals["wall-clock (s)"] = float(ts["wall_clock_s"]) if ts else 0.0
    return vals


def _fmt(mean: float, std: float | None, col: str) -> str:
    def f(v: float) -> str:
        if not math.isfinite(v):
            return "inf" if v > 0 else "nan"
        if "settled" in col:
            return f"{v:.0%}"
        if col in ("timesteps", "diverged (MC)", "quantizer switches", "wall-clock (s)"):
            return f"{v:.0f}"
        if "energy" in col:
            return f"{v:.3g}"
        return f"{v:.3g}"
    return f(mean) if std is None else f"{f(mean)} ± {f(std)}"


def do_report() -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    cols = [c for c, _, _ in METRICS] + ["timesteps", "wall-clock (s)"]
    table_rows, csv_rows = [], []
    for cond in conditions():
        groups: dict[str, list[dict[str, float]]] = {}
        order: list[str] = []
        for _, label, _ in [b for b in baselines() if b[0] == cond]:
            vals = _row_values(RUNS / cond / label)
            if vals is not None:
                groups[label] = [vals]
                order.append(label)
                if RUNS.is_dir():
                    _copy_small(RUNS / cond / label, RESULTS / cond / label)
        for r in runs():
            if r.condition != cond:
                continue
            for which, out in (("final", r.out), ("best", r.out / "best")):
                vals = _row_values(out, r.out)
                if vals is None:
                    continue
                agent = r.agent if which == "final" else f"{r.agent} [best]"
                if agent not in groups:
                    groups[agent] = []
                    order.append(agent)
                groups[agent].append(vals)
                csv_rows.append({"condition": cond, "agent": r.agent, "model": which, "seed": r.seed,
                                 **vals})
                if RUNS.is_dir():
                    _copy_small(out, RESULTS / cond / r.name / ("" if which == "final" else "best"))
        ref = {k: groups[k][0]["IAE (rad s)"] for k in ("analytic", "analytic_tuned") if k in groups}
        for agent in order:
            vs = groups[agent]
            cells = []
            for c in cols:
                arr = np.array([v[c] for v in vs])
                if c in ("timesteps", "wall-clock (s)") and agent.startswith("analytic"):
                    cells.append("-")
                    continue
                cells.append(_fmt(float(arr.mean()), float(arr.std()) if len(vs) > 1 else None, c))
            iae = float(np.mean([v["IAE (rad s)"] for v in vs]))
            cuts = [f"{iae / ref[k] - 1.0:+.0%}" if k in ref and agent != k else ""
                    for k in ("analytic", "analytic_tuned")]
            table_rows.append((cond, agent, len(vs), cells, cuts))
        _learning_curves(cond)
    lines = ["| condition | agent | seeds | " + " | ".join(c.replace("|", "\\|") for c in cols)
             + " | IAE vs analytic (paper) | IAE vs tuned |", "|" + "---|" * (len(cols) + 5)]
    for cond, agent, n, cells, cuts in table_rows:
        lines.append(f"| {cond} | {agent} | {n} | " + " | ".join(cells + cuts) + " |")
    (RESULTS / "table.md").write_text("\n".join(lines) + "\n")
    _speed_table()
    if csv_rows:
        with (RESULTS / "summary.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(csv_rows[0]))
            w.writeheader()
            w.writerows(csv_rows)
    print("\n".join(lines))


def _speed_table() -> None:
    """results/rl/speed.md: training steps/s (wall clock, whole learn() incl. EvalCallback)."""
    speeds: dict[str, list[float]] = {}
    for r in runs():
        ts = _load(r.out / "train_summary.json")
        if ts:
            speeds.setdefault(f"{r.algo}{' residual' if r.residual else ''}", []).append(ts["steps_per_s"])
    lines = ["| agent | runs | steps/s median | min | max |", "|---|---|---|---|---|"]
    for k, v in sorted(speeds.items()):
        lines.append(f"| {k} | {len(v)} | {np.median(v):.0f} | {min(v):.0f} | {max(v):.0f} |")
    (RESULTS / "speed.md").write_text("\n".join(lines) + "\n")


def _copy_small(src: Path, dst: Path) -> None:
    """Copy a run's small files to results/; models (~0.3 MB each) only for the final model."""
    names = ["command.txt", "resolved_config.yaml", "train_summary.json", "evaluations.npz",
             "eval/summary.json", "eval/episodes.csv", "mc/summary.json"]
    if src.name != "best":
        names += ["model.zip", "vecnormalize.pkl"]
    for name in names:
        f = src / name
        if f.is_file() and f.stat().st_size < MAX_COMMIT_BYTES:
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(f, dst / name)


def _learning_curves(cond: str) -> None:
    """EvalCallback mean return (3 held-out 40 s episodes) vs timesteps: median over seeds and
    the min-max band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agents: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for r in runs():
        d = _curve(r.out) if r.condition == cond else None
        if d is not None:
            agents.setdefault(r.agent, []).append((d["timesteps"], d["results"].mean(axis=1)))
    if not agents:
        return
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, algo in zip(axes, ("ppo", "sac", "td3")):
        for agent, curves in sorted(agents.items()):
            if agent.split("_")[0] != algo:
                continue
            n = min(len(t) for t, _ in curves)
            t = curves[0][0][:n]
            y = np.array([c[:n] for _, c in curves])
            ax.plot(t, np.median(y, 0), label=f"{agent} (median of {len(curves)} seeds)")
            ax.fill_between(t, y.min(0), y.max(0), alpha=0.2)
        base = _load(RUNS / cond / "analytic" / "eval" / "summary.json")
        if base is not None:
            ax.axhline(base["return"]["mean"], color="k", ls="--", lw=1, label="analytic (eval mean)")
        ax.set_yscale("symlog", linthresh=100.0)  # returns span +100 .. -4e5 (a slipped link)
        ax.set_title(f"{algo.upper()} ({cond})")
        ax.set_xlabel("timesteps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("EvalCallback return, 3 held-out 40 s episodes (symlog)")
    fig.tight_layout()
    fig.savefig(RESULTS / f"learning_curves_{cond}.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("phase", choices=("evaluate", "report", "commands"))
    args = p.parse_args(argv)
    if args.phase == "commands":
        print(shlex.join(["predef", "sweep", "--grid", str(GRID.relative_to(ROOT))]))
        for cond, label, spec in baselines():
            for cmd in eval_commands(spec, conditions()[cond], RUNS / cond / label):
                print(shlex.join(cmd))
        for r in runs():
            for cmd in eval_commands(str(r.out.relative_to(ROOT)), r.run_config, r.out):
                print(shlex.join(cmd))
        return 0
    if args.phase == "evaluate":
        do_evaluate()
    if args.phase == "report":
        do_report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
