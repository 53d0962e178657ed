"""Other people's models as policies: rl_zoo3 run folders and bare SB3 zips (+ ``--env``),
evaluated on the same seeded episodes as every other policy.

The fast tests build the folder rl_zoo3 writes by hand (an SB3 model, VecNormalize statistics,
``config.yml``/``args.yml`` dumped as rl_zoo3 dumps them); the slow one trains with
``rl_zoo3.train`` itself.
"""

from __future__ import annotations

import pickle
import sys
from collections import OrderedDict
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from rl_zoo3.utils import get_wrapper_class
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import predef_env  # noqa: F401  (registers the ids)
from agents import load_policy
from agents.experiments.compare import compare
from agents.experiments.evaluate import default_run_config, evaluate, evaluate_episodes
from agents.learning.zoo import SB3Policy, read_zoo_folder
from agents.paths import PROJECT_ROOT
from agents.policy import resolve_policy
from agents.run_config import load_run_config
from predef_env.config import ConfigError

RL = "predef_env/QuantizedElectromechRL-v0"
REPRO = "predef_env/QuantizedElectromech-v0"
NAME = RL.replace("/", "-")  # rl_zoo3's folder and file name for an id


def _dump(data: dict, path: Path) -> None:
    with path.open("w") as fh:  # as rl_zoo3's ExperimentManager writes them
        yaml.dump(OrderedDict(sorted(data.items())), fh)


def make_zoo_run(root: Path, env_id: str = RL, config: dict | None = None,
                 model: bool = True, algo: str = "ppo") -> Path:
    """``root/ALGO/NAME_1``: an untrained SB3 model with VecNormalize statistics of 200 steps."""
    name = env_id.replace("/", "-")
    run = root / algo / f"{name}_1"
    params = run / name
    params.mkdir(parents=True)
    config = {"normalize": "{'norm_obs': True, 'norm_reward': False}", "policy": "MlpPolicy",
              "n_envs": 1, **(config or {})}
    wrap = get_wrapper_class(config) or (lambda e: e)  # rl_zoo3's own reading of env_wrapper
    kwargs = config.get("env_kwargs") or {}
    venv = VecNormalize(DummyVecEnv([lambda: wrap(gym.make(env_id, **kwargs))]),
                        norm_reward=False)
    venv.seed(0)
    venv.reset()
    for _ in range(200):  # statistics away from (0, 1)
        venv.step(np.array([venv.action_space.sample()]))
    cls = PPO if algo == "ppo" else SAC
    agent = cls("MlpPolicy", venv, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16]})
    if model:
        agent.save(run / f"{name}.zip")
    venv.save(params / "vecnormalize.pkl")
    _dump(config, params / "config.yml")
    _dump({"algo": algo, "env": env_id, "env_kwargs": None, "seed": 0}, params / "args.yml")
    return run


@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory) -> Path:
    return make_zoo_run(tmp_path_factory.mktemp("logs"))


def test_zoo_folder_acts_like_rl_zoo3_enjoy(zoo_run):
    """The action rl_zoo3.enjoy takes: VecNormalize-d observation, SB3's predict."""
    policy = load_policy(str(zoo_run))
    assert isinstance(policy, SB3Policy) and policy.env_id == RL and policy.env_kwargs == {}
    model = PPO.load(zoo_run / f"{NAME}.zip", device="cpu")
    with (zoo_run / NAME / "vecnormalize.pkl").open("rb") as fh:
        stats = pickle.load(fh)
    env = gym.make(RL)
    obs, _ = env.reset(seed=1)
    for _ in range(200):
        want, _ = model.predict(stats.normalize_obs(obs[None]), deterministic=True)
        got, _ = policy.predict(obs)
        np.testing.assert_allclose(got, want[0], rtol=1e-5, atol=1e-6)
        obs, *_ = env.step(got)
    batch = np.stack([env.reset(seed=s)[0] for s in range(3)])
    np.testing.assert_array_equal(policy.predict(batch)[0][1], policy.predict(batch[1])[0])


def test_every_form_of_a_zoo_run_is_the_same_run(zoo_run):
    for spec in (zoo_run, zoo_run / NAME, zoo_run / f"{NAME}.zip"):
        src = resolve_policy(str(spec))
        assert src.kind == "zoo", spec
    run = read_zoo_folder(zoo_run / NAME)
    assert run.model_file == zoo_run / f"{NAME}.zip" and run.env_id == RL


def test_zoo_run_is_evaluated_on_the_same_episodes(zoo_run):
    """No --config: the run config of the run's env id (its shipped task config), so the
    zoo policy meets the starts every other policy meets there."""
    run, path = default_run_config(None, [str(zoo_run)])
    task = load_run_config("configs/tasks/QuantizedElectromechRL-v0.yaml")
    assert path is None and (run.env_id, run.band, dict(run.env)) == (RL, task.band, {})
    _, zoo_rows, _ = evaluate_episodes(str(zoo_run), run, 2, 0, False, path, False)
    _, zero_rows, _ = evaluate_episodes("zero", task, 2, 0, False, None, False)
    starts = ("seed", "x0_1", "x0_2", "x0_3")
    assert [[r[k] for k in starts] for r in zoo_rows] == [[r[k] for k in starts] for r in zero_rows]
    _, per_episode, _ = evaluate_episodes(str(zoo_run), run, 2, 0, False, path, False, False)
    for a, b in zip(zoo_rows, per_episode):  # batched (the default) = one at a time
        assert a["return"] == pytest.approx(b["return"], rel=1e-9)
    rows = compare(None, [str(zoo_run), "zero"], episodes=1)
    assert [r["policy"] for r in rows] == [zoo_run.name, "zero"]


def test_zoo_env_kwargs_and_action_wrapper(tmp_path):
    """The shipped configs/zoo/ppo.yml entry of the reproduction id: env_kwargs and a
    RescaleAction wrapper, as rl_zoo3 builds the env."""
    with (PROJECT_ROOT / "configs" / "zoo" / "ppo.yml").open() as fh:
        entry = yaml.load(fh, Loader=yaml.UnsafeLoader)[REPRO]  # rl_zoo3's own loader
    config = {k: entry[k] for k in ("env_kwargs", "env_wrapper")}
    run = make_zoo_run(tmp_path, REPRO, config)
    policy = load_policy(str(run))
    assert policy.env_kwargs == {"u_max": 10000.0} and len(policy.action_wrappers) == 1
    wrapped = gym.wrappers.RescaleAction(gym.make(REPRO, u_max=10000.0), -1.0, 1.0)
    model = PPO.load(run / f"{REPRO.replace('/', '-')}.zip", device="cpu")
    with (run / REPRO.replace("/", "-") / "vecnormalize.pkl").open("rb") as fh:
        stats = pickle.load(fh)
    obs, _ = wrapped.reset(seed=2)
    a, _ = model.predict(stats.normalize_obs(obs[None]), deterministic=True)
    np.testing.assert_allclose(policy.predict(obs)[0], wrapped.action(a[0]), rtol=1e-5)
    summary = evaluate(str(run), None, episodes=1)
    assert summary["resolved_config"]["env"]["u_max"] == 10000.0


def test_bare_zip_with_env_id(tmp_path):
    env = gym.make(RL)
    SAC("MlpPolicy", env, seed=0, device="cpu").save(tmp_path / "agent.zip")
    with pytest.raises(ConfigError, match="--env"):
        evaluate(str(tmp_path / "agent.zip"), None, episodes=1)
    summary = evaluate(str(tmp_path / "agent.zip"), None, episodes=1, env_id=RL)
    assert summary["policy"] == "agent" and np.isfinite(summary["return"]["mean"])
    policy = load_policy(str(tmp_path / "agent.zip"), env_id=RL)
    model = SAC.load(tmp_path / "agent.zip", device="cpu")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(policy.predict(obs)[0], model.predict(obs, deterministic=True)[0],
                               rtol=1e-5, atol=1e-6)


def test_zip_for_another_observation_space_is_named(tmp_path):
    ours = PROJECT_ROOT / "results" / "rl" / "best" / "QuantizedElectromechRL-v0" / "model.zip"
    (tmp_path / "nine").mkdir()
    (tmp_path / "nine" / "model.zip").write_bytes(ours.read_bytes())  # without its run files
    with pytest.raises(ConfigError, match=r"shape \(9,\).*shape \(10,\)"):
        load_policy(str(tmp_path / "nine" / "model.zip"), env_id=RL)
    PPO("MlpPolicy", gym.make(RL), device="cpu").save(tmp_path / "rl.zip")
    with pytest.raises(ConfigError, match="bounds"):  # same shape, the raw id's bounds
        load_policy(str(tmp_path / "rl.zip"), env_id=REPRO)


def test_zoo_folder_without_model_or_with_a_stateful_wrapper(tmp_path):
    run = make_zoo_run(tmp_path / "a", model=False)
    with pytest.raises(ConfigError, match=f"has no model: expected {NAME}.zip"):
        load_policy(str(run))
    run = make_zoo_run(tmp_path / "b", config={
        "env_wrapper": [{"gymnasium.wrappers.DelayObservation": {"delay": 1}}]})
    with pytest.raises(ConfigError, match="DelayObservation keeps state"):
        load_policy(str(run))
    run = make_zoo_run(tmp_path / "c", config={"frame_stack": 4})
    with pytest.raises(ConfigError, match="frame_stack"):
        load_policy(str(run))


# --- rl_zoo3 itself -----------------------------------------------------------------------
@pytest.mark.slow
def test_a_run_of_rl_zoo3_train_is_a_policy(tmp_path, monkeypatch):
    from rl_zoo3.train import train

    monkeypatch.setattr(sys, "argv", [
        "rl_zoo3.train", "--algo", "ppo", "--env", RL, "--gym-packages", "predef_env",
        "--conf-file", str(PROJECT_ROOT / "configs" / "zoo" / "ppo.yml"), "-f", str(tmp_path),
        "--seed", "0", "-n", "64", "--eval-freq", "-1", "--device", "cpu", "--num-threads", "1",
        "--verbose", "0", "--hyperparams", "n_envs:1", "n_steps:64", "batch_size:64",
        "n_epochs:1", "normalize:True"])
    train()
    run = tmp_path / "ppo" / f"{NAME}_1"
    policy = load_policy(str(run))
    assert policy.vecnormalize is not None and policy.env_id == RL
    summary = evaluate(str(run), None, episodes=2)
    assert summary["n_episodes"] == 2 and np.isfinite(summary["normalized_score"]["mean"])


def test_command_line_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    from agents.cli import main

    empty = make_zoo_run(tmp_path / "logs", model=False)
    out = tmp_path / "ev"
    assert main(["evaluate", "--policy", str(empty), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no model" in err[0] and not out.exists()
    PPO("MlpPolicy", gym.make(RL), device="cpu").save(tmp_path / "rl.zip")
    assert main(["evaluate", "--policy", str(tmp_path / "rl.zip"), "--env", REPRO,
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bounds" in err[0] and not out.exists()
    with pytest.raises(SystemExit) as exc:  # argparse's own exit, while parsing
        main(["evaluate", "--policy", str(tmp_path / "rl.zip"), "--env", "nope-v0",
              "--out", str(out)])
    assert exc.value.code == 2
    assert "argument --env: must be a registered id" in capsys.readouterr().err
    assert main(["evaluate", "--policy", str(tmp_path / "rl.zip"), "--env", RL,
                 "--episodes", "1", "--out", str(out)]) == 0
    assert (out / "summary.json").is_file()


def test_a_zip_that_is_no_model_is_named(tmp_path):
    (tmp_path / "notes.zip").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a Stable-Baselines3 model file"):
        load_policy(str(tmp_path / "notes.zip"), env_id=RL)
