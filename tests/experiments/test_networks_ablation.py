"""studies/networks_ablation/run.py: each variant is what its name says, on a tiny batch."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from agents.paths import PROJECT_ROOT as ROOT
from agents.run_config import load_run_config, make_env


@pytest.fixture(scope="module")
def ablation():
    spec = importlib.util.spec_from_file_location("networks_ablation",
                                                  ROOT / "studies" / "networks_ablation" / "run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_variants_keep_the_gain_and_switch_off_what_they_name(ablation) -> None:
    cfg = load_run_config(ROOT / "configs" / "dawson1994.yaml").with_overrides(
        env={"t_final": 1.0, "predefined_time": 0.5})
    env = make_env(cfg)
    full = ablation.variant_policy("full", cfg, env)
    K = ablation.cascade_gain(full.config.p, full.config.predefined_time)
    assert K == pytest.approx(2.39, abs=0.01)  # the paper's constants (REPRODUCTION.md 2.2)
    lin = ablation.variant_policy("linear", cfg, env)
    assert lin.config.p == ablation.P_LINEAR
    assert ablation.cascade_gain(lin.config.p, lin.config.predefined_time) == pytest.approx(K)
    assert ablation.variant_policy("no networks", cfg, env).config.a == (ablation.A_OFF,) * 3
    frozen = ablation.variant_policy("frozen", cfg, env)
    eta = np.array([4.0, 2.0, 3.0])
    assert np.array_equal(frozen.advance_eta(eta, np.ones(3), np.ones(3)), eta)
    classical = ablation.variant_policy("classical", cfg, env)
    assert classical.config.k == pytest.approx((K,) * 3)


def test_measure_runs_every_variant_on_the_same_states(ablation) -> None:
    cfg = load_run_config(ROOT / "configs" / "tuned.yaml").with_overrides(
        env={"t_final": 0.6, "predefined_time": 0.3})
    res = ablation.measure(cfg, ablation.VARIANTS, n=2, seed=0)
    assert set(res) == set(ablation.VARIANTS)
    for r in res.values():
        assert 0.0 <= r["settled"] <= 1.0 and r["diverged"] == 0
