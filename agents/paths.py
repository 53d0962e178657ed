"""Where the project's folders are, found one way: from the ``agents`` package upwards.

``PROJECT_ROOT`` is the nearest folder above the ``agents`` package that holds both
``pyproject.toml`` and ``configs/`` (the checkout of an editable install); without one (a
non-editable install) it is the current directory. Every default path to a config file
(``configs/train/ALGO.yaml``, ``configs/dawson1994.yaml``) is built from it, so no module
depends on how deep it sits in the package.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["PROJECT_ROOT", "CONFIG_DIR"]


def _project_root() -> Path:
    package = Path(__file__).resolve().parent
    for folder in package.parents:
        if (folder / "pyproject.toml").is_file() and (folder / "configs").is_dir():
            return folder
    return Path.cwd()


PROJECT_ROOT = _project_root()
CONFIG_DIR = PROJECT_ROOT / "configs"
