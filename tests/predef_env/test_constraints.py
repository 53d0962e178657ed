"""Constraint monitor (predef_env.constraints), its modes in both envs, and dead time."""

import math

import numpy as np
import pytest

from predef_env import QuantizedElectromechEnv, QuantizedElectromechVectorEnv
from predef_env.config import ConfigError
from predef_env.constraints import ConstraintConfig, monitor, violation_degree
from predef_env.tasks import RL_ENV_ID, TASKS

RL = TASKS[RL_ENV_ID]
CONSTRAINT_KEYS = {"constraint_current", "constraint_voltage", "constraint_speed",
                   "constraint_violated"}


def test_degree_is_zero_inside_margin_linear_and_one_at_the_limit():
    d = violation_degree(np.array([0.0, 8.9, -9.0, 9.5, -10.0, 12.0, np.nan, np.inf]), 10.0, 0.1)
    np.testing.assert_allclose(d, [0, 0, 0, 0.5, 1, 1, 1, 1], atol=1e-12)
    assert float(violation_degree(9.5, 10.0, 0.1)) == pytest.approx(0.5)


def test_monitor_in_si_units():
    cfg = ConstraintConfig()
    assert cfg.limits() == pytest.approx((4.8, 24.0, 24.0 / 0.9))  # 24 V / 5 Ohm, 24 V, 24 V / K_B
    M, L = 0.0642, 0.025
    # I = M x3 = 4.8 A (at the limit), v0 = u M L = 12 V, speed 0
    out = monitor(0.0, 4.8 / M, 12.0 / (M * L), M, L, cfg)
    assert out["constraint_current"] == pytest.approx(1.0)
    assert out["constraint_voltage"] == 0.0 and out["constraint_speed"] == 0.0
    assert not out["constraint_violated"]  # at, not beyond, the limit
    beyond = monitor(np.array([0.0, 30.0]), np.zeros(2), np.zeros(2), M, L, cfg)
    np.testing.assert_array_equal(beyond["constraint_violated"], [False, True])


@pytest.mark.parametrize("kwargs, key", [
    ({"constraint_mode": "clip"}, "constraint_mode"),
    ({"dead_time_steps": -1}, "dead_time_steps"),
    ({"dead_time_steps": 1.5}, "dead_time_steps"),
    ({"constraints": {"current_limit": 0.0}}, "constraints.current_limit"),
    ({"constraints": {"voltage_limit": -24.0}}, "constraints.voltage_limit"),
    ({"constraints": {"speed_limit": 0}}, "constraints.speed_limit"),
    ({"constraints": {"soft_margin": 1.5}}, "constraints.soft_margin"),
    ({"constraints": {"torque_limit": 1.0}}, "torque_limit"),
    ({"action_units": "volts"}, "action_units"),
])
def test_bad_settings_are_config_errors_naming_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        QuantizedElectromechEnv(**kwargs)
    with pytest.raises(ConfigError, match=key):
        QuantizedElectromechVectorEnv(16, **kwargs)


def test_off_is_the_reproduction_default_and_adds_no_info_keys():
    env = QuantizedElectromechEnv()
    assert env.config.constraint_mode == "off" and env.config.dead_time_steps == 0
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([1e5], np.float32))
    assert not CONSTRAINT_KEYS & set(info)


def _drive_past_current_limit(mode: str, **overrides):
    """Spin the link at 20 rad/s, then apply -24 V: I -> (-24 - 0.9*20)/5 = -8.4 A."""
    env = QuantizedElectromechEnv(**{**RL, "constraint_mode": mode, **overrides})
    env.reset(seed=0, options={"x0": [0.0, 20.0, 0.0]})
    rows = []
    for _ in range(50):
        _, r, term, trunc, info = env.step(np.array([-1.0], np.float32))
        rows.append((r, term, info))
        if term or trunc:
            break
    return rows


def test_terminate_ends_the_run_driven_past_the_current_limit_with_a_penalty():
    rows = _drive_past_current_limit("terminate")
    r, term, info = rows[-1]
    assert term and info["constraint_violated"] and not info["diverged"]
    assert info["constraint_current"] == 1.0
    assert abs(info["constraint_current"]) <= 1.0 and len(rows) < 50
    ref = _drive_past_current_limit("off")
    r_off = ref[len(rows) - 1][0]
    # "remaining" (the RL ids): the 4000 - k steps left at the worst step cost 1 + 0.01 + 0.1
    steps_left = 4000 - len(rows)
    assert r == pytest.approx(r_off - 0.1 * 1.0 - steps_left * 1.11)
    fixed = _drive_past_current_limit("terminate", constraints={"termination_penalty": 110})
    assert len(fixed) == len(rows) and fixed[-1][0] == pytest.approx(r_off - 0.1 * 1.0 - 110.0)


def test_divergence_pays_the_remaining_horizon_and_only_once():
    """x1 past 4 pi (its divergence bound; no constraint on x1) on the first step."""
    env = QuantizedElectromechEnv(**RL)
    assert env.worst_step_cost == pytest.approx(1.11)
    env.reset(seed=0, options={"x0": [4 * math.pi - 0.05, 20.0, 0.0]})
    _, r, term, _, info = env.step(np.array([1.0], np.float32))
    assert term and info["diverged"] and not info["constraint_violated"]
    worst = max(info["constraint_current"], info["constraint_voltage"], info["constraint_speed"])
    assert r == pytest.approx(-1.0 - 0.1 * worst - 3999 * 1.11)
    # past the divergence bound of x1 and the speed limit (26.7 rad/s) at once: one end, one
    # penalty
    env.reset(seed=0, options={"x0": [4 * math.pi - 0.05, 30.0, 0.0]})
    _, r, term, _, info = env.step(np.array([1.0], np.float32))
    assert term and info["diverged"] and info["constraint_violated"]
    assert r == pytest.approx(-1.0 - 0.1 - 3999 * 1.11)


@pytest.mark.parametrize(("key", "value"), [
    ("constraints.termination_penalty", "rest"), ("constraints.termination_penalty", -1.0),
    ("reward.divergence_penalty", "remainder"), ("reward.divergence_penalty", -5)])
def test_end_penalty_settings_are_remaining_or_a_nonnegative_number(key, value):
    group, name = key.split(".")
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        QuantizedElectromechEnv(**{**RL, group: {name: value}})
    assert ConstraintConfig(termination_penalty="remaining").termination_penalty == "remaining"
    assert ConstraintConfig(termination_penalty="7.5").termination_penalty == 7.5


def test_penalize_subtracts_the_degree_and_keeps_the_episode():
    pen, off = _drive_past_current_limit("penalize"), _drive_past_current_limit("off")
    assert len(pen) == len(off) == 50 and not any(t for _, t, _ in pen)
    for (rp, _, ip), (ro, _, _) in zip(pen, off):
        worst = max(ip["constraint_current"], ip["constraint_voltage"], ip["constraint_speed"])
        assert rp == pytest.approx(ro - 0.1 * worst)
    assert any(ip["constraint_current"] == 1.0 for _, _, ip in pen)


@pytest.mark.parametrize("backend", ["arrays", "loop"])
def test_vector_env_terminates_the_same_rows(backend):
    n = 4
    x0 = np.array([[0.0, 20.0, 0.0], [0.0, 0.0, 0.0], [0.0, -20.0, 0.0], [0.0, 5.0, 0.0]])
    venv = QuantizedElectromechVectorEnv(n, backend=backend, autoreset_mode="SameStep", **RL)
    venv.reset(seed=0, options={"x0": x0})
    env = QuantizedElectromechEnv(**RL)
    actions = np.array([[-1.0], [0.0], [1.0], [0.0]], np.float32)
    singles = []
    for i in range(n):
        env.reset(seed=i, options={"x0": x0[i]})
        for k in range(30):  # noqa: B007  (k, the last step, is read after the loop)
            _, r, term, _, info = env.step(actions[i])
            if term:
                break
        singles.append((k, term, info["constraint_current"]))
    ended = np.full(n, -1)
    for k in range(30):
        _, _, term, _, info = venv.step(actions)
        for i in np.flatnonzero(term & (ended < 0)):
            ended[i] = k
            assert info["final_info"]["constraint_current"][i] == singles[i][2]
    assert [bool(e >= 0) for e in ended] == [s[1] for s in singles] == [True, False, True, False]
    assert [int(e) for e in ended if e >= 0] == [s[0] for s in singles if s[1]]


def test_dead_time_delays_the_quantized_input_by_k_periods():
    k = 3
    rng = np.random.default_rng(0)
    u = rng.uniform(-3e3, 3e3, 200)
    plain = QuantizedElectromechEnv(plant="dawson1994", v0_max=24.0)
    late = QuantizedElectromechEnv(plant="dawson1994", v0_max=24.0, dead_time_steps=k)
    q_plain, q_late = [], []
    for env, out in ((plain, q_plain), (late, q_late)):
        env.reset(seed=1)
        for v in u:
            out.append(env.step(np.array([v], np.float32))[4]["q"])
    np.testing.assert_array_equal(q_late[:k], 0.0)
    np.testing.assert_array_equal(q_late[k:], q_plain[:-k])
    # the plant with dead time is the plant without it fed the delayed sequence
    ref = QuantizedElectromechEnv(plant="dawson1994", v0_max=24.0, quantizer=None)
    late.reset(seed=1)
    ref.reset(seed=1)
    for j, v in enumerate(u):
        late.step(np.array([v], np.float32))
        ref.step(np.array([q_late[j]]))
        np.testing.assert_allclose(late.state, ref.state, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("backend", ["arrays", "loop"])
def test_dead_time_in_the_vector_env_matches_single_envs(backend):
    n, k = 3, 2
    venv = QuantizedElectromechVectorEnv(n, backend=backend, dead_time_steps=k, **RL)
    obs, _ = venv.reset(seed=[0, 1, 2])
    envs = [QuantizedElectromechEnv(dead_time_steps=k, **RL) for _ in range(n)]
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(e.reset(seed=i)[0], obs[i])
    rng = np.random.default_rng(3)
    for _ in range(40):
        a = rng.uniform(-0.3, 0.3, (n, 1)).astype(np.float32)
        vobs, vr, _, _, vinfo = venv.step(a)
        for i, e in enumerate(envs):
            o, r, _, _, info = e.step(a[i])
            np.testing.assert_allclose(o, vobs[i], rtol=1e-6, atol=1e-6)
            assert r == pytest.approx(vr[i]) and info["q"] == vinfo["q"][i]
            assert info["quantizer_switches"] == vinfo["quantizer_switches"][i]
    assert math.isfinite(float(vr.sum()))
