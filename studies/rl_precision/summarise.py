"""The precision target per run: the Monte Carlo max |e| after T_j inside and outside the
training box.

    python studies/rl_precision/summarise.py      # -> results/rl/precision/summary.md

For every RL-v0 PPO run (final and best model) of the grids in ``FOLDERS`` (precision,
precision_wide, precision_wide_select(_precise), precision_finetune, precision_residual, the
precision_tight grids (precision_tight_patient among them), verdict2 and verdict_tuned_residual),
from its stored Monte Carlo (``predef montecarlo --n 1000 --seed 0``, as ``predef report`` made
it; read from the folder's tables, :mod:`agents.experiments.stored_runs`): the fraction settled
by T_j, the median and worst max |e| after T_j over the 1000 starts, the fraction at or under
0.01 rad, and the same inside the RL id's training box |x_i(0)| <= 1 (x(0) ~ U(-1, 1)^3) with
the smallest ||x(0)|| of a start that did not settle.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np

from agents.experiments.montecarlo import montecarlo_start_states
from agents.experiments.stored_runs import open_stored

RL = Path(__file__).resolve().parents[2] / "results" / "rl"
HERE = RL / "precision"
FOLDERS = ("precision", "precision_wide", "precision_wide_select", "precision_wide_select_precise",
           "precision_finetune", "precision_residual", "precision_tight", "precision_tight_patient",
           "precision_tight_finetune", "precision_tight_residual_tuned", "precision_tight_finetune_tuned",
           "precision_tight_finetune_tuned_slow", "verdict2", "verdict_tuned_residual")
AGENTS = ("ppo", "ppo_res", "ppo_res_tuned")
TASK = "RL-v0"


def row(name: str, m: dict) -> str:
    """One model's line from its Monte Carlo summary (the start states drawn again)."""
    x0 = montecarlo_start_states(int(m["n"]), int(m["seed"]))[0]
    ts, err = m["settling_times"], m["max_abs_error_after_T"]
    ok = ts <= float(m["predefined_time"])
    box = np.all(np.abs(x0) <= 1.0, axis=1)
    fail_norm = np.linalg.norm(x0[~ok], axis=1).min() if (~ok).any() else float("nan")
    return (f"| {name} | {ok.mean():.3f} | {np.median(err):.4g} | {err.max():.4g} | "
            f"{np.mean(err <= 0.01):.3f} | {box.sum()} | {ok[box].mean():.3f} | {err[box].max():.4g} | "
            f"{fail_norm:.3g} |")


def main() -> None:
    lines = ["# The precision target (worst max|e| after T_j <= 0.01 rad on 1000 starts), per run", "",
             "Made by `python studies/rl_precision/summarise.py` from each run's stored "
             "`montecarlo/` (1000 starts, ||x0|| log-uniform 1e-2..3). Box: the RL id's training "
             "starts, |x_i(0)| <= 1.", "",
             "| run | settled | median max\\|e\\| (rad) | worst (rad) | fraction <= 0.01 rad | "
             "starts in box | settled in box | worst in box (rad) | smallest ||x0|| not settled |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for folder in FOLDERS:
        store = open_stored(RL / folder)
        runs = sorted({k.split("/")[1] for k in store.dirs() if k.startswith(f"{TASK}/")})
        for agent in AGENTS:
            for run in fnmatch.filter(runs, f"{agent}_s[0-9]*"):
                for model, key in (("final", f"{TASK}/{run}"), ("best", f"{TASK}/{run}/best")):
                    m = store.montecarlo(key) if key in store else None
                    if m is not None:
                        lines.append(row(f"{folder} {run} {model}", m))
    (HERE / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
