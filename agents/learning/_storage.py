"""Optuna storages and studies shared by ``predef tune`` and ``predef sweep``.

Storage (``--storage URL``):

* none: a local journal file, ``OUT/study.log`` (:class:`optuna.storages.JournalStorage` on a
  :class:`~optuna.storages.journal.JournalFileBackend`). Embedded, no server. Chosen over
  ``sqlite:///`` because the journal is an append-only log whose appends take a file lock
  (a symlink made atomically), so any number of processes on one machine write it safely,
  while SQLite serialises writers on one database lock and Optuna's RDB code then fails with
  "database is locked" under parallel workers (the SQLAlchemy and Optuna docs warn against
  SQLite for parallel optimisation). The journal has no heartbeat; the sweep keeps its own
  liveness record instead (:mod:`agents.learning.sweep`).
* ``postgresql://...`` (or ``postgresql+psycopg://``): :class:`optuna.storages.RDBStorage`
  through SQLAlchemy 2 and psycopg 3; workers on any number of machines share the study.
  A bare ``postgresql://`` gets the psycopg dialect (SQLAlchemy's default would be psycopg2).
  Any other SQLAlchemy URL (``sqlite:///``, ``mysql+pymysql://``) is passed through.
  The storage is wrapped in :class:`agents.learning._retry.RetryingStorage`: a worker rides
  out a database restart or an outage up to ``outage_limit`` seconds (``--db-outage-limit``)
  and then stops with :class:`~agents.learning._retry.StorageOutageError` (exit status 75).
  Opening it is checked at once: a server that does not answer or refuses the password is
  a ConfigError before anything runs.

Each study stores what it was made for as the user attr ``predef`` (a mapping, e.g.
``{"command": "tune", "algo": "sac", ...}``); :func:`open_study` refuses a study whose
record differs (a study made for another algorithm), naming the differing keys.

Optuna, SQLAlchemy and psycopg are the ``tune`` extra (``pip install "predef-env[tune]"``); they
are imported inside the functions (:func:`import_optuna` names the extra when missing).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from predef_env.config import ConfigError

__all__ = ["import_optuna", "normalise_url", "open_storage", "open_study", "LOCAL_STUDY_FILE"]

LOCAL_STUDY_FILE = "study.log"
STUDY_ATTR = "predef"


def import_optuna():
    """The optuna module, or a ConfigError naming the extra that installs it."""
    try:
        import optuna
    except ImportError as exc:  # pragma: no cover - dev installs have it
        raise ConfigError('tuning and sweeps need optuna: pip install "predef-env[tune]"') from exc
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    import warnings

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def normalise_url(url: str) -> str:
    """``postgresql://`` -> ``postgresql+psycopg://`` (psycopg 3); other URLs unchanged."""
    for bare in ("postgresql://", "postgres://"):
        if url.startswith(bare):
            return "postgresql+psycopg://" + url[len(bare):]
    return url


def _redact(url: str) -> str:
    """The URL without its password (for error messages)."""
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - a malformed URL is shown as given
        return url


def open_storage(url: str | None, local_path: str | Path, heartbeat_interval: int | None = None,
                 stale_trial_callback: Callable | None = None, outage_limit: float | None = None):
    """The Optuna storage of ``--storage URL`` (None: the journal file ``local_path``).

    Args:
        url: an SQLAlchemy URL, or None for the local journal file.
        local_path: the journal file (its folder must exist).
        heartbeat_interval: seconds between heartbeats of a running trial (RDB storages only;
            a trial silent for 2 intervals is failed and ``stale_trial_callback`` runs on it).
        stale_trial_callback: e.g. ``RetryHeartbeatStaleTrialCallback()`` (re-queues the trial).
        outage_limit: seconds a database outage is ridden out (RDB storages; default
            :data:`agents.learning._retry.DEFAULT_OUTAGE_LIMIT`), > 0.

    Raises:
        ConfigError: the URL has no driver here, cannot be parsed, or the server does not answer.
    """
    optuna = import_optuna()
    if outage_limit is not None and not outage_limit > 0:
        raise ConfigError(f"--db-outage-limit must be > 0 s, got {outage_limit}")
    if url is None:
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(str(local_path)))
    url = normalise_url(url)
    kwargs: dict[str, Any] = {}
    if heartbeat_interval is not None:
        kwargs = {"heartbeat_interval": int(heartbeat_interval), "grace_period": 2 * int(heartbeat_interval),
                  "heartbeat_stale_trial_callback": stale_trial_callback}
    engine_kwargs: dict[str, Any] = {"pool_pre_ping": True}
    if url.startswith("postgresql"):
        engine_kwargs["connect_args"] = {"connect_timeout": 10}
    import time

    import sqlalchemy.exc

    try:
        for attempt in range(5):
            try:
                rdb = optuna.storages.RDBStorage(url, engine_kwargs=engine_kwargs, **kwargs)
                break
            except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.ProgrammingError):
                # workers starting together race to create Optuna's tables (unique violation on
                # the catalogue); the loser finds them made when it tries again
                if attempt == 4:
                    raise
                time.sleep(0.5 * (attempt + 1))
    except ImportError as exc:
        raise ConfigError(f"--storage {_redact(url)}: its database driver is not installed ({exc}); "
                          'pip install "predef-env[tune]" installs psycopg for postgresql://') from None
    except Exception as exc:  # sqlalchemy.exc.OperationalError / ArgumentError, ValueError
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "password authentication failed" in str(exc) or "no password supplied" in str(exc):
            raise ConfigError(f"--storage {_redact(url)}: the server refused the user name or "
                              f"password ({first})") from None
        raise ConfigError(f"--storage {_redact(url)} is unreachable or invalid: {first}") from None
    from agents.learning._retry import DEFAULT_OUTAGE_LIMIT, RetryingStorage

    # get_storage adds Optuna's cache of finished trials, as optuna.load_study(url) would; the
    # retries come no slower than the heartbeat, so a worker is back soon after the server
    return RetryingStorage(optuna.storages.get_storage(rdb), where=_redact(url),
                           outage_limit=DEFAULT_OUTAGE_LIMIT if outage_limit is None else outage_limit,
                           max_delay=min(10.0, float(heartbeat_interval or 10)))


def open_study(storage: Any, name: str, record: Mapping[str, Any], direction: str = "maximize",
               sampler: Any = None, pruner: Any = None, create: bool = True):
    """Load the study ``name`` (made by the same command for the same ``record``) or create it.

    Returns:
        ``(study, created)``; ``created`` is True for the one process that made it.

    Raises:
        ConfigError: the study exists with another ``record`` (names the differing keys), or
            does not exist and ``create`` is False.
    """
    optuna = import_optuna()
    record = dict(record)
    if not create:
        study = existing_study(storage, name)
        if study is None:
            raise ConfigError(f"no study {name!r} in this storage")
        check_record(study, record)
        return study, False
    try:
        study = optuna.create_study(study_name=name, storage=storage, direction=direction,
                                    sampler=sampler, pruner=pruner, load_if_exists=False)
        study.set_user_attr(STUDY_ATTR, record)
        return study, True
    except optuna.exceptions.DuplicatedStudyError:
        pass
    study = optuna.load_study(study_name=name, storage=storage, sampler=sampler, pruner=pruner)
    check_record(study, record)
    return study, False


def existing_study(storage: Any, name: str):
    """The study ``name`` or None (read only)."""
    optuna = import_optuna()
    names = [s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)]
    return optuna.load_study(study_name=name, storage=storage) if name in names else None


def check_record(study: Any, record: Mapping[str, Any]) -> None:
    """ConfigError if ``study`` was made for something other than ``record``."""
    import time

    have = study.user_attrs.get(STUDY_ATTR)
    for _ in range(50):  # its creator sets the record right after creating it
        if have is not None:
            break
        time.sleep(0.1)
        have = study.user_attrs.get(STUDY_ATTR)
    if have is None:
        raise ConfigError(f"study {study.study_name!r} was not made by predef (no {STUDY_ATTR!r} "
                          "user attr); use another --study name")
    diff = {k: (have.get(k), v) for k, v in record.items() if have.get(k) != v}
    if diff:
        said = ", ".join(f"{k}: study has {a!r}, asked {b!r}" for k, (a, b) in diff.items())
        raise ConfigError(f"study {study.study_name!r} was made for something else ({said}); "
                          "use another --study name or the same settings")
