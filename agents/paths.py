"""Where the project's folders are, and config files found by path or by name from anywhere.

The shipped configs (the checkout's ``configs/``) are package data: ``setup.py`` installs
them as the package ``agents.configs``, so :data:`CONFIG_DIR` comes from
``importlib.resources`` and is the same folder in an editable install and a wheel.
:func:`resolve_config` turns what a user wrote (``tuned``, ``configs/controller/tuned.yaml``,
``../my.yaml``) into a file, from any working directory: a relative path is looked up
against the file that names it (``base_dir``), then the current directory, then the shipped
configs; a bare name is a shipped config of that kind (``tuned`` ->
``configs/controller/tuned.yaml`` for a controller, ``configs/tuned.yaml`` for a run config),
and a name with folders one inside that kind's folder (``tuned/ppo_QuantizedElectromechRL-v0``
-> ``configs/train/tuned/ppo_QuantizedElectromechRL-v0.yaml`` for a train config).
:func:`portable_path` is how saved files record a config: ``configs/...`` for a shipped one,
relative to the project for other files inside it, never an absolute machine path there.

``PROJECT_ROOT`` is the nearest folder above the ``agents`` package that holds both
``pyproject.toml`` and ``configs/`` (an editable checkout); without one (a wheel) it is the
current directory.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

from predef_env.config import ConfigError

__all__ = ["PROJECT_ROOT", "CONFIG_DIR", "CONFIG_KINDS", "resolve_config", "portable_path",
           "rel_path", "shipped_configs"]


def _project_root() -> Path:
    package = Path(__file__).resolve().parent
    for folder in package.parents:
        if (folder / "pyproject.toml").is_file() and (folder / "configs").is_dir():
            return folder
    return Path.cwd()


PROJECT_ROOT = _project_root()
CONFIG_DIR = Path(str(importlib.resources.files("agents.configs")))

# kind of config -> its sub-folder of CONFIG_DIR (where a bare name is looked up)
CONFIG_KINDS: dict[str, str] = {"run": "", "controller": "controller", "train": "train",
                                "task": "tasks"}
_SUFFIXES = (".yaml", ".yml")


def shipped_configs(kind: str = "run") -> list[str]:
    """Names of the shipped configs of ``kind``: file stems in its folder, and for a kind with
    its own folder also those of its sub-folders (``tuned/ppo_QuantizedElectromechRL-v0``)."""
    folder = CONFIG_DIR / CONFIG_KINDS[kind]
    files = folder.rglob("*") if CONFIG_KINDS[kind] else folder.iterdir()
    return sorted(p.relative_to(folder).with_suffix("").as_posix() for p in files
                  if p.suffix in _SUFFIXES)


def resolve_config(spec: str | os.PathLike, kind: str = "run",
                   base_dir: str | os.PathLike | None = None, what: str = "config") -> Path:
    """The config file ``spec`` names (see the module docstring); ConfigError if none.

    Args:
        spec: a path (absolute, or relative to ``base_dir`` / the current directory /
            the project, ``configs/...`` included) or a shipped config's name.
        kind: ``run``, ``controller``, ``train`` or ``task`` (:data:`CONFIG_KINDS`).
        base_dir: the folder of the file that names ``spec`` (None: only the current directory).
        what: how error messages name the input (e.g. ``--config``).
    """
    if kind not in CONFIG_KINDS:
        raise ConfigError(f"config kind must be one of {sorted(CONFIG_KINDS)}, got {kind!r}")
    text = os.fspath(spec)
    if not text.strip():
        raise ConfigError(f"{what} must name a config file or a shipped config, got ''")
    path = Path(text).expanduser()
    candidates: list[Path] = []
    if path.is_absolute():
        candidates.append(path)
    else:
        if base_dir is not None:
            candidates.append(Path(base_dir) / path)
        candidates += [Path.cwd() / path, PROJECT_ROOT / path]
        if path.parts and path.parts[0] == "configs":  # configs/... from any directory
            candidates.append(CONFIG_DIR.joinpath(*path.parts[1:]))
        # a shipped config's name; in a kind's own folder also a nested one (tuned/NAME)
        if path.suffix not in _SUFFIXES and (len(path.parts) == 1 or CONFIG_KINDS[kind]):
            folder = CONFIG_DIR / CONFIG_KINDS[kind]
            candidates += [folder.joinpath(*path.parts[:-1], f"{path.name}{s}") for s in _SUFFIXES]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    for c in candidates:
        if c.is_dir():
            raise ConfigError(f"{what} {text!r} is a directory, not a YAML file")
    raise ConfigError(f"{what} {text!r} not found (a YAML path, or a shipped {kind} config: "
                      f"{shipped_configs(kind)})")


def rel_path(path: str | os.PathLike) -> str:
    """``path`` resolved and made relative to :data:`PROJECT_ROOT` (for tables, logs and grid
    points), or the resolved absolute path of a file outside the project."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(PROJECT_ROOT))
    except ValueError:
        return str(p)


def portable_path(path: str | os.PathLike) -> str:
    """How saved files record ``path``: ``configs/...`` for a shipped config, relative to the
    project for a file inside it, else as given (a file outside the project)."""
    p = Path(path)
    resolved = p.resolve() if p.is_absolute() or p.exists() else p
    for root, prefix in ((CONFIG_DIR.resolve(), Path("configs")), (PROJECT_ROOT.resolve(), Path())):
        try:
            return (prefix / resolved.relative_to(root)).as_posix()
        except ValueError:
            continue
    return os.fspath(path)
