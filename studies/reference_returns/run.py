"""Reference returns of the RL ids: the 0 and 100 of predef_env.normalized_score (D4RL style).

For each RL id (predef_env.tasks.TASKS) runs the zero-voltage policy (``zero``) and the model
oracle (``configs/controller/oracle.yaml``, through agents.control.task_adapter.TaskAdapter)
on the same seeded episodes (``agents.experiments.evaluate.episode_seeds(SEED, EPISODES)``,
the seeds ``predef evaluate --seed 0`` uses) and writes their returns, means and seeds to
``predef_env/data/reference_returns.json`` (package data). Deterministic: a rerun writes the
same file. About 1 minute on one core.

    python studies/reference_returns/run.py            # writes the data file
    python studies/reference_returns/run.py --check    # recomputes and compares, writes nothing
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from agents.experiments.evaluate import episode_seeds
from agents.experiments.rollout import run_episode
from agents.outputs import dumps_json, write_json
from agents.paths import CONFIG_DIR as CONFIGS
from agents.policy import load_policy
from agents.run_config import RunConfig, make_env
from predef_env.tasks import TASKS

SEED = 0
EPISODES = 20
POLICIES = {"zero": "zero", "oracle": str(CONFIGS / "controller" / "oracle.yaml")}
OUT = Path(__file__).resolve().parents[2] / "predef_env" / "data" / "reference_returns.json"


def reference_table() -> dict:
    seeds = episode_seeds(SEED, EPISODES)
    tasks = {}
    for env_id in TASKS:
        run_cfg = RunConfig(env_id=env_id, base_dir=str(CONFIGS))
        env = make_env(run_cfg)
        row: dict = {"episodes": EPISODES, "master_seed": SEED, "seeds": seeds}
        for name, spec in POLICIES.items():
            policy = load_policy(spec, run_cfg, env)
            returns, ended = [], 0
            for s in seeds:
                traj = run_episode(env, policy, seed=s)
                returns.append(float(traj.metrics(run_cfg.band)["return"]))
                ended += int(len(traj.u) < env.n_steps and not traj.diverged)
            row[name] = {"policy": spec if name == "zero" else "configs/controller/oracle.yaml",
                         "mean_return": float(np.mean(returns)), "returns": returns,
                         "ended_by_constraint": ended}
        tasks[env_id] = row
    return {"command": "python studies/reference_returns/run.py",
            "convention": "score = 100 (R - zero.mean_return) / (oracle.mean_return - zero.mean_return)",
            "tasks": tasks}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with the stored file")
    args = p.parse_args(argv)
    table = reference_table()
    for env_id, row in table["tasks"].items():
        print(f"{env_id}: zero {row['zero']['mean_return']:.2f}, oracle "
              f"{row['oracle']['mean_return']:.2f} (oracle ended by a constraint in "
              f"{row['oracle']['ended_by_constraint']}/{row['episodes']})")
    if args.check:
        same = json.loads(OUT.read_text()) == json.loads(dumps_json(table))
        print("matches the stored file" if same else "DIFFERS from the stored file")
        return 0 if same else 1
    write_json(table, OUT, indent=1)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
