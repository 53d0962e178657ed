"""``provenance.json``: what made a run directory, written beside every command's results.

Every run directory a command writes (:func:`agents.outputs.run_directory`, and ``predef
train``'s resumable run folder, both through :func:`agents.outputs.write_provenance`) holds
one small ``provenance.json``::

    {"argv": ["predef", "evaluate", "--policy", "tuned", ...],   # as typed (paths portable)
     "command": "predef evaluate --policy tuned ...",            # the same, one shell line
     "config": {...},                                             # the resolved config, if any
     "git": {"commit": "f51eaad...", "dirty": false},             # null outside a checkout
     "python": "3.11.7", "packages": {"numpy": "2.3.1", ...},
     "started": "2026-12-23T18:40:01+00:00", "ended": "...", "wall_s": 12.3}

Paths in it are portable (:func:`agents.paths.portable_path`): project-relative inside the
project, as the user gave them outside it. ``argv`` is what the ``predef`` CLI was given
(:func:`recorded_command`); a library call made from Python records ``sys.argv`` of the
calling script.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from agents.paths import PROJECT_ROOT, portable_path

__all__ = ["PROVENANCE_FILE", "provenance", "recorded_command", "portable_values", "git_state"]

PROVENANCE_FILE = "provenance.json"
# the packages whose versions decide a result (numbers, models, statistics)
KEY_PACKAGES = ("predef-env", "numpy", "scipy", "gymnasium", "stable-baselines3", "torch", "optuna",
                "casadi", "rliable")

_ARGV: list[str] | None = None  # set by the CLI while a command runs


@contextlib.contextmanager
def recorded_command(argv: Sequence[str]) -> Iterator[None]:
    """While the block runs, provenance records ``argv`` (the CLI's words, program first)."""
    global _ARGV
    previous, _ARGV = _ARGV, [str(a) for a in argv]
    try:
        yield
    finally:
        _ARGV = previous


def _portable_word(word: str) -> str:
    """A command-line word with an absolute path inside the project made project-relative
    (``--out=/abs/x`` too); anything else as typed."""
    key, sep, value = word.partition("=") if word.startswith("-") else ("", "", word)
    if os.path.isabs(value):
        value = portable_path(value)
    return f"{key}{sep}{value}"


def portable_values(obj: Any) -> Any:
    """``obj`` (dicts, lists, strings, numbers) with every absolute path string made portable."""
    if isinstance(obj, dict):
        return {k: portable_values(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [portable_values(v) for v in obj]
    if isinstance(obj, os.PathLike):
        obj = os.fspath(obj)
    if isinstance(obj, str) and os.path.isabs(obj):
        return portable_path(obj)
    return obj


def git_state(root: Path = PROJECT_ROOT) -> dict[str, Any] | None:
    """``{"commit": sha, "dirty": bool}`` of the checkout at ``root``; None without one."""
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": bool(status.strip())}


def _versions() -> dict[str, str]:
    out = {}
    for name in KEY_PACKAGES:
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[name] = metadata.version(name)
    return out


def _iso(t: float) -> str:
    return _dt.datetime.fromtimestamp(t, _dt.timezone.utc).isoformat(timespec="seconds")


def provenance(config: Any = None, started: float | None = None) -> dict[str, Any]:
    """The provenance record of a run that started at ``started`` (``time.time()``) and ends now.

    Args:
        config: the run's resolved config (a dict or a dataclass), stored with portable paths.
        started: the start time (seconds since the epoch); None: now.
    """
    from predef_env.config import to_dict

    end = time.time()
    start = end if started is None else float(started)
    argv = [_portable_word(w) for w in (_ARGV if _ARGV is not None else sys.argv)]
    if _ARGV is None and argv:
        argv[0] = portable_path(argv[0]) if os.path.isabs(argv[0]) else argv[0]
    return {"argv": argv, "command": shlex.join(argv),
            "config": portable_values(to_dict(config)) if config is not None else None,
            "git": git_state(), "python": platform.python_version(), "packages": _versions(),
            "started": _iso(start), "ended": _iso(end), "wall_s": round(end - start, 3)}
