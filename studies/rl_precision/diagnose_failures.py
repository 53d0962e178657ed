"""The precision target: why the precise policy's Monte Carlo episodes from large starts fail.

    python studies/rl_precision/diagnose_failures.py   # -> results/rl/precision/failures.md

Replays the best model of results/rl/precision/RL-v0/ppo_s2 (results/rl/best/QuantizedElectromechRL-v0
when this script was written) on RL-v0 from every Monte Carlo start it did not settle (its stored
Monte Carlo, ``predef montecarlo --n 1000 --seed 0``, in the folder's tables) and records, per
episode, when it ended, which constraint ended it (RL-v0 ends an episode beyond 4.8 A or
26.7 rad/s), the largest speed |x2| and the supply fraction |a| of the last action.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import predef_env  # noqa: F401  (registers the ids)
from agents.experiments.montecarlo import montecarlo_start_states
from agents.experiments.stored_runs import open_stored
from agents.learning.loader import load_policy_dir

HERE = Path(__file__).resolve().parents[2] / "results" / "rl" / "precision"
RUN = HERE / "RL-v0" / "ppo_s2"


def replay(env, policy, x0: np.ndarray) -> dict:
    obs, _ = env.reset(seed=0, options={"x0": [float(v) for v in x0]})
    policy.reset(0)
    speed, a, info = abs(float(x0[1])), 0.0, {}
    truncated = False
    for _ in range(env.unwrapped.n_steps):
        action, _ = policy.predict(obs, deterministic=True)
        a = float(np.asarray(action).ravel()[0])
        obs, _, terminated, truncated, info = env.step(np.asarray(action, np.float32).reshape(1))
        speed = max(speed, abs(float(env.unwrapped.state[1])))
        if terminated or truncated:
            break
    hit = [name for name in ("current", "speed") if info.get(f"constraint_{name}", 0.0) >= 1.0]
    return {"t_end": float(info["t"]), "ended_by": "+".join(hit) or ("-" if truncated else "other"),
            "max_speed": speed, "last_a": a}


def main() -> None:
    mc = open_stored(HERE).montecarlo("RL-v0/ppo_s2/best")  # its stored Monte Carlo
    x0s = montecarlo_start_states(int(mc["n"]), int(mc["seed"]))[0]  # the starts it met
    settled = mc["settling_times"] <= float(mc["predefined_time"])
    env = gym.make("predef_env/QuantizedElectromechRL-v0")
    policy = load_policy_dir(RUN, env, "best")
    rows = [(i, x0s[i], replay(env, policy, x0s[i])) for i in np.flatnonzero(~settled)]
    ended = [r for _, _, r in rows]
    t_end = np.array([r["t_end"] for r in ended])
    by = {k: sum(r["ended_by"] == k for r in ended) for k in sorted({r["ended_by"] for r in ended})}
    lines = ["# The precision target: the precise policy's Monte Carlo failures", "",
             "Made by `python studies/rl_precision/diagnose_failures.py`: the best model of "
             "`results/rl/precision/RL-v0/ppo_s2` replayed on RL-v0 from each of the "
             f"{len(rows)} of {len(x0s)} Monte Carlo starts it did not settle.", "",
             f"* ended by: {', '.join(f'{k} {v}' for k, v in by.items())}",
             f"* episode end: median {np.median(t_end):.2f} s, latest {t_end.max():.2f} s",
             f"* smallest ||x0||: {min(np.linalg.norm(x) for _, x, _ in rows):.2f}; "
             f"largest |x2| reached: median {np.median([r['max_speed'] for r in ended]):.1f} rad/s",
             f"* |a| of the last action (supply fraction): median "
             f"{np.median([abs(r['last_a']) for r in ended]):.2f}", "",
             "| start | x0 | ends at (s) | ended by | max \\|x2\\| (rad/s) | last a |",
             "|---:|---|---:|---|---:|---:|"]
    lines += [f"| {i} | ({', '.join(f'{v:.2f}' for v in x)}) | {r['t_end']:.2f} | {r['ended_by']} | "
              f"{r['max_speed']:.1f} | {r['last_a']:.2f} |" for i, x, r in rows]
    (HERE / "failures.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:10]))


if __name__ == "__main__":
    main()
