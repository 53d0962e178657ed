"""Writing a command's outputs: run directories filled atomically, strict JSON, exact CSV.

Run directories. :func:`run_directory` is how every command writes its ``--out`` folder::

    with run_directory(out, overwrite=False) as tmp:   # refused here if out holds files
        ...compute...; write_json(result, tmp / "summary.json")
    # out now holds everything, or (after an error or Ctrl-C) nothing new at all

The files go into a hidden sibling ``.NAME.partial-XXXX`` that is renamed to ``NAME`` only
when the block finishes, so a half-written folder never looks like a result, and an
existing folder that holds files is refused *before* computing unless ``overwrite``
(:func:`check_run_dir`, which the CLI also calls while validating arguments). An empty
existing folder is fine. A killed process can leave a ``.NAME.partial-*`` folder behind,
which no command reads; delete it at will.

JSON. :func:`write_json` and :func:`dumps_json` write strict JSON (RFC 8259, which has no
Infinity or NaN): a non-finite float is written as the *string* ``"Infinity"``,
``"-Infinity"`` or ``"NaN"`` (so ``float(value)`` reads it back, and "never settles"
stays distinct from "undefined"); :func:`read_json` turns those strings back into floats.
numpy scalars and arrays, tuples and dataclasses are converted on the way.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from predef_env.config import ConfigError, to_dict

__all__ = ["run_directory", "check_run_dir", "write_provenance", "write_json", "dumps_json", "read_json",
           "strict_json_value", "restrict_json_file", "write_csv", "NONFINITE_STRINGS"]

NONFINITE_STRINGS = {"Infinity": math.inf, "-Infinity": -math.inf, "NaN": math.nan}
_PARTIAL = ".partial-"


# --------------------------------------------------------------------------- run directories


def check_run_dir(out: str | os.PathLike, overwrite: bool = False, what: str = "--out") -> Path:
    """``out`` as a Path if a run may be written there; ConfigError naming ``what`` if not.

    Refused: a path that is a file, an existing folder that holds files (unless
    ``overwrite``), and a parent that exists but is not a writable folder.
    """
    path = Path(out)
    if not str(out).strip():
        raise ConfigError(f"{what} must name a folder, got ''")
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{what} {os.fspath(out)!r} is an existing file, not a folder")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise ConfigError(f"{what} {os.fspath(out)!r} already holds files; choose another folder "
                          "or pass --overwrite to replace it")
    parent = _existing_parent(path)
    if not parent.is_dir():
        raise ConfigError(f"{what} {os.fspath(out)!r}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {os.fspath(out)!r}: {parent} is not writable")
    return path


def _existing_parent(path: Path) -> Path:
    parent = path.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def run_directory(out: str | os.PathLike, overwrite: bool = False, config: Any = None) -> Iterator[Path]:
    """Fill a run directory under a temporary sibling name; rename it to ``out`` at the end.

    Yields the temporary folder. On success it gets ``provenance.json``
    (:mod:`agents.provenance`: the command, ``config``, commit, versions, times) and an
    existing ``out`` (empty, or any with ``overwrite``) is replaced; on an exception
    (KeyboardInterrupt included) the temporary folder is removed and ``out`` is left as it
    was. The folder's permissions follow the umask, as ``mkdir`` would give. See the module
    docstring.

    Args:
        out: the run directory.
        overwrite: replace an ``out`` that already holds files.
        config: the run's resolved config, recorded in ``provenance.json``.
    """
    path = check_run_dir(out, overwrite).absolute()
    started = time.time()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}{_PARTIAL}", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700 folders
    try:
        yield tmp
        write_provenance(tmp, config, started)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if path.exists():
        old = path.with_name(f".{path.name}.replaced-{tmp.name.rsplit('-', 1)[-1]}")
        os.replace(path, old)  # out is never missing and never half-replaced
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, path)


def write_provenance(folder: str | os.PathLike, config: Any = None, started: float | None = None) -> Path:
    """Write :func:`agents.provenance.provenance` to ``folder/provenance.json``; returns the file.

    Args:
        folder: the run directory.
        config: the run's resolved config.
        started: when the run started (``time.time()``); None: now.
    """
    from agents.provenance import PROVENANCE_FILE, provenance

    path = Path(folder) / PROVENANCE_FILE
    write_json(provenance(config, started), path)
    return path


# --------------------------------------------------------------------------- JSON and CSV


def strict_json_value(obj: Any) -> Any:
    """``obj`` as plain JSON values: non-finite floats as ``"Infinity"``/``"-Infinity"``/``"NaN"``."""
    obj = to_dict(obj)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        return "NaN" if math.isnan(v) else ("Infinity" if v > 0 else "-Infinity")
    if isinstance(obj, dict):
        return {str(k): strict_json_value(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json_value(v) for v in obj]
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return str(obj)


def dumps_json(obj: Any, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see the module docstring); never emits Infinity/NaN."""
    return json.dumps(strict_json_value(obj), indent=indent, allow_nan=False)


def write_json(obj: Any, path: str | os.PathLike, indent: int | None = 2) -> None:
    """Write ``obj`` as strict JSON (``dumps_json``) to ``path``, creating its folder; complete
    or absent (:func:`agents.atomic.write_text`: a temporary name, then a rename)."""
    from agents.atomic import write_text

    write_text(path, dumps_json(obj, indent=indent) + "\n")


def read_json(path: str | os.PathLike) -> Any:
    """Read a JSON file written by :func:`write_json`; ``"Infinity"`` etc. become floats again."""

    def back(v: Any) -> Any:
        if isinstance(v, str) and v in NONFINITE_STRINGS:
            return NONFINITE_STRINGS[v]
        if isinstance(v, list):
            return [back(x) for x in v]
        if isinstance(v, dict):
            return {k: back(x) for k, x in v.items()}
        return v

    return back(json.loads(Path(path).read_text()))


def restrict_json_file(path: str | os.PathLike) -> bool:
    """Rewrite a JSON file that holds bare ``Infinity``/``NaN`` as strict JSON; True if changed.

    Read with Python's permissive parser, written with :func:`write_json` (values and key
    order unchanged, the file's indent kept). The committed files written before the strict
    writer were converted so: ``git ls-files '*.json' | xargs python -c "import sys;
    from agents.outputs import restrict_json_file as r; [r(f) for f in sys.argv[1:]]"``.
    """
    path = Path(path)
    text = path.read_text()
    found: list[str] = []
    data = json.loads(text, parse_constant=lambda name: found.append(name) or float(name))
    if not found:
        return False
    second = text.split("\n", 2)[1] if text.count("\n") > 1 else ""
    write_json(data, path, indent=len(second) - len(second.lstrip(" ")) or None)
    return True


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """One row per mapping (the first row's keys are the header); floats written by repr."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v)
                        for k, v in r.items()})
