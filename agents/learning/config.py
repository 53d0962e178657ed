"""Train configs (``configs/train/ALGO.yaml``): read, checked key by key, overridden by dotted keys.

:func:`load_train_config` returns a plain dict with every section present (``normalize``,
``scratch``, ``residual``, ``eval``; unknown keys are a
:class:`~predef_env.config.ConfigError`), ``run_config`` and ``controller`` resolved to
absolute paths (relative to the YAML's folder, then the project root, then the current
directory) and the defaults filled in. :data:`ALGOS` is the one table of algorithms
(name -> Stable-Baselines3 class name).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from agents.paths import CONFIG_DIR, PROJECT_ROOT
from agents.run_config import RunConfig, load_run_config
from predef_env.config import ConfigError, load_yaml, reject_unknown

__all__ = [
    "ALGOS",
    "DEFAULT_TRAIN_DIR",
    "DEFAULT_RUN_CONFIG",
    "load_train_config",
    "train_run_config",
    "deep_update",
    "PATH_KEYS",
    "portable_paths",
    "run_files",
]


# algorithm name (``--algo``, the YAML's ``algo``) -> Stable-Baselines3 class name
ALGOS: dict[str, str] = {"ppo": "PPO", "sac": "SAC", "td3": "TD3"}
DEFAULT_TRAIN_DIR = CONFIG_DIR / "train"
DEFAULT_RUN_CONFIG = CONFIG_DIR / "dawson1994.yaml"

_TOP_KEYS = ("algo", "description", "run_config", "controller", "n_timesteps", "n_envs",
             "env_overrides", "eval_env_overrides", "obs_exclude", "normalize", "scratch",
             "residual", "hyperparams", "eval", "checkpoint_freq", "checkpoint_keep", "torch_threads",
             "init_from")
_NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward")
_SCRATCH_KEYS = ("u_limit", "hyperparams")
_RESIDUAL_KEYS = ("scale", "include_base_action_in_obs", "base_obs_scale", "clip_base", "zero_init",
                  "log_std_init", "noise_std", "warmup_steps", "hyperparams")
_EVAL_KEYS = ("freq", "n_episodes", "seeds", "plateau_fraction", "plateau_min_steps")
_INIT_FROM_KEYS = ("run", "which")


def deep_update(base: dict[str, Any], new: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in new.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_update(dict(out[key]), value)
        else:
            out[key] = copy.deepcopy(value)
    return out


_FLOAT_RE = None


def _numbers(value: Any) -> Any:
    """Turn numeric strings into floats, recursively (YAML 1.1 reads ``1e-3`` as a string)."""
    global _FLOAT_RE
    if _FLOAT_RE is None:
        import re

        _FLOAT_RE = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
    if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
        return float(value)
    if isinstance(value, Mapping):
        return {k: _numbers(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_numbers(v) for v in value]
    return value


def _set_dotted(cfg: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = cfg
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ConfigError(f"cannot set {dotted!r}: {key!r} is not a mapping")
    node[keys[-1]] = value


def load_train_config(algo: str, config_path: str | Path | None = None,
                      overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Read ``configs/train/ALGO.yaml`` (or ``config_path``), check keys, apply overrides.

    ``overrides`` maps dotted keys (``"hyperparams.learning_rate"``, ``"residual.scale"``) to
    values. ``run_config`` and ``controller`` are resolved relative to the YAML's folder.
    """
    if algo not in ALGOS:
        raise ConfigError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    path = Path(config_path) if config_path is not None else DEFAULT_TRAIN_DIR / f"{algo}.yaml"
    cfg = load_yaml(path)
    for dotted, value in (overrides or {}).items():
        _set_dotted(cfg, dotted, value)
    cfg = _numbers(cfg)
    reject_unknown(f"train config {path}", cfg, _TOP_KEYS)
    if cfg.setdefault("algo", algo) != algo:
        raise ConfigError(f"{path} is for algo {cfg['algo']!r}, not {algo!r}")
    for key, allowed in (("normalize", _NORMALIZE_KEYS), ("scratch", _SCRATCH_KEYS),
                         ("residual", _RESIDUAL_KEYS), ("eval", _EVAL_KEYS)):
        cfg[key] = dict(cfg.get(key) or {})
        reject_unknown(f"train config {path}: {key}", cfg[key], allowed)
    frac = cfg["eval"].get("plateau_fraction")
    if frac is not None and (isinstance(frac, bool) or not isinstance(frac, (int, float))
                             or not 0.0 < frac <= 1.0):
        raise ConfigError(f"train config {path}: eval.plateau_fraction must be a number in (0, 1] "
                          f"(the flat share of the budget that ends a run) or null, got {frac!r}")
    min_steps = cfg["eval"].get("plateau_min_steps")
    if min_steps is not None and (isinstance(min_steps, bool) or not isinstance(min_steps, (int, float))
                                  or not 0 <= min_steps < float("inf")):
        raise ConfigError(f"train config {path}: eval.plateau_min_steps must be an integer >= 0 "
                          f"(env steps before the plateau rule may end a run) or null, got {min_steps!r}")
    base_dir = path.resolve().parent
    cfg["init_from"] = _init_from(cfg.get("init_from"), path, base_dir)
    run_config = cfg.get("run_config") or DEFAULT_RUN_CONFIG
    cfg["run_config"] = str(_resolve(run_config, base_dir))
    if cfg.get("controller") is not None and isinstance(cfg["controller"], str):
        cfg["controller"] = str(_resolve(cfg["controller"], base_dir))
    cfg.setdefault("n_envs", 1)
    cfg.setdefault("env_overrides", {})
    cfg.setdefault("eval_env_overrides", {})
    cfg.setdefault("obs_exclude", ["t_over_T"])
    cfg.setdefault("hyperparams", {})
    cfg.setdefault("checkpoint_freq", 25_000)
    cfg.setdefault("checkpoint_keep", 2)  # newest checkpoints kept (<= 0: all)
    if isinstance(cfg["checkpoint_keep"], bool) or not isinstance(cfg["checkpoint_keep"], int):
        raise ConfigError(f"train config {path}: checkpoint_keep must be an integer (newest "
                          f"checkpoints kept; 0 keeps all), got {cfg['checkpoint_keep']!r}")
    cfg.setdefault("torch_threads", 1)
    cfg["config_path"] = str(path.resolve())
    return cfg


def run_files(run: str | Path, which: str) -> tuple[Path, Path]:
    """(model, VecNormalize statistics) of a run directory written by ``predef train``:
    ``which`` "final" -> model.zip, vecnormalize.pkl; "best" -> best_model.zip,
    vecnormalize_best.pkl (the best EvalCallback mean)."""
    run = Path(run)
    if which == "final":
        return run / "model.zip", run / "vecnormalize.pkl"
    return run / "best_model.zip", run / "vecnormalize_best.pkl"


def _init_from(spec: Any, path: Path, base_dir: Path) -> dict[str, str] | None:
    """``init_from: {run: DIR, which: best|final}``: start the networks (and the VecNormalize
    observation statistics) from a run directory that :func:`~agents.learning.training.train`
    wrote, i.e. fine-tune it; null: a fresh network."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ConfigError(f"train config {path}: init_from must be a mapping {{run: DIR, which: "
                          f"best|final}} or null, got {spec!r}")
    spec = dict(spec)
    reject_unknown(f"train config {path}: init_from", spec, _INIT_FROM_KEYS)
    which = spec.get("which", "best")
    if which not in ("best", "final"):
        raise ConfigError(f"train config {path}: init_from.which must be 'best' or 'final', got {which!r}")
    if not isinstance(spec.get("run"), (str, Path)):
        raise ConfigError(f"train config {path}: init_from.run must be a run directory, got "
                          f"{spec.get('run')!r}")
    run = _resolve(spec["run"], base_dir)
    model, _ = run_files(run, which)
    if not model.is_file():
        raise ConfigError(f"train config {path}: init_from.run {spec['run']!r} has no {model.name} "
                          f"(a run directory written by predef train, which={which!r})")
    return {"run": str(run), "which": which}


def _resolve(p: str | Path, base_dir: Path) -> Path:
    p = Path(p)
    if p.is_absolute():
        return p
    for root in (base_dir, PROJECT_ROOT, Path.cwd()):
        if (root / p).exists():
            return (root / p).resolve()
    return (base_dir / p).resolve()


def train_run_config(cfg: Mapping[str, Any]) -> RunConfig:
    """The run config a (loaded) train config names."""
    return load_run_config(cfg["run_config"])


# keys of a loaded train config that hold file paths (saved portably, see portable_paths)
PATH_KEYS = ("run_config", "controller", "config_path")


def portable_paths(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """``cfg`` with the file paths of :data:`PATH_KEYS` as :func:`agents.paths.portable_path`
    records them (``configs/...`` or relative to the project), as saved next to results."""
    from agents.paths import portable_path

    out = {k: (portable_path(v) if k in PATH_KEYS and isinstance(v, str) else v)
           for k, v in cfg.items()}
    if isinstance(out.get("init_from"), Mapping):  # the run fine-tuned from
        out["init_from"] = {**out["init_from"], "run": portable_path(out["init_from"]["run"])}
    return out
