"""``agents.load_policy``: a trained model runs on ``gym.make(env_id)`` as it is, and every
policy is found by name from any directory."""

from __future__ import annotations

import csv
import shutil

import gymnasium as gym
import numpy as np
import pytest

import agents.paths
from agents import load_policy
from agents.experiments.evaluate import default_run_config, evaluate
from agents.paths import PROJECT_ROOT, shipped_configs
from agents.policy import policy_help, policy_label, policy_names, resolve_policy
from predef_env.config import ConfigError

BEST = PROJECT_ROOT / "results" / "rl" / "best"
RL = "predef_env/QuantizedElectromechRL-v0"
TASKS = [pytest.param("QuantizedElectromechRL-v0", id="RL-v0"),
         pytest.param("QuantizedElectromechRL-Robust-v0", id="RL-Robust-v0",
                      marks=pytest.mark.slow)]  # ~8 s an episode (oracle base, randomised)
EPISODES = 2  # of the 20 stored


@pytest.mark.parametrize("task", TASKS)
def test_best_model_returns_its_stored_returns_on_gym_make(task):
    """Nothing but ``load_policy(path)`` and ``gym.make(policy.env_id)``: the stored
    evaluation's returns on its seeds, to 1e-9."""
    with (BEST / task / "evaluation" / "episodes.csv").open() as fh:
        stored = list(csv.DictReader(fh))
    policy = load_policy(str(BEST / task))
    assert policy.env_id == f"predef_env/{task}" and policy.env_kwargs == {}
    env = gym.make(policy.env_id, **policy.env_kwargs)
    for row in stored[:EPISODES]:
        obs, _ = env.reset(seed=int(row["seed"]))
        policy.reset()
        done, ret = False, 0.0
        while not done:
            obs, r, term, trunc, _ = env.step(policy.predict(obs)[0])
            ret += float(r)
            done = term or trunc
        assert ret == pytest.approx(float(row["return"]), rel=1e-9, abs=1e-9)


def test_batched_observations_give_the_rows_actions():
    policy = load_policy(f"best:{RL}")
    env = gym.make(policy.env_id)
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    policy.reset()
    batched, _ = policy.predict(obs)
    assert batched.shape == (4, 1) and batched.dtype == np.float32
    for i in range(4):
        policy.reset()
        single, _ = policy.predict(obs[i])
        assert single.shape == (1,)
        np.testing.assert_allclose(single, batched[i], rtol=1e-6, atol=1e-7)
    for wrong in (obs[:, :5], obs[0, :-1], obs[None]):  # a message, not numpy's broadcast error
        with pytest.raises(ValueError, match=r"observation must have shape \(10,\) or \(n, 10\)"):
            policy.predict(wrong)


@pytest.mark.parametrize("name", ["oracle", "mpc", "pid", "paper", "prescribed_time_rl"])
def test_a_controller_acts_in_the_env_gym_make_returns(name):
    """``env=gym.make(id)`` (wrapped in TimeLimit, OrderEnforcing...) as well as the bare env;
    a wrong-width observation is refused with the expected shape."""
    env = gym.make(RL)
    obs, _ = env.reset(seed=0)
    wrapped = load_policy(name, env=env)
    bare = load_policy(name, env=env.unwrapped)
    np.testing.assert_array_equal(wrapped.predict(obs)[0], bare.predict(obs)[0])
    with pytest.raises(ValueError, match=r"observation must have shape \(10,\) or \(n, 10\)"):
        wrapped.predict(obs[:-1])


def test_every_name_is_listed_and_loads():
    names = policy_names()
    assert names[:2] == ["analytic", "zero"]
    controllers = shipped_configs("controller")
    assert {"paper", "tuned", "classical", "pid", "oracle"} <= set(controllers)
    assert set(controllers) <= set(names)
    assert {f"best:{p.name}" for p in BEST.iterdir() if p.is_dir()} <= set(names)
    text = policy_help()
    for name in [*controllers, "zero", "analytic", "best:<task>"]:
        assert name in text
    for name in controllers + ["zero"]:
        policy = load_policy(name, env_id=RL)
        action, _ = policy.predict(gym.make(RL).reset(seed=0)[0])
        assert np.all(np.isfinite(action)), name


def test_unknown_name_lists_every_name():
    with pytest.raises(ConfigError) as info:
        resolve_policy("opt1mal")
    for name in policy_names():
        assert name in str(info.value)
    with pytest.raises(ConfigError, match="QuantizedElectromechRL-v0"):
        resolve_policy("best:nope")
    with pytest.raises(ConfigError, match="needs an environment"):
        load_policy("tuned")


def test_a_new_shipped_controller_file_is_a_name(tmp_path, monkeypatch):
    """The name table is the folder: a kind another module adds with its
    configs/controller/<name>.yaml is found without touching the resolver."""
    configs = tmp_path / "configs"
    shutil.copytree(agents.paths.CONFIG_DIR, configs)
    shutil.copy(configs / "controller" / "oracle.yaml", configs / "controller" / "my_law.yaml")
    monkeypatch.setattr(agents.paths, "CONFIG_DIR", configs)
    assert "my_law" in policy_names() and "my_law" in policy_help()
    assert resolve_policy("my_law").path == (configs / "controller" / "my_law.yaml").resolve()
    load_policy("my_law", env_id=RL)


def test_names_and_project_paths_resolve_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_policy("tuned").kind == "controller"
    assert resolve_policy("configs/controller/pid.yaml").path.name == "pid.yaml"
    for spec in (f"best:{RL}", "best:QuantizedElectromechRL-v0",
                 "results/rl/best/QuantizedElectromechRL-v0",
                 "results/rl/best/QuantizedElectromechRL-v0/model.zip"):
        src = resolve_policy(spec)
        assert (src.kind, src.path) == ("run", BEST / "QuantizedElectromechRL-v0"), spec
    assert resolve_policy("best=results/rl/best/QuantizedElectromechRL-v0").kind == "run"
    assert policy_label(f"best:{RL}") == "best-QuantizedElectromechRL-v0"  # a folder name


def test_a_name_brings_the_run_config_of_env_id():
    run, path = default_run_config(None, ["oracle"], env_id=RL)
    assert run.env_id == RL and path is None
    run, path = default_run_config(None, [f"best:{RL}"])
    assert run.env_id == RL and path.endswith("resolved_config.yaml")
    with pytest.raises(ConfigError, match="--config is needed"):
        default_run_config(None, ["oracle"])
    with pytest.raises(ConfigError, match="--env"):
        default_run_config("configs/tasks/QuantizedElectromechRL-v0.yaml", ["oracle"],
                           env_id="predef_env/QuantizedElectromechRL-Robust-v0")


def test_evaluate_by_name_is_the_file():
    by_name = evaluate("pid", None, episodes=1, env_id=RL)
    by_file = evaluate("configs/controller/pid.yaml",
                       "configs/tasks/QuantizedElectromechRL-v0.yaml", episodes=1)
    assert by_name["return"]["mean"] == by_file["return"]["mean"]
    assert by_name["policy"] == "pid"


def test_help_of_every_policy_option_lists_the_names():
    from agents.cli import build_parser

    parser = build_parser()
    for command, flag in (("evaluate", "--policy"), ("compare", "--policies"),
                          ("montecarlo", "--policy"), ("export", "--policy")):
        action = parser.commands[command]._option_string_actions[flag]
        for name in [*shipped_configs("controller"), "zero", "analytic", "best:<task>"]:
            assert name in action.help, (command, name)
        assert "--env" in parser.commands[command]._option_string_actions
