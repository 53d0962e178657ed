"""The typed train config: unknown keys named, defaults in one place, the run config parsed once
(also by ``predef train``), overrides checked as on loading, and the training stack's action
layer holding what the per-env wrappers apply (what resolved_config.yaml records)."""

from __future__ import annotations

import sys

import pytest
import yaml

import agents.run_config as run_config_module
from agents.learning.config import (
    DEFAULT_TRAIN_DIR,
    EvalConfig,
    ResidualConfig,
    TrainConfig,
    load_train_config,
)
from agents.learning.residual import DEFAULT_RESIDUAL_SCALE, ResidualActionWrapper
from predef_env.config import ConfigError


def _write(tmp_path, data: dict):
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(("data", "key", "where"), [
    ({"algo": "ppo", "n_env": 4}, "n_env", "train config"),
    ({"algo": "ppo", "residual": {"scael": 2.0}}, "scael", "residual"),
    ({"algo": "ppo", "eval": {"frequency": 10}}, "frequency", "eval"),
    ({"algo": "ppo", "normalize": {"norm_rewards": True}}, "norm_rewards", "normalize"),
])
def test_unknown_key_is_named_with_the_allowed_ones(tmp_path, data, key, where):
    with pytest.raises(ConfigError) as err:
        load_train_config("ppo", _write(tmp_path, data))
    msg = str(err.value)
    assert f"unknown key(s) ['{key}']" in msg and where in msg and "allowed keys:" in msg
    assert "train.yaml" in msg  # the file


def test_defaults_are_the_dataclass_fields(tmp_path):
    cfg = load_train_config("sac", _write(tmp_path, {"algo": "sac"}))
    assert isinstance(cfg, TrainConfig)
    assert cfg.residual == ResidualConfig() and cfg.eval == EvalConfig()
    assert cfg.residual.scale == DEFAULT_RESIDUAL_SCALE
    assert cfg.eval.episode_seeds == [100_000, 100_001, 100_002] and cfg.eval.episodes == 3
    assert (cfg.n_envs, cfg.n_timesteps, cfg.obs_exclude) == (1, 10_000, ("t_over_T",))
    assert cfg.run_config.name == "dawson1994.yaml" and cfg.run.band > 0
    # the wrapper's own default is the same constant
    import inspect

    assert inspect.signature(ResidualActionWrapper).parameters["scale"].default == DEFAULT_RESIDUAL_SCALE
    # the source holds the saved top-level defaults, not the sections'
    assert cfg.source["n_envs"] == 1 and cfg.source["obs_exclude"] == ["t_over_T"]
    assert cfg.source["residual"] == {}


@pytest.mark.parametrize(("override", "match"), [
    ({"residual.scale": -1.0}, "residual.scale must be > 0"),
    ({"residual.clip_base": "false"}, "residual.clip_base must be true or false"),
    ({"eval.n_episodes": 0}, "eval.n_episodes must be an integer >= 1"),
    ({"n_envs": 2.5}, "n_envs must be an integer"),
    ({"normalize.norm_obs": 1}, "normalize.norm_obs must be true or false"),
])
def test_bad_values_are_named(override, match):
    with pytest.raises(ConfigError, match=match):
        load_train_config("ppo", overrides=override)


# the train configs shipped (configs/train/ also holds a run config that some name as run_config)
SHIPPED = [p for p in sorted(DEFAULT_TRAIN_DIR.rglob("*.yaml")) if "algo" in yaml.safe_load(p.read_text())]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_train_config_loads(path):
    algo = yaml.safe_load(path.read_text())["algo"]
    cfg = load_train_config(algo, path)
    assert cfg.algo == algo and cfg.config_path == path.resolve()


def test_with_overrides_checks_and_keeps_the_parsed_run_config():
    cfg = load_train_config("ppo")
    new = cfg.with_overrides({"residual.scale": 2000.0, "hyperparams.gamma": 0.9})
    assert new.residual.scale == 2000.0 and new.hyperparams["gamma"] == 0.9
    assert cfg.residual.scale == 8000.0  # frozen: the original is unchanged
    assert new.run is cfg.run  # same run config file: not parsed again
    with pytest.raises(ConfigError, match="unknown key"):
        cfg.with_overrides({"residual.sclae": 1.0})
    other = cfg.with_overrides({"run_config": "configs/tasks/QuantizedElectromechRL-v0.yaml"})
    assert other.run.env_id == "predef_env/QuantizedElectromechRL-v0"


def test_predef_train_parses_the_run_config_once(tmp_path, monkeypatch):
    """Counted across every module that bound ``load_run_config``, until training ends."""
    from agents.cli import main

    calls = []
    original = run_config_module.load_run_config

    def counted(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    for module in list(sys.modules.values()):
        if getattr(module, "load_run_config", None) is original:
            monkeypatch.setattr(module, "load_run_config", counted)
    argv = ["train", "--algo", "ppo", "--residual", "--timesteps", "64", "--out", str(tmp_path / "r"),
            "--no-progress-bar", "--env", "t_final=1.0", "--set", "n_envs=2",
            "--set", "hyperparams.n_steps=32", "--set", "hyperparams.batch_size=32",
            "--set", "eval.n_episodes=1", "--set", "eval_env_overrides={t_final: 1.0}"]
    assert main(argv) == 0
    assert len(calls) == 1, calls


@pytest.mark.parametrize("residual", [False, True], ids=["scratch", "residual"])
def test_the_stack_action_layer_applies_what_the_per_env_wrappers_do(residual):
    from agents.learning.envs import build_env
    from agents.learning.vec_envs import VecRescaleAction, VecResidualAction, action_wrapper, build_vec_env

    cfg = load_train_config("ppo", overrides={"env_overrides": {"t_final": 1.0}})
    layer = action_wrapper(build_vec_env(cfg, residual, 2))
    single = build_env(cfg, residual)
    if residual:
        assert isinstance(layer, VecResidualAction)
        assert layer.base_obs_scale == single.get_wrapper_attr("base_obs_scale")
        assert layer.scale == single.get_wrapper_attr("scale") == cfg.residual.scale
    else:
        assert isinstance(layer, VecRescaleAction)
        assert layer.u_limit == single.get_wrapper_attr("u_limit")
