"""The single env's plain-float step terms equal the numpy expressions they replace."""

from __future__ import annotations

import numpy as np
import pytest

from predef_env.env_config import RewardConfig
from predef_env.step_terms import clip_entries, noisy_state, out_of_bounds, scalar_action, task_reward


def test_task_reward_floats_equal_arrays():
    rc = RewardConfig()
    rng = np.random.default_rng(0)
    e = np.concatenate([rng.normal(0, 0.1, 500), rng.normal(0, 20, 500), [np.nan, 0.05, -0.05]])
    u = rng.normal(0, 3e4, e.size)
    t = rng.uniform(15, 25, e.size)
    diverged = rng.random(e.size) < 0.05
    arrays = task_reward(e, u, t, diverged, rc, 20.0, 123.0)
    floats = [task_reward(float(a), float(b), float(c), bool(d), rc, 20.0, 123.0)
              for a, b, c, d in zip(e, u, t, diverged)]
    assert all(type(r) is float for r in floats)
    np.testing.assert_array_equal(np.array(floats), arrays)


def test_clip_entries_equals_numpy_clip_of_float32():
    high = np.array([1.0, 3.5, 1e4, 2.0, 7.25, 1e8], dtype=np.float32)
    cases = [[0.5, -3.5, 1e4, np.nan, np.inf, -np.inf], [1.0000001, -3.5000002, 9999.9999, 2.0, 7.25, 1e300],
             [-1.0, 3.4999999999, -1e4 - 1e-3, -0.0, -7.3, -1e8]]
    for entries in cases:
        with np.errstate(over="ignore"):  # 1e300 -> inf in float32, as in the env
            ref = np.clip(np.nan_to_num(np.array(entries, dtype=np.float32), nan=0.0), -high, high)
        got = np.array(clip_entries(entries, high.tolist()), dtype=np.float32)
        np.testing.assert_array_equal(got, ref)


def test_noisy_state_draws_as_one_normal_per_noisy_state():
    x, std = [0.1, 0.2, 0.3], [1e-3, 0.0, 0.15]
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    got = noisy_state(x, std, a)
    ref = [v + s * float(b.normal()) if s else v for v, s in zip(x, std)]
    assert got == ref and a.random() == b.random()


def test_scalar_action_and_bounds():
    assert scalar_action(np.array([2.5], dtype=np.float32)) == 2.5
    assert scalar_action([[3.0]]) == 3.0
    with pytest.raises(ValueError, match="shape"):
        scalar_action(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        scalar_action(np.array([np.nan]))
    assert not out_of_bounds([1.0, -2.0], [1.0, 2.0])
    assert out_of_bounds([1.0, 2.1], [1.0, 2.0])
    assert out_of_bounds([np.nan, 0.0], [1.0, 2.0])
    assert out_of_bounds([np.inf, 0.0], [np.inf, 2.0])
