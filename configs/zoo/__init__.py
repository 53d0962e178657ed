"""rl_zoo3 hyperparameters (``ppo.yml``, ``sac.yml``) and the modules that hand them to rl_zoo3
from an installed package, where no ``configs/`` folder lies in the working directory:
``python -m rl_zoo3.train ... --conf-file agents.configs.zoo.ppo`` (rl_zoo3 reads the
``hyperparams`` dict of a module it is given by name instead of a YAML path).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

__all__ = ["read"]


def read(algo: str) -> dict[str, Any]:
    """The hyperparameters of ``ALGO.yml`` beside this file, keyed by env id.

    Args:
        algo: the file's stem, ``ppo`` or ``sac``.

    Returns:
        The file as rl_zoo3's own YAML loader reads it (``yaml.safe_load``), a new dict on each
        call.
    """
    with open(Path(__file__).with_name(f"{algo}.yml")) as f:
        return yaml.safe_load(f)
