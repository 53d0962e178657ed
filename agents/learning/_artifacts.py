"""A sweep's run files in the study's artifact store, so that a point can resume on any machine.

``predef sweep --artifacts DIR`` (a folder every worker mounts, :class:`optuna.artifacts.
FileSystemArtifactStore`; ``s3://BUCKET`` for :class:`optuna.artifacts.Boto3ArtifactStore`
with boto3's usual credentials) stores, next to the study:

* each checkpoint of a running point, as it is written (:class:`CheckpointUploader`: a
  background thread, so training does not wait for the copy or the database): its files
  and the run's ``evaluations.npz`` at that moment go into the store, then the trial's user
  attr ``checkpoint`` = ``{"steps": N, "files": {name: artifact id}}`` points at them (a
  checkpoint is referenced only once all its files are in the store); the checkpoint before
  it is kept, older ones are removed from the store;
* when the point ends, the newest checkpoint (waited for, so that the last one is never
  lost to timing) and every file of the run directory except ``checkpoints/`` and ``tb/``
  (models, VecNormalize statistics, evaluations, summaries), uploaded with
  :func:`optuna.artifacts.upload_artifact` (listed by Optuna's own tools) and indexed in the
  trial's user attr ``files`` = ``{path in the run directory: artifact id}``.

A point re-queued after its worker was lost is a new trial carrying the old one's user attrs
(Optuna's retry callback copies them), so the worker that claims it, on whatever machine,
finds the newest uploaded checkpoint there (:func:`fetch_checkpoint`) or, when the run had
finished but its result never reached the study, the whole run (:func:`fetch_run`).
:func:`fetch_run` also serves ``predef sweep --fetch DEST``.
"""

from __future__ import annotations

import logging
import os
import queue
import shutil
import threading
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from agents.atomic import atomic_path, is_temporary
from predef_env.config import ConfigError

__all__ = ["open_artifact_store", "CheckpointUploader", "fetch_checkpoint", "fetch_run",
           "upload_run", "run_file_names"]

log = logging.getLogger("agents.learning.artifacts")

CHECKPOINT_ATTR = "checkpoint"
FILES_ATTR = "files"
_SKIPPED = ("checkpoints", "tb")  # checkpoints travel as CHECKPOINT_ATTR; TensorBoard stays local


def open_artifact_store(spec: str | os.PathLike) -> Any:
    """The artifact store of ``--artifacts``: a folder (made if missing) or ``s3://BUCKET``.

    Raises:
        ConfigError: the folder cannot be made or written (checked by writing a file), or
            boto3 is missing for ``s3://``.
    """
    from optuna.artifacts import Boto3ArtifactStore, FileSystemArtifactStore

    text = os.fspath(spec)
    if text.startswith("s3://"):
        bucket = text[len("s3://"):].strip("/")
        if not bucket or "/" in bucket:
            raise ConfigError(f"--artifacts {text!r}: give a bucket, s3://BUCKET")
        try:
            return Boto3ArtifactStore(bucket)
        except ImportError as exc:
            raise ConfigError(f"--artifacts {text!r} needs boto3 (pip install boto3): {exc}") from None
    folder = Path(text)
    probe = folder / f".predef-write-test-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--artifacts {text!r} is not a writable folder ({exc.strerror or exc})") from None
    return FileSystemArtifactStore(folder)


def _write(store: Any, path: Path) -> str:
    """Copy ``path`` into ``store`` under a new artifact id; returns the id."""
    artifact_id = str(uuid.uuid4())
    with path.open("rb") as fh:
        store.write(artifact_id, fh)
    return artifact_id


def _download(store: Any, artifact_id: str, dest: Path) -> None:
    """``artifact_id`` to ``dest``, complete or absent (replacing an older ``dest``)."""
    with atomic_path(dest, durable=False) as tmp, store.open_reader(artifact_id) as src, \
            tmp.open("wb") as out:
        shutil.copyfileobj(src, out)


class CheckpointUploader:
    """Uploads a running point's checkpoints from a background thread.

    Use as a context manager around the training; pass :meth:`add` as ``train(on_checkpoint=)``.
    :meth:`add` hard-links the checkpoint's files into ``RUN/.upload/`` at once (pruning
    cannot remove them before they are copied; a copy where links are not possible), the
    thread copies them into the store and then records the trial's ``checkpoint`` attr; a
    checkpoint superseded while it waited (the database away) is dropped unsent.
    :meth:`finish` uploads the newest local checkpoint if it is not yet and waits for the queue.
    A database outage that outlasts the limit stops the thread (logged); training goes on.

    Args:
        study: the sweep's study.
        trial_id: the running trial.
        store: from :func:`open_artifact_store`.
        run_dir: the point's run directory.
    """

    def __init__(self, study: Any, trial_id: int, store: Any, run_dir: Path):
        self.storage, self.trial_id, self.store, self.run_dir = study._storage, trial_id, store, Path(run_dir)
        self.staging = self.run_dir / ".upload"
        current = self.storage.get_trial_user_attrs(trial_id).get(CHECKPOINT_ATTR) or {}
        self.uploaded: list[dict[str, Any]] = [current] if current else []  # newest last
        self.queue: queue.Queue = queue.Queue()
        self.queued = -1  # env steps of the newest checkpoint queued
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True, name="checkpoint-upload")

    @property
    def steps(self) -> int:
        """Env steps of the newest uploaded checkpoint (-1: none)."""
        return int(self.uploaded[-1]["steps"]) if self.uploaded else -1

    def add(self, ckpt: Any) -> None:
        """Queue a checkpoint (:class:`~agents.learning.checkpoints.Checkpoint`) for upload."""
        if self.error is not None:
            return
        folder = self.staging / str(ckpt.steps)
        folder.mkdir(parents=True, exist_ok=True)
        files = list(ckpt.files)
        evaluations = self.run_dir / "evaluations.npz"
        if evaluations.is_file():
            files.append(evaluations)
        staged = []
        for f in files:
            dest = folder / f.name
            dest.unlink(missing_ok=True)
            try:
                os.link(f, dest)
            except OSError:
                shutil.copy2(f, dest)
            staged.append(dest)
        self.queued = max(self.queued, int(ckpt.steps))
        self.queue.put((ckpt.steps, staged))

    def _run(self) -> None:
        while True:
            item = self.queue.get()
            try:
                if item is None:
                    return
                if self.error is None and item[0] >= self.queued:  # older ones: superseded
                    self._upload(*item)
            except BaseException as exc:  # noqa: BLE001 - reported by finish(); training goes on
                self.error = exc
                log.warning("checkpoint upload stopped: %s", " ".join(str(exc).split()))
            finally:
                if item is not None:
                    shutil.rmtree(item[1][0].parent, ignore_errors=True)
                self.queue.task_done()

    def _upload(self, steps: int, staged: list[Path]) -> None:
        if steps <= self.steps:
            return
        ids = {f.name: _write(self.store, f) for f in staged}
        record = {"steps": int(steps), "files": ids}
        self.storage.set_trial_user_attr(self.trial_id, CHECKPOINT_ATTR, record)
        self.uploaded.append(record)
        for old in self.uploaded[:-2]:  # the newest two stay, as checkpoint_keep does locally
            for artifact_id in old["files"].values():
                try:
                    self.store.remove(artifact_id)
                except Exception:  # noqa: BLE001 - another worker's copy or already gone
                    pass
        self.uploaded = self.uploaded[-2:]

    def __enter__(self) -> CheckpointUploader:
        self.thread.start()
        return self

    def finish(self) -> None:
        """Upload the newest local checkpoint if it is newer than the last upload; wait for all.

        Raises:
            the upload thread's error (e.g. StorageOutageError), if it stopped on one.
        """
        from agents.learning.checkpoints import latest_checkpoint

        newest = latest_checkpoint(self.run_dir)
        if newest is not None and newest.steps > self.steps:
            self.add(newest)
        self.queue.join()
        if self.error is not None:
            raise self.error

    def __exit__(self, *exc: Any) -> None:
        self.queue.put(None)
        self.thread.join()
        shutil.rmtree(self.staging, ignore_errors=True)


def fetch_checkpoint(attrs: Mapping[str, Any], store: Any, run_dir: Path) -> int | None:
    """Download the checkpoint a trial's user ``attrs`` point at into ``run_dir`` unless the
    local one is as new; returns its env steps (None: nothing downloaded)."""
    from agents.learning.checkpoints import latest_checkpoint

    record = attrs.get(CHECKPOINT_ATTR)
    if not record:
        return None
    local = latest_checkpoint(run_dir)
    if local is not None and local.steps >= int(record["steps"]):
        return None
    for name, artifact_id in record["files"].items():
        dest = run_dir / name if name == "evaluations.npz" else run_dir / "checkpoints" / name
        _download(store, artifact_id, dest)
    log.warning("resuming %s from the uploaded checkpoint at %d env steps", run_dir.name, record["steps"])
    return int(record["steps"])


def run_file_names(run_dir: Path) -> list[str]:
    """The files of a run directory that :func:`upload_run` uploads (relative, sorted)."""
    out = []
    for f in sorted(run_dir.rglob("*")):
        rel = f.relative_to(run_dir)
        if f.is_file() and rel.parts[0] not in _SKIPPED and not rel.parts[0].startswith(".") \
                and not is_temporary(f):
            out.append(rel.as_posix())
    return out


def upload_run(study: Any, trial_id: int, store: Any, run_dir: Path) -> dict[str, str]:
    """Upload a finished run's files (:func:`run_file_names`) with ``upload_artifact`` and
    record the trial's ``files`` attr; returns it."""
    from optuna.artifacts import upload_artifact

    frozen = study._storage.get_trial(trial_id)
    files = {rel: upload_artifact(artifact_store=store, file_path=str(run_dir / rel),
                                  study_or_trial=frozen, storage=study._storage)
             for rel in run_file_names(run_dir)}
    study._storage.set_trial_user_attr(trial_id, FILES_ATTR, files)
    return files


def fetch_run(attrs: Mapping[str, Any], store: Any, dest: Path) -> list[str] | None:
    """Download the run files a trial's user ``attrs`` index into ``dest``; returns their
    names (None: the trial has none)."""
    files = attrs.get(FILES_ATTR)
    if not files:
        return None
    for rel, artifact_id in files.items():
        _download(store, artifact_id, dest / rel)
    return sorted(files)
