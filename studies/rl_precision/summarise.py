"""Target 1 per run: the Monte Carlo max |e| after T_j inside and outside the training box.

    python studies/rl_precision/summarise.py      # -> results/rl/precision/summary.md

For every RL-v0 PPO run (final and best model) of the grids in ``FOLDERS`` (precision,
precision_wide, precision_wide_select(_precise), precision_finetune, precision_residual, the
precision_tight grids (precision_tight_patient among them), verdict2 and verdict_tuned_residual),
from its stored ``montecarlo/``
(``predef montecarlo --n 1000 --seed 0``, as ``predef report`` made it): the fraction settled
by T_j, the median and worst max |e| after T_j over the 1000 starts, the fraction at or under
0.01 rad, and the same inside the RL id's training box |x_i(0)| <= 1 (x(0) ~ U(-1, 1)^3) with
the smallest ||x(0)|| of a start that did not settle.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

RL = Path(__file__).resolve().parents[2] / "results" / "rl"
HERE = RL / "precision"
FOLDERS = {"precision": RL / "precision" / "RL-v0", "precision_wide": RL / "precision_wide" / "RL-v0",
           "precision_wide_select": RL / "precision_wide_select" / "RL-v0",
           "precision_wide_select_precise": RL / "precision_wide_select_precise" / "RL-v0",
           "precision_finetune": RL / "precision_finetune" / "RL-v0",
           "precision_residual": RL / "precision_residual" / "RL-v0",
           "precision_tight": RL / "precision_tight" / "RL-v0",
           "precision_tight_patient": RL / "precision_tight_patient" / "RL-v0",
           "precision_tight_finetune": RL / "precision_tight_finetune" / "RL-v0",
           "precision_tight_residual_tuned": RL / "precision_tight_residual_tuned" / "RL-v0",
           "precision_tight_finetune_tuned": RL / "precision_tight_finetune_tuned" / "RL-v0",
           "precision_tight_finetune_tuned_slow": RL / "precision_tight_finetune_tuned_slow" / "RL-v0",
           "verdict2": RL / "verdict2" / "RL-v0",
           "verdict_tuned_residual": RL / "verdict_tuned_residual" / "RL-v0"}
AGENTS = ("ppo", "ppo_res", "ppo_res_tuned")


def row(name: str, mc: Path) -> str:
    m = json.loads((mc / "summary.json").read_text())
    x0 = np.load(mc / "start_states.npy")[:, :3]
    ts = np.array(m["settling_times"], dtype=float)
    err = np.array(m["max_abs_error_after_T"], dtype=float)
    ok = ts <= float(m["predefined_time"])
    box = np.all(np.abs(x0) <= 1.0, axis=1)
    fail_norm = np.linalg.norm(x0[~ok], axis=1).min() if (~ok).any() else float("nan")
    return (f"| {name} | {ok.mean():.3f} | {np.median(err):.4g} | {err.max():.4g} | "
            f"{np.mean(err <= 0.01):.3f} | {box.sum()} | {ok[box].mean():.3f} | {err[box].max():.4g} | "
            f"{fail_norm:.3g} |")


def main() -> None:
    lines = ["# Target 1 (worst max|e| after T_j <= 0.01 rad on 1000 starts), per run", "",
             "Made by `python studies/rl_precision/summarise.py` from each run's stored "
             "`montecarlo/` (1000 starts, ||x0|| log-uniform 1e-2..3). Box: the RL id's training "
             "starts, |x_i(0)| <= 1.", "",
             "| run | settled | median max\\|e\\| (rad) | worst (rad) | fraction <= 0.01 rad | "
             "starts in box | settled in box | worst in box (rad) | smallest ||x0|| not settled |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for folder, root in FOLDERS.items():
        for agent in AGENTS:
            for run in sorted(root.glob(f"{agent}_s[0-9]*")):
                for model, mc in (("final", run / "montecarlo"), ("best", run / "best" / "montecarlo")):
                    if (mc / "summary.json").is_file():
                        lines.append(row(f"{folder} {run.name} {model}", mc))
    (HERE / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
