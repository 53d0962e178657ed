"""Resuming a run directory from its last SB3 ``CheckpointCallback`` files.

:func:`~agents.learning.training.train` writes, every ``checkpoint_freq`` env steps, into
``RUN/checkpoints/``: ``rl_model_<steps>_steps.zip`` (the model), and beside it, where the
run has them, ``rl_model_vecnormalize_<steps>_steps.pkl`` (VecNormalize statistics) and
``rl_model_replay_buffer_<steps>_steps.pkl`` (SAC/TD3 replay buffer). :func:`latest_checkpoint`
finds the newest complete one; :func:`resume_model` loads the model onto a freshly built
(VecNormalize-wrapped) env, copying the saved statistics into it and reloading the replay
buffer; :func:`restore_eval_log` puts the EvalCallback's earlier evaluations back so that
``evaluations.npz`` keeps the whole learning curve. The caller continues with
``model.learn(total - model.num_timesteps, reset_num_timesteps=False)``.
:func:`prune_checkpoints` keeps the newest ``checkpoint_keep`` of them (SAC/TD3 replay buffers
are megabytes each); :class:`PrunedCheckpointCallback` calls it after every save.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback

__all__ = ["Checkpoint", "latest_checkpoint", "prune_checkpoints", "PrunedCheckpointCallback",
           "resume_model", "restore_eval_log"]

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


def _complete_zip(path: Path) -> bool:
    """A model zip SB3 finished writing (it holds ``data``; a killed writer leaves less)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as zf:
            return "data" in zf.namelist() and zf.testzip() is None
    except (zipfile.BadZipFile, OSError):
        return False


def _saved_models(folder: Path) -> list[tuple[int, Path]]:
    """(steps, model zip) of every checkpoint in ``folder``, newest first."""
    return sorted(((int(m.group(1)), f) for f in folder.glob(f"{PREFIX}_*_steps.zip")
                   if (m := _MODEL_RE.match(f.name))), reverse=True)


def latest_checkpoint(run_dir: str | Path) -> Checkpoint | None:
    """The newest complete checkpoint in ``run_dir/checkpoints`` (None if there is none).

    Complete: the model zip holds SB3's ``data`` entry and every companion kind the run
    writes (VecNormalize, replay buffer: whichever any checkpoint has) exists for the same
    step count. A worker killed while writing leaves the newest one incomplete; the one
    before it is used.
    """
    folder = Path(run_dir) / "checkpoints"
    if not folder.is_dir():
        return None
    found = _saved_models(folder)
    kinds = [k for k in _COMPANIONS if any(folder.glob(f"{PREFIX}_{k}_*_steps.pkl"))]
    for steps, model in found:
        extra = {k: folder / f"{PREFIX}_{k}_{steps}_steps.pkl" for k in kinds}
        if all(f.is_file() and f.stat().st_size > 0 for f in extra.values()) and _complete_zip(model):
            return Checkpoint(steps, model, extra.get("vecnormalize"), extra.get("replay_buffer"))
    return None


def prune_checkpoints(run_dir: str | Path, keep: int) -> list[int]:
    """Delete all but the newest ``keep`` checkpoints (by step count) of ``run_dir``, with their
    VecNormalize and replay-buffer files; returns the step counts removed. ``keep`` >= 2
    leaves a complete one behind a newest one a killed writer left incomplete."""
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
    """SB3's ``CheckpointCallback`` that keeps only the newest ``keep`` checkpoints of its run
    directory (``save_path`` is ``RUN/checkpoints``; ``keep`` <= 0: all of them)."""

    def __init__(self, *args: Any, keep: int = 2, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.keep = int(keep)

    def _on_step(self) -> bool:
        result = super()._on_step()
        if self.n_calls % self.save_freq == 0:
            prune_checkpoints(Path(self.save_path).parent, self.keep)
        return result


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
    """
    from stable_baselines3.common.vec_env import VecNormalize

    if ckpt.vecnormalize is not None and isinstance(venv, VecNormalize):
        saved = VecNormalize.load(str(ckpt.vecnormalize), venv.venv)
        venv.obs_rms, venv.ret_rms = saved.obs_rms, saved.ret_rms
    model = algo_cls.load(str(ckpt.model), env=venv, device="cpu", tensorboard_log=tb_dir,
                          verbose=verbose)
    if ckpt.replay_buffer is not None and hasattr(model, "load_replay_buffer"):
        model.load_replay_buffer(str(ckpt.replay_buffer))
    return model


def restore_eval_log(eval_callback: Any, run_dir: str | Path, upto: int) -> None:
    """Load ``run_dir/evaluations.npz`` rows with timesteps <= ``upto`` into an EvalCallback."""
    f = Path(run_dir) / "evaluations.npz"
    if not f.is_file():
        return
    d = np.load(f)
    keep = d["timesteps"] <= upto
    eval_callback.evaluations_timesteps = [int(t) for t in d["timesteps"][keep]]
    eval_callback.evaluations_results = [list(r) for r in d["results"][keep]]
    eval_callback.evaluations_length = [list(r) for r in d["ep_lengths"][keep]]
    if eval_callback.evaluations_results:
        eval_callback.best_mean_reward = float(max(np.mean(r) for r in eval_callback.evaluations_results))
