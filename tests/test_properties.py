"""Property tests (hypothesis): random input gives a result or a clear error, never a crash.

Random keyword arguments, actions and reset options go to the env; random flag values go to
each command. Every outcome is a result, or a ConfigError/ValueError (the env; exit status 2
with one ``predef CMD: error:`` line for the CLI) that names the input. Small example counts
and a deadline keep it fast.
"""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.paths import PROJECT_ROOT as ROOT
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError

SETTINGS = settings(max_examples=25, deadline=2000,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])

junk = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12),
                 st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                 st.lists(st.floats(-10, 10), max_size=4), st.dictionaries(st.text(max_size=4),
                                                                           st.integers(), max_size=2))
ENV_KEYS = ["dt", "t_final", "predefined_time", "substeps", "integrator", "u_max", "v0_max", "x0",
            "x0_range", "divergence_bound", "normalize_obs", "obs_scale_x", "param_randomization",
            "measurement_noise", "action_units", "constraint_mode", "dead_time_steps", "quantizer",
            "reference", "plant", "load_disturbance", "render_mode", "not_a_setting"]


@SETTINGS
@given(st.dictionaries(st.sampled_from(ENV_KEYS), junk, max_size=3))
def test_env_kwargs_give_an_env_or_a_named_error(kwargs) -> None:
    try:
        env = QuantizedElectromechEnv(**{"t_final": 0.05, "predefined_time": 0.05, **kwargs})
    except ConfigError as exc:
        named = [k for k in kwargs if k.split("_")[0] in str(exc)]
        assert named, (kwargs, str(exc))
        return
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_u_max_beyond_float32_is_a_named_error() -> None:
    """Found by the property above: a u_max that float32 rounds to inf made gymnasium's Box
    raise from deep inside; u_max (given, or v0_max / (M L)) is a ConfigError naming it and its
    range beyond a quarter of float32's largest value, where the Q(u) observation bound ~2 u_max
    would overflow too."""
    big = float(np.finfo(np.float32).max) / 4
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow in the float32 bounds at the limit
        env = QuantizedElectromechEnv(u_max=big)
    assert np.all(np.isfinite(env.observation_space.high)) and env.action_space.high[0] == np.float32(big)
    with pytest.raises(ConfigError, match=r"u_max must lie in \(0, 8.507059e\+37\]"):
        QuantizedElectromechEnv(u_max=float(np.nextafter(big, np.inf)))
    with pytest.raises(ConfigError, match=r"v0_max must lie in \(0, .* V for this plant"):
        QuantizedElectromechEnv(v0_max=1e300)
    QuantizedElectromechEnv(v0_max=24.0)


@SETTINGS
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.lists(st.floats(-1e7, 1e7), min_size=0, max_size=3)), max_size=8),
       st.one_of(st.none(), junk, st.fixed_dictionaries({"x0": junk})))
def test_actions_and_reset_options(actions, options) -> None:
    env = QuantizedElectromechEnv(t_final=0.03, predefined_time=0.03)
    try:
        env.reset(seed=1, options=options)
    except (ConfigError, ValueError) as exc:
        assert "option" in str(exc) or "x0" in str(exc), str(exc)
        env.reset(seed=1)
    for a in actions:
        try:
            obs, r, term, trunc, info = env.step(np.asarray(a, dtype=np.float64))
        except gym.error.ResetNeeded:
            env.reset(seed=2)
            continue
        except ValueError as exc:
            assert "action" in str(exc), str(exc)
            continue
        assert math.isfinite(r) and env.observation_space.contains(obs)
        if term or trunc:
            with pytest.raises(gym.error.ResetNeeded):
                env.step(np.zeros(1))
            env.reset(seed=3)


flag_values = st.one_of(st.integers(-5, 5).map(str), st.sampled_from(["0", "-1", "1e9", "nan", "inf",
                                                                       "x", "", "1.5", "true"]))
COMMAND_FLAGS = {
    "simulate": ["--dt", "--t-final", "--dpi"],
    "evaluate": ["--episodes", "--seed", "--policy"],
    "montecarlo": ["--n", "--seed", "--band"],
    "compare": ["--episodes", "--seed"],
    "train": ["--timesteps", "--seed", "--verbose"],
}


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.sampled_from(sorted(COMMAND_FLAGS)), st.data())
def test_random_flag_values(tmp_path_factory, command, data) -> None:
    """A random value for one flag: either exit 2 with a one-line error naming the flag, or
    (for a valid value) the parse succeeds; nothing runs long (the run is stubbed out)."""
    import agents.cli as cli

    flag = data.draw(st.sampled_from(COMMAND_FLAGS[command]))
    value = data.draw(flag_values)
    out = tmp_path_factory.mktemp("p") / "out"
    base = {"simulate": ["--config", str(ROOT / "configs" / "paper.yaml")],
            "evaluate": ["--config", str(ROOT / "configs" / "paper.yaml")],
            "montecarlo": ["--config", str(ROOT / "configs" / "paper.yaml")],
            "compare": ["--config", str(ROOT / "configs" / "paper.yaml"), "--policies", "analytic"],
            "train": ["--algo", "ppo"]}[command]
    argv = [command, *base, "--out", str(out), flag, value]
    parser = cli.build_parser()
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            lines = err.getvalue().strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith(f"predef {command}: error: ")
            assert f"argument {flag}" in lines[0], lines[0]  # argparse names the flag
            return
    assert getattr(args, flag.lstrip("-").replace("-", "_")) is not None
    assert not out.exists()
