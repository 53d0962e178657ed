"""Gymnasium's vector conventions as the vector env uses them: autoreset modes and infos.

A vector env's ``info`` is a dict of (N,) arrays, one per single-env key, each with a
``_key`` bool mask of the rows it holds (:class:`gymnasium.vector.SyncVectorEnv`). The keys
and dtypes are the single env's (:func:`predef_env.env.step_info`: t, u, q, e, yr in float64,
quantizer_switches int64, diverged and action_clipped bool) plus, with a constraint monitor,
:data:`predef_env.constraints.INFO_DTYPES`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from predef_env.config import ConfigError
from predef_env.constraints import INFO_DTYPES as CONSTRAINT_INFO_DTYPES

__all__ = ["INFO_DTYPES", "as_autoreset_mode", "with_masks", "stack_infos", "scatter_rows"]

INFO_DTYPES = {"t": np.float64, "u": np.float64, "q": np.float64, "e": np.float64,
               "yr": np.float64, "quantizer_switches": np.int64, "diverged": np.bool_,
               "action_clipped": np.bool_}


def as_autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """An AutoresetMode from itself, its value ("NextStep") or its name ("next_step")."""
    if isinstance(mode, AutoresetMode):
        return mode
    for member in AutoresetMode:
        if str(mode).replace("_", "").lower() == member.value.lower():
            return member
    raise ConfigError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                      f"got {mode!r}")


def with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Add the ``_key`` masks of Gymnasium's vector info convention (one copy per key)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = value
        out[f"_{key}"] = mask.copy()
    return out


def stack_infos(infos: Sequence[dict[str, Any] | None],
                 dtypes: Mapping[str, Any] = INFO_DTYPES) -> dict[str, np.ndarray]:
    """Single-env infos as (n,) arrays of the vector dtypes (None: a zero placeholder row)."""
    return {key: np.array([0 if inf is None else inf[key] for inf in infos], dtype=dtype)
            for key, dtype in dtypes.items()}


def scatter_rows(info: dict[str, np.ndarray], idx: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Infos of rows idx as (n,) arrays, zero elsewhere (as SyncVectorEnv with reset_mask)."""
    out = {}
    for key, value in info.items():
        full = np.zeros(n, dtype={**INFO_DTYPES, **CONSTRAINT_INFO_DTYPES}.get(
            key, np.asarray(value).dtype))
        full[idx] = value
        out[key] = full
    return out
