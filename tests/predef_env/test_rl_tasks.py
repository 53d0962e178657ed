"""The RL-ready ids (predef_env.tasks): registration, spaces, checkers, vector env, scores."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import predef_env
from predef_env import QuantizedElectromechEnv, normalized_score
from predef_env.config import ConfigError
from predef_env.env_config import EnvConfig
from predef_env.tasks import RL_ENV_ID, RL_ROBUST_ENV_ID, TASKS, reference_returns

RL_IDS = [RL_ENV_ID, RL_ROBUST_ENV_ID]


def test_reproduction_id_keeps_its_defaults():
    spec = gym.spec(predef_env.ENV_ID)
    assert spec.kwargs == {} and spec.max_episode_steps == 4000
    env = gym.make(predef_env.ENV_ID).unwrapped
    assert env.config == EnvConfig()
    assert env.action_space.high[0] == np.float32(1e6)


@pytest.mark.parametrize("env_id", RL_IDS)
def test_rl_ids_are_settings_of_the_one_class(env_id):
    spec = gym.spec(env_id)
    assert spec.entry_point == "predef_env.env:QuantizedElectromechEnv"
    assert spec.vector_entry_point == "predef_env.vector:QuantizedElectromechVectorEnv"
    env = gym.make(env_id)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    base = env.unwrapped
    assert base.config.plant == "dawson1994" and base.config.constraint_mode == "terminate"
    assert base.n_steps == 4000 and base.u_max == pytest.approx(24.0 / (0.0642 * 0.025), rel=1e-3)
    assert np.all(env.observation_space.high <= 14.0)  # O(1) scales


@pytest.mark.parametrize("env_id", RL_IDS)
def test_both_checkers_pass_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped)
        sb3_check_env(gym.make(env_id), warn=True)


@pytest.mark.parametrize("env_id", RL_IDS)
@pytest.mark.parametrize("policy", ["random", "zero", "bang"])
def test_observations_stay_in_the_box_and_rewards_are_order_one(env_id, policy):
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    for seed in range(1):
        obs, _ = env.reset(seed=seed)
        assert env.observation_space.contains(obs)
        for k in range(4000):
            if policy == "random":
                a = rng.uniform(-1, 1, 1)
            elif policy == "zero":
                a = np.zeros(1)
            else:  # full supply, reversing every 0.5 s: drives the current limit
                a = np.array([1.0 if (k // 50) % 2 == 0 else -1.0])
            obs, r, term, trunc, info = env.step(a.astype(np.float32))
            assert env.observation_space.contains(obs), (k, obs)
            if term or trunc:
                break
            assert -1.2 <= r <= 0.1 + 1e-12
        if term:
            assert info["constraint_violated"] or info["diverged"]
            assert r < -100


def test_robust_id_redraws_plant_reference_and_disturbance_per_episode():
    env = gym.make(RL_ROBUST_ENV_ID).unwrapped
    draws = []
    for seed in range(12):
        env.reset(seed=seed)
        p = env.plant.params
        draws.append((p.M, env.reference.kind, env._dist_phase, env._u_per_a * p.M * p.L))
    Ms, kinds, phases, supply = zip(*draws)
    assert len(set(Ms)) == 12 and len(set(phases)) == 12
    assert set(kinds) == {"sine", "multisine", "step"}
    # the action is a fraction of the supply of the true plant: u = a 24 V / (M L)
    np.testing.assert_allclose(supply, 24.0)
    # measurement noise: the observed x differs from the state
    obs, _ = env.reset(seed=0)
    assert not np.allclose(obs[:3] * env.obs_scale[:3], env.state, rtol=0, atol=1e-6)


@pytest.mark.parametrize("env_id", RL_IDS)
def test_make_vec_matches_single_envs(env_id):
    n = 3
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=[0, 1, 2])
    envs = [gym.make(env_id) for _ in range(n)]
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(e.reset(seed=i)[0], obs[i])
    rng = np.random.default_rng(1)
    for _ in range(100):
        a = rng.uniform(-0.5, 0.5, (n, 1)).astype(np.float32)
        vobs, vr, vterm, _, _ = venv.step(a)
        for i, e in enumerate(envs):
            o, r, term, _, _ = e.step(a[i])
            np.testing.assert_allclose(o, vobs[i], atol=1e-6)
            assert r == pytest.approx(vr[i]) and term == vterm[i]


def _plugging(k: int) -> float:
    """Full voltage for 0.3 s, then reversed: the back-EMF adds to the supply, I >> 4.8 A."""
    return 1.0 if k < 30 else -1.0


def _returns(env, policy, seeds):
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        total, k, done, ended = 0.0, 0, False, False
        while not done:
            _, r, term, trunc, info = env.step(np.array([policy(k)], np.float32))
            total, k, done = total + r, k + 1, term or trunc
            ended = term and (info["constraint_violated"] or info["diverged"])
        out.append((total, k, ended))
    return out


@pytest.mark.parametrize("env_id", RL_IDS)
def test_ending_early_at_the_current_limit_scores_below_the_zero_voltage_policy(env_id):
    """termination_penalty "remaining": no return is gained by ending an episode early."""
    seeds = reference_returns()["tasks"][env_id]["seeds"][:3]
    zero = _returns(gym.make(env_id), lambda k: 0.0, seeds)
    plug = _returns(gym.make(env_id), _plugging, seeds)
    for (r0, k0, _), (r, k, ended) in zip(zero, plug):
        assert k0 == 4000 and ended and k <= 40  # at the limit within 0.4 s
        assert r < r0 and normalized_score(env_id, r) < 0.0
    if env_id == RL_ENV_ID:  # the former fixed penalty made ending early pay (the loophole)
        fixed = gym.make(env_id, constraints={"termination_penalty": 110.0})
        assert all(r > r0 for (r, _, _), (r0, _, _) in zip(_returns(fixed, _plugging, seeds),
                                                           zero))
    # the vector env charges the same penalties on the same steps
    venv = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point")
    venv.reset(seed=seeds)
    totals, done = np.zeros(len(seeds)), np.zeros(len(seeds), dtype=bool)
    for k in range(max(k for _, k, _ in plug)):
        _, vr, vterm, vtrunc, _ = venv.step(np.full((len(seeds), 1), _plugging(k), np.float32))
        totals += np.where(done, 0.0, vr)
        done |= vterm | vtrunc
    assert done.all()
    np.testing.assert_allclose(totals, [r for r, _, _ in plug], rtol=1e-12)


def test_help_shows_the_spaces_and_rewards_per_id():
    doc = QuantizedElectromechEnv.__doc__
    for text in ("QuantizedElec", "tromechRL-v0", "Robust-v0", "Box(-1, 1, (1,))", "24 V",
                 "constraint_mode", "dead_time_steps"):
        assert text in doc


def test_tasks_table_matches_registry():
    for env_id, kwargs in TASKS.items():
        assert gym.spec(env_id).kwargs == kwargs


def test_normalized_score_maps_the_reference_returns_to_0_and_100():
    table = reference_returns()
    assert set(table["tasks"]) == set(RL_IDS)
    for env_id, ref in table["tasks"].items():
        assert normalized_score(env_id, ref["zero"]["mean_return"]) == pytest.approx(0.0)
        assert normalized_score(env_id, ref["oracle"]["mean_return"]) == pytest.approx(100.0)
        assert len(ref["seeds"]) == ref["episodes"]
    with pytest.raises(ConfigError, match="env_id"):
        normalized_score(predef_env.ENV_ID, 0.0)


def test_stored_zero_policy_returns_reproduce():
    """The zero-voltage rows of the data file come back exactly on the stored seeds."""
    table = reference_returns()
    for env_id, ref in table["tasks"].items():
        env = gym.make(env_id)
        returns = []
        for seed in ref["seeds"][:2]:
            env.reset(seed=seed)
            total, done = 0.0, False
            while not done:
                _, r, term, trunc, _ = env.step(np.zeros(1, np.float32))
                total += r
                done = term or trunc
            returns.append(total)
        np.testing.assert_allclose(returns, ref["zero"]["returns"][:2], rtol=1e-9)


def test_evaluate_puts_analytic_policies_on_the_rl_task_and_reports_the_score():
    from agents.experiments.evaluate import evaluate
    from agents.paths import CONFIG_DIR
    from agents.run_config import RunConfig

    ref = reference_returns()["tasks"][RL_ENV_ID]
    run = RunConfig(env_id=RL_ENV_ID, base_dir=str(CONFIG_DIR))
    oracle = evaluate(str(CONFIG_DIR / "controller" / "oracle.yaml"), run, episodes=2, seed=0)
    zero = evaluate("zero", run, episodes=2, seed=0)
    for summary, name in ((oracle, "oracle"), (zero, "zero")):
        expected = [normalized_score(RL_ENV_ID, r) for r in ref[name]["returns"][:2]]
        assert summary["normalized_score"]["mean"] == pytest.approx(np.mean(expected))
    assert oracle["return"]["mean"] > zero["return"]["mean"]


def test_task_adapter_reads_the_physical_state_and_clips_to_the_supply():
    from agents.control.task_adapter import TaskAdapter

    class Echo:  # returns x1 * 1e6 rad/s^3: far beyond the supply
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.seen = np.asarray(observation)
            return self.seen[..., :1] * 1e6, state

    env = gym.make(RL_ENV_ID)
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    adapter = TaskAdapter(Echo(), env)
    a, _ = adapter.predict(obs)
    np.testing.assert_allclose(adapter.controller.seen[:3], base.state, rtol=1e-6)
    assert a.dtype == np.float32 and a.shape == (1,) and abs(a[0]) == 1.0
    batch, _ = adapter.predict(np.stack([obs, -obs]))
    assert batch.shape == (2, 1) and batch[0, 0] == -batch[1, 0]
    with pytest.raises(ConfigError, match="env_id"):
        RunConfig = __import__("agents.run_config", fromlist=["RunConfig"]).RunConfig
        RunConfig(env_id="predef_env/Nope-v0")
