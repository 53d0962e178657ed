"""The Robust-v0 target, paired: each Robust-v0 learned model's normalised score against an
analytic controller's on the same 20 evaluation episodes (``predef evaluate`` 20 episodes, seed 0,
as the report stores them), against the oracle and against the MPC.

    python studies/rl_robust/summarise.py
    # -> results/rl/robust_oracle_residual/paired.md (against the oracle)
    #    results/rl/robust_mpc_residual_steep_reward/paired.md (against the MPC)

Per model: its IQM, the episodes it scores above the controller, the median per-episode
difference and a 95 % bootstrap interval of that median (episodes resampled, 2000 times, seed 0),
for the residuals on the oracle (robust_oracle_residual, _gentle, _tight), on the MPC
(robust_mpc_residual_steep_reward) and the Robust-v0 target's best from-scratch run
(robust_tight ppo_s0).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from agents.experiments.stats import iqm
from agents.experiments.stored_runs import open_stored

RL = Path(__file__).resolve().parents[2] / "results" / "rl"
ANALYTIC = RL / "analytic" / "QuantizedElectromechRL-Robust-v0"
FOLDERS = ("robust_oracle_residual", "robust_oracle_residual_gentle", "robust_oracle_residual_tight",
           "robust_mpc_residual_steep_reward")
# (name, its stored evaluation, the table written)
BASELINES = (("oracle", ANALYTIC / "oracle" / "evaluation" / "episodes.csv",
              RL / "robust_oracle_residual" / "paired.md"),
             ("MPC", ANALYTIC / "mpc" / "evaluation" / "episodes.csv",
              RL / "robust_mpc_residual_steep_reward" / "paired.md"))


def scores(rows: list[dict[str, str]]) -> tuple[np.ndarray, list[str]]:
    return np.array([float(r["normalized_score"]) for r in rows]), [r["seed"] for r in rows]


def main() -> None:
    models = [("robust_tight", "RL-Robust-v0/ppo_s0")]
    for folder in FOLDERS:  # each run of the folder, final and best model
        for run in sorted({k.split("/")[1] for k in open_stored(RL / folder).dirs()
                           if k.startswith("RL-Robust-v0/")}):
            models += [(folder, f"RL-Robust-v0/{run}"), (folder, f"RL-Robust-v0/{run}/best")]
    for name, stored, out in BASELINES:
        out.write_text(paired_table(name, stored, models))
        print(out.read_text())


def paired_table(name: str, stored: Path, models: list[tuple[str, str]]) -> str:
    base, seeds = scores(list(csv.DictReader(stored.open())))
    lines = [f"# Robust-v0: learned models against the {name} on the same episodes", "",
             "Made by `python studies/rl_robust/summarise.py` from the stored "
             f"evaluations (20 episodes, seed 0). {name[0].upper()}{name[1:]} IQM {iqm(base):.2f}.", "",
             f"| model | IQM score | episodes above the {name} | median difference [95 % CI] "
             "| worst difference |",
             "|---|---:|---:|---|---:|"]
    rng = np.random.default_rng(0)
    for folder, key in models:
        s, ss = scores(open_stored(RL / folder).episode_rows(key))
        if ss != seeds:
            raise SystemExit(f"{folder}/{key}: its evaluation episodes are not the {name}'s")
        d = s - base
        boot = np.median(d[rng.integers(0, d.size, (2000, d.size))], axis=1)
        lo, hi = np.percentile(boot, [2.5, 97.5])
        label = f"{folder}/{key}".replace("/RL-Robust-v0/", " ")
        lines.append(f"| {label} | {iqm(s):.2f} | {int((d > 0).sum())} of {d.size} | "
                     f"{np.median(d):+.3f} [{lo:+.3f}, {hi:+.3f}] | {d.min():+.2f} |")
    return "\n".join(lines) + "\n"

if __name__ == "__main__":
    main()
