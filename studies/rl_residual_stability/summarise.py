"""Summary of the residual-stability ablation (studies/rl_residual_stability/grid.yaml).

For every finished run ``results/rl/residual_ablation/<variant>/sac_res_s<seed>`` (the folder's
gathered tables, :mod:`agents.experiments.stored_runs`, or its files) it evaluates the
final model where it has no evaluation yet (``predef evaluate --policy RUN --episodes 20
--seed 0 --out RUN/evaluation``: the run's own config, 20 seeded episodes from its start
distribution), then writes ``summary.md``: per variant, the IAE (rad s) of each seed's final
model (mean over the 20 episodes) and the number of seeds that spun the link away (an
episode whose largest |e| after T_j exceeds pi rad: half a turn or more off the reference),
with the base controller alone for comparison.

    python studies/rl_residual_stability/summarise.py
"""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path

import numpy as np

from agents.experiments.evaluate import evaluate
from agents.experiments.stored_runs import open_stored
from agents.outputs import read_json

HERE = Path(__file__).resolve().parents[2] / "results" / "rl" / "residual_ablation"
VARIANTS = ["base", "v24", "v24_clip", "lr_1e-4", "scale_2000", "base_obs"]
BASES = {"base": "configs/dawson1994.yaml", "v24": "configs/train/dawson1994_v24.yaml"}


def run_summary(run: str, policy: str | None = None, config: str | None = None) -> dict:
    """The evaluation summary of a model folder below HERE: from the folder's gathered tables,
    else its evaluation files, evaluated first (``predef evaluate``) when it has none."""
    store = open_stored(HERE)
    if store is not None and run in store and store.episode_rows(run) is not None:
        return store.evaluation_summary(run)
    out = HERE / run / ("evaluation" if policy is None else "")
    if not (out / "summary.json").is_file():
        evaluate(policy or str(HERE / run), config, episodes=20, seed=0, out=out)
    return read_json(out / "summary.json")


def finished_runs(variant: str) -> list[str]:
    """The variant's runs that finished training (a train summary), by name."""
    store = open_stored(HERE)
    done = {k for k in store.dirs() if store.train_summary(k)} if store is not None else set()
    done |= {p.relative_to(HERE).as_posix() for p in (HERE / variant).glob("sac_res_s*")
             if (p / "train_summary.json").is_file()}
    return sorted(fnmatch.filter(done, f"{variant}/sac_res_s*"))


def row(label: str, summaries: list[dict]) -> str:
    iae = [s["iae"]["mean"] for s in summaries]
    worst = [s["max_abs_error_after_T"]["worst"] for s in summaries]
    spun = sum(1 for w in worst if not (math.isfinite(w) and w <= math.pi))
    return (f"| {label} | {len(iae)} | {' / '.join(f'{v:.3g}' for v in iae)} | "
            f"{np.median(iae):.3g} | {spun} | {max(worst):.3g} |")


def main() -> None:
    lines = ["# Residual stability ablation (SAC residual on the paper controller, 8000 env steps)", "",
             "Written by `python studies/rl_residual_stability/summarise.py` from the runs of "
             "`predef sweep --grid studies/rl_residual_stability/grid.yaml` (variants: that file). "
             "IAE: mean over 20 evaluation episodes (`predef evaluate --policy RUN --episodes 20 "
             "--seed 0`) of each seed's final model; spun: seeds with an episode whose max |e| "
             "after T_j exceeds pi rad.", "",
             "| variant | seeds | IAE per seed (rad s) | median IAE | seeds spun "
             "| worst max\\|e\\| after T_j (rad) |",
             "|---|---:|---|---:|---:|---:|"]
    for name, cfg in BASES.items():  # the base controller alone on the same episodes
        summary = run_summary(f"controller_alone/{name}", "configs/controller/paper.yaml", cfg)
        lines.append(row(f"paper controller alone ({cfg})", [summary]))
    for v in VARIANTS:
        runs = finished_runs(v)
        if runs:
            lines.append(row(v, [run_summary(r) for r in runs]))
    (HERE / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
