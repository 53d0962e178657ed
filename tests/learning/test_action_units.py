"""Residual and from-scratch authorities are rad/s^3 on every env, converted on the RL ids.

On ``predef_env/QuantizedElectromechRL-v0`` the action is the armature voltage as a fraction
of the supply and the base controller (through the task adapter) returns a supply fraction;
``residual.scale`` and ``scratch.u_limit`` are rad/s^3 and are divided by the env's u per unit
action (``u_max`` = v0_max/(M L), :func:`agents.learning.residual.u_per_action`) by the
single-env wrappers, the vector wrappers and the loader alike.
"""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecEnvWrapper

from agents.learning.config import load_train_config
from agents.learning.envs import base_controller, build_env
from agents.learning.loader import LearnedPolicy
from agents.learning.residual import u_per_action
from agents.paths import PROJECT_ROOT as ROOT

TASK_RUN = str(ROOT / "configs" / "tasks" / "QuantizedElectromechRL-v0.yaml")
SCALE = 500.0  # rad/s^3: small enough that u_base +- SCALE stays inside the supply


def _cfg(**overrides):
    return load_train_config("ppo", overrides={"run_config": TASK_RUN,
                                               "env_overrides": {"t_final": 1.0},
                                               "residual.scale": SCALE, **overrides})


class _RecordActions(VecEnvWrapper):
    """Passes everything through; remembers the last actions sent to the raw vector env."""

    def __init__(self, venv):
        super().__init__(venv)
        self.actions = None

    def step_async(self, actions):
        self.actions = np.array(actions, dtype=np.float64)
        self.venv.step_async(actions)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


def _fixed_actor(value: float):
    return lambda feat: np.full((feat.shape[0], 1), value)


def test_u_per_action_is_u_max_on_supply_fraction_envs_only():
    assert u_per_action(14953.3, "supply_fraction") == 14953.3
    assert u_per_action(1e6, "u") == 1.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_single_env_residual_adds_scale_in_rad_s3_on_an_rl_id(sign):
    env = build_env(_cfg(), residual=True)
    base = env.unwrapped
    assert base.config.action_units == "supply_fraction"
    u_max = base.u_max
    env.reset(seed=3)
    for _ in range(20):  # into the episode, away from the supply limit
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert info["u_total"] == info["u_base"]  # a = 0: the analytic controller exactly
    _, _, _, _, info = env.step(np.array([sign], dtype=np.float32))
    assert abs(info["u_base"]) + SCALE / u_max < 1.0
    assert info["u_total"] * u_max == pytest.approx(info["u_base"] * u_max + sign * SCALE, rel=1e-9)
    assert info["u"] == pytest.approx(info["u_base"] * u_max + sign * SCALE, rel=1e-6)  # applied
    assert env.get_wrapper_attr("action_scale") == pytest.approx(SCALE / u_max)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_vector_residual_adds_scale_in_rad_s3_on_an_rl_id_as_the_single_env(sign):
    from agents.learning.vec_envs import VecResidualAction, vector_env

    cfg = _cfg()
    n = 2
    template = build_env(cfg, residual=True)
    u_max = template.unwrapped.u_max
    rec = _RecordActions(vector_env(cfg, n))
    venv = VecResidualAction(rec, base_controller(cfg, template.unwrapped), SCALE, u_max)
    venv.seed(3)
    venv.reset()
    single = build_env(cfg, residual=True)
    single.reset(seed=3)
    zeros = np.zeros((n, 1), dtype=np.float32)
    for _ in range(20):
        venv.step(zeros)
        _, _, _, _, info = single.step(zeros[0])
        assert rec.actions[0, 0] == pytest.approx(info["u_base"], rel=1e-6, abs=1e-9)  # a = 0
    venv.step(np.full((n, 1), sign, dtype=np.float32))
    _, _, _, _, info = single.step(np.array([sign], dtype=np.float32))
    # row 0 plays seed 3 as the single env: same base action, same total
    assert rec.actions[0, 0] == pytest.approx(info["u_total"], rel=1e-6, abs=1e-9)
    assert (rec.actions[0, 0] - info["u_base"]) * u_max == pytest.approx(sign * SCALE, rel=1e-5)
    assert venv.action_scale == pytest.approx(SCALE / u_max)


def test_appended_base_action_is_in_rad_s3_on_an_rl_id():
    """include_base_action_in_obs: the entry is u_base in rad/s^3 / base_obs_scale (the reward's
    effort_scale, u_max on the RL ids: the supply fraction), single and vector alike."""
    from agents.learning.vec_envs import build_vec_env

    cfg = _cfg(**{"residual.include_base_action_in_obs": True})
    env = build_env(cfg, residual=True)
    venv = build_vec_env(cfg, True, 1)
    assert env.observation_space == venv.observation_space
    assert env.observation_space.high[-1] == pytest.approx(1.0)  # u_max / effort_scale
    obs, _ = env.reset(seed=3)
    venv.seed(3)
    vobs = venv.reset()
    for _ in range(5):
        obs, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        vobs, *_ = venv.step(np.zeros((1, 1), dtype=np.float32))
    u_base_next = env.get_wrapper_attr("_u_base")[0]  # supply fraction of the next step
    assert obs[-1] == pytest.approx(u_base_next, rel=1e-6)
    np.testing.assert_allclose(vobs[0], obs, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_loader_residual_adds_scale_in_rad_s3_on_an_rl_id_as_training(sign):
    env = build_env(_cfg(obs_exclude=[]), residual=True)  # raw observations, all entries
    base = env.unwrapped
    resolved = {"residual_agent": True, "feature_indices": list(range(base.observation_space.shape[0])),
                "obs_dim": base.observation_space.shape[0], "backend": "sb3",
                "env_resolved": base.resolved_config(),
                "residual_resolved": {"scale": SCALE, "include_base_action_in_obs": False,
                                      "base_obs_scale": env.get_wrapper_attr("base_obs_scale")}}
    ctl = base_controller(_cfg(), base)
    policy = LearnedPolicy(None, None, resolved, ctl, actor=_fixed_actor(sign))
    zero = LearnedPolicy(None, None, resolved, base_controller(_cfg(), base), actor=_fixed_actor(0.0))
    obs, _ = env.reset(seed=3)
    policy.reset(3)
    zero.reset(3)
    for _ in range(20):
        u0, _ = zero.predict(obs)
        u1, _ = policy.predict(obs)
        obs, _, _, _, info = env.step(np.array([sign], dtype=np.float32))
        # the loader's u is the wrapper's u_total for the same a (the wrapper's base has
        # seen the same observations)
        assert float(u1[0]) == pytest.approx(info["u_total"], rel=1e-6, abs=1e-7)
        assert float(u0[0]) == pytest.approx(info["u_base"], rel=1e-6, abs=1e-7)
        assert (float(u1[0]) - float(u0[0])) * base.u_max == pytest.approx(sign * SCALE, rel=1e-5)


@pytest.mark.parametrize(("u_limit", "want"), [(10_000.0, None), (None, 1.0), (1e9, 1.0)])
def test_scratch_u_limit_is_rad_s3_capped_at_the_supply_on_an_rl_id(u_limit, want):
    from agents.learning.vec_envs import build_vec_env

    cfg = _cfg(**{"scratch.u_limit": u_limit})
    env = build_env(cfg, residual=False)
    raw = build_env(_cfg(obs_exclude=[]), residual=False).unwrapped
    u_max = env.unwrapped.u_max
    want = u_limit / u_max if want is None else want  # a = +-1: +-u_limit, or the full supply
    assert env.get_wrapper_attr("u_limit") == pytest.approx(want)
    from agents.learning.vec_envs import VecRescaleAction

    venv = build_vec_env(cfg, False, 2)
    while not isinstance(venv, VecRescaleAction):
        venv = venv.venv
    assert venv.u_limit == pytest.approx(want)
    np.testing.assert_allclose(venv.to_u(np.array([[1.0], [-1.0]])), [[want], [-want]], rtol=1e-6)
    env.reset(seed=0)
    for a in (1.0, -1.0):  # the applied u (rad/s^3, info["u"]): +-u_limit or +-u_max
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        assert info["u"] == pytest.approx(a * want * u_max, rel=1e-6)
    # the loader maps a = +-1 onto the recorded limit (env action units)
    resolved = {"residual_agent": False, "feature_indices": list(range(raw.observation_space.shape[0])),
                "obs_dim": raw.observation_space.shape[0], "backend": "sb3",
                "u_limit_resolved": env.get_wrapper_attr("u_limit")}
    obs, _ = raw.reset(seed=0)
    for a in (1.0, -1.0):
        u, _ = LearnedPolicy(None, None, resolved, actor=_fixed_actor(a)).predict(obs)
        assert float(u[0]) == pytest.approx(a * want, rel=1e-6)



@pytest.mark.parametrize("clip_base", [False, True])
def test_clip_base_gives_a_saturated_base_back_to_the_residual(clip_base):
    """On the paper plant bounded at u_max = 5000 rad/s^3 the paper controller's first sample
    asks for far more: without clip_base, a = -1 (scale 2000) leaves the applied input at the
    bound; with it, it takes 2000 rad/s^3 off. (On the RL ids the task adapter already clips
    the base to the supply.) Single env, vector env and loader agree."""
    from agents.learning.vec_envs import VecResidualAction, vector_env

    cfg = load_train_config("ppo", overrides={"env_overrides": {"t_final": 1.0, "u_max": 5000.0},
                                              "residual.scale": 2000.0, "obs_exclude": [],
                                              "residual.clip_base": clip_base})
    env = build_env(cfg, residual=True)
    base = env.unwrapped
    obs, _ = env.reset(seed=3)
    _, _, _, _, info = env.step(np.array([-1.0], dtype=np.float32))
    assert abs(info["u_base"]) > 5000.0 + 2000.0  # the base asks for far more than the bound
    s = np.sign(info["u_base"])
    if clip_base:
        assert info["u_total"] == pytest.approx(s * 5000.0 - 2000.0, rel=1e-9)
        assert info["u"] == pytest.approx(s * 5000.0 - 2000.0, rel=1e-9)  # applied
    else:
        assert info["u_total"] == pytest.approx(info["u_base"] - 2000.0, rel=1e-9)
        assert info["u"] == pytest.approx(s * 5000.0, rel=1e-9)  # still the bound
    rec = _RecordActions(vector_env(cfg, 1))
    venv = VecResidualAction(rec, base_controller(cfg, base), 2000.0, 1e3, clip_base=clip_base)
    venv.seed(3)
    venv.reset()
    venv.step(np.full((1, 1), -1.0, dtype=np.float32))
    assert rec.actions[0, 0] == pytest.approx(info["u_total"], rel=1e-6)
    resolved = {"residual_agent": True, "feature_indices": list(range(base.observation_space.shape[0])),
                "obs_dim": base.observation_space.shape[0], "backend": "sb3",
                "env_resolved": base.resolved_config(),
                "residual_resolved": {"scale": 2000.0, "include_base_action_in_obs": False,
                                      "base_obs_scale": env.get_wrapper_attr("base_obs_scale"),
                                      "clip_base": clip_base}}
    policy = LearnedPolicy(None, None, resolved, base_controller(cfg, base), actor=_fixed_actor(-1.0))
    policy.reset(3)
    u, _ = policy.predict(obs)
    assert float(u[0]) == pytest.approx(info["u_total"], rel=1e-6)
