"""Run files that are complete or absent: written under a temporary name, then renamed.

A crash, a ``SIGKILL`` or a full disk in the middle of a write must not leave a file that
looks complete but is not: a resumed run would load half a model, and a truncated
``evaluations.npz`` would poison a results table. Every model zip, VecNormalize pickle,
replay buffer, checkpoint and evaluation log of a training run is therefore written by
:func:`atomic_path`: the bytes go to a hidden sibling ``.NAME.tmp-PID-N.SUFFIX`` in the same
folder, are flushed to the disk (``fsync``), and the temporary file is renamed onto ``NAME``
(``os.replace``, atomic on POSIX file systems). A reader sees the old file or the new one,
never a part. A failed write removes its temporary file.

A full disk (``ENOSPC``/``EDQUOT`` anywhere in the exception chain, also when a library
wraps it in another exception, as torch does) becomes :class:`DiskFullError`, which names
the file and the free space; the ``predef`` command line prints it as one line and exits
with status 74 (``EX_IOERR`` of ``sysexits.h``). Nothing older is touched, so the last
complete checkpoint stays.

Reading: :func:`check_zip` and :func:`load_pickle` turn a truncated or corrupt file into
:class:`CorruptFileError` (a :class:`~predef_env.config.ConfigError`) naming it.
"""

from __future__ import annotations

import contextlib
import errno
import itertools
import os
import pickle
import shutil
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from agents.paths import portable_path
from predef_env.config import ConfigError

__all__ = ["atomic_path", "DiskFullError", "CorruptFileError", "is_disk_full", "save_model",
           "save_vecnormalize", "save_replay_buffer", "savez", "write_text", "check_zip",
           "load_pickle", "is_temporary", "DISK_FULL_EXIT"]

DISK_FULL_EXIT = 74  # sysexits.h EX_IOERR
_FULL = {errno.ENOSPC, errno.EDQUOT}
_TMP = ".tmp-"
_counter = itertools.count()


class DiskFullError(OSError):
    """A write failed because the file system is full; ``path`` is the file being written."""

    exit_status = DISK_FULL_EXIT

    def __init__(self, path: str | os.PathLike, cause: BaseException | None = None):
        self.path = Path(path)
        try:
            free = f"{shutil.disk_usage(self.path.parent).free // 1024} KiB free"
        except OSError:
            free = "free space unknown"
        super().__init__(errno.ENOSPC, f"disk full while writing {self.path} ({free}); "
                                       "nothing older was changed")
        self.__cause__ = cause

    def __str__(self) -> str:
        return str(self.args[1])


class CorruptFileError(ConfigError):
    """A run file that cannot be read back (truncated or corrupt); the message names it."""

    def __init__(self, path: str | os.PathLike, why: str):
        self.path = Path(path)
        super().__init__(f"{self.path} is truncated or corrupt ({why})")


def is_disk_full(exc: BaseException | None) -> bool:
    """True if ``exc`` or an exception it was raised from is ENOSPC/EDQUOT.

    torch reports a failed write inside a zip member as ``RuntimeError: ... file write
    failed`` with no errno; the message is the only trace of the cause there.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, DiskFullError) or (isinstance(exc, OSError) and exc.errno in _FULL):
            return True
        text = str(exc)
        if "No space left on device" in text or "file write failed" in text:
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def is_temporary(path: str | os.PathLike) -> bool:
    """True for a temporary file of :func:`atomic_path` (left only by a killed process)."""
    name = Path(path).name
    return name.startswith(".") and _TMP in name


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, durable: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` when the block succeeds.

    The temporary name keeps ``path``'s suffix (SB3 and numpy add theirs when it is missing).
    On any exception the temporary file is removed; a full disk is re-raised as
    :class:`DiskFullError` naming ``path``. ``durable``: ``fsync`` the file before the rename
    and the folder after it, so that a power cut cannot leave the new name on old or missing
    bytes (without it the file is still complete or absent for any crash of the process).

    Raises:
        DiskFullError: the file system filled up while writing or renaming.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}{_TMP}{os.getpid()}-{next(_counter)}{path.suffix}")
    try:
        yield tmp
        if durable:
            with open(tmp, "rb+") as fh:  # the bytes on the disk before the name points at them
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if is_disk_full(exc) and not isinstance(exc, DiskFullError):
            raise DiskFullError(path, exc) from exc
        raise
    if not durable:
        return
    with contextlib.suppress(OSError):  # the rename itself on the disk (POSIX folders)
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _with_suffix(path: str | os.PathLike, suffix: str) -> Path:
    """``path`` with ``suffix`` appended when it has none (as SB3 and numpy name their files)."""
    path = Path(path)
    return path if path.suffix else path.with_name(path.name + suffix)


def save_model(model: Any, path: str | os.PathLike) -> Path:
    """``model.save`` (an SB3 model zip; ``.zip`` added when ``path`` has no suffix) through
    :func:`atomic_path`; returns the file written.

    The zip's ``data`` member records the model's ``tensorboard_log`` folder; it is written
    as :func:`agents.paths.portable_path` gives it (project-relative inside the project), so
    that a model trained here and committed holds no path of this machine. The model itself
    keeps logging where it did.
    """
    path = _with_suffix(path, ".zip")
    tb = getattr(model, "tensorboard_log", None)
    if isinstance(tb, str):
        model.tensorboard_log = portable_path(tb)
    try:
        with atomic_path(path) as tmp:
            model.save(tmp)
    finally:
        if isinstance(tb, str):
            model.tensorboard_log = tb
    return path


def save_vecnormalize(venv: Any, path: str | os.PathLike) -> Path:
    """``VecNormalize.save`` (its statistics pickle) through :func:`atomic_path`."""
    with atomic_path(path) as tmp:
        venv.save(str(tmp))
    return Path(path)


def save_replay_buffer(model: Any, path: str | os.PathLike) -> Path:
    """``model.save_replay_buffer`` (SAC/TD3) through :func:`atomic_path`."""
    with atomic_path(path) as tmp:
        model.save_replay_buffer(tmp)
    return Path(path)


def savez(path: str | os.PathLike, **arrays: Any) -> Path:
    """``numpy.savez`` through :func:`atomic_path` (``.npz`` added when ``path`` has no suffix,
    as numpy does; e.g. the EvalCallback's ``evaluations.npz``); returns the file written."""
    import numpy as np

    path = _with_suffix(path, ".npz")
    with atomic_path(path) as tmp:
        np.savez(tmp, **arrays)
    return path


def write_text(path: str | os.PathLike, text: str, durable: bool = False) -> Path:
    """Write ``text`` to ``path`` through :func:`atomic_path` (not ``durable`` by default:
    summaries and tables are small and many)."""
    with atomic_path(path, durable) as tmp:
        tmp.write_text(text)
    return Path(path)


def check_zip(path: str | os.PathLike, member: str | None = "data") -> Path:
    """``path`` if it is a complete zip (every member's CRC checked) holding ``member``.

    An SB3 model zip holds ``data`` (written first) and the ``.pth`` tensors; a truncated one
    has no central directory, a corrupt one fails a CRC.

    Raises:
        CorruptFileError: naming ``path``.
    """
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            bad = zf.testzip()
            names = zf.namelist()
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        raise CorruptFileError(path, f"not a complete zip file: {exc}") from None
    if bad is not None:
        raise CorruptFileError(path, f"member {bad!r} fails its CRC check")
    if member is not None and member not in names:
        raise CorruptFileError(path, f"no {member!r} member")
    return path


def load_pickle(path: str | os.PathLike) -> Any:
    """Unpickle ``path`` (a VecNormalize or a replay buffer as SB3 saves them).

    Raises:
        CorruptFileError: naming ``path`` when it cannot be unpickled; a missing file is
            the usual FileNotFoundError.
    """
    path = Path(path)
    with path.open("rb") as fh:
        try:
            return pickle.load(fh)
        except Exception as exc:  # noqa: BLE001 - garbage bytes can raise any error
            raise CorruptFileError(path, f"cannot be unpickled: {type(exc).__name__}: {exc}") from None
