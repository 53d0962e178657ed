"""Run configs: the one place that turns a run config into its environment and controller.

A *run config* (``configs/*.yaml``) describes one closed-loop experiment: the environment
settings (``env``, keyword arguments of :class:`predef_env.QuantizedElectromechEnv`), the
controller (a controller YAML path, relative to the run config's folder, or an inline
mapping, plus ``controller_overrides``), the start state ``x0``, the ``seed`` and the
settling ``band`` (rad). :func:`load_run_config` reads and validates one (unknown keys are a
:class:`~predef_env.config.ConfigError`); :func:`make_env` and :func:`make_controller` build
what it describes, the controller matched to the environment's ``dt`` and quantizer ``rho``
and built through :func:`agents.control.build_controller`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.control.kinds import build_controller
from agents.control.task_adapter import adapt_to_env
from agents.paths import portable_path, resolve_config
from predef_env import QuantizedElectromechEnv
from predef_env.config import ConfigError, check_positive, from_dict, load_yaml
from predef_env.env_config import check_horizon

__all__ = ["RunConfig", "load_run_config", "resolve_run_config", "make_env", "controller_dict",
           "make_controller", "env_settings"]


@dataclasses.dataclass
class RunConfig:
    """One closed-loop experiment.

    ``controller`` is a path to a controller YAML (relative paths resolve against the run
    config's folder) or an inline mapping. ``controller_overrides`` are applied on top.
    The controller's period and quantizer density follow the environment (``dt``, ``rho``)
    unless the controller config sets them differently, which is an error.
    """

    env: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    env_id: str | None = None  # a registered id whose settings ``env`` overrides (None: defaults)
    controller: Any = "controller/paper.yaml"
    controller_overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    x0: Sequence[float] | None = None
    seed: int = 0
    band: float = 0.05  # rad, for settling time and the verdicts
    description: str = ""
    base_dir: str = "."  # set by load_run_config; where relative paths resolve

    def __post_init__(self) -> None:
        self.band = check_positive("band", self.band)
        if not isinstance(self.env, Mapping):
            raise ConfigError("env must be a mapping of QuantizedElectromechEnv settings")
        if self.env_id is not None:
            env_settings(self)  # an unknown id fails here, naming env_id

    def with_overrides(self, env: Mapping[str, Any] | None = None,
                       controller: Mapping[str, Any] | None = None) -> RunConfig:
        return dataclasses.replace(self, env={**self.env, **(env or {})},
                                   controller_overrides={**self.controller_overrides,
                                                         **(controller or {})})


def load_run_config(path: str | Path) -> RunConfig:
    """Read and validate a run config: a YAML path or a shipped name (``tuned``).

    The environment it describes is built once here, so a bad env setting or a T_j beyond
    ``t_final`` is a ConfigError naming the file before anything runs.
    """
    path = resolve_config(path, "run", what="run config")
    data = load_yaml(path)
    data.setdefault("base_dir", str(path.parent))
    cfg = from_dict(RunConfig, data, f"run config {path}")
    try:
        env = make_env(cfg)
        check_horizon(env.config)
    except ConfigError as exc:
        raise ConfigError(f"run config {path}: env: {exc}") from None
    env.close()
    return cfg


def env_settings(cfg: RunConfig) -> dict[str, Any]:
    """The env keyword arguments: the registered settings of ``env_id``, then ``env``."""
    base: dict[str, Any] = {}
    if cfg.env_id is not None:
        import gymnasium as gym

        import predef_env  # noqa: F401  (registers the ids)

        try:
            spec = gym.spec(cfg.env_id)
        except gym.error.Error as exc:
            raise ConfigError(f"env_id {cfg.env_id!r} is not registered ({exc})") from None
        if spec.entry_point != "predef_env.env:QuantizedElectromechEnv":
            raise ConfigError(f"env_id must name a predef_env id, got {cfg.env_id!r}")
        base = dict(spec.kwargs)
    return {**base, **cfg.env}


def make_env(cfg: RunConfig, **overrides: Any) -> QuantizedElectromechEnv:
    """The environment of a run config (``overrides`` replace env settings)."""
    return QuantizedElectromechEnv(**{**env_settings(cfg), **overrides})


def controller_dict(cfg: RunConfig, spec: Any = None) -> dict[str, Any]:
    """The controller config mapping of a run config, with overrides applied."""
    spec = cfg.controller if spec is None else spec
    if isinstance(spec, (str, Path)):
        data = load_yaml(resolve_config(spec, "controller", cfg.base_dir, what="controller"))
    elif isinstance(spec, Mapping):
        data = dict(spec)
    else:
        raise ConfigError(f"controller must be a YAML path or a mapping, got {spec!r}")
    return {**data, **cfg.controller_overrides}


def make_controller(cfg: RunConfig, env: QuantizedElectromechEnv, spec: Any = None):
    """The controller of a run config (any kind of :data:`~agents.control.CONTROLLER_KINDS`),
    matched to the environment's dt and rho; on an RL id (scaled observation, supply-fraction
    action) wrapped in :class:`agents.control.task_adapter.TaskAdapter`."""
    return adapt_to_env(build_controller(_match_env(controller_dict(cfg, spec), env), env), env)


def _match_env(data: dict[str, Any], env: QuantizedElectromechEnv) -> dict[str, Any]:
    """The controller runs at the environment's period and knows its quantizer's density.

    ``dt`` in a controller file is the default period; the environment's ``dt`` replaces it
    (so the fine-rate mode changes both). ``rho`` is the env quantizer's (None if it has none
    or a quantizer without rho, which makes kappa = 0 in (51)).
    """
    base = getattr(env, "unwrapped", env)  # gym.make's wrappers do not forward dt or quantizer
    return {**data, "dt": base.dt, "rho": getattr(base.quantizer, "rho", None)}


def resolve_run_config(run_cfg: RunConfig | str | Path) -> tuple[RunConfig, str | None]:
    """A RunConfig and the path it came from, as saved files record it (``configs/...``, or
    relative to the project: :func:`agents.paths.portable_path`; None for an object)."""
    if isinstance(run_cfg, RunConfig):
        return run_cfg, None
    return load_run_config(run_cfg), portable_path(run_cfg)
