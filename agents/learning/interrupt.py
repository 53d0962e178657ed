"""Ctrl-C during training: the model at that step saved as the newest checkpoint, so
``predef train --resume`` (:func:`agents.learning.checkpoints.latest_checkpoint`) starts from it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["save_interrupted"]


def save_interrupted(model: Any, out: Path) -> Path:
    """Save ``model`` (and its VecNormalize statistics, replay buffer) as the newest checkpoint.

    Named as CheckpointCallback names its files, so a resumed run starts from it; written by
    :func:`agents.learning.checkpoints.write_checkpoint` (each file under a temporary name).

    Args:
        model: the model being trained.
        out: the run directory (the checkpoint goes to ``out/checkpoints``).

    Returns:
        The model file.
    """
    from agents.learning.checkpoints import write_checkpoint

    return write_checkpoint(model, Path(out) / "checkpoints").model  # complete or absent
