"""``export_policy``: a learned policy as an ONNX / TorchScript file that onnxruntime and
torch.jit run without this project, giving the Python policy's actions on 1,000 closed-loop
observations."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from stable_baselines3 import PPO, SAC

from agents.learning.export import closed_loop_observations, export_policy
from agents.policy import load_policy
from agents.run_config import RunConfig, make_env
from predef_env.config import ConfigError

RL = "predef_env/QuantizedElectromechRL-v0"
BEST = f"best:{RL}"
STEPS = 1000


def _closed_loop(spec: str, env_id: str | None = None):
    policy = load_policy(spec, env_id=env_id)
    env = make_env(RunConfig(env_id=policy.env_id, env=policy.env_kwargs))
    return closed_loop_observations(policy, env, STEPS)


def _onnx_actions(path, obs, u_base=None):
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feed = {"obs": obs}
    if u_base is not None:
        feed["u_base"] = u_base
    return session.run(["action"], feed)[0]


def _torch_actions(path, obs, u_base=None):
    module = torch.jit.load(str(path))
    args = [torch.from_numpy(obs)] + ([] if u_base is None else [torch.from_numpy(u_base)])
    with torch.no_grad():
        return module(*args).numpy()


RUNNERS = {"onnx": _onnx_actions, "torchscript": _torch_actions}


@pytest.mark.parametrize("fmt", ["onnx", "torchscript"])
def test_residual_best_model_exports_with_u_base_input(tmp_path, fmt):
    out = tmp_path / f"policy.{fmt}"
    summary = export_policy(BEST, out, fmt)
    assert summary["residual"] and set(summary["inputs"]) == {"obs", "u_base"}
    assert summary["max_abs_difference"] <= 1e-5 and summary["env_id"] == RL
    obs, actions, u_base = _closed_loop(BEST)
    assert obs.shape == (STEPS, 10) and u_base.shape == (STEPS, 1)
    got = RUNNERS[fmt](out, obs, u_base)
    assert got.shape == (STEPS, 1) and got.dtype == np.float32
    np.testing.assert_allclose(got, actions, rtol=0, atol=1e-5)
    assert np.ptp(actions) > 0.1  # the check covers more than one saturated value


def test_onnx_metadata_names_env_inputs_and_base_controller(tmp_path):
    export_policy(BEST, tmp_path / "p.onnx")
    model = onnx.load(tmp_path / "p.onnx")
    meta = json.loads({p.key: p.value for p in model.metadata_props}["predef.json"])
    assert meta["env_id"] == RL and meta["base_controller"]["m"] == 3
    assert "outside this file" in meta["inputs"]["u_base"]
    assert [i.name for i in model.graph.input] == ["obs", "u_base"]


def test_sb3_zip_with_tanh_actor_exports(tmp_path):
    """A bare SAC zip (tanh actor, SB3's unscaling) on gym.make(RL)'s observations."""
    SAC("MlpPolicy", gym.make(RL), seed=1, device="cpu",
        policy_kwargs={"net_arch": [32, 32]}).save(tmp_path / "sac.zip")
    summary = export_policy(str(tmp_path / "sac.zip"), tmp_path / "sac.onnx", env_id=RL)
    assert not summary["residual"] and set(summary["inputs"]) == {"obs"}
    obs, actions, u_base = _closed_loop(str(tmp_path / "sac.zip"), env_id=RL)
    assert u_base is None
    np.testing.assert_allclose(_onnx_actions(tmp_path / "sac.onnx", obs), actions, atol=1e-5)


@pytest.mark.slow
def test_from_scratch_run_exports(tmp_path, tiny):
    """A predef train run from scratch (the RescaleAction map onto +-u_limit)."""
    from agents.learning.training import train

    run = tmp_path / "ppo"
    train("ppo", timesteps=256, seed=0, out=run, progress_bar=False,
          run_config="configs/tasks/QuantizedElectromechRL-v0.yaml",
          overrides={**tiny.algo["ppo"], "eval.freq": 10_000, "eval.n_episodes": 1,
                     "env_overrides": {"t_final": 1.0}, "checkpoint_freq": 10_000})
    for fmt in ("onnx", "torchscript"):
        out = tmp_path / f"scratch.{fmt}"
        assert export_policy(str(run), out, fmt)["max_abs_difference"] <= 1e-5
        obs, actions, _ = _closed_loop(str(run))
        np.testing.assert_allclose(RUNNERS[fmt](out, obs), actions, atol=1e-5)


def test_what_cannot_be_exported_is_named_and_nothing_is_written(tmp_path):
    out = tmp_path / "sub" / "p.onnx"
    with pytest.raises(ConfigError, match="'paper' cannot be exported: it is not a trained"):
        export_policy("paper", out)
    with pytest.raises(ConfigError, match="analytic controller"):
        export_policy("oracle", out, env_id=RL)
    with pytest.raises(ConfigError, match="format must be one of"):
        export_policy(BEST, out, "tflite")
    assert not out.parent.exists()
    PPO("MlpPolicy", gym.make(RL), device="cpu").save(tmp_path / "m.zip")
    out.parent.mkdir()
    out.write_text("keep")
    with pytest.raises(ConfigError, match="--overwrite"):
        export_policy(str(tmp_path / "m.zip"), out, env_id=RL)
    assert out.read_text() == "keep" and sorted(p.name for p in out.parent.iterdir()) == ["p.onnx"]


def test_predef_export_command(tmp_path, capsys):
    from agents.cli import main

    out = tmp_path / "policy.onnx"
    assert main(["export", "--policy", BEST, "--format", "onnx", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.is_file() and "inputs obs, u_base" in text and "1000 closed-loop" in text
    bad = tmp_path / "none" / "paper.onnx"
    assert main(["export", "--policy", "paper", "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be exported" in err[0] and not bad.parent.exists()
    assert main(["export", "--policy", BEST, "--out", str(out)]) == 2  # exists
    assert "--overwrite" in capsys.readouterr().err
