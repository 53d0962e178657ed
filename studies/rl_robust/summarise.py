"""The Robust-v0 target, paired: each Robust-v0 learned model's normalised score against the
oracle's on the same 20 evaluation episodes (``predef evaluate`` 20 episodes, seed 0, as the report
stores them).

    python studies/rl_robust/summarise.py   # -> results/rl/robust_oracle_residual/paired.md

Per model: its IQM, the episodes it scores above the oracle, the median per-episode difference
and a 95 % bootstrap interval of that median (episodes resampled, 2000 times, seed 0), for the
residuals on the oracle (robust_oracle_residual, _gentle, _tight) and the Robust-v0 target's
best from-scratch run (robust_tight ppo_s0).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from agents.experiments.stats import iqm
from agents.experiments.stored_runs import open_stored

RL = Path(__file__).resolve().parents[2] / "results" / "rl"
ORACLE = RL / "analytic" / "QuantizedElectromechRL-Robust-v0" / "oracle" / "evaluation" / "episodes.csv"
FOLDERS = ("robust_oracle_residual", "robust_oracle_residual_gentle", "robust_oracle_residual_tight")


def scores(rows: list[dict[str, str]]) -> tuple[np.ndarray, list[str]]:
    return np.array([float(r["normalized_score"]) for r in rows]), [r["seed"] for r in rows]


def main() -> None:
    oracle, seeds = scores(list(csv.DictReader(ORACLE.open())))
    models = [("robust_tight", "RL-Robust-v0/ppo_s0")]
    for folder in FOLDERS:  # each run of the folder, final and best model
        for run in sorted({k.split("/")[1] for k in open_stored(RL / folder).dirs()
                           if k.startswith("RL-Robust-v0/")}):
            models += [(folder, f"RL-Robust-v0/{run}"), (folder, f"RL-Robust-v0/{run}/best")]
    lines = ["# Robust-v0: learned models against the oracle on the same episodes", "",
             "Made by `python studies/rl_robust/summarise.py` from the stored "
             f"evaluations (20 episodes, seed 0). Oracle IQM {iqm(oracle):.2f}.", "",
             "| model | IQM score | episodes above the oracle | median difference [95 % CI] "
             "| worst difference |",
             "|---|---:|---:|---|---:|"]
    rng = np.random.default_rng(0)
    for folder, key in models:
        s, ss = scores(open_stored(RL / folder).episode_rows(key))
        if ss != seeds:
            raise SystemExit(f"{folder}/{key}: its evaluation episodes are not the oracle's")
        d = s - oracle
        boot = np.median(d[rng.integers(0, d.size, (2000, d.size))], axis=1)
        lo, hi = np.percentile(boot, [2.5, 97.5])
        name = f"{folder}/{key}".replace("/RL-Robust-v0/", " ")
        lines.append(f"| {name} | {iqm(s):.2f} | {int((d > 0).sum())} of {d.size} | "
                     f"{np.median(d):+.3f} [{lo:+.3f}, {hi:+.3f}] | {d.min():+.2f} |")
    out = RL / "robust_oracle_residual" / "paired.md"
    out.write_text("\n".join(lines) + "\n")
    print(out.read_text())


if __name__ == "__main__":
    main()
