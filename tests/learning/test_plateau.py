"""A run ends when its evaluation curve has been flat for a share of its budget."""

from __future__ import annotations

import pytest

from agents.learning.config import load_train_config
from predef_env.config import ConfigError


def test_flat_evaluation_curve_ends_the_run_early(tmp_path, tiny):
    from agents.learning.training import train

    # A zero-initialised residual actor frozen for the whole run (warm-up > budget) plays the
    # analytic controller at every evaluation: the curve is exactly flat after the first one.
    overrides = tiny("sac", **{"residual.warmup_steps": 10_000,
                 "eval.plateau_fraction": 0.1})
    summary = train("sac", residual=True, timesteps=3000, seed=0, out=tmp_path / "run",
                    progress_bar=False, overrides=overrides)
    assert summary["stopped_by"] == "plateau"
    # first evaluation at 100 steps, no improvement for 300 (= 0.1 x 3000) steps after it
    assert 400 <= summary["timesteps"] <= 500


@pytest.mark.parametrize("bad", [0.0, 1.5, -0.2, "a fifth", True])
def test_plateau_fraction_outside_0_1_is_refused(bad):
    with pytest.raises(ConfigError, match="plateau_fraction"):
        load_train_config("ppo", None, {"eval.plateau_fraction": bad})


def test_plateau_min_steps_holds_the_stop_back(tmp_path, tiny):
    from agents.learning.training import train

    # the same exactly flat curve as above: without min_steps it stops by 500 steps
    overrides = tiny("sac", **{"residual.warmup_steps": 10_000,
                 "eval.plateau_fraction": 0.1, "eval.plateau_min_steps": 1500})
    summary = train("sac", residual=True, timesteps=3000, seed=0, out=tmp_path / "run",
                    progress_bar=False, overrides=overrides)
    assert summary["stopped_by"] == "plateau"
    assert 1500 <= summary["timesteps"] <= 1600


@pytest.mark.parametrize("bad", [-1, "a million", True, float("inf")])
def test_plateau_min_steps_outside_its_range_is_refused(bad):
    with pytest.raises(ConfigError, match="plateau_min_steps"):
        load_train_config("ppo", None, {"eval.plateau_min_steps": bad})
