"""The oracle as a current-limited drive on the RL ids (configs/controller/oracle.yaml current_limit)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.control import build_controller
from agents.control.task_adapter import TaskAdapter
from agents.experiments.evaluate import episode_seeds
from agents.experiments.rollout import run_episode
from agents.paths import PROJECT_ROOT as ROOT
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError, load_yaml

ORACLE = load_yaml(ROOT / "configs" / "controller" / "oracle.yaml")


def oracle(env, **over):
    return build_controller({**ORACLE, **over, "dt": env.unwrapped.dt}, env)


def test_off_on_the_reproduction_id_auto_is_bit_for_bit_off():
    env = QuantizedElectromechEnv(plant="dawson1994", quantizer={"rho": 0.96, "u_min": 0.99}, t_final=3.0)
    auto, off = oracle(env), oracle(env, current_limit="off")
    assert auto.i_limit is None
    a = run_episode(env, auto, seed=0, x0=[1.0, -1.0, 1.0])
    b = run_episode(env, off, seed=0, x0=[1.0, -1.0, 1.0])
    np.testing.assert_array_equal(a.u, b.u)


def test_clamp_keeps_the_steady_current_below_i_lim():
    env = gym.make("predef_env/QuantizedElectromechRL-v0")
    ctrl = oracle(env)
    base = env.unwrapped
    assert ctrl.i_limit == pytest.approx(0.7 * base.config.constraints.current_limit)
    # large errors ask for far more than I_lim; the steady current of the held command may not
    rng = np.random.default_rng(0)
    obs = np.zeros((256, base.observation_space.shape[0]))
    obs[:, :3] = rng.uniform([-3, -20, -60], [3, 20, 60], (256, 3))
    obs[:, 3] = rng.uniform(-1, 1, 256)
    u, _ = ctrl.predict(obs)
    p = ctrl.plant.params
    i_ss = (u[:, 0] * p.M * p.L - p.K_B * obs[:, 1]) / p.R  # A, (v - K_B x2)/R
    assert np.max(np.abs(i_ss)) <= ctrl.i_limit * (1 + 1e-5)
    assert np.max(np.abs(i_ss)) > 0.99 * ctrl.i_limit  # the clamp is active on these states


def test_rl_v0_reference_episodes_complete_within_the_current_limit():
    env = gym.make("predef_env/QuantizedElectromechRL-v0")
    seed = episode_seeds(0, 20)[0]  # an episode the unlimited oracle loses to the current limit
    ends = {}
    for mode in ("auto", "off"):
        tr = run_episode(env, TaskAdapter(oracle(env, current_limit=mode), env), seed=seed)
        ends[mode] = len(tr.u)
    assert ends["off"] < env.unwrapped.n_steps
    assert ends["auto"] == env.unwrapped.n_steps


def test_robust_derates_i_lim_for_the_drawn_resistance_and_completes_every_reference_episode():
    env = gym.make("predef_env/QuantizedElectromechRL-Robust-v0")
    base = env.unwrapped
    f = base.config.param_randomization
    assert f == pytest.approx(0.3)
    ctrl = oracle(env)
    assert ctrl.i_limit == pytest.approx(0.7 * (1 - f) * base.config.constraints.current_limit)
    from predef_env.tasks import reference_returns
    oracle_row = reference_returns()["tasks"]["predef_env/QuantizedElectromechRL-Robust-v0"]["oracle"]
    assert oracle_row["ended_by_constraint"] == 0
    seed = int(np.argmin(oracle_row["returns"]))  # its worst reference episode still completes
    tr = run_episode(env, TaskAdapter(ctrl, env), seed=episode_seeds(0, 20)[seed])
    assert len(tr.u) == base.n_steps
    assert tr.metrics(0.05)["return"] == pytest.approx(oracle_row["returns"][seed])


@pytest.mark.parametrize("over, match", [({"current_limit": "on"}, "current_limit"),
                                         ({"current_limit": -1.0}, "current_limit"),
                                         ({"current_limit": None}, "current_limit"),
                                         ({"current_margin": 0.0}, "current_margin"),
                                         ({"current_margin": 1.5}, "current_margin")])
def test_bad_current_limit_settings_name_the_key(over, match):
    with pytest.raises(ConfigError, match=match):
        build_controller({"kind": "oracle", **over})
