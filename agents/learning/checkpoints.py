"""Resuming a run directory from its last checkpoint, written so that it is complete or absent.

:func:`~agents.learning.training.train` writes, every ``checkpoint_freq`` env steps, into
``RUN/checkpoints/``: ``rl_model_<steps>_steps.zip`` (the model), and beside it, where the
run has them, ``rl_model_vecnormalize_<steps>_steps.pkl`` (VecNormalize statistics) and
``rl_model_replay_buffer_<steps>_steps.pkl`` (SAC/TD3 replay buffer), the names of SB3's
``CheckpointCallback``. :func:`write_checkpoint` writes each file through
:func:`agents.atomic.atomic_path` (temporary name, then rename) and the model zip last, so a
model zip on the disk means its companions were written before it. :func:`latest_checkpoint`
finds the newest checkpoint whose files all read back (the zip's CRCs, the pickles
unpickled); a truncated or corrupt one is named in a warning and the one before it is used.
:func:`resume_model` loads it onto a freshly built (VecNormalize-wrapped) env, copying the
saved statistics into it and reloading the replay buffer; :func:`restore_eval_log` puts the
EvalCallback's earlier evaluations back so that ``evaluations.npz`` keeps the whole learning
curve. The caller continues with ``model.learn(total - model.num_timesteps,
reset_num_timesteps=False)``. :func:`prune_checkpoints` keeps the newest ``checkpoint_keep``
of them (SAC/TD3 replay buffers are megabytes each); :class:`PrunedCheckpointCallback` calls
it after every complete save, so a disk that fills during a save keeps the checkpoints before.
"""

from __future__ import annotations

import dataclasses
import logging
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback

from agents.atomic import (
    CorruptFileError,
    DiskFullError,
    check_zip,
    load_pickle,
    save_model,
    save_replay_buffer,
    save_vecnormalize,
)

__all__ = ["Checkpoint", "latest_checkpoint", "prune_checkpoints", "PrunedCheckpointCallback",
           "resume_model", "restore_eval_log", "write_checkpoint", "checkpoint_files",
           "continue_schedules"]

log = logging.getLogger(__name__)

PREFIX = "rl_model"  # CheckpointCallback's default name_prefix
_MODEL_RE = re.compile(rf"^{PREFIX}_(\d+)_steps\.zip$")
_COMPANIONS = ("vecnormalize", "replay_buffer")  # files saved beside a model, per step count


@dataclasses.dataclass(frozen=True)
class Checkpoint:
    """One saved checkpoint: env steps and its files (None where the run has none)."""

    steps: int
    model: Path
    vecnormalize: Path | None
    replay_buffer: Path | None

    @property
    def files(self) -> list[Path]:
        """Its files, companions first, the model zip last (the order they are written in)."""
        return [f for f in (self.vecnormalize, self.replay_buffer, self.model) if f is not None]


def checkpoint_files(folder: str | Path, steps: int) -> dict[str, Path]:
    """The file names of the checkpoint at ``steps`` in ``folder``: model, vecnormalize, replay_buffer."""
    folder = Path(folder)
    return {"model": folder / f"{PREFIX}_{steps}_steps.zip",
            **{k: folder / f"{PREFIX}_{k}_{steps}_steps.pkl" for k in _COMPANIONS}}


def _saved_models(folder: Path) -> list[tuple[int, Path]]:
    """(steps, model zip) of every checkpoint in ``folder``, newest first."""
    return sorted(((int(m.group(1)), f) for f in folder.glob(f"{PREFIX}_*_steps.zip")
                   if (m := _MODEL_RE.match(f.name))), reverse=True)


def _check(ckpt: Checkpoint) -> None:
    """CorruptFileError (naming the file) unless every file of ``ckpt`` reads back."""
    check_zip(ckpt.model)
    for f in (ckpt.vecnormalize, ckpt.replay_buffer):
        if f is not None:
            load_pickle(f)


def latest_checkpoint(run_dir: str | Path) -> Checkpoint | None:
    """The newest complete checkpoint in ``run_dir/checkpoints`` (None if there is none).

    Complete: the model zip passes its CRC checks and holds SB3's ``data`` entry, and every
    companion kind the run writes (VecNormalize, replay buffer: whichever any checkpoint
    has) exists for the same step count and unpickles. A checkpoint that fails is named in
    a warning (``agents.learning.checkpoints`` logger) and the one before it is used: a file
    cut short by a crash, a full disk or a bad copy costs one checkpoint interval.
    """
    folder = Path(run_dir) / "checkpoints"
    if not folder.is_dir():
        return None
    kinds = [k for k in _COMPANIONS if any(folder.glob(f"{PREFIX}_{k}_*_steps.pkl"))]
    for steps, model in _saved_models(folder):
        names = checkpoint_files(folder, steps)
        missing = [names[k].name for k in kinds if not names[k].is_file()]
        ckpt = Checkpoint(steps, model, *(names[k] if k in kinds else None for k in _COMPANIONS))
        try:
            if missing:
                raise CorruptFileError(model, f"its {', '.join(missing)} is missing")
            _check(ckpt)
        except CorruptFileError as exc:
            log.warning("checkpoint skipped: %s; trying the one before it", exc)
            continue
        return ckpt
    return None


def write_checkpoint(model: Any, folder: str | Path, steps: int | None = None) -> Checkpoint:
    """Save ``model`` (with its VecNormalize statistics and replay buffer) as the checkpoint at
    ``steps`` (default ``model.num_timesteps``) in ``folder``, named as SB3's CheckpointCallback
    names its files; companions first, the model zip last, each through a temporary name.

    Raises:
        DiskFullError: the disk filled up; the files of this checkpoint written so far are
            removed, earlier checkpoints are untouched (the message names the newest of them).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps if steps is None else steps)
    names = checkpoint_files(folder, steps)
    vn = model.get_vec_normalize_env()
    buffer = getattr(model, "replay_buffer", None)
    ckpt = Checkpoint(steps, names["model"], names["vecnormalize"] if vn is not None else None,
                      names["replay_buffer"] if buffer is not None else None)
    try:
        if vn is not None:
            save_vecnormalize(vn, ckpt.vecnormalize)
        if buffer is not None:
            save_replay_buffer(model, ckpt.replay_buffer)
        save_model(model, ckpt.model)
    except DiskFullError as exc:
        for f in ckpt.files:
            f.unlink(missing_ok=True)
        before = [s for s, _ in _saved_models(folder) if s != steps]
        kept = (f"the last complete checkpoint is {names['model'].parent / f'{PREFIX}_{before[0]}_steps.zip'}"
                if before else "no checkpoint was complete yet")
        exc.args = (exc.args[0], f"{exc.args[1]}; {kept}")
        raise
    return ckpt


def prune_checkpoints(run_dir: str | Path, keep: int) -> list[int]:
    """Delete all but the newest ``keep`` checkpoints (by step count) of ``run_dir``, with their
    VecNormalize and replay-buffer files; returns the step counts removed. ``keep`` >= 2
    leaves a complete one behind a newest one that was damaged after it was written."""
    folder = Path(run_dir) / "checkpoints"
    if keep <= 0 or not folder.is_dir():
        return []
    removed = _saved_models(folder)[keep:]
    for n, model in removed:
        model.unlink(missing_ok=True)
        for k in _COMPANIONS:
            (folder / f"{PREFIX}_{k}_{n}_steps.pkl").unlink(missing_ok=True)
    return [n for n, _ in removed]


class PrunedCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` whose files are written by :func:`write_checkpoint`
    (complete or absent) and that keeps only the newest ``keep`` checkpoints of its run
    directory (``save_path`` is ``RUN/checkpoints``; ``keep`` <= 0: all of them).

    ``on_save(checkpoint)`` runs after each complete save and its pruning (e.g. a sweep
    uploading it to the study's artifact store); its own failures are its business.
    """

    def __init__(self, *args: Any, keep: int = 2,
                 on_save: Callable[[Checkpoint], None] | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.keep = int(keep)
        self.on_save = on_save

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            ckpt = write_checkpoint(self.model, self.save_path)
            prune_checkpoints(Path(self.save_path).parent, self.keep)
            if self.on_save is not None:
                self.on_save(ckpt)
        return True


def resume_model(algo_cls: type, ckpt: Checkpoint, venv: Any, tb_dir: str | None = None,
                 verbose: int = 0) -> Any:
    """The checkpoint's model on ``venv``, with its VecNormalize statistics and replay buffer.

    Args:
        algo_cls: the SB3 class (PPO, SAC, TD3).
        ckpt: from :func:`latest_checkpoint`.
        venv: the training env as built for a fresh run; if it is a VecNormalize, the saved
            ``obs_rms`` / ``ret_rms`` replace its statistics (in place).
        tb_dir: TensorBoard folder (the run's).

    Returns:
        The model, ``num_timesteps`` = ``ckpt.steps``.

    Raises:
        CorruptFileError: a file of ``ckpt`` cannot be read back (named).
    """
    from stable_baselines3.common.vec_env import VecNormalize

    if ckpt.vecnormalize is not None and isinstance(venv, VecNormalize):
        saved = load_pickle(ckpt.vecnormalize)
        venv.obs_rms, venv.ret_rms = saved.obs_rms, saved.ret_rms
    try:
        model = algo_cls.load(str(ckpt.model), env=venv, device="cpu", tensorboard_log=tb_dir,
                              verbose=verbose)
    except (ValueError, RuntimeError, KeyError, EOFError) as exc:  # SB3/torch on a bad zip
        raise CorruptFileError(ckpt.model, f"{type(exc).__name__}: {exc}") from None
    if ckpt.replay_buffer is not None and hasattr(model, "load_replay_buffer"):
        try:
            model.load_replay_buffer(str(ckpt.replay_buffer))
        except Exception as exc:  # noqa: BLE001 - garbage bytes can raise any error
            raise CorruptFileError(ckpt.replay_buffer, f"{type(exc).__name__}: {exc}") from None
    return model


def restore_eval_log(eval_callback: Any, run_dir: str | Path, upto: int) -> None:
    """Load ``run_dir/evaluations.npz`` rows with timesteps <= ``upto`` into an EvalCallback."""
    f = Path(run_dir) / "evaluations.npz"
    if not f.is_file():
        return
    try:
        d = dict(np.load(f))
    except Exception as exc:  # noqa: BLE001 - a damaged npz raises zip or pickle errors
        raise CorruptFileError(f, f"{type(exc).__name__}: {exc}") from None
    keep = d["timesteps"] <= upto
    eval_callback.evaluations_timesteps = [int(t) for t in d["timesteps"][keep]]
    eval_callback.evaluations_results = [list(r) for r in d["results"][keep]]
    eval_callback.evaluations_length = [list(r) for r in d["ep_lengths"][keep]]
    if eval_callback.evaluations_results:
        eval_callback.best_mean_reward = float(max(np.mean(r) for r in eval_callback.evaluations_results))


def continue_schedules(callbacks: Any, steps: int, n_envs: int) -> None:
    """Start each callback's call count where an uninterrupted run would be at ``steps``.

    SB3's EvalCallback and CheckpointCallback act every ``freq`` calls of their own counter
    (one call per vector step), which a new ``learn`` starts at 0: a run resumed at step S
    would evaluate at S + freq, S + 2 freq, ... and, when S + freq lies past the budget, end
    with no final evaluation. With the counter at ``steps // n_envs`` they act at the step
    counts the uninterrupted run acts at.
    """
    for cb in callbacks:
        cb.n_calls = int(steps) // int(n_envs)
