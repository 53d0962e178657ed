"""Summary of results/rl/norm_reward (written by run.sh): per run, the EvalCallback's mean
return (5 held-out episodes) over training, and the best, the last and the first step at which
it reached 180 (the oracle's mean reference return is 191.9). Writes summary.md next to it.

    python studies/rl_reward_normalisation/summarise.py
"""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np

from agents.experiments.stored_runs import open_stored

HERE = Path(__file__).resolve().parents[2] / "results" / "rl" / "norm_reward"
VARIANTS = {"norm": "VecNormalize norm_reward true, clip_reward 10 (configs/train/ppo.yaml)",
            "nonorm": "norm_reward false", "noclip": "norm_reward true, clip_reward 1e4"}


def main() -> None:
    lines = ["# PPO with and without reward normalisation (QuantizedElectromechRL-v0)", "",
             "Written by `python studies/rl_reward_normalisation/summarise.py` from the runs of "
             "`bash studies/rl_reward_normalisation/run.sh` (800k env steps each; evaluation every 40k "
             "steps, 5 held-out episodes).", "",
             "| variant | seed | best eval return | at step | last eval return | first step >= 180 |",
             "|---|---:|---:|---:|---:|---:|"]
    store = open_stored(HERE)
    for v, what in VARIANTS.items():
        for run in fnmatch.filter([k for k in store.dirs() if "/" not in k], f"{v}_s*"):
            d = store.curve(run)
            if d is None:
                continue
            r, t = d["results"].mean(axis=1), d["timesteps"]
            hit = t[np.argmax(r >= 180)] if (r >= 180).any() else None
            lines.append(f"| {what} | {run.split('_s')[-1]} | {r.max():.1f} | {t[r.argmax()]} | "
                         f"{r[-1]:.1f} | {hit if hit is not None else 'never'} |")
    (HERE / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
