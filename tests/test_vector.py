"""QuantizedElectromechVectorEnv: equivalence with single envs, autoreset, make_vec, SB3 adapter."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from predef_env import ENV_ID, QuantizedElectromechEnv, QuantizedElectromechVectorEnv
from predef_env.config import ConfigError
from predef_env.quantizer import HysteresisQuantizer
from predef_env.reference import SineReference

TOL = dict(rtol=1e-9, atol=1e-9)
SEEDS = [11, 3, 2024, 7, 0]
BACKENDS = ["arrays", "loop"]

# Short episodes so that truncation, divergence and autoreset all happen within the test.
BASE = dict(t_final=0.3, predefined_time=0.2, u_max=1e7, divergence_bound=[3.0, 300.0, 1e5])
CONFIGS = {
    "default": {},
    "features": dict(plant="dawson1994", reference="random", param_randomization=0.2,
                     measurement_noise=[1e-3, 1e-2, 0.0], normalize_obs=True,
                     load_disturbance={"bias": 0.5, "amplitude": 1.0, "omega": 2.0,
                                       "random_phase": True}),
    "no_quantizer_step_ref": dict(quantizer=None, reference={"kind": "step", "t_step": 0.1},
                                  load_disturbance={"bias": -0.3}),
    "logarithmic": dict(quantizer={"kind": "logarithmic"}, reference="multisine", x0=[0.2, 0, 0]),
}


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Mostly moderate actions; sub-env 1 is pushed hard (diverges), some get clipped."""
    a = rng.uniform(-80.0, 80.0, (n, 1))
    a[1] = 5e6 * np.sign(a[1])
    a[2] *= rng.choice([1.0, 2e5])  # sometimes beyond u_max = 1e7
    return a.astype(np.float32)


def _assert_same(out_v, out_s, mask_keys=True):
    obs_v, r_v, te_v, tr_v, info_v = out_v
    obs_s, r_s, te_s, tr_s, info_s = out_s
    np.testing.assert_allclose(obs_v, obs_s, **TOL)
    np.testing.assert_allclose(r_v, r_s, **TOL)
    np.testing.assert_array_equal(te_v, te_s)
    np.testing.assert_array_equal(tr_v, tr_s)
    _assert_same_info(info_v, info_s)


def _assert_same_info(info_v, info_s):
    assert set(info_v) == set(info_s)
    for key, value in info_s.items():
        if key == "final_obs":
            for a, b in zip(info_v[key], value):
                assert (a is None) == (b is None)
                if b is not None:
                    np.testing.assert_allclose(a, b, **TOL)
        elif key == "final_info":
            _assert_same_info(info_v[key], value)
        else:
            assert info_v[key].dtype == value.dtype, key
            np.testing.assert_allclose(info_v[key], value, **TOL, err_msg=key)


# The loop backend steps the single envs themselves: two configs suffice for it.
CASES = [(name, "arrays") for name in CONFIGS] + [("default", "loop"), ("logarithmic", "loop")]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("name, backend", CASES)
def test_matches_sync_vector_of_single_envs(name, backend, mode):
    """Step by step equal to SyncVectorEnv over single envs: obs, rewards, flags, infos."""
    kw = {**BASE, **CONFIGS[name]}
    n = len(SEEDS)
    vec = QuantizedElectromechVectorEnv(n, autoreset_mode=mode, backend=backend, **kw)
    ref = SyncVectorEnv([lambda: QuantizedElectromechEnv(**kw) for _ in range(n)],
                        autoreset_mode=mode)
    obs_v, info_v = vec.reset(seed=SEEDS)
    obs_s, info_s = ref.reset(seed=SEEDS)
    np.testing.assert_allclose(obs_v, obs_s, **TOL)
    _assert_same_info(info_v, info_s)
    rng = np.random.default_rng(5)
    ended = 0
    for _ in range(75):  # 2.5 episodes of 30 steps
        a = _actions(rng, n)
        out_v, out_s = vec.step(a), ref.step(a)
        _assert_same(out_v, out_s)
        states = np.array([e.unwrapped.state for e in ref.envs])
        np.testing.assert_allclose(vec.state, states, **TOL)
        ended += int(np.sum(out_s[2] | out_s[3]))
    assert ended >= n  # every sub-env ended at least once (truncated, or 1: diverged)
    assert vec.metadata["autoreset_mode"] is mode


@pytest.mark.parametrize("backend", BACKENDS)
def test_matches_individual_envs_with_autoreset_and_seed_list(backend):
    """NEXT_STEP by hand: the step after an ending returns the sub-env's own reset."""
    kw = dict(BASE, plant="dawson1994", reference="random")
    n = len(SEEDS)
    vec = QuantizedElectromechVectorEnv(n, backend=backend, **kw)
    singles = [QuantizedElectromechEnv(**kw) for _ in range(n)]
    obs, _ = vec.reset(seed=SEEDS)
    for i, (env, s) in enumerate(zip(singles, SEEDS)):
        np.testing.assert_allclose(obs[i], env.reset(seed=s)[0], **TOL)
    rng = np.random.default_rng(1)
    done = np.zeros(n, bool)
    saw = {"reset": False, "trunc": False, "term": False}
    for _ in range(70):
        a = _actions(rng, n)
        obs, rew, term, trunc, info = vec.step(a)
        for i, env in enumerate(singles):
            if done[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                saw["reset"] = True
            else:
                o, r, te, tr, inf = env.step(a[i])
            np.testing.assert_allclose(obs[i], o, **TOL)
            np.testing.assert_allclose(vec.state[i], env.state, **TOL)
            assert rew[i] == pytest.approx(r, rel=1e-9, abs=1e-9)
            assert (term[i], trunc[i]) == (te, tr)
            for key in ("t", "u", "q", "e", "yr", "quantizer_switches", "diverged",
                        "action_clipped"):
                assert info[key][i] == pytest.approx(inf[key], rel=1e-9, abs=1e-9), key
            saw["trunc"] |= bool(tr)
            saw["term"] |= bool(te)
        done = term | trunc
    assert all(saw.values())


class _PhaseReference(SineReference):
    """A user reference with a random reset (the vector env keeps one copy per sub-env)."""

    def reset(self, rng=None):
        self.phase = float(rng.uniform(0.0, 6.0))


@pytest.mark.parametrize("backend", BACKENDS)
def test_custom_random_reference_and_quantizer_instances(backend):
    kw = dict(BASE, reference=_PhaseReference(), quantizer=HysteresisQuantizer(0.9, 0.5))
    n = 3
    vec = QuantizedElectromechVectorEnv(n, backend=backend, **kw)
    singles = [QuantizedElectromechEnv(**copy.deepcopy(kw)) for _ in range(n)]
    obs, _ = vec.reset(seed=[1, 2, 3])
    np.testing.assert_allclose(obs, [e.reset(seed=s)[0] for e, s in zip(singles, [1, 2, 3])], **TOL)
    for _ in range(20):
        a = np.full((n, 1), 7.0)
        obs, rew, *_ = vec.step(a)
        ref = [e.step(a[0]) for e in singles]
        np.testing.assert_allclose(obs, [r[0] for r in ref], **TOL)
        np.testing.assert_allclose(rew, [r[1] for r in ref], **TOL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_int_seed_x0_options_and_reset_mask(backend):
    n = 4
    vec = QuantizedElectromechVectorEnv(n, backend=backend)
    a, _ = vec.reset(seed=5)
    b, _ = QuantizedElectromechVectorEnv(n, backend=backend).reset(seed=[5, 6, 7, 8])
    np.testing.assert_array_equal(a, b)
    obs, info = vec.reset(options={"x0": [0.1, 0.2, 0.3]})
    np.testing.assert_array_equal(vec.state, np.tile([0.1, 0.2, 0.3], (n, 1)))
    x0 = np.arange(12.0).reshape(n, 3) / 10
    vec.reset(options={"x0": x0})
    np.testing.assert_array_equal(vec.state, x0)
    assert info["t"].shape == (n,) and info["_t"].all()
    vec.step(np.zeros((n, 1)))
    mask = np.array([False, True, False, True])
    obs, info = vec.reset(seed=[None, 1, None, 2], options={"reset_mask": mask})
    np.testing.assert_array_equal(info["_t"], mask)
    np.testing.assert_array_equal(vec.t, [0.01, 0.0, 0.01, 0.0])
    single = QuantizedElectromechEnv()
    np.testing.assert_allclose(obs[3], single.reset(seed=2)[0], **TOL)
    with pytest.raises(ConfigError, match="bogus"):
        vec.reset(options={"bogus": 1})
    with pytest.raises(ConfigError, match="x0"):
        vec.reset(options={"x0": np.zeros((n + 1, 3))})


@pytest.mark.parametrize("backend", BACKENDS)
def test_disabled_mode_requires_reset_mask(backend):
    vec = QuantizedElectromechVectorEnv(2, t_final=0.02, predefined_time=0.02, autoreset_mode="disabled", backend=backend)
    vec.reset(seed=0)
    vec.step(np.zeros((2, 1)))
    _, _, _, trunc, _ = vec.step(np.zeros((2, 1)))
    assert trunc.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        vec.step(np.zeros((2, 1)))
    vec.reset(options={"reset_mask": np.array([True, True])})
    vec.step(np.zeros((2, 1)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_errors(backend):
    vec = QuantizedElectromechVectorEnv(3, backend=backend)
    with pytest.raises(gym.error.ResetNeeded):
        vec.step(np.zeros((3, 1)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        vec.step(np.array([[0.0], [np.nan], [0.0]]))
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 1)))
    with pytest.raises(ConfigError, match="num_envs"):
        QuantizedElectromechVectorEnv(0)
    with pytest.raises(ConfigError, match="bogus"):
        QuantizedElectromechVectorEnv(2, bogus=1)
    with pytest.raises(ConfigError, match="backend"):
        QuantizedElectromechVectorEnv(2, backend="gpu")


def test_backends_agree_and_auto_choice():
    """The array backend (large N) and the loop backend (N <= 8 by default) agree."""
    from predef_env.vector import LOOP_MAX_ENVS

    assert QuantizedElectromechVectorEnv(LOOP_MAX_ENVS).backend == "loop"
    assert QuantizedElectromechVectorEnv(LOOP_MAX_ENVS + 1).backend == "arrays"
    n, kw = 12, dict(BASE, reference="multisine", measurement_noise=0.01)
    a = QuantizedElectromechVectorEnv(n, backend="arrays", **kw)
    b = QuantizedElectromechVectorEnv(n, backend="loop", **kw)
    np.testing.assert_allclose(a.reset(seed=3)[0], b.reset(seed=3)[0], **TOL)
    rng = np.random.default_rng(0)
    for _ in range(40):
        act = rng.uniform(-60.0, 60.0, (n, 1))
        _assert_same(a.step(act), b.step(act))
        np.testing.assert_allclose(a.state, b.state, **TOL)


def test_make_vec_returns_vector_env_with_time_limit():
    envs = gym.make_vec(ENV_ID, num_envs=8, vectorization_mode="vector_entry_point",
                        plant="dawson1994")
    base = envs.unwrapped
    assert isinstance(base, QuantizedElectromechVectorEnv)
    assert base.num_envs == 8 and base.max_episode_steps == 4000
    assert base.config.plant == "dawson1994" and envs.spec.id == ENV_ID
    assert envs.observation_space.shape == (8, 10) and envs.action_space.shape == (8, 1)
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (8, 10) and obs.dtype == np.float32
    assert envs.observation_space.contains(obs)
    # max_episode_steps truncates as gymnasium.make's TimeLimit does.
    single = gym.make(ENV_ID, t_final=1.0, predefined_time=1.0, max_episode_steps=7)
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                       t_final=1.0, predefined_time=1.0, max_episode_steps=7)
    single.reset(seed=0)
    vec.reset(seed=0)
    for _ in range(7):
        *_, trunc_s, _ = single.step(np.zeros(1, np.float32))
        *_, trunc_v, _ = vec.step(np.zeros((2, 1), np.float32))
    assert trunc_s and trunc_v.all()


def test_sb3_adapter_terminal_observation_semantics():
    from predef_env import SB3VecEnvAdapter

    kw = dict(t_final=0.05, predefined_time=0.05)
    venv = SB3VecEnvAdapter(QuantizedElectromechVectorEnv(3, **kw))
    single = QuantizedElectromechEnv(**kw)
    venv.seed(4)
    obs = venv.reset()
    np.testing.assert_allclose(obs[1], single.reset(seed=5)[0], **TOL)
    for k in range(5):
        obs, rew, done, infos = venv.step(np.full((3, 1), 2.0, np.float32))
        o, r, te, tr, inf = single.step(np.array([2.0], np.float32))
        assert rew.dtype == np.float32 and rew[1] == pytest.approx(r, rel=1e-6)
        assert infos[1]["e"] == pytest.approx(inf["e"], rel=1e-9)
        assert infos[1]["TimeLimit.truncated"] == (tr and not te)
        if k < 4:
            assert not done.any() and "terminal_observation" not in infos[1]
            np.testing.assert_allclose(obs[1], o, **TOL)
    assert done.all() and infos[1]["TimeLimit.truncated"]
    np.testing.assert_allclose(infos[1]["terminal_observation"], o, **TOL)
    assert infos[1]["t"] == pytest.approx(0.05)  # the final step's info
    assert obs[1][single.obs_index["t_over_T"]] == 0.0  # already reset
    assert venv.reset_infos[1]["t"] == 0.0
    assert venv.get_attr("dt") == [0.01] * 3 and venv.env_is_wrapped(gym.Wrapper) == [False] * 3


@pytest.mark.parametrize("source", ["arrays", "loop", "sync_same_step", "sync_disabled"])
def test_sb3_adapter_matches_dummy_vec_env(source):
    """Against SB3's DummyVecEnv over single envs: obs, rewards, dones, infos, reset_infos."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from predef_env import SB3VecEnvAdapter

    kw = dict(BASE, reference="random")
    n = 3
    if source in BACKENDS:
        venv = QuantizedElectromechVectorEnv(n, backend=source, **kw)
    else:
        mode = AutoresetMode.SAME_STEP if source == "sync_same_step" else AutoresetMode.DISABLED
        venv = SyncVectorEnv([lambda: QuantizedElectromechEnv(**kw) for _ in range(n)],
                             autoreset_mode=mode)
    ours = SB3VecEnvAdapter(venv)
    ref = DummyVecEnv([lambda: QuantizedElectromechEnv(**kw) for _ in range(n)])
    ours.seed(21)
    ref.seed(21)
    np.testing.assert_allclose(ours.reset(), ref.reset(), **TOL)
    rng = np.random.default_rng(2)
    for _ in range(40):
        a = _actions(rng, n)
        obs, rew, done, infos = ours.step(a)
        obs_r, rew_r, done_r, infos_r = ref.step(a)
        np.testing.assert_allclose(obs, obs_r, **TOL)
        np.testing.assert_allclose(rew, rew_r, rtol=1e-6)
        np.testing.assert_array_equal(done, done_r)
        for i in range(n):
            assert set(infos[i]) == set(infos_r[i])
            for key, value in infos_r[i].items():
                np.testing.assert_allclose(infos[i][key], value, **TOL, err_msg=key)
            for key, value in ref.reset_infos[i].items():
                np.testing.assert_allclose(ours.reset_infos[i][key], value, **TOL, err_msg=key)


def test_sb3_adapter_ppo_smoke_with_vecnormalize():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from predef_env import SB3VecEnvAdapter

    venv = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", t_final=0.5,
                        predefined_time=0.5)
    env = VecNormalize(SB3VecEnvAdapter(venv, info_keys=("e",)))
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, device="cpu", seed=0)
    model.learn(256)
    assert model.num_timesteps >= 256
    assert venv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
