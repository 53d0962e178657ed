"""The prescribed-time controller: T_j sets the settling time; bad T_j; the safe input."""

from __future__ import annotations

import numpy as np
import pytest

from agents.control import build_controller
from agents.control.prescribed_time import (
    PROFILES,
    PrescribedTimeConfig,
    shaping_profile,
    time_varying_gain,
)
from agents.experiments.tj_sweep import sweep_tj
from agents.paths import PROJECT_ROOT as ROOT
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError, load_yaml

RUN = ROOT / "configs" / "prescribed_time.yaml"
PT = load_yaml(ROOT / "configs" / "controller" / "prescribed_time.yaml")
CFG = {k: v for k, v in PT.items() if k != "kind"}


def test_small_monte_carlo_settles_by_tj_with_tj_setting_ts() -> None:
    rows = sweep_tj(RUN, [0.5, 2.0, 8.0], n=24, seed=3, t_final_after=0.5, plots=False)
    for r in rows:
        assert r["status"] == "ok"
        assert r["settled_by_Tj"] == 1.0, r["T_j"]
        assert 0.5 <= r["ratio_max"] <= 1.0, (r["T_j"], r["ratio_max"])
        assert r["diverged"] == 0 and r["ended_early"] == 0


def test_shaping_profiles_are_smooth_steps() -> None:
    for name in PROFILES:
        t = np.array([0.0, 0.5, 1.0, 2.0])
        s = shaping_profile(name, t, 1.0)
        assert s[0].tolist() == pytest.approx([1.0, 0.5, 0.0, 0.0])
        assert s[1:, 0] == pytest.approx([0.0, 0.0, s[3, 0]])  # at rest at the start
        assert np.all(s[:, 2:] == 0.0)  # zero with its derivatives from T_b on
    # the quintic's peak acceleration 10/sqrt(3) (of e_0/T_b^2)
    t = np.linspace(0, 1, 20001)
    assert np.max(np.abs(shaping_profile("quintic", t, 1.0)[2])) == pytest.approx(10 / 3**0.5, rel=1e-6)


def test_gain_grows_to_the_cap_and_holds() -> None:
    mu = time_varying_gain(np.array([0.0, 0.5, 0.9, 1.0, 5.0]), 1.0, 2.0, 5.0)
    assert mu.tolist() == pytest.approx([1.0, 4.0, 5.0, 5.0, 5.0])


@pytest.mark.parametrize("over, match", [
    ({"predefined_time": 0.1}, "must be >= 0.1111 s at dt = 0.01 s"),
    ({"predefined_time": -1.0}, "predefined_time"),
    ({"predefined_time": "soon"}, "predefined_time"),
    ({"base_fraction": 1.5}, "base_fraction"),
    ({"gain_cap": 0.5}, "gain_cap"),
    ({"profile": "cubic"}, "profile"),
    ({"tracking": {"discrete_poles": [0, 0, 0]}}, "discrete_poles"),
    ({"tracking": {"dt": 0.1}}, "tracking.dt"),
    ({"tracking": {"poles": [1.0, -1.0, -1.0]}}, "tracking: poles"),
    ({"tracking": {"current_limit": "on"}}, "current_limit"),
    ({"horizon": 3}, "horizon"),
])
def test_bad_config_is_a_config_error(over, match) -> None:
    with pytest.raises(ConfigError, match=match):
        PrescribedTimeConfig.from_dict({**CFG, **over})


def test_env_tj_below_what_dt_allows_is_refused() -> None:
    env = QuantizedElectromechEnv(plant="dawson1994", predefined_time=0.05, t_final=1.0)
    with pytest.raises(ConfigError, match="environment's predefined_time"):
        build_controller({**PT, "dt": env.dt}, env)


def test_batched_rows_equal_single_rows_and_episode_start_restarts_the_clock() -> None:
    env = QuantizedElectromechEnv(plant="dawson1994", quantizer={"rho": 0.96, "u_min": 0.99},
                                  predefined_time=1.0, t_final=1.0)
    rng = np.random.default_rng(0)
    obs = np.zeros((3, env.observation_space.shape[0]))
    obs[:, :7] = rng.uniform(-1, 1, (3, 7))
    batch = build_controller({**PT, "dt": env.dt}, env)
    singles = [build_controller({**PT, "dt": env.dt}, env) for _ in range(3)]
    for _ in range(5):
        ub, _ = batch.predict(obs)
        us = [c.predict(obs[i])[0] for i, c in enumerate(singles)]
        np.testing.assert_allclose(ub[:, 0], np.concatenate(us), rtol=1e-6)
        obs[:, :3] += 0.01
    fresh = build_controller({**PT, "dt": env.dt}, env)
    u_new, _ = fresh.predict(obs)
    u_restart, _ = batch.predict(obs, episode_start=np.ones(3, dtype=bool))
    np.testing.assert_array_equal(u_restart, u_new)


def test_non_finite_command_falls_back_to_zero_current_voltage_and_is_counted() -> None:
    env = QuantizedElectromechEnv(plant="dawson1994", predefined_time=1.0, t_final=1.0)
    ctrl = build_controller({**PT, "dt": env.dt}, env)
    obs = np.zeros((2, env.observation_space.shape[0]))
    obs[:, 1] = 2.0  # x2: the safe u is c x2 (v = K_B x2, the current decays to 0)
    obs[1, 2] = np.nan
    u, _ = ctrl.predict(obs)
    assert np.isfinite(u).all()
    assert u[1, 0] == pytest.approx(ctrl.tracker.c * 2.0, rel=1e-6)
    assert ctrl.solver_stats == {"control_steps": 2, "safe_input_steps": 1}
