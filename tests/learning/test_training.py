"""Residual wrapper identity, action rescaling, zero-initialised residual agents, and a smoke
test that trains PPO/SAC/TD3 (pure and residual) for a few hundred steps and loads them back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents import ResidualActionWrapper
from agents.experiments.rollout import run_episode
from agents.learning.residual import make_rescaled_env, rescale_action
from agents.paths import PROJECT_ROOT as ROOT
from agents.run_config import load_run_config, make_controller, make_env

RUN = ROOT / "configs" / "dawson1994.yaml"

def _env_and_controller(**env_overrides):
    cfg = load_run_config(RUN)
    env = make_env(cfg, **env_overrides)
    return cfg, env, make_controller(cfg, env)


def _zero_action_episode(wrapped, base_env, seed, x0):
    """States, u, q and infos of one episode of ``wrapped`` with a = 0 at every step."""
    obs, _ = wrapped.reset(seed=seed, options={"x0": x0})
    xs, us, qs, infos = [base_env.state.copy()], [], [], []
    done = False
    while not done:
        obs, _, term, trunc, info = wrapped.step(np.zeros(1, dtype=np.float32))
        assert wrapped.observation_space.contains(obs)
        xs.append(base_env.state.copy())
        us.append(info["u"])
        qs.append(info["q"])
        infos.append(info)
        done = term or trunc
    return np.array(xs), np.array(us), np.array(qs), infos


# --- residual wrapper ------------------------------------------------------------------------
@pytest.mark.parametrize("include_base", [False, True])
@pytest.mark.parametrize("env_overrides", [{}, {"v0_max": 24.0}], ids=["nominal", "v0_max24"])
def test_zero_residual_reproduces_analytic_controller_bit_for_bit(include_base, env_overrides):
    cfg, env, ctl = _env_and_controller(**env_overrides)
    ref = run_episode(env, ctl, seed=3, x0=cfg.x0)

    _, env2, ctl2 = _env_and_controller(**env_overrides)
    wrapped = ResidualActionWrapper(env2, ctl2, scale=5000.0, include_base_action_in_obs=include_base)
    x, u, q, infos = _zero_action_episode(wrapped, env2, seed=3, x0=cfg.x0)

    assert len(u) == len(ref.u) == env.n_steps  # the whole 40 s episode
    np.testing.assert_array_equal(x, ref.x)
    np.testing.assert_array_equal(u, ref.u)
    np.testing.assert_array_equal(q, ref.q)
    assert infos[-1]["quantizer_switches"] == ref.quantizer_switches
    assert all(i["u_residual"] == 0.0 and i["u_total"] == i["u_base"] for i in infos)
    if env_overrides:  # the analytic peaks are cut by the voltage limit: the clipping is the env's
        assert ref.clipped_steps > 0 and np.max(np.abs(u)) == pytest.approx(env.u_max, rel=1e-6)


def test_residual_wrapper_spaces_info_and_base_calls():
    cfg, env, ctl = _env_and_controller(t_final=0.5, predefined_time=0.5)
    calls, etas = [], []
    predict = ctl.predict

    def counting_predict(obs, **kw):
        calls.append(np.array(obs))
        etas.append(ctl.eta_hat.copy())
        return predict(obs, **kw)

    ctl.predict = counting_predict
    w = ResidualActionWrapper(env, ctl, scale=100.0, include_base_action_in_obs=True)
    assert w.action_space.low.tolist() == [-1.0] and w.action_space.high.tolist() == [1.0]
    assert w.observation_space.shape == (env.observation_space.shape[0] + 1,)
    obs, _ = w.reset(seed=0)
    u_base_0 = float(ctl.last_diagnostics["u"])
    assert len(calls) == 1  # the base action of the first observation, for the agent to see
    assert obs[-1] == pytest.approx(np.clip(u_base_0, -env.u_max, env.u_max) / 1e3, rel=1e-6)
    np.testing.assert_array_equal(obs[:-1], calls[0])  # the base saw the raw observation
    obs, _, _, _, info = w.step(np.array([0.5], dtype=np.float32))
    assert len(calls) == 2  # one predict per observation
    assert info["u_base"] == pytest.approx(u_base_0)
    assert info["u_residual"] == 50.0 and info["u_total"] == pytest.approx(u_base_0 + 50.0)
    assert info["u"] == pytest.approx(info["u_total"])
    _, _, _, _, info = w.step(np.array([7.0], dtype=np.float32))  # a is clipped to [-1, 1]
    assert info["u_residual"] == 100.0
    # the base policy is reset on reset: its first predict of the new episode sees eta_hat0
    ctl.eta_hat = ctl.eta_hat + 1.0
    w.reset(seed=1)
    assert len(calls) == 4
    np.testing.assert_array_equal(etas[-1], ctl.eta_hat0)


def test_residual_wrapper_rejects_normalised_observations():
    cfg, env, ctl = _env_and_controller(normalize_obs=True)
    with pytest.raises(ValueError, match="raw observations"):
        ResidualActionWrapper(env, ctl, scale=1.0)


def test_rescaled_env_maps_unit_interval_to_u_limit():
    _, env, _ = _env_and_controller()
    w = make_rescaled_env(env, u_limit=2000.0)
    assert w.action_space.low.tolist() == [-1.0] and w.action_space.high.tolist() == [1.0]
    assert w.get_wrapper_attr("u_limit") == 2000.0
    w.reset(seed=0)
    for a, want in [(1.0, 2000.0), (-1.0, -2000.0), (0.25, 500.0), (3.0, 2000.0)]:
        _, _, _, _, info = w.step(np.array([a], dtype=np.float32))
        assert info["u"] == pytest.approx(want, rel=1e-6)
        assert info["u"] == float(rescale_action(np.array([a]), 2000.0)[0])
    # u_limit is capped at the environment's own bound (v0_max)
    _, env24, _ = _env_and_controller(v0_max=24.0)
    assert make_rescaled_env(env24, 1e9).get_wrapper_attr("u_limit") == pytest.approx(env24.u_max)


# --- zero-initialised residual agents --------------------------------------------------------
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_residual_agent_initial_action_is_exactly_zero(algo):
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.learning.config import load_train_config
    from agents.learning.envs import build_env
    from agents.learning.model import check_zero_initial_action, make_model

    cfg = load_train_config(algo, overrides={"env_overrides": {"t_final": 1.0, "predefined_time": 1.0},
                                             "hyperparams.policy_kwargs.net_arch": [16, 16],
                                             "hyperparams.batch_size": 64})
    venv = VecNormalize(DummyVecEnv([lambda: build_env(cfg, residual=True)]))
    model = make_model(cfg, True, venv, seed=1)
    assert check_zero_initial_action(model, n=512, seed=2) == 0.0
    # not an artefact of the check: a pure agent's initial actions are not all zero
    pure = make_model(cfg, False, VecNormalize(DummyVecEnv([lambda: build_env(cfg, residual=False)])))
    assert check_zero_initial_action(pure) > 0.0
    if algo == "sac":  # small initial exploration: std = exp(log_std_init)
        import torch

        obs = torch.zeros((4, *model.observation_space.shape))
        _, log_std, _ = model.policy.actor.get_action_dist_params(obs)
        np.testing.assert_allclose(log_std.detach().numpy(), cfg.residual.log_std_init)


# --- smoke: train, save, load back through load_policy_dir ------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("residual", [False, True], ids=["scratch", "residual"])
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_train_smoke_and_load_policy_dir(algo, residual, tmp_path, tiny):
    from agents.learning.loader import load_policy_dir
    from agents.learning.training import train
    from agents.policy import Policy

    out = tmp_path / f"{algo}_{'res' if residual else 'scratch'}"
    summary = train(algo, residual=residual, timesteps=tiny.steps[algo], seed=0, out=out,
                    overrides=tiny(algo), progress_bar=False)
    assert summary["timesteps"] >= tiny.steps[algo]
    for name in ("model.zip", "vecnormalize.pkl", "resolved_config.yaml", "train_summary.json",
                 "evaluations.npz", "best_model.zip", "vecnormalize_best.pkl"):
        assert (out / name).is_file(), name
    assert list((out / "checkpoints").glob("*.zip"))
    assert json.loads((out / "train_summary.json").read_text())["seed"] == 0
    if residual:
        assert summary["initial_max_abs_action"] == 0.0

    cfg, env, _ = _env_and_controller(t_final=0.3, predefined_time=0.3)
    policy = load_policy_dir(out, env)
    assert isinstance(policy, Policy)
    traj = run_episode(env, policy, seed=5)
    assert np.all(np.isfinite(traj.u)) and len(traj.u) == env.n_steps
    # batched raw observations (the Monte Carlo harness)
    obs = np.stack([env.reset(seed=s)[0] for s in range(3)])
    policy.reset()
    action, _ = policy.predict(obs)
    assert action.shape == (3, 1) and action.dtype == np.float32
    if not residual:
        u_limit = policy.u_limit
        assert np.all(np.abs(action) <= u_limit)
    best = load_policy_dir(out, env, which="best")
    best.reset()
    assert best.predict(obs[0])[0].shape == (1,)


@pytest.mark.slow
def test_frozen_residual_agent_is_the_analytic_controller_after_loading(tmp_path, tiny):
    """Actor held for the whole run (warm-up > timesteps): the saved agent, normalisation and
    all, still acts exactly as the analytic controller over a full 40 s episode."""
    from agents.learning.loader import load_policy_dir
    from agents.learning.training import train

    out = tmp_path / "sac_frozen"
    train("sac", residual=True, timesteps=150, seed=1, out=out, progress_bar=False,
          overrides=tiny("sac", **{"residual.warmup_steps": 10_000}))
    cfg, env, ctl = _env_and_controller()
    ref = run_episode(env, ctl, seed=7, x0=cfg.x0)
    _, env2, _ = _env_and_controller()
    got = run_episode(env2, load_policy_dir(out, env2), seed=7, x0=cfg.x0)
    np.testing.assert_array_equal(got.u, ref.u)
    np.testing.assert_array_equal(got.x, ref.x)
    np.testing.assert_array_equal(got.eta_hat, ref.eta_hat)


def test_checkpoints_are_pruned_to_the_newest_checkpoint_keep(tmp_path, tiny):
    from agents.learning.checkpoints import latest_checkpoint
    from agents.learning.training import train

    for keep, expect in ((2, 2), (0, 4)):
        out = tmp_path / f"keep{keep}"
        train("sac", residual=False, timesteps=200, seed=0, out=out, progress_bar=False,
              overrides=tiny("sac", checkpoint_freq=50, checkpoint_keep=keep))
        zips = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"))
        buffers = sorted((out / "checkpoints").glob("rl_model_replay_buffer_*_steps.pkl"))
        assert len(zips) == len(buffers) == expect  # 4 envs: saves at 48, 96, 144, 192 steps
        steps = sorted(int(z.name.split("_")[2]) for z in zips)
        assert steps == [48, 96, 144, 192][-expect:]
        assert latest_checkpoint(out).steps == 192


def test_bad_checkpoint_keep_is_named():
    from agents.learning.config import load_train_config
    from predef_env.config import ConfigError

    with pytest.raises(ConfigError, match="checkpoint_keep must be an integer"):
        load_train_config("ppo", overrides={"checkpoint_keep": 1.5})


def test_init_from_fine_tunes_a_finished_run(tmp_path, tiny):
    """init_from starts from a run's weights and observation statistics: with a 1e-30 learning
    rate the fine-tuned networks equal the run's, and its VecNormalize counts carry on."""
    import pickle

    import torch
    from stable_baselines3 import PPO

    from agents.learning.training import train
    from predef_env.config import ConfigError

    first = tmp_path / "first"
    train("ppo", timesteps=256, seed=0, out=first, progress_bar=False, overrides=tiny("ppo"))
    second = tmp_path / "second"
    train("ppo", timesteps=256, seed=1, out=second, progress_bar=False, overrides=tiny(
        "ppo", **{"init_from.run": str(first), "init_from.which": "final",
                  "hyperparams.learning_rate": 1e-30}))
    a = PPO.load(first / "model.zip").policy.state_dict()
    b = PPO.load(second / "model.zip").policy.state_dict()
    assert a.keys() == b.keys() and all(torch.allclose(a[k], b[k], rtol=0, atol=1e-20) for k in a)
    fresh = tmp_path / "fresh"
    train("ppo", timesteps=256, seed=1, out=fresh, progress_bar=False,
          overrides=tiny("ppo", **{"hyperparams.learning_rate": 1e-30}))
    c = PPO.load(fresh / "model.zip").policy.state_dict()
    # seed 1 from scratch gives other weights
    assert not all(torch.allclose(a[k], c[k], rtol=0, atol=1e-20) for k in a)
    import yaml

    saved = yaml.safe_load((second / "resolved_config.yaml").read_text())["init_from"]
    assert saved["which"] == "final" and Path(saved["run"]).name == "first"
    counts = [pickle.loads((d / "vecnormalize.pkl").read_bytes()).obs_rms.count for d in (first, second)]
    assert counts[1] > counts[0] + 200  # the run's statistics, updated by the new steps

    bad = {"init_from.run": str(first)}
    with pytest.raises(ConfigError, match="from-scratch run; this one is ppo residual"):
        train("ppo", residual=True, timesteps=64, out=tmp_path / "r", progress_bar=False,
              overrides=tiny("ppo", **bad, **{"init_from.which": "final"}))
    with pytest.raises(ConfigError, match="init_from.which must be 'best' or 'final'"):
        train("ppo", timesteps=64, out=tmp_path / "w", progress_bar=False,
              overrides=tiny("ppo", **bad, **{"init_from.which": "last"}))
    with pytest.raises(ConfigError, match="has no model.zip"):
        train("ppo", timesteps=64, out=tmp_path / "m", progress_bar=False,
              overrides=tiny("ppo", **{"init_from.run": str(tmp_path), "init_from.which": "final"}))


def test_a_run_inside_the_project_records_no_machine_path_in_its_model_files(tiny):
    """``--out`` given absolute inside the project (as ``predef sweep`` passes it): every zip
    the run writes (model, best model, checkpoints) records its TensorBoard folder
    project-relative, and the logs still go there."""
    import shutil
    import tempfile
    import zipfile

    from agents.learning.training import train

    (ROOT / "runs").mkdir(exist_ok=True)
    out = Path(tempfile.mkdtemp(prefix="test-portable-", dir=ROOT / "runs"))  # runs/ is ignored
    try:
        train("sac", residual=False, timesteps=100, seed=0, out=out, progress_bar=False,
              overrides=tiny("sac", checkpoint_freq=50))
        zips = [out / "model.zip", out / "best_model.zip", *(out / "checkpoints").glob("*.zip")]
        assert len(zips) >= 3
        for z in zips:
            data = json.loads(zipfile.ZipFile(z).read("data"))
            assert data["tensorboard_log"] == (out / "tb").relative_to(ROOT).as_posix(), z
            assert str(ROOT) not in zipfile.ZipFile(z).read("data").decode(), z
        assert list((out / "tb").rglob("events.out.tfevents.*"))
    finally:
        shutil.rmtree(out)
