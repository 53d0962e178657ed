"""Training on the batched vector env (agents/learning/vec_envs.py) and batched evaluation.

* the vector wrappers reproduce the single-env stack row by row (residual with a = 0, across
  an autoreset; rescaled actions; selected observations);
* a trained agent evaluated in one vector env (one batched predict per step) gives the rows
  of the per-episode path to 1e-9, and ``evaluate`` needs no run config for a model dir;
* the EvalCallback's fast evaluation (numpy actor, all episodes at once) gives SB3's
  ``evaluate_policy`` results to 1e-9 with the same float64 actor, and to float32 rounding
  with SB3's own ``predict``;
* Ctrl-C during ``predef train`` saves the last checkpoint and says where;
* ``--backend sbx`` when sbx-rl (the optional extra ``sbx``) is installed.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from agents.learning.config import load_train_config
from agents.learning.envs import build_env
from agents.paths import PROJECT_ROOT as ROOT

SHORT = {"env_overrides": {"t_final": 1.0, "predefined_time": 0.5}}


def _vec_and_single(residual: bool, n: int = 3):
    from agents.learning.vec_envs import build_vec_env

    cfg = load_train_config("ppo", overrides=SHORT)
    venv = build_vec_env(cfg, residual, n)
    singles = [build_env(cfg, residual) for _ in range(n)]
    return venv, singles


@pytest.mark.parametrize("residual", [True, False], ids=["residual", "scratch"])
def test_vector_stack_matches_single_env_stack_row_by_row(residual):
    """Same seeds and actions: the vector stack's observations, rewards and dones are those
    of n single-env stacks, through an episode end (row resets, base controller re-armed)."""
    n, seed = 3, 11
    venv, singles = _vec_and_single(residual, n)
    venv.seed(seed)
    obs = venv.reset()
    single_obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_allclose(obs, np.stack(single_obs), rtol=1e-6, atol=1e-6)
    rng = np.random.default_rng(0)
    steps = singles[0].unwrapped.n_steps + 30  # past the first episode end
    for _ in range(steps):
        a = (rng.uniform(-0.3, 0.3, (n, 1)) if not residual else np.zeros((n, 1))).astype(np.float32)
        obs, reward, done, infos = venv.step(a)
        for i, env in enumerate(singles):
            o, r, term, trunc, _ = env.step(a[i])
            assert done[i] == (term or trunc)
            if term or trunc:
                np.testing.assert_allclose(infos[i]["terminal_observation"], o, rtol=1e-6, atol=1e-6)
                o, _ = env.reset()
            np.testing.assert_allclose(obs[i], o, rtol=1e-6, atol=1e-6)
            assert reward[i] == pytest.approx(r, rel=1e-6, abs=1e-9)
    assert venv.observation_space == singles[0].observation_space


# --- the EvalCallback's evaluation = SB3's evaluate_policy ------------------------------------
def _eval_setup(algo: str, residual: bool, tiny):
    """An untrained model with perturbed weights (actions far from 0) and its evaluation VecEnv
    (3 rows, held-out seeds, VecNormalize with non-trivial statistics)."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learning.callbacks import BatchedEvalCallback
    from agents.learning.model import make_model
    from agents.learning.vec_envs import VecFixedSeeds, build_vec_env

    cfg = load_train_config(algo, overrides={**SHORT, **tiny(algo)})
    venv = VecNormalize(build_vec_env(cfg, residual, 2), gamma=0.99)
    model = make_model(cfg, residual, venv, 0, None, 0)
    with torch.no_grad():
        gen = torch.Generator().manual_seed(0)
        for p in model.policy.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=gen))
    ev = VecNormalize(VecFixedSeeds(build_vec_env(cfg, residual, 3, evaluation=True), [7, 8, 11]),
                      training=False, norm_reward=False, gamma=0.99)
    ev.obs_rms.mean = np.linspace(-0.1, 0.1, ev.observation_space.shape[0])
    ev.obs_rms.var = np.linspace(0.5, 2.0, ev.observation_space.shape[0])
    callback = BatchedEvalCallback(ev, n_eval_episodes=3, deterministic=True, warn=False)
    callback.init_callback(model)
    return model, ev, callback


@pytest.mark.parametrize(("algo", "residual"), [("ppo", False), ("ppo", True), ("sac", False),
                                                ("td3", False)])
def test_fast_eval_callback_equals_evaluate_policy(algo, residual, tiny):
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.learning.loader import _torch_actor, deterministic_actor

    model, ev, callback = _eval_setup(algo, residual, tiny)
    actor = callback._actor()
    assert actor is not None
    fast_r, fast_l = callback.evaluate(actor)

    class TorchFloat64:  # SB3's predict with the float64 torch modules
        def __init__(self):
            pol = model.policy
            if hasattr(pol, "action_net"):
                parts = [pol.pi_features_extractor, pol.mlp_extractor.policy_net, pol.action_net]
            elif hasattr(pol.actor, "latent_pi"):  # SAC: tanh of the mean
                parts = [pol.actor.features_extractor, pol.actor.latent_pi, pol.actor.mu]
            else:
                parts = [pol.actor.features_extractor, pol.actor.mu]
            self.act = _torch_actor(parts, squash=algo == "sac")

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            a = self.act(obs)
            if model.policy.squash_output:
                return model.policy.unscale_action(a), state
            return np.clip(a, ev.action_space.low, ev.action_space.high), state

    ref_r, ref_l = evaluate_policy(TorchFloat64(), ev, n_eval_episodes=3, deterministic=True,
                                   return_episode_rewards=True)
    assert fast_l == ref_l and len(fast_r) == 3
    np.testing.assert_allclose(fast_r, ref_r, rtol=1e-9, atol=1e-9)
    sb3_r, sb3_l = evaluate_policy(model, ev, n_eval_episodes=3, deterministic=True,
                                   return_episode_rewards=True)  # float32 predict
    assert fast_l == sb3_l
    np.testing.assert_allclose(fast_r, sb3_r, rtol=1e-5)
    assert len(set(np.round(fast_r, 3))) == 3  # three different episodes
    # the numpy actor is the float64 torch one
    obs = ev.reset()
    np.testing.assert_allclose(deterministic_actor(model)(obs), TorchFloat64().act(obs),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("include_base", [False, True], ids=["scratch", "residual_base_in_obs"])
def test_step_maps_step_as_the_stack(include_base):
    """step_maps' step (no per-row infos) gives the stack's observations, rewards and dones
    exactly, through episode ends; stacks it does not know are stepped as they are (None)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.learning.vec_envs import VecFixedSeeds, build_vec_env, step_maps

    residual = include_base
    over = {**SHORT, "residual.include_base_action_in_obs": include_base}
    cfg = load_train_config("ppo", overrides=over)

    def stack():
        ev = VecNormalize(VecFixedSeeds(build_vec_env(cfg, residual, 3, evaluation=True), [7, 8, 11]),
                          training=False, norm_reward=False)
        ev.obs_rms.mean = np.linspace(-0.1, 0.1, ev.observation_space.shape[0])
        ev.obs_rms.var = np.linspace(0.5, 2.0, ev.observation_space.shape[0])
        return ev

    ref, fast = stack(), stack()
    maps = step_maps(fast)
    assert maps is not None and maps.monitored
    np.testing.assert_array_equal(ref.reset(), fast.reset())
    rng = np.random.default_rng(0)
    n_done = 0
    for _ in range(2 * ref.get_attr("n_steps")[0] + 5):  # two episodes per row and more
        a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        obs, reward, done, _ = ref.step(a)
        obs_f, reward_f, done_f = maps.step(a)
        np.testing.assert_array_equal(obs_f, obs)
        np.testing.assert_array_equal(reward_f, reward)
        np.testing.assert_array_equal(done_f, done)
        n_done += int(done.sum())
    assert n_done >= 6
    training = VecNormalize(build_vec_env(cfg, residual, 2))  # updates statistics per step
    assert step_maps(training) is None


@pytest.mark.parametrize(("algo", "residual"), [("ppo", False), ("ppo", True), ("sac", False),
                                                ("td3", True)])
def test_saved_actor_is_the_models_actor(algo, residual, tmp_path, tiny):
    """The actor rebuilt from model.zip's weights (load_policy_dir: no model, no optimiser)
    gives the model's deterministic actions exactly."""
    from agents.learning.loader import deterministic_actor, saved_actor

    model, ev, _ = _eval_setup(algo, residual, tiny)
    model.save(tmp_path / "model.zip")
    obs = np.random.default_rng(1).normal(size=(7, ev.observation_space.shape[0])).astype(np.float32)
    actor = saved_actor(tmp_path / "model.zip")
    assert actor is not None
    np.testing.assert_array_equal(actor(obs), deterministic_actor(model)(obs))


# --- trained agents: batched evaluation = per-episode evaluation ------------------------------
@pytest.fixture(scope="module")
def trained(tmp_path_factory, tiny):
    """A residual PPO agent and a from-scratch SAC agent, tiny budgets (vector training path)."""
    from agents.learning.training import train

    out = {}
    for algo, residual in (("ppo", True), ("sac", False)):
        d = tmp_path_factory.mktemp(f"{algo}_{residual}")
        summary = train(algo, residual=residual, timesteps=tiny.steps[algo], seed=0, out=d,
                        overrides=tiny(algo), progress_bar=False)
        assert summary["n_envs"] == load_train_config(algo, overrides=tiny(algo)).n_envs
        out[algo] = d
    return out


def _assert_rows_equal(rows_a, rows_b):
    assert len(rows_a) == len(rows_b)
    for a, b in zip(rows_a, rows_b):
        assert a.keys() == b.keys()
        for key in a:
            va, vb = float(a[key]), float(b[key])
            if math.isfinite(va):
                assert vb == pytest.approx(va, rel=1e-9, abs=1e-9), key
            else:
                assert va == vb, key


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_batched_evaluation_equals_per_episode(trained, algo):
    from agents.experiments.evaluate import default_run_config, evaluate_episodes

    run, path = default_run_config(None, [str(trained[algo])])
    _, per_episode, _ = evaluate_episodes(str(trained[algo]), run, 6, 3, False, path, False, False)
    _, batched, _ = evaluate_episodes(str(trained[algo]), run, 6, 3, False, path, False, True)
    _assert_rows_equal(per_episode, batched)
    assert len({r["seed"] for r in batched}) == 6
    # the model itself is loaded only for stochastic actions
    from agents.learning.loader import load_policy_dir

    policy = load_policy_dir(trained[algo])
    obs = np.zeros((2, policy.obs_dim), dtype=np.float32)
    det, _ = policy.predict(obs)
    assert not hasattr(policy._model, "predict")
    sto, _ = policy.predict(obs, deterministic=False)
    assert hasattr(policy._model, "predict") and sto.shape == det.shape == (2, 1)


@pytest.mark.slow
def test_evaluate_and_compare_need_no_config_for_a_model_dir(trained, tmp_path):
    from agents.cli import main

    d = str(trained["ppo"])
    assert main(["evaluate", "--policy", d, "--episodes", "3", "--out", str(tmp_path / "ev")]) == 0
    assert (tmp_path / "ev" / "summary.json").is_file()
    assert main(["compare", "--policies", f"agent={d}", "analytic", "--episodes", "2",
                 "--out", str(tmp_path / "cmp")]) == 0
    assert (tmp_path / "cmp" / "table.md").is_file()
    assert main(["montecarlo", "--policy", d, "--n", "4", "--no-plots",
                 "--out", str(tmp_path / "mc")]) == 0


@pytest.mark.slow
def test_batched_montecarlo_matches_per_episode_runs(trained):
    """run_batch (montecarlo's loop) with a learned policy: the error trace of each row is
    that of a per-episode run from the same start state."""
    from agents.experiments.batch import run_batch
    from agents.experiments.evaluate import default_run_config
    from agents.experiments.rollout import run_episode
    from agents.learning.loader import load_policy_dir
    from agents.run_config import make_env

    run, _ = default_run_config(None, [str(trained["ppo"])])
    x0 = np.array([[0.1, 0.0, 0.0], [-0.2, 0.1, 0.0], [0.05, 0.0, 0.3]])
    seeds = [5, 6, 7]
    res = run_batch(run, x0, seeds=seeds, policy_spec=str(trained["ppo"]))
    for i in range(3):
        env = make_env(run)
        traj = run_episode(env, load_policy_dir(trained["ppo"], env), seed=seeds[i], x0=x0[i])
        np.testing.assert_allclose(res.e[i, :len(traj.e) - 1], traj.e[1:], rtol=1e-9, atol=1e-9)


# --- Ctrl-C --------------------------------------------------------------------------------
@pytest.mark.slow
def test_ctrl_c_saves_the_last_checkpoint_and_says_where(tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-c", "import sys; from agents.cli import main; sys.exit(main(sys.argv[1:]))",
            "train", "--algo", "sac", "--timesteps", "1000000", "--out", str(out), "--no-progress-bar",
            "--set", "hyperparams.learning_starts=50", "--set", "hyperparams.policy_kwargs.net_arch=[8,8]",
            "--set", "hyperparams.batch_size=32", "--set", "eval.freq=1000000"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.time() + 120
    while not (out / "resolved_config.yaml").is_file() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(3.0)  # inside model.learn
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    saved = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"))
    assert saved, err
    assert str(saved[-1]) in err and "interrupted" in err
    from agents.learning.checkpoints import latest_checkpoint

    ckpt = latest_checkpoint(out)
    assert ckpt is not None and ckpt.model == saved[-1] and ckpt.vecnormalize is not None


# --- optional backend -------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_sbx_backend_trains_and_loads(algo, tmp_path, tiny):
    pytest.importorskip("sbx", reason="sbx-rl is the optional extra 'sbx' (pip install predef-env[sbx])")
    from agents.learning.loader import load_policy_dir
    from agents.learning.training import train

    summary = train(algo, residual=False, timesteps=tiny.steps[algo], seed=0, out=tmp_path,
                    overrides=tiny(algo), progress_bar=False, backend="sbx")
    assert summary["backend"] == "sbx" and summary["timesteps"] >= tiny.steps[algo]
    policy = load_policy_dir(tmp_path)
    obs = np.zeros((2, policy.obs_dim), dtype=np.float32)
    action, _ = policy.predict(obs)
    assert action.shape == (2, 1) and np.all(np.isfinite(action))
