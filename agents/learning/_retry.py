"""An Optuna storage that rides out a database restart or outage: :class:`RetryingStorage`.

:func:`agents.learning._storage.open_storage` wraps every ``--storage URL`` (RDB) storage in
it. Each storage call that fails because the server cannot be reached (a connection refused,
reset or timed out; SQLAlchemy's ``OperationalError``/``InterfaceError``, usually inside
Optuna's ``StorageInternalError``) is retried with exponential backoff (0.5 s doubling, at
most ``max_delay`` between tries, with jitter) until the server answers again or the outage
has lasted ``outage_limit`` seconds, when :class:`StorageOutageError` is raised (the
``predef`` command line exits with status 75, ``EX_TEMPFAIL``). Other errors pass through at
once. The outage clock is shared by the threads of a process (the training loop and the
heartbeat thread): one ``database unreachable`` warning when it starts, one ``database
back`` when it ends (logger ``agents.learning.storage``).

A call whose commit reached the server before the connection broke is sent again; the
state changes this project makes are then either idempotent (user and system attributes,
heartbeats) or detected: finishing a trial that is already finished with the same state and
values counts as done (:meth:`RetryingStorage.set_trial_state_values`). Claiming a WAITING
trial whose first attempt was committed returns False; that trial has no heartbeat and is
re-queued as stale, so nothing is lost.

After an outage every running trial's heartbeat is old, although its worker is alive and
training. So that no worker fails (and re-queues) a live trial, stale trials are not looked
for during an outage and for ``hold_off`` seconds after it (long enough for every worker's
heartbeat thread to get through again): :meth:`RetryingStorage._get_stale_trial_ids` (Optuna's
``fail_stale_trials``, used by ``Study.optimize`` and the sweep's reaper) returns none then,
and :meth:`RetryingStorage.holding_off` tells the sweep's own liveness check to wait.

This module imports Optuna and SQLAlchemy at the top; it is imported when a URL storage is
opened.
"""

from __future__ import annotations

import abc
import logging
import random
import threading
import time
from collections.abc import Callable
from typing import Any

import sqlalchemy.exc
from optuna.exceptions import StorageInternalError, UpdateFinishedTrialError
from optuna.storages import BaseStorage
from optuna.storages._heartbeat import BaseHeartbeat

__all__ = ["RetryingStorage", "StorageOutageError", "is_connection_error", "OUTAGE_EXIT",
           "DEFAULT_OUTAGE_LIMIT"]

log = logging.getLogger("agents.learning.storage")

OUTAGE_EXIT = 75  # sysexits.h EX_TEMPFAIL: try again later
DEFAULT_OUTAGE_LIMIT = 600.0  # s; maintenance restarts and fail-overs take seconds to minutes


class StorageOutageError(ConnectionError):
    """The study's database stayed unreachable for longer than the outage limit; ``predef``
    exits with 75 (its ``exit_status``)."""

    exit_status = OUTAGE_EXIT



def is_connection_error(exc: BaseException | None) -> bool:
    """True if ``exc`` (or an exception it comes from) says the server could not be reached."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, (sqlalchemy.exc.OperationalError, sqlalchemy.exc.InterfaceError,
                            ConnectionError, TimeoutError)):
            return True
        if isinstance(exc, sqlalchemy.exc.DBAPIError) and exc.connection_invalidated:
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _first_line(exc: BaseException) -> str:
    inner = exc.__cause__ if isinstance(exc, StorageInternalError) and exc.__cause__ else exc
    text = str(getattr(inner, "orig", None) or inner).strip()
    return (text.splitlines()[0] if text else type(inner).__name__)[:200]


class RetryingStorage(BaseStorage, BaseHeartbeat):
    """``backend`` (an Optuna storage) whose calls are retried through a database outage.

    Args:
        backend: the storage, e.g. ``optuna.storages.get_storage(RDBStorage(url))``.
        outage_limit: seconds an outage may last before :class:`StorageOutageError`.
        where: how the database is named in messages (the URL without its password).
        max_delay: the longest wait between two tries, s.
        hold_off: s after an outage during which no trial is taken for stale (default: three
            heartbeat intervals plus ``max_delay``).

    Every method of :class:`~optuna.storages.BaseStorage` and of Optuna's heartbeat interface
    is the backend's, retried; other attributes are the backend's as they are.
    """

    def __init__(self, backend: Any, outage_limit: float = DEFAULT_OUTAGE_LIMIT, where: str = "",
                 max_delay: float = 10.0, hold_off: float | None = None):
        self._backend = backend
        self.outage_limit = float(outage_limit)
        self.where = where or type(backend).__name__
        self.max_delay = float(max_delay)
        interval = self._heartbeat_interval() or 0
        self.hold_off = float(hold_off) if hold_off is not None else 3 * interval + self.max_delay
        self._lock = threading.Lock()
        self._down_since: float | None = None  # time.monotonic() of the first failed call
        self._back_at: float | None = None  # when the last outage ended
        self.outages: list[float] = []  # durations of the outages this process saw, s

    # --- the retry loop ------------------------------------------------------------------
    def _call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        method = getattr(self._backend, name)
        tries, failed_before = 0, False
        while True:
            try:
                result = method(*args, **kwargs)
            except UpdateFinishedTrialError:
                if failed_before and name == "set_trial_state_values" and self._already(*args, **kwargs):
                    self._up()
                    return True
                raise
            except Exception as exc:  # noqa: BLE001 - sorted by is_connection_error
                if not is_connection_error(exc):
                    raise
                failed_before = True
                down_for = self._down(exc)
                if down_for > self.outage_limit:
                    raise StorageOutageError(
                        f"the study's database {self.where} has been unreachable for {down_for:.0f} s, "
                        f"longer than --db-outage-limit {self.outage_limit:g} s ({_first_line(exc)}); "
                        "stopping: this worker's point stays in the study and resumes from its last "
                        "checkpoint when a worker runs again") from None
                delay = min(self.max_delay, 0.5 * 2 ** tries) * random.uniform(0.75, 1.25)
                time.sleep(max(0.0, min(delay, self.outage_limit - down_for + 0.1)))
                tries += 1
                continue
            self._up()
            return result

    def _down(self, exc: BaseException) -> float:
        now = time.monotonic()
        with self._lock:
            if self._down_since is None:
                self._down_since = now
                log.warning("database %s unreachable (%s); retrying with backoff for up to %g s "
                            "(--db-outage-limit)", self.where, _first_line(exc), self.outage_limit)
            return now - self._down_since

    def _up(self) -> None:
        if self._down_since is None:  # the common case: no lock taken
            return
        with self._lock:
            if self._down_since is None:
                return
            now = time.monotonic()
            lasted = now - self._down_since
            self._down_since, self._back_at = None, now
            self.outages.append(lasted)
        log.warning("database %s back after %.1f s; continuing", self.where, lasted)

    def _already(self, trial_id: int, state: Any, values: Any = None) -> bool:
        """True if the trial is already in ``state`` with ``values`` (an earlier try committed)."""
        trial = self._backend.get_trial(trial_id)
        return trial.state == state and (values is None or list(trial.values or []) == list(values))

    def holding_off(self) -> bool:
        """True during an outage and for ``hold_off`` s after it: heartbeats are not current."""
        with self._lock:
            if self._down_since is not None:
                return True
            return self._back_at is not None and time.monotonic() - self._back_at < self.hold_off

    # --- heartbeat ---------------------------------------------------------------------------
    def _heartbeat_interval(self) -> int | None:
        get = getattr(self._backend, "get_heartbeat_interval", None)
        return get() if get is not None else None

    def get_heartbeat_interval(self) -> int | None:
        return self._heartbeat_interval()

    def get_heartbeat_stale_trial_callback(self) -> Callable | None:
        get = getattr(self._backend, "get_heartbeat_stale_trial_callback", None)
        return get() if get is not None else None

    def _get_stale_trial_ids(self, study_id: int) -> list[int]:
        if self.holding_off() or not hasattr(self._backend, "_get_stale_trial_ids"):
            return []
        return self._call("_get_stale_trial_ids", study_id)

    def record_heartbeat(self, trial_id: int) -> None:
        if hasattr(self._backend, "record_heartbeat"):
            self._call("record_heartbeat", trial_id)

    def __getattr__(self, name: str) -> Any:  # remove_session, upgrade, ... as they are
        if name.startswith("__") or name == "_backend":
            raise AttributeError(name)
        return getattr(self._backend, name)


def _retried(name: str) -> Callable:
    def method(self: RetryingStorage, *args: Any, **kwargs: Any) -> Any:
        return self._call(name, *args, **kwargs)

    method.__name__ = method.__qualname__ = name
    method.__doc__ = f"The backend's ``{name}``, retried through an outage."
    return method


# every storage method (abstract or not: the backend may implement it faster) goes through _call
for _name, _value in vars(BaseStorage).items():
    if callable(_value) and not _name.startswith("_"):
        setattr(RetryingStorage, _name, _retried(_name))
abc.update_abstractmethods(RetryingStorage)
del _name, _value
