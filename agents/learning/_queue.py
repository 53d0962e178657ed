"""The sweep's work queue on an Optuna study: claiming points, heartbeats, re-queueing stale ones.

Grid points are WAITING trials (:mod:`agents.learning.sweep`). :func:`claim` moves one to
RUNNING with ``storage.set_trial_state_values``, which succeeds for exactly one caller (the
storage checks the state in the same transaction, as ``Study.ask`` relies on).
:class:`Heartbeat` records a running point's liveness; :func:`reap_stale` fails the running
points whose worker stopped and re-queues them through the retry callback. During a database
outage and shortly after it (:meth:`agents.learning._retry.RetryingStorage.holding_off`)
heartbeats are late for every worker, so only points whose worker process is gone from this
host are reaped then. A heartbeat that meets an outage longer than the limit interrupts the
training (as Ctrl-C does: the model is saved as the newest checkpoint), so the worker stops
with its point resumable.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from agents.learning._storage import import_optuna

__all__ = ["claim", "reap_stale", "Heartbeat"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def reap_stale(study: Any, retry: Any, heartbeat: int) -> list[int]:
    """Fail (and re-queue) running points whose worker stopped; returns their trial numbers."""
    optuna = import_optuna()
    from optuna.trial import TrialState

    optuna.storages.fail_stale_trials(study)  # RDB heartbeat (a no-op on the journal file)
    holding_off = getattr(study._storage, "holding_off", lambda: False)()
    host, now, reaped = socket.gethostname(), time.time(), []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        worker = t.user_attrs.get("worker") or {}
        beat = t.system_attrs.get("heartbeat")
        if beat is None and t.datetime_start is not None:
            beat = t.datetime_start.timestamp()
        dead = worker.get("host") == host and not _alive(int(worker.get("pid", -1)))
        if dead or (not holding_off and beat is not None and now - beat > 3 * heartbeat):
            try:
                if study._storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL):
                    reaped.append(t.number)
                    retry(study, study._storage.get_trial(t._trial_id))
            except optuna.exceptions.UpdateFinishedTrialError:
                pass
    return reaped


def claim(study: Any, rank: Callable[[Any], Any] | None = None):
    """A WAITING point moved to RUNNING by this worker (None when the queue is empty): the
    first by ``rank(frozen_trial)`` (default: trial number, i.e. queue order)."""
    optuna = import_optuna()
    from optuna.trial import TrialState

    waiting = study.get_trials(deepcopy=False, states=(TrialState.WAITING,))
    for t in sorted(waiting, key=rank) if rank is not None else waiting:
        try:
            if study._storage.set_trial_state_values(t._trial_id, state=TrialState.RUNNING):
                return optuna.Trial(study, t._trial_id)
        except optuna.exceptions.UpdateFinishedTrialError:
            continue
    return None


class Heartbeat:
    """Records a running point's liveness every ``interval`` s (RDB: Optuna's heartbeat table;
    else a ``heartbeat`` system attr).

    When the database stays away longer than the outage limit, :attr:`lost` holds the
    :class:`~agents.learning._retry.StorageOutageError` and the main thread is interrupted
    (``KeyboardInterrupt``, which ``train`` answers by saving a checkpoint); the caller turns
    it back into the outage error.
    """

    def __init__(self, study: Any, trial_id: int, interval: int):
        self.storage, self.trial_id, self.interval = study._storage, trial_id, interval
        self.stop = threading.Event()
        self.lost: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import _thread

        from agents.learning._retry import StorageOutageError

        while True:
            try:
                if hasattr(self.storage, "record_heartbeat") and self.storage.get_heartbeat_interval():
                    self.storage.record_heartbeat(self.trial_id)
                self.storage.set_trial_system_attr(self.trial_id, "heartbeat", time.time())
            except StorageOutageError as exc:
                if not self.stop.is_set():
                    self.lost = exc
                    _thread.interrupt_main()
                return
            if self.stop.wait(self.interval):
                return

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join()
