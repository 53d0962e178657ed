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
    vec = QuantizedElectromechVectorEnv(2, t_final=0.02, predefined_time=0.02,
                                        autoreset_mode="disabled", backend=backend)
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


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("name, backend", [("default", "loop"), ("default", "arrays"),
                                           ("features", "arrays")])
def test_step_infos_off_gives_the_same_steps(name, backend, mode):
    """step_infos False: the same obs, rewards, flags and final_obs, and no info keys."""
    kw = {**BASE, **CONFIGS[name]}
    n = len(SEEDS)
    full = QuantizedElectromechVectorEnv(n, autoreset_mode=mode, backend=backend, **kw)
    bare = QuantizedElectromechVectorEnv(n, autoreset_mode=mode, backend=backend, **kw)
    bare.step_infos = False
    full.reset(seed=SEEDS)
    bare.reset(seed=SEEDS)
    rng = np.random.default_rng(5)
    ended = 0
    for _ in range(75):
        a = _actions(rng, n)
        *out_f, info_f = full.step(a)
        *out_b, info_b = bare.step(a)
        for x, y in zip(out_f, out_b):
            np.testing.assert_array_equal(x, y)
        assert set(info_b) == ({"final_obs", "_final_obs", "final_info", "_final_info"}
                               if "final_obs" in info_f else set())
        if "final_obs" in info_f:
            for x, y in zip(info_f["final_obs"], info_b["final_obs"]):
                assert (x is None and y is None) or np.array_equal(x, y)
            assert info_b["final_info"] == {}
        ended += int(np.sum(out_f[2] | out_f[3]))
    assert ended >= n


def test_sb3_adapter_without_info_keys_switches_step_infos_off():
    from predef_env import SB3VecEnvAdapter

    venv = QuantizedElectromechVectorEnv(3, **BASE)
    adapter = SB3VecEnvAdapter(venv, info_keys=())
    assert venv.step_infos is False
    adapter.info_keys = ("e",)  # the infos are needed again
    assert venv.step_infos is True
    adapter.seed(0)
    adapter.reset()
    _, _, _, infos = adapter.step(np.zeros((3, 1), np.float32))
    assert set(infos[0]) == {"e", "TimeLimit.truncated"}
    wrapped = gym.wrappers.vector.RecordEpisodeStatistics(QuantizedElectromechVectorEnv(3, **BASE))
    SB3VecEnvAdapter(wrapped, info_keys=())  # a wrapper may read the infos: they stay on
    assert wrapped.unwrapped.step_infos is True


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


# --- array paths of the randomised task --------------------------------------------------

RANDOMISED = dict(reference="random", param_randomization=0.3,
                  measurement_noise=[1e-3, 1e-2, 0.0],
                  load_disturbance={"bias": 0.5, "amplitude": 1.0, "omega": 2.0,
                                    "random_phase": True})


@pytest.mark.parametrize("scale", [1e-4, 0.05, 0.5, 2.0, 8.0, 60.0])
def test_expm_batch_matches_scipy(scale):
    from scipy.linalg import expm

    from predef_env.dynamics import expm_batch

    rng = np.random.default_rng(int(scale * 1e4))
    X = rng.normal(size=(40, 6, 6)) * scale / 6
    X[::3] = np.triu(X[::3])  # and some defective-looking triangular ones
    got = expm_batch(X)
    for g, x in zip(got, X):
        want = expm(x)
        assert np.abs(g - want).max() <= 1e-12 * np.abs(want).max()
    assert expm_batch(X[:0]).shape == (0, 6, 6)


@pytest.mark.parametrize("preset", ["paper", "dawson1994"])
def test_batched_etd_matrices_match_single(preset):
    from predef_env.dynamics import etd_matrices, etd_matrices_batch
    from predef_env.plant import PRESETS, ElectromechanicalPlant

    rng = np.random.default_rng(0)
    params = PRESETS[preset].scaled(rng.uniform(0.5, 1.5, (16, 10)))
    h = rng.uniform(1e-3, 1e-2, 16)
    A = np.stack([ElectromechanicalPlant(PRESETS[preset].scaled(f)).A
                  for f in rng.uniform(0.5, 1.5, (16, 10))])
    A[:8] = [ElectromechanicalPlant(PRESETS[preset]).A] * 8
    got = etd_matrices_batch(A, h)
    for i in range(16):
        want = etd_matrices(A[i], h[i])
        for key, value in want.items():
            np.testing.assert_allclose(got[key][i], value, rtol=0,
                                       atol=1e-12 * np.abs(value).max(), err_msg=key)
    assert params.M.shape == (16,)


@pytest.mark.parametrize("method", ["etdrk4", "rk4"])
@pytest.mark.parametrize("preset", ["paper", "dawson1994"])
def test_per_row_integrator_matches_each_plants_integrator(preset, method):
    """One plant per row (ragged sub-step counts) = each plant's own HeldInputIntegrator."""
    from predef_env.dynamics import HeldInputIntegrator, PerRowIntegrator
    from predef_env.plant import PRESETS, ElectromechanicalPlant

    rng = np.random.default_rng(1)
    n = 40
    factors = rng.uniform(0.6, 1.4, (n, 10))
    rows = PerRowIntegrator(n, 0.01, None, method)
    rows.set_plants(np.arange(n), PRESETS[preset].scaled(factors))
    singles = [HeldInputIntegrator(ElectromechanicalPlant(PRESETS[preset].scaled(f)), 0.01,
                                   None, method) for f in factors]
    np.testing.assert_array_equal(rows.substeps, [s.substeps for s in singles])
    if preset == "paper":
        assert len(set(rows.substeps.tolist())) > 1  # ragged: rows with an extra sub-step
    x = rng.uniform(-1.0, 1.0, (n, 3))
    q, d = rng.uniform(-50.0, 50.0, n), rng.uniform(-1.0, 1.0, n)
    for dist in (None, d):
        got = rows.advance(x, q, dist)
        want = [s.advance_one(list(xi), qi, 0.0 if dist is None else di)
                for s, xi, qi, di in zip(singles, x.tolist(), q.tolist(), d.tolist())]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # New plants for some rows only: the others keep theirs.
    rows.set_plants(np.array([0, 5]), PRESETS[preset].scaled(np.ones((2, 10))))
    nominal = HeldInputIntegrator(ElectromechanicalPlant(PRESETS[preset]), 0.01, None, method)
    got = rows.advance(x, q)
    np.testing.assert_allclose(got[[0, 5]], [nominal.advance_one(list(x[i]), q[i]) for i in (0, 5)],
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[1], singles[1].advance_one(list(x[1]), q[1]), rtol=1e-12,
                               atol=1e-12)


def test_multisine_rows_match_multisine_references():
    from predef_env.reference import MultiSineReference, RandomSmoothReference
    from predef_env.reference_rows import MultiSineRows

    ref = RandomSmoothReference(n_components=4)
    rng = np.random.default_rng(3)
    a, w, ph = (np.array(v) for v in zip(*[ref.draw(rng) for _ in range(30)]))
    rows = MultiSineRows(30, 4, 3)
    rows.set_rows(np.arange(30), a, w, ph)
    t = rng.uniform(0.0, 40.0, 30)
    got = rows.derivatives(t)
    assert got.shape == (4, 30)
    for i in range(30):
        want = MultiSineReference(a[i].tolist(), w[i].tolist(), ph[i].tolist()).derivatives(t[i], 3)
        np.testing.assert_allclose(got[:, i], want, rtol=1e-14, atol=1e-14)
    sub = np.array([2, 17])
    np.testing.assert_array_equal(rows.derivatives(t[sub], sub), got[:, sub])


def test_randomised_reset_equals_single_env_draws():
    """Many seeds: x(0), plant, reference, phase and noise of every row = the single env's."""
    n = 48
    seeds = list(range(100, 100 + n))
    kw = dict(BASE, **RANDOMISED)
    vec = QuantizedElectromechVectorEnv(n, backend="arrays", **kw)
    obs, info = vec.reset(seed=seeds)
    singles = [QuantizedElectromechEnv(**kw) for _ in range(n)]
    for i, (env, s) in enumerate(zip(singles, seeds)):
        o, inf = env.reset(seed=s)
        np.testing.assert_allclose(obs[i], o, **TOL)
        np.testing.assert_allclose(vec.state[i], env.state, **TOL)
        assert info["yr"][i] == pytest.approx(inf["yr"], rel=1e-12, abs=1e-12)
        # The row's plant is the single env's (its integrator's sub-steps and matrices).
        assert vec._row_plant(i).params == env.plant.params
    a = np.full((n, 1), 20.0)
    for _ in range(5):
        obs, rew, *_ = vec.step(a)
        for i, env in enumerate(singles):
            o, r, *_ = env.step(a[i])
            np.testing.assert_allclose(obs[i], o, **TOL)
            assert rew[i] == pytest.approx(r, rel=1e-9, abs=1e-9)


def test_randomised_reset_distribution():
    """Factors in [1-f, 1+f] with mean 1, phases in [0, 2 pi), noise N(0, std) per column."""
    n = 2000
    vec = QuantizedElectromechVectorEnv(n, **dict(BASE, **RANDOMISED))
    vec.reset(seed=7)
    f = vec._rows.factors
    assert f.shape == (n, 10) and f.min() >= 0.7 and f.max() <= 1.3
    assert abs(f.mean() - 1.0) < 0.01 and abs(f.std() - 0.3 / np.sqrt(3)) < 0.01
    assert vec._rows.phase.min() >= 0.0 and vec._rows.phase.max() < 2 * np.pi
    assert abs(vec._rows.phase.mean() - np.pi) < 0.1
    noise = np.concatenate([vec._rows.random.noise() for _ in range(20)])
    assert noise.shape == (20 * n, 3)
    np.testing.assert_array_equal(noise[:, 2], 0.0)
    np.testing.assert_allclose(noise[:, :2].std(axis=0), [1e-3, 1e-2], rtol=0.02)
    assert np.all(np.abs(noise[:, :2].mean(axis=0)) < [1e-4, 1e-3])
    yr = vec._rows.yr(np.full(n, 10))
    assert yr.shape == (4, n) and np.abs(yr[0]).max() <= 1.0


def test_randomised_task_is_deterministic_and_seeds_matter():
    kw = dict(BASE, **RANDOMISED)
    runs = []
    for seed in (3, 3, 4):
        vec = QuantizedElectromechVectorEnv(16, **kw)
        out = [vec.reset(seed=seed)[0]]
        rng = np.random.default_rng(0)
        for _ in range(70):  # more than two 30-step episodes: resets drawn in between
            out.append(vec.step(_actions(rng, 16))[0])
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.allclose(runs[0], runs[2])


@pytest.mark.parametrize("block", [4, 256])
def test_noise_blocks_and_early_resets_keep_single_env_streams(block, monkeypatch):
    """Noise drawn ahead in blocks, episodes cut short (divergence, reset() mid-episode):
    every generator still gives the single env's numbers."""
    import predef_env.randomization as randomization

    monkeypatch.setattr(randomization, "NOISE_BLOCK", block)
    kw = dict(BASE, **RANDOMISED)
    n = 5
    vec = QuantizedElectromechVectorEnv(n, backend="arrays", **kw)
    singles = [QuantizedElectromechEnv(**kw) for _ in range(n)]
    obs, _ = vec.reset(seed=SEEDS)
    ref = [e.reset(seed=s)[0] for e, s in zip(singles, SEEDS)]
    np.testing.assert_allclose(obs, ref, **TOL)
    rng = np.random.default_rng(4)
    done = np.zeros(n, bool)
    for k in range(45):
        if k == 17:  # a reset of every row mid-episode, generators kept
            obs, _ = vec.reset()
            np.testing.assert_allclose(obs, [e.reset()[0] for e in singles], **TOL)
            done[:] = False
            continue
        a = _actions(rng, n)
        obs, _, term, trunc, _ = vec.step(a)
        for i, env in enumerate(singles):
            o = env.reset()[0] if done[i] else env.step(a[i])[0]
            np.testing.assert_allclose(obs[i], o, **TOL)
        done = term | trunc


# --- the Robust RL id: switched references as arrays ---------------------------------------

def test_switched_rows_match_each_drawn_reference():
    """SwitchedRows = the drawn sine, multisine or smooth step of each row, at every order."""
    from predef_env.reference import SwitchedReference
    from predef_env.reference_rows import SwitchedRows

    ref = SwitchedReference()
    n = 90
    drawn = [ref.draw(np.random.default_rng(s)) for s in range(n)]
    assert {kind for kind, _ in drawn} == set(ref.kinds)
    rows = SwitchedRows(n, ref, 3)
    rows.set_rows(np.arange(n), drawn)
    assert [ref.kinds[i] for i in rows.kind] == [kind for kind, _ in drawn]
    t = np.random.default_rng(1).uniform(0.0, 40.0, n)
    got = rows.derivatives(t)
    assert got.shape == (4, n)
    for i, (_, r) in enumerate(drawn):
        np.testing.assert_allclose(got[:, i], r.derivatives_list(t[i], 3), rtol=1e-12, atol=1e-12)
    sub = np.array([3, 40, 77])
    np.testing.assert_array_equal(rows.derivatives(t[sub], sub), got[:, sub])
    rows.set_rows(sub, drawn[:3])  # redrawn rows take their new kind and parameters
    for j, i in enumerate(sub.tolist()):
        np.testing.assert_allclose(rows.derivatives(t[i:i + 1], np.array([i]))[:, 0],
                                   drawn[j][1].derivatives_list(t[i], 3), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seeds", [[11, 3, 2024, 7, 0, 5, 9, 42], list(range(300, 308))])
def test_robust_id_matches_single_envs_with_resets(seeds):
    """The Robust id's vector env (arrays) = single envs: switched references, randomised plants,
    noise and the disturbance phase, over autoresets (short episodes and limit terminations)."""
    from predef_env.tasks import RL_ROBUST_ENV_ID, TASKS

    kw = dict(TASKS[RL_ROBUST_ENV_ID], t_final=0.5)
    n = len(seeds)
    vec = QuantizedElectromechVectorEnv(n, backend="arrays", **kw)
    assert vec._rows.reference_kind == "switched"
    singles = [QuantizedElectromechEnv(**kw) for _ in range(n)]
    obs, info = vec.reset(seed=seeds)
    for i, (env, s) in enumerate(zip(singles, seeds)):
        o, inf = env.reset(seed=s)
        np.testing.assert_allclose(obs[i], o, **TOL)
        assert info["yr"][i] == pytest.approx(inf["yr"], rel=1e-12, abs=1e-12)
    rng = np.random.default_rng(8)
    done = np.zeros(n, bool)
    kinds, resets = set(), 0
    for _ in range(160):  # about three 50-step episodes per row
        a = rng.uniform(-1.0, 1.0, (n, 1)).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(a)
        for i, env in enumerate(singles):
            if done[i]:
                (o, inf), r, te, tr = env.reset(), 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, inf = env.step(a[i])
            kinds.add(env.reference.kind)
            np.testing.assert_allclose(obs[i], o, **TOL)
            np.testing.assert_allclose(vec.state[i], env.state, **TOL)
            assert rew[i] == pytest.approx(r, rel=1e-9, abs=1e-9)
            assert (term[i], trunc[i]) == (te, tr)
            assert info["yr"][i] == pytest.approx(inf["yr"], rel=1e-12, abs=1e-12)
            assert info["e"][i] == pytest.approx(inf["e"], rel=1e-9, abs=1e-9)
        done = term | trunc
    assert resets >= 2 * n and kinds == {"sine", "multisine", "step"}


@pytest.mark.parametrize("backend", BACKENDS)
def test_reset_x0_is_checked_against_the_observation_bounds_as_in_the_single_env(backend):
    vec = QuantizedElectromechVectorEnv(2, backend=backend)
    single = QuantizedElectromechEnv()
    row_cases = (([[0.0, 0.0, 0.0], [0.0, 1e9, 0.0]], r"options\['x0'\]\[1\]\[1\] = 1000000000.0 lies"),
                 ([[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]], r"options\['x0'\]\[1\] must be finite"))
    shared_cases = (([1e9, 0.0, 0.0], r"options\['x0'\]\[0\] = 1000000000.0 lies outside the observation"),
                    ("abc", r"options\['x0'\] must be 3 numbers"),
                    ([[1.0, 2.0], [3.0]], r"options\['x0'\] must be 3 numbers"),
                    ({"a": 1}, r"options\['x0'\] must be 3 numbers"))
    for x0, message in row_cases + shared_cases:
        with pytest.raises(ConfigError, match=message):
            vec.reset(options={"x0": x0})
    for x0, message in shared_cases:  # the same check, so the same message
        with pytest.raises(ConfigError, match=message):
            single.reset(options={"x0": x0})
    with pytest.raises(ConfigError, match=r"x0\[0\] = 1000000000.0 lies outside"):
        QuantizedElectromechVectorEnv(2, backend=backend, x0=[1e9, 0.0, 0.0])
    vec.reset(options={"x0": [[0.1, 0.0, 0.0], [100.0, 0.0, 0.0]]})  # on the bound: allowed
