"""Per-episode seeds shared by every experiment (evaluate, batch, Monte Carlo, T_j sweep)."""

from __future__ import annotations

import numpy as np

__all__ = ["episode_seeds"]


def episode_seeds(seed: int, n: int) -> list[int]:
    """Per-episode seeds: the first word of each ``SeedSequence(seed).spawn(n)`` child.

    Prefix-stable: the first k seeds do not depend on n.

    Args:
        seed: the master seed.
        n: the number of episodes.

    Returns:
        ``n`` seeds in [0, 2**32).
    """
    return [int(c.generate_state(1, np.uint32)[0]) for c in np.random.SeedSequence(seed).spawn(n)]
