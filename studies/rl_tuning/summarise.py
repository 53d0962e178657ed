"""Summarise the `predef tune` studies (studies/rl_tuning/run.sh) into results/rl/tune/summary.md.

    python studies/rl_tuning/summarise.py

For each study: trials complete / pruned / failed, the best value (the mean return of the last
evaluation, 5 episodes) and the trial that reached it, the best-so-far after each quarter of the
trials (has it stopped moving?), and the shipped config's value at the same env step and seed:
the grid's seed-0 point (results/rl/verdict2, its <task>/<agent>_s0 curve) was trained with
the same seed, settings and evaluation episodes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import optuna

ROOT = Path(__file__).resolve().parents[2]
HERE = ROOT / "results" / "rl" / "tune"
GRID = ROOT / "results" / "rl" / "verdict2"
# (study, task folder, study-name suffix): run.sh: six on RL-v0, ppo_robust on Robust-v0
STUDIES = [(name, "RL-v0", "rl_v0_i12") for name in
           ("ppo", "ppo_res_tuned", "sac", "td3", "sac_res_tuned", "td3_res_tuned")]
STUDIES.append(("ppo", "RL-Robust-v0", "rl_robust_v0_i12"))
BUDGET = {"ppo": 320_000, "ppo_res_tuned": 320_000}  # others 60k


def load(name: str, task: str = "RL-v0", suffix: str = "rl_v0_i12"):
    path = HERE / f"{name}_{task}" / "study.log"
    if not path.is_file():
        return None
    from agents.learning._storage import open_storage  # the journal storage predef tune wrote

    return optuna.load_study(study_name=f"{name}_{suffix}", storage=open_storage(None, path))


def shipped_value(name: str, budget: int, task: str = "RL-v0") -> float | None:
    from agents.experiments.stored_runs import open_stored  # the grid's gathered tables

    key = f"{task}/{name}_s0"
    store = open_stored(GRID)
    data = store.curve(key) if store is not None and key in store else None
    if data is None:
        return None
    hit = np.flatnonzero(data["timesteps"] == budget)
    return float(data["results"][hit[0]].mean()) if hit.size else None


def main() -> None:
    lines = ["# The `predef tune` studies on QuantizedElectromechRL-v0 (and one on -Robust-v0)", "",
             "Made by `python studies/rl_tuning/summarise.py` from the studies that "
             "`bash studies/rl_tuning/run.sh` ran (value: mean return of the "
             "last evaluation, 5 episodes, seed 0; on RL-v0 the oracle's reference return is 191.9, "
             "the 0 V one -2027.3).", "",
             "| study | env steps | trials (complete / pruned / failed / running or stopped by hand) | "
             "best value (trial) | "
             "best after 1/4, 1/2, 3/4, all trials | shipped config, same seed and step | "
             "tuned config |", "|---|---:|---|---|---|---:|---|"]
    params = []
    for name, task, suffix in STUDIES:
        study = load(name, task, suffix)
        if study is None:
            continue
        budget = BUDGET.get(name, 60_000)
        trials = sorted(study.trials, key=lambda t: t.number)
        states = [t.state for t in trials]
        n = len(trials)
        running, best, curve = -np.inf, None, []
        for t in trials:
            if t.state == optuna.trial.TrialState.COMPLETE and t.value > running:
                running, best = t.value, t
            curve.append(running)
        marks = [curve[max(int(np.ceil(n * q)) - 1, 0)] for q in (0.25, 0.5, 0.75, 1.0)] if n else []
        shipped = shipped_value(name, budget, task)
        T = optuna.trial.TrialState
        counts = {s: states.count(s) for s in (T.COMPLETE, T.PRUNED, T.FAIL, T.RUNNING)}
        # the tuned config that holds the study's best trial (a resumed study may write another)
        config = next((p for p in sorted((ROOT / "configs" / "train" / "tuned").glob("*.yaml"))
                       if best is not None
                       and f"study {name}_{suffix}, trial {best.number} of" in p.read_text()), None)
        lines.append(
            f"| {name if task == 'RL-v0' else f'{name} ({task})'} | {budget} | {n} ("
            + " / ".join(str(counts[s]) for s in (T.COMPLETE, T.PRUNED, T.FAIL, T.RUNNING)) + ") | "
            + (f"{best.value:.1f} ({best.number})" if best else "-") + " | "
            + ", ".join(f"{m:.1f}" for m in marks) + " | "
            + (f"{shipped:.1f}" if shipped is not None else "-") + " | "
            + (f"`{config.relative_to(ROOT)}`" if config else "-") + " |")
        if best is not None:
            params.append(f"* {name} {task} (trial {best.number}): `{json.dumps(best.params)}`")
    lines += ["", "Best trials' parameters:", "", *params, ""]
    (HERE / "summary.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
