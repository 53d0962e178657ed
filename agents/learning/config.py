"""Train configs (``configs/train/ALGO.yaml``): read once, checked key by key, typed.

:func:`load_train_config` reads a train YAML, applies dotted overrides
(``"hyperparams.learning_rate"``, ``"residual.scale"``) and returns a :class:`TrainConfig`: a
frozen dataclass with one section dataclass per block (:class:`NormalizeConfig`,
:class:`ScratchConfig`, :class:`ResidualConfig`, :class:`EvalConfig`, :class:`InitFrom`), every
default written once in those fields, and the run config it names parsed once
(:attr:`TrainConfig.run`). Unknown keys, at the top or in a section, are a
:class:`~predef_env.config.ConfigError` naming the key and the allowed ones. ``run_config``,
``controller`` and ``init_from.run`` resolve relative to the YAML's folder, then the project
root, then the current directory.

:attr:`TrainConfig.source` is the checked mapping as written (the YAML with the overrides, paths
resolved, the top-level defaults filled in): what ``resolved_config.yaml`` saves, and where
:meth:`TrainConfig.with_overrides` starts from. :data:`ALGOS` is the one table of algorithms
(name -> Stable-Baselines3 class name).
"""

from __future__ import annotations

import copy
import dataclasses
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.learning.residual import DEFAULT_RESIDUAL_SCALE
from agents.paths import CONFIG_DIR, PROJECT_ROOT, resolve_config
from agents.run_config import RunConfig, load_run_config
from predef_env.config import (
    ConfigError,
    check_bool,
    check_int,
    check_positive,
    from_dict,
    load_yaml,
    reject_unknown,
)

__all__ = [
    "ALGOS",
    "DEFAULT_TRAIN_DIR",
    "DEFAULT_RUN_CONFIG",
    "TrainConfig",
    "NormalizeConfig",
    "ScratchConfig",
    "ResidualConfig",
    "EvalConfig",
    "InitFrom",
    "load_train_config",
    "deep_update",
    "set_dotted",
    "PATH_KEYS",
    "portable_paths",
    "run_files",
]


# algorithm name (``--algo``, the YAML's ``algo``) -> Stable-Baselines3 class name
ALGOS: dict[str, str] = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}
DEFAULT_TRAIN_DIR = CONFIG_DIR / "train"
DEFAULT_RUN_CONFIG = CONFIG_DIR / "dawson1994.yaml"
EVAL_SEED_BASE = 100_000  # held-out evaluation seeds: 100000, 100001, ... unless eval.seeds


def _optional(name: str, value: Any, check) -> Any:
    return None if value is None else check(name, value)


@dataclasses.dataclass(frozen=True)
class NormalizeConfig:
    """VecNormalize settings (``normalize:``)."""

    norm_obs: bool = True
    norm_reward: bool = False
    clip_obs: float = 10.0
    clip_reward: float = 10.0

    def __post_init__(self) -> None:
        for key in ("norm_obs", "norm_reward"):
            object.__setattr__(self, key, check_bool(f"normalize.{key}", getattr(self, key)))
        for key in ("clip_obs", "clip_reward"):
            object.__setattr__(self, key, check_positive(f"normalize.{key}", getattr(self, key)))


@dataclasses.dataclass(frozen=True)
class ScratchConfig:
    """From-scratch agents (``scratch:``): u = u_limit a; ``u_limit`` rad/s^3, None = the env's bound."""

    u_limit: float | None = None
    hyperparams: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "u_limit", _optional("scratch.u_limit", self.u_limit, check_positive))
        object.__setattr__(self, "hyperparams", _mapping("scratch.hyperparams", self.hyperparams))


@dataclasses.dataclass(frozen=True)
class ResidualConfig:
    """Residual agents (``residual:``): u = u_base + scale a on the base controller.

    ``scale`` and ``base_obs_scale`` are rad/s^3 (``base_obs_scale`` None: the reward's
    effort scale); ``log_std_init`` is PPO's (and SAC's log-std bias), ``noise_std`` TD3's
    action noise; the actor is held for the first ``warmup_steps`` env steps.
    """

    scale: float = DEFAULT_RESIDUAL_SCALE
    include_base_action_in_obs: bool = False
    base_obs_scale: float | None = None
    clip_base: bool = False
    zero_init: bool = True
    log_std_init: float | None = None
    noise_std: float | None = None
    warmup_steps: int = 0
    hyperparams: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "scale", check_positive("residual.scale", self.scale))
        for key in ("include_base_action_in_obs", "clip_base", "zero_init"):
            set_(self, key, check_bool(f"residual.{key}", getattr(self, key)))
        set_(self, "base_obs_scale", _optional("residual.base_obs_scale", self.base_obs_scale,
                                               check_positive))
        set_(self, "log_std_init", _optional("residual.log_std_init", self.log_std_init, _number))
        set_(self, "noise_std", _optional("residual.noise_std", self.noise_std, _number))
        set_(self, "warmup_steps", check_int("residual.warmup_steps", self.warmup_steps, 0))
        set_(self, "hyperparams", _mapping("residual.hyperparams", self.hyperparams))


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """The EvalCallback (``eval:``): every ``freq`` env steps, ``n_episodes`` held-out episodes
    (seeds ``seeds``, cycled, or 100000, 100001, ...; default 3 episodes, or one per seed);
    a run ends once its best evaluation is ``plateau_fraction`` of the budget old (after
    ``plateau_min_steps`` env steps); None: never."""

    freq: int = 10_000
    n_episodes: int | None = None
    seeds: Sequence[int] | None = None
    plateau_fraction: float | None = None
    plateau_min_steps: int | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "freq", check_int("eval.freq", self.freq, 1))
        set_(self, "n_episodes", _optional("eval.n_episodes", self.n_episodes,
                                           lambda n, v: check_int(n, v, 1)))
        if self.seeds is not None:
            if isinstance(self.seeds, (str, Mapping)) or not isinstance(self.seeds, Sequence) \
                    or not self.seeds:
                raise ConfigError(f"eval.seeds must be a non-empty list of integers or null, "
                                  f"got {self.seeds!r}")
            set_(self, "seeds", tuple(check_int("eval.seeds", s, 0) for s in self.seeds))
        frac = self.plateau_fraction
        if frac is not None and (isinstance(frac, bool) or not isinstance(frac, (int, float))
                                 or not 0.0 < frac <= 1.0):
            raise ConfigError(f"eval.plateau_fraction must be a number in (0, 1] (the flat share "
                              f"of the budget that ends a run) or null, got {frac!r}")
        steps = self.plateau_min_steps
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, (int, float))
                                  or not 0 <= steps < float("inf")):
            raise ConfigError(f"eval.plateau_min_steps must be an integer >= 0 (env steps before "
                              f"the plateau rule may end a run) or null, got {steps!r}")

    @property
    def episode_seeds(self) -> list[int]:
        """The held-out seeds the evaluation episodes cycle through."""
        if self.seeds:
            return list(self.seeds)
        return [EVAL_SEED_BASE + i for i in range(3 if self.n_episodes is None else self.n_episodes)]

    @property
    def episodes(self) -> int:
        """Episodes per evaluation (``n_episodes``, or one per seed)."""
        return len(self.episode_seeds) if self.n_episodes is None else self.n_episodes


@dataclasses.dataclass(frozen=True)
class InitFrom:
    """``init_from: {run: DIR, which: best|final}``: fine-tune a finished run
    (:func:`agents.learning.finetune.init_from_run`)."""

    run: Path
    which: str = "best"


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number or null, got {value!r}")
    return float(value)


def _mapping(name: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name} must be a mapping, got {value!r}")
    return dict(value)


# the top-level keys a train YAML may hold (config_path is added by the loader)
_TOP_KEYS = ("algo", "description", "run_config", "controller", "n_timesteps", "n_envs",
             "env_overrides", "eval_env_overrides", "obs_exclude", "normalize", "scratch",
             "residual", "hyperparams", "eval", "checkpoint_freq", "checkpoint_keep", "torch_threads",
             "init_from")
_SECTIONS = {"normalize": NormalizeConfig, "scratch": ScratchConfig, "residual": ResidualConfig,
             "eval": EvalConfig}


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """One train config, checked and typed (see the module docstring).

    Attributes:
        algo: a key of :data:`ALGOS`.
        run: the run config that ``run_config`` names, parsed once.
        run_config: its file.
        config_path: the train YAML read.
        controller: the residual base controller (a YAML path or a mapping; None: the run
            config's).
        n_timesteps: default budget in env steps.
        n_envs: rows of the batched training env.
        env_overrides: env settings of training (and, but ``t_final``, of evaluation).
        eval_env_overrides: env settings of evaluation on top.
        obs_exclude: observation entries the agent does not get.
        hyperparams: the algorithm class's keyword arguments (both agents; the sections'
            ``hyperparams`` go on top).
        checkpoint_freq, checkpoint_keep: env steps between checkpoints, newest kept (0: all).
        torch_threads: torch's intra-op threads.
        source: the checked mapping as written, what ``resolved_config.yaml`` saves.
    """

    algo: str
    run: RunConfig
    run_config: Path
    config_path: Path
    description: str | None = None
    controller: Any = None
    n_timesteps: int = 10_000
    n_envs: int = 1
    env_overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    eval_env_overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    obs_exclude: tuple[str, ...] = ("t_over_T",)
    normalize: NormalizeConfig = dataclasses.field(default_factory=NormalizeConfig)
    scratch: ScratchConfig = dataclasses.field(default_factory=ScratchConfig)
    residual: ResidualConfig = dataclasses.field(default_factory=ResidualConfig)
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)
    hyperparams: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    checkpoint_freq: int = 25_000
    checkpoint_keep: int = 2
    torch_threads: int = 1
    init_from: InitFrom | None = None
    source: Mapping[str, Any] = dataclasses.field(default_factory=dict, compare=False, repr=False)

    def agent(self, residual: bool) -> ScratchConfig | ResidualConfig:
        """The section of the residual (or from-scratch) agent."""
        return self.residual if residual else self.scratch

    def env_settings(self, evaluation: bool = False) -> dict[str, Any]:
        """Env settings on top of the run config's: ``env_overrides`` for training; for
        evaluation the same without ``t_final`` (the run config's full horizon), then
        ``eval_env_overrides``."""
        return eval_env_settings(self.source) if evaluation else dict(self.env_overrides)

    def with_overrides(self, overrides: Mapping[str, Any]) -> TrainConfig:
        """This config with dotted keys set (checked as on loading); the run config is parsed
        again only if ``run_config`` changes."""
        raw = copy.deepcopy({k: v for k, v in self.source.items() if k != "config_path"})
        for dotted, value in overrides.items():
            set_dotted(raw, dotted, value)
        source = _checked_source(_numbers(raw), self.algo, self.config_path)
        same_run = source["run_config"] == self.source["run_config"]
        return _typed(source, self.run if same_run else None)


def deep_update(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in new.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_update(dict(out[key]), value)
        else:
            out[key] = copy.deepcopy(value)
    return out


_FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _numbers(value: Any) -> Any:
    """Turn numeric strings into floats, recursively (YAML 1.1 reads ``1e-3`` as a string)."""
    if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
        return float(value)
    if isinstance(value, Mapping):
        return {k: _numbers(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_numbers(v) for v in value]
    return value


def set_dotted(cfg: dict[str, Any], dotted: str, value: Any) -> None:
    """``cfg[a][b][c] = value`` for ``dotted`` "a.b.c" (missing mappings are created)."""
    keys = dotted.split(".")
    node = cfg
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ConfigError(f"cannot set {dotted!r}: {key!r} is not a mapping")
    node[keys[-1]] = value


def load_train_config(algo: str, config_path: str | Path | None = None,
                      overrides: Mapping[str, Any] | None = None, *,
                      run_config: str | Path | None = None, controller: str | Path | None = None,
                      env_overrides: Mapping[str, Any] | None = None) -> TrainConfig:
    """Read ``configs/train/ALGO.yaml`` (or ``config_path``: a path or a shipped train config's
    name, :func:`~agents.paths.resolve_config`), check it, apply overrides.

    Args:
        algo: a key of :data:`ALGOS` (the YAML's ``algo`` must agree).
        config_path: the train YAML (default ``configs/train/ALGO.yaml``).
        overrides: dotted train-config keys (``"hyperparams.learning_rate"``,
            ``"residual.scale"``) and their values.
        run_config, controller: replace the YAML's run config / base controller (a path or a
            shipped name, as ``predef train --run-config`` / ``--controller`` take them).
        env_overrides: env settings on top of the YAML's ``env_overrides``.

    Returns:
        The :class:`TrainConfig`, its run config parsed (once).

    Raises:
        ConfigError: an unknown key (naming it and the allowed ones), a value out of its range,
            an algo mismatch, a missing ``init_from`` run or an invalid run config.
    """
    if algo not in ALGOS:
        raise ConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    path = (resolve_config(config_path, "train", what="train config") if config_path is not None
            else DEFAULT_TRAIN_DIR / f"{algo}.yaml")
    raw = load_yaml(path)
    for dotted, value in (overrides or {}).items():
        set_dotted(raw, dotted, value)
    source = _checked_source(_numbers(raw), algo, path)
    # the caller's replacements go where the YAML's values were (resolved_config.yaml's order)
    if run_config is not None:
        source["run_config"] = str(resolve_config(run_config, "run", what="run_config"))
    if controller is not None:
        source["controller"] = str(resolve_config(controller, "controller", what="controller"))
    if env_overrides:
        source["env_overrides"] = {**source["env_overrides"], **env_overrides}
    return _typed(source)


def _checked_source(cfg: dict[str, Any], algo: str, path: Path) -> dict[str, Any]:
    """The train YAML's mapping checked key by key, paths resolved, top-level defaults set."""
    where = f"train config {path}"
    reject_unknown(where, cfg, _TOP_KEYS)
    if cfg.setdefault("algo", algo) != algo:
        raise ConfigError(f"{path} is for algo {cfg['algo']!r}, not {algo!r}")
    for key in _SECTIONS:
        cfg[key] = dict(cfg.get(key) or {})
    base_dir = path.resolve().parent
    cfg["init_from"] = _init_from(cfg.get("init_from"), where, base_dir)
    cfg["run_config"] = str(_resolve(cfg.get("run_config") or DEFAULT_RUN_CONFIG, base_dir))
    if isinstance(cfg.get("controller"), str):
        cfg["controller"] = str(_resolve(cfg["controller"], base_dir))
    for key in _SAVED_DEFAULTS:  # saved with the run, so a later default change cannot alter it
        value = _default(key)
        cfg.setdefault(key, list(value) if isinstance(value, tuple) else value)
    cfg["config_path"] = str(path.resolve())
    return cfg


# top-level defaults written into the source (resolved_config.yaml); the sections' and
# n_timesteps' defaults stay in the dataclasses only
_SAVED_DEFAULTS = ("n_envs", "env_overrides", "eval_env_overrides", "obs_exclude", "hyperparams",
                   "checkpoint_freq", "checkpoint_keep", "torch_threads")


def _default(name: str) -> Any:
    """The default of the :class:`TrainConfig` field ``name`` (a fresh one for a factory)."""
    field = next(f for f in dataclasses.fields(TrainConfig) if f.name == name)
    return field.default if field.default is not dataclasses.MISSING else field.default_factory()


def _typed(source: dict[str, Any], run: RunConfig | None = None) -> TrainConfig:
    """The :class:`TrainConfig` of a checked source (``run``: its run config, if parsed)."""
    path = source["config_path"]
    where = f"train config {path}"
    try:
        sections = {key: from_dict(cls, source[key], f"{where}: {key}")
                    for key, cls in _SECTIONS.items()}
        keep = source["checkpoint_keep"]
        if isinstance(keep, bool) or not isinstance(keep, int):
            raise ConfigError(f"checkpoint_keep must be an integer (newest checkpoints kept; "
                              f"0 keeps all), got {keep!r}")
        exclude = source["obs_exclude"] or []
        if isinstance(exclude, str) or not all(isinstance(n, str) for n in exclude):
            raise ConfigError(f"obs_exclude must be a list of observation names, got {exclude!r}")
        init = source["init_from"]
        fields = dict(
            algo=source["algo"], run_config=Path(source["run_config"]), config_path=Path(path),
            description=source.get("description"), controller=source.get("controller"),
            n_timesteps=check_int("n_timesteps", source.get("n_timesteps", _default("n_timesteps")), 1),
            n_envs=check_int("n_envs", source["n_envs"], 1),
            env_overrides=_mapping("env_overrides", source["env_overrides"]),
            eval_env_overrides=_mapping("eval_env_overrides", source["eval_env_overrides"]),
            obs_exclude=tuple(exclude), hyperparams=_mapping("hyperparams", source["hyperparams"]),
            checkpoint_freq=check_int("checkpoint_freq", source["checkpoint_freq"], 1),
            checkpoint_keep=keep, torch_threads=check_int("torch_threads", source["torch_threads"], 1),
            init_from=None if init is None else InitFrom(Path(init["run"]), init["which"]),
            **sections)
    except ConfigError as exc:
        if str(exc).startswith(where) or str(exc).startswith("unknown key"):
            raise
        raise ConfigError(f"{where}: {exc}") from None
    if run is None:
        run = load_run_config(source["run_config"])  # the one place a train config parses it
    return TrainConfig(run=run, source=source, **fields)


def run_files(run: str | Path, which: str) -> tuple[Path, Path]:
    """(model, VecNormalize statistics) of a run directory written by ``predef train``:
    ``which`` "final" -> model.zip, vecnormalize.pkl; "best" -> best_model.zip,
    vecnormalize_best.pkl (the best EvalCallback mean)."""
    run = Path(run)
    if which == "final":
        return run / "model.zip", run / "vecnormalize.pkl"
    return run / "best_model.zip", run / "vecnormalize_best.pkl"


def _init_from(spec: Any, where: str, base_dir: Path) -> dict[str, str] | None:
    """``init_from: {run: DIR, which: best|final}`` checked (the run holds that model), the
    run directory resolved; null: a fresh network."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where}: init_from must be a mapping {{run: DIR, which: "
                          f"best|final}} or null, got {spec!r}")
    spec = dict(spec)
    reject_unknown(f"{where}: init_from", spec, [f.name for f in dataclasses.fields(InitFrom)])
    which = spec.get("which", InitFrom.which)
    if which not in ("best", "final"):
        raise ConfigError(f"{where}: init_from.which must be 'best' or 'final', got {which!r}")
    if not isinstance(spec.get("run"), (str, Path)):
        raise ConfigError(f"{where}: init_from.run must be a run directory, got {spec.get('run')!r}")
    run = _resolve(spec["run"], base_dir)
    model, _ = run_files(run, which)
    if not model.is_file():
        raise ConfigError(f"{where}: init_from.run {spec['run']!r} has no {model.name} "
                          f"(a run directory written by predef train, which={which!r})")
    return {"run": str(run), "which": which}


def _resolve(p: str | Path, base_dir: Path) -> Path:
    p = Path(p)
    if p.is_absolute():
        return p
    candidates = [root / p for root in (base_dir, PROJECT_ROOT, Path.cwd())]
    if p.parts[:1] == ("configs",):  # a shipped config: also found in a wheel (agents.configs)
        candidates.append(CONFIG_DIR.joinpath(*p.parts[1:]))
    for c in candidates:
        if c.exists():
            return c.resolve()
    return (base_dir / p).resolve()


def eval_env_settings(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Env settings of evaluation of a train config's mapping (its source, or a saved
    ``resolved_config.yaml``): ``env_overrides`` without ``t_final`` (the run config's full
    horizon), then ``eval_env_overrides``."""
    out = {k: v for k, v in (cfg.get("env_overrides") or {}).items() if k != "t_final"}
    return {**out, **(cfg.get("eval_env_overrides") or {})}


# keys of a train config's source that hold file paths (saved portably, see portable_paths)
PATH_KEYS = ("run_config", "controller", "config_path")


def portable_paths(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``cfg`` (a train config's source) with the file paths of :data:`PATH_KEYS` as
    :func:`agents.paths.portable_path` records them (``configs/...`` or relative to the
    project), as saved next to results."""
    from agents.paths import portable_path

    out = {k: (portable_path(v) if k in PATH_KEYS and isinstance(v, str) else v)
           for k, v in cfg.items()}
    if isinstance(out.get("init_from"), Mapping):  # the run fine-tuned from
        out["init_from"] = {**out["init_from"], "run": portable_path(out["init_from"]["run"])}
    return out
