"""The MPC controller (``kind: mpc``, configs/controller/mpc.yaml): limits, batching, fallback, config."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from agents.control import build_controller
from agents.control.mpc import MPCConfig
from agents.control.task_adapter import TaskAdapter
from agents.experiments.batch import run_episodes_batched
from agents.experiments.evaluate import evaluate
from agents.experiments.rollout import run_episode
from agents.experiments.seeding import episode_seeds
from agents.paths import PROJECT_ROOT as ROOT
from agents.run_config import load_run_config
from predef_env.config import ConfigError, load_yaml

MPC = load_yaml(ROOT / "configs" / "controller" / "mpc.yaml")
RL = "predef_env/QuantizedElectromechRL-v0"
# RL-v0 reference episodes (seed 0) with the largest start errors: the limits bind in their transients
SEEDS = [episode_seeds(0, 20)[i] for i in (7, 13, 16)]


def mpc(env, **over):
    return build_controller({**MPC, **over, "dt": env.unwrapped.dt}, env)


def test_the_yaml_is_the_dataclass_default():
    assert MPCConfig.from_dict({k: v for k, v in MPC.items() if k != "kind"}) == MPCConfig()


def test_rl_v0_episodes_keep_the_limits_the_mpc_plans_with():
    env = gym.make(RL, t_final=1.5)
    base = env.unwrapped
    ctrl = mpc(env)
    lim = base.config.constraints
    assert ctrl.i_limit == pytest.approx(0.85 * lim.current_limit)
    for seed in SEEDS:
        tr = run_episode(env, TaskAdapter(ctrl, env), seed=seed)
        assert len(tr.u) == base.n_steps  # no episode ended at a limit
        current = np.abs(tr.x[:, 2]) * base.plant.params.M
        voltage = np.abs(tr.u) * base.plant.params.M * base.plant.params.L
        # below the monitor's soft band (from 90 % of each limit): no constraint penalty at all
        assert current.max() <= 0.9 * lim.current_limit
        assert voltage.max() <= 0.9 * lim.voltage_limit * (1 + 1e-6)
        assert np.abs(tr.x[:, 1]).max() <= 0.9 * lim.speed_limit
        assert current.max() > 0.8 * lim.current_limit  # the current constraint was active
        assert abs(tr.e[-1]) < 0.01  # and it tracks
    stats = ctrl.solver_stats
    assert stats["qp_solves"] > 0 and stats["qp_failures"] == 0 and stats["safe_input_steps"] == 0
    assert stats["control_steps"] == 3 * base.n_steps
    assert stats["unconstrained_optimum"] + stats["qp_solves"] == stats["control_steps"]


def test_batched_equals_per_row():
    cfg = load_run_config(ROOT / "configs" / "tasks" / "QuantizedElectromechRL-v0.yaml")
    cfg = dataclasses.replace(cfg, env={**cfg.env, "t_final": 0.5})
    env = gym.make(RL, t_final=0.5)
    one = [run_episode(env, TaskAdapter(mpc(env), env), seed=s) for s in SEEDS]
    batch = run_episodes_batched(cfg, TaskAdapter(mpc(env), env), SEEDS)
    # to rounding: the vector env's arithmetic and a QP solved from a rounding-different H
    for a, b in zip(one, batch):
        np.testing.assert_allclose(b.u, a.u, rtol=1e-6)
        np.testing.assert_allclose(b.x, a.x, rtol=1e-6, atol=1e-9)


def test_screening_takes_the_qp_optimum():
    """A row whose unconstrained optimum is feasible gets what the solver would give."""
    env = gym.make(RL, t_final=0.4)
    runs = {s: run_episode(env, TaskAdapter(mpc(env, screen_unconstrained=s), env), seed=SEEDS[0])
            for s in (True, False)}
    np.testing.assert_allclose(runs[True].u, runs[False].u, rtol=1e-6, atol=1e-3)


def test_solver_failure_falls_back_to_the_safe_input_and_is_counted():
    # one active-set iteration is too few for any QP with an active constraint: a real failure
    env = gym.make(RL, t_final=1.0)
    ctrl = mpc(env, qp_max_iter=1)
    tr = run_episode(env, TaskAdapter(ctrl, env), seed=SEEDS[1])
    stats = ctrl.solver_stats
    assert stats["qp_failures"] > 0
    assert stats["safe_input_steps"] == stats["qp_failures"] == stats["qp_solves"]
    assert len(tr.u) == env.unwrapped.n_steps and np.all(np.isfinite(tr.u))
    p = env.unwrapped.plant.params
    assert np.abs(tr.x[:, 2]).max() * p.M < env.unwrapped.config.constraints.current_limit


def test_evaluate_summary_counts_the_solver():
    cfg = load_run_config(ROOT / "configs" / "tasks" / "QuantizedElectromechRL-v0.yaml")
    cfg = dataclasses.replace(cfg, env={**cfg.env, "t_final": 0.3})
    s = evaluate(str(ROOT / "configs" / "controller" / "mpc.yaml"), cfg, episodes=2)
    assert s["policy"] == "mpc"
    assert s["solver_stats"]["control_steps"] == 60 and s["solver_stats"]["qp_failures"] == 0


def test_runs_on_the_reproduction_id_without_limits():
    env = gym.make("predef_env/QuantizedElectromech-v0", t_final=1.0)
    ctrl = mpc(env)
    assert ctrl.i_limit is None and ctrl.x2_limit is None and ctrl.qp.n_con == 0
    tr = run_episode(env, ctrl, seed=0, x0=[0.5, 0.0, 0.0])
    assert np.abs(tr.e[-50:]).max() < 1e-3


@pytest.mark.parametrize("over, match", [
    ({"horizon": 0}, r"horizon must be an integer in \[1, 200\]"),
    ({"horizon": -3}, "horizon"),
    ({"horizon": 201}, "horizon"),
    ({"horizon": 2.5}, "horizon must be an integer"),
    ({"horizon": True}, "horizon"),
    ({"weights": [1.0, 1.0]}, "weights"),
    ({"weights": [0.0, 1.0, 1.0]}, r"weights\[0\]"),
    ({"weights": [1.0, -1.0, 1.0]}, r"weights\[1\]"),
    ({"input_weight": 0.0}, "input_weight"),
    ({"soft_penalty": [0.0, 1.0]}, r"soft_penalty\[0\]"),
    ({"current_limit": "on"}, "current_limit"),
    ({"current_margin": 1.5}, "current_margin"),
    ({"speed_limit": -1.0}, "speed_limit"),
    ({"voltage_margin": 0.0}, "voltage_margin"),
    ({"quantizer_error_feedback": 2.0}, "quantizer_error_feedback"),
    ({"solver": "cplex"}, "solver"),
    ({"qp_max_iter": 0}, "qp_max_iter"),
    ({"plant": "nope"}, "plant"),
    ({"horizon_s": 1.0}, "horizon_s"),
])
def test_bad_config_is_a_config_error_naming_the_key(over, match):
    with pytest.raises(ConfigError, match=match):
        build_controller({**MPC, **over}, gym.make(RL))
