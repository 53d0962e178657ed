"""Ctrl-C during training: the model at that step saved as the newest checkpoint, so
``predef train --resume`` (:func:`agents.learning.checkpoints.latest_checkpoint`) starts from it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["save_interrupted"]


def save_interrupted(model: Any, out: Path) -> Path:
    """Save ``model`` (and its VecNormalize statistics, replay buffer) as the newest checkpoint.

    Named as CheckpointCallback names its files, so a resumed run starts from it.

    Args:
        model: the model being trained.
        out: the run directory (the checkpoint goes to ``out/checkpoints``).

    Returns:
        The model file.
    """
    from agents.learning.checkpoints import PREFIX

    folder = Path(out) / "checkpoints"
    folder.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    path = folder / f"{PREFIX}_{steps}_steps.zip"
    model.save(path)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(folder / f"{PREFIX}_vecnormalize_{steps}_steps.pkl"))
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(folder / f"{PREFIX}_replay_buffer_{steps}_steps.pkl")
    return path
