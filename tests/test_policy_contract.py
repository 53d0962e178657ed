"""The Policy contract (agents/policy.py), for every name ``agents.load_policy`` knows, on the RL
ids' own observations (``gym.make``): one row or a batch, the same action for a row either way
over a stateful trajectory, ``episode_start`` restarting only its rows, ``reset`` restarting all,
and float32 actions of the env's shape. The controllers' own tests check the same on raw
observations (tests/control/); this suite goes through the loader and the task adapter, as a
user does.

Analytic controllers' actions lie in the action space (the adapter clips them); a learned
residual's need not: it is u_base plus its correction, and the env clips it and counts the step
(``info["action_clipped"]``, ``clipped_steps`` in the evaluation tables).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import predef_env  # noqa: F401  (registers the ids)
from agents import load_policy
from agents.policy import policy_names

TASKS = ("QuantizedElectromechRL-v0", "QuantizedElectromechRL-Robust-v0")
ROWS, STEPS = 4, 6


def _cases():
    for name in policy_names():
        if name == "analytic":  # the run config's controller: needs a run config, not a name
            continue
        for task in TASKS:
            if name.startswith("best:") and name != f"best:{task}":
                continue
            yield pytest.param(name, task, id=f"{name}-{task.removeprefix('QuantizedElectromech')}")


def _observations(env_id):
    """(ROWS, STEPS, obs_dim) observations of the oracle's closed loop from ROWS seeds (it ends no
    episode early on either id; a controller under test may meet a limit within a few steps)."""
    rows = []
    for row in range(ROWS):
        env = gym.make(f"predef_env/{env_id}")
        oracle = load_policy("oracle", env=env)
        obs, _ = env.reset(seed=10 + row)
        seen = []
        for _ in range(STEPS):
            seen.append(obs)
            obs, _, terminated, truncated, _ = env.step(oracle.predict(obs)[0])
            assert not (terminated or truncated)
        rows.append(seen)
    return np.asarray(rows), env


def _actions(name, env, obs):
    """Each row's actions from a policy of its own fed that row alone, step after step."""
    out = []
    for row in obs:
        policy = load_policy(name, env=env)
        policy.reset(seed=0)
        out.append([policy.predict(o, deterministic=True)[0] for o in row])
    return np.asarray(out)


@pytest.mark.parametrize(("name", "task"), list(_cases()))
def test_policy_contract(name, task):
    obs, env = _observations(task)  # (ROWS, STEPS, obs_dim)
    actions = _actions(name, env, obs)  # (ROWS, STEPS, 1)
    space = env.action_space
    assert actions.dtype == np.float32 and actions.shape[2:] == space.shape
    assert np.all(np.isfinite(actions))
    if name != "zero":  # the rows differ, so a batch that mixed them up would be seen
        assert np.ptp(actions[:, 0, 0]) > 0, actions[:, 0, 0]
    if not name.startswith("best:"):
        assert np.all((actions >= space.low) & (actions <= space.high)), actions.min()

    # a batch gives each row the action it got alone, step after step (state kept per row)
    batched = load_policy(name, env=env)
    batched.reset(seed=0)
    for k in range(STEPS):
        a, _ = batched.predict(obs[:, k], deterministic=True)
        assert a.shape == (ROWS, *space.shape) and a.dtype == np.float32
        np.testing.assert_allclose(a, actions[:, k], rtol=1e-5, atol=1e-6, err_msg=f"step {k}")

    # episode_start restarts only the flagged rows: row 0 acts as at its first step again
    restart = np.zeros(ROWS, dtype=bool)
    restart[0] = True
    again = obs[:, 1].copy()
    again[0] = obs[0, 0]
    a, _ = batched.predict(again, episode_start=restart, deterministic=True)
    np.testing.assert_allclose(a[0], actions[0, 0], rtol=1e-5, atol=1e-6)

    # reset restarts every row: the first step's actions again
    batched.reset(seed=0)
    a, _ = batched.predict(obs[:, 0], deterministic=True)
    np.testing.assert_allclose(a, actions[:, 0], rtol=1e-5, atol=1e-6)
