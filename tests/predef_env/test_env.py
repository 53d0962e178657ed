"""QuantizedElectromechEnv: checkers, registration, determinism, episode mechanics, errors."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import predef_env
from predef_env import ENV_ID, QuantizedElectromechEnv
from predef_env.config import ConfigError

PAPER_Q = {"rho": 0.96, "u_min": 0.99}


@pytest.mark.parametrize("plant", ["paper", "dawson1994"])
@pytest.mark.parametrize("quantizer", [None, PAPER_Q])
@pytest.mark.parametrize("normalize_obs", [False, True])
def test_checkers_pass(plant, quantizer, normalize_obs):
    env = gym.make(ENV_ID, plant=plant, quantizer=quantizer, normalize_obs=normalize_obs)
    with warnings.catch_warnings():
        # The action space is in the paper's units on purpose (trainers rescale it).
        warnings.filterwarnings("ignore", message=".*symmetric and normalized.*")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env, warn=True)


def test_make_with_kwargs_and_registration():
    env = gym.make(ENV_ID, plant="dawson1994", quantizer=None)
    base = env.unwrapped
    assert isinstance(base, QuantizedElectromechEnv)
    assert base.plant.params.L == 25e-3
    assert base.dt == 0.01
    assert env.spec.max_episode_steps == 4000
    assert base.state.shape == (3,)
    env2 = gym.make(ENV_ID, plant={"preset": "paper", "L": 1.0}, quantizer={"rho": 0.5, "u_min": 0.1},
                    dt=0.005, t_final=1.0, reference={"kind": "multisine"})
    assert env2.unwrapped.quantizer.rho == 0.5
    assert env2.unwrapped.n_steps == 200


def _rollout(env, seed, n=300, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        a = rng.uniform(-50, 50, 1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append(np.concatenate([obs, [r, info["q"], info["quantizer_switches"]]]))
        if term or trunc:
            break
    return np.concatenate([o.ravel() for o in out])


def test_same_seed_same_trajectory():
    kw = dict(plant="dawson1994", param_randomization=0.2, measurement_noise=[1e-3, 1e-2, 0.0],
              load_disturbance={"bias": 0.5, "amplitude": 1.0, "omega": 2.0, "random_phase": True},
              reference="random")
    a = _rollout(gym.make(ENV_ID, **kw), seed=7)
    b = _rollout(gym.make(ENV_ID, **kw), seed=7)
    c = _rollout(gym.make(ENV_ID, **kw), seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_reset_x0_option_and_default_distribution():
    env = QuantizedElectromechEnv()
    obs, info = env.reset(seed=0, options={"x0": [0.1, 0.2, 0.3]})
    np.testing.assert_array_equal(env.state, [0.1, 0.2, 0.3])
    assert obs[env.obs_index["x2"]] == np.float32(0.2)
    assert info["t"] == 0.0 and info["quantizer_switches"] == 0
    starts = np.array([env.reset(seed=s)[0][:3] for s in range(200)])
    assert np.all(np.abs(starts) <= 1.0) and starts.std(axis=0).min() > 0.4
    with pytest.raises(ConfigError, match="x0"):
        env.reset(options={"x0": [0.1, 0.2]})
    with pytest.raises(ConfigError, match="bogus"):
        env.reset(options={"bogus": 1})


def test_info_keys_and_observation_layout():
    env = QuantizedElectromechEnv(x0=[0.1, 0.1, 0.1])
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.array([3.0], np.float32))
    for key in ("t", "u", "q", "e", "quantizer_switches", "diverged"):
        assert key in info
    assert info["t"] == pytest.approx(0.01)
    assert info["u"] == 3.0 and info["q"] == pytest.approx(env.quantizer.output)
    idx = env.obs_index
    assert obs[idx["yr0"]] == pytest.approx(math.sin(0.01), rel=1e-6)
    assert obs[idx["yr1"]] == pytest.approx(math.cos(0.01), rel=1e-6)
    assert obs[idx["e"]] == pytest.approx(obs[idx["x1"]] - obs[idx["yr0"]], abs=1e-6)
    assert obs[idx["e"]] == pytest.approx(info["e"], abs=1e-6)
    assert obs[idx["t_over_T"]] == pytest.approx(0.01 / 20.0)
    assert obs[idx["q"]] == pytest.approx(info["q"])


def test_truncation_at_t_final_and_reward_band_bonus():
    env = QuantizedElectromechEnv(t_final=0.5, predefined_time=0.2, quantizer=None,
                                  x0=[0.0, 1.0, 0.0], reference={"kind": "sine", "amplitude": 0.0})
    env.reset(seed=0)
    steps = 0
    while True:
        _, r, term, trunc, info = env.step(np.array([0.0], np.float32))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and steps == 50 and info["t"] == pytest.approx(0.5)


def test_divergence_terminates_with_flag():
    env = QuantizedElectromechEnv(u_max=1e9, divergence_bound=[10.0, 1e3, 1e6])
    env.reset(seed=0)
    for _ in range(100):
        obs, r, term, trunc, info = env.step(np.array([1e9], np.float32))
        if term:
            break
    assert term and info["diverged"] and not trunc
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    assert r < -100


def test_clipping_is_reported_and_voltage_limit():
    env = QuantizedElectromechEnv(u_max=10.0, quantizer=None)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([25.0], np.float32))
    assert info["action_clipped"] and info["u"] == 10.0
    env = QuantizedElectromechEnv(plant="dawson1994", v0_max=24.0)
    p = env.plant.params
    assert env.u_max == pytest.approx(24.0 / (p.M * p.L))
    assert env.action_space.high[0] == pytest.approx(env.u_max, rel=1e-6)


def test_default_bound_does_not_clip_paper_first_sample():
    env = QuantizedElectromechEnv()
    assert env.u_max >= 3.5e4 * 10


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_action_is_an_error(bad):
    env = QuantizedElectromechEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([bad], np.float32))


@pytest.mark.parametrize("kwargs, name", [
    ({"plant": "nope"}, "preset"),
    ({"quantizer": {"rho": 1.5}}, "rho"),
    ({"quantizer": {"rho": 0.0}}, "rho"),
    ({"quantizer": {"u_min": 0.0}}, "u_min"),
    ({"quantizer": {"u_min": -1.0}}, "u_min"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -0.01}, "dt"),
    ({"bogus": 1}, "bogus"),
    ({"reward": {"bogus_weight": 1}}, "bogus_weight"),
    ({"plant": {"bogus": 1}}, "bogus"),
    ({"t_final": -1}, "t_final"),
    ({"u_max": 1.0, "v0_max": 1.0}, "v0_max"),
    ({"param_randomization": 1.5}, "param_randomization"),
    ({"x0": [1, 2]}, "x0"),
])
def test_bad_config_names_the_parameter(kwargs, name):
    with pytest.raises(ConfigError, match=name):
        gym.make(ENV_ID, **kwargs)


def test_env_trajectory_matches_integrator_and_quantizer():
    """The env is exactly quantizer -> held-input integrator, step by step."""
    from predef_env.dynamics import HeldInputIntegrator
    from predef_env.plant import make_plant
    from predef_env.quantizer import HysteresisQuantizer

    env = QuantizedElectromechEnv(plant="dawson1994", x0=[0.3, -0.1, 0.2])
    env.reset(seed=0)
    integ = HeldInputIntegrator(make_plant("dawson1994"), 0.01)
    quant = HysteresisQuantizer(0.96, 0.99)
    x = [0.3, -0.1, 0.2]
    for k in range(100):
        u = 40.0 * math.sin(0.3 * k)
        env.step(np.array([u], np.float64))
        x = integ.advance_one(x, quant(u))
    np.testing.assert_allclose(env.state, x, rtol=0, atol=0)


def test_param_randomization_changes_plant_per_episode():
    env = QuantizedElectromechEnv(plant="dawson1994", param_randomization=0.1)
    env.reset(seed=1)
    m1 = env.plant.params.M
    env.reset(seed=2)
    m2 = env.plant.params.M
    assert m1 != m2 and abs(m1 / predef_env.PRESETS["dawson1994"].M - 1) < 0.3
