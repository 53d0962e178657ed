"""Gymnasium's vector conventions as the vector env uses them: autoreset modes and infos.

A vector env's ``info`` is a dict of (N,) arrays, one per single-env key, each with a
``_key`` bool mask of the rows it holds (:class:`gymnasium.vector.SyncVectorEnv`). The keys
and dtypes are the single env's (:func:`predef_env.step_terms.step_info`: t, u, q, e, yr in float64,
quantizer_switches int64, diverged and action_clipped bool) plus, with a constraint monitor,
:data:`predef_env.constraints.INFO_DTYPES`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from predef_env.config import ConfigError
from predef_env.constraints import INFO_DTYPES as CONSTRAINT_INFO_DTYPES

__all__ = ["INFO_DTYPES", "as_autoreset_mode", "reset_arguments", "x0_rows_of", "step_actions",
           "with_masks", "stack_infos", "stack_values", "scatter_rows", "final_entries"]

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


def reset_arguments(seed: int | Sequence[int | None] | None, options: Mapping[str, Any] | None,
                    n: int, option_keys: Sequence[str]) -> tuple[list, np.ndarray, dict[str, Any]]:
    """``reset``'s seed and options as (seeds per sub-env, rows to reset, options).

    seed: None (keep each generator), an int s (seeds s+i, as
    :class:`~gymnasium.vector.SyncVectorEnv`) or a list of n ints/None. options: the
    ``option_keys`` and ``reset_mask`` ((n,) bool, at least one True; default all rows).
    """
    if seed is None:
        seeds: list[int | None] = [None] * n
    elif isinstance(seed, (int, np.integer)):
        seeds = [int(seed) + i for i in range(n)]
    else:
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed list must have num_envs={n} entries, got {len(seeds)}")
    options = dict(options or {})
    allowed = sorted({*option_keys, "reset_mask"})
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown reset option(s) {unknown}; allowed: {allowed}")
    if "reset_mask" not in options:
        return seeds, np.arange(n), options
    mask = options["reset_mask"]
    if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
        raise ValueError(f"options['reset_mask'] must be a bool numpy array of shape ({n},)")
    if not mask.any():
        raise ValueError("options['reset_mask'] must contain at least one True value")
    return seeds, np.flatnonzero(mask), options


def x0_rows_of(x0: Any, idx: np.ndarray, shape: tuple[int, int],
               check: Callable[[Any, str], Any]) -> list[Any]:
    """``options["x0"]`` ((m,) for all rows or ``shape`` = (n, m)) as one x(0) per row of idx.

    ``check(value, name)`` validates one x(0) (the single env's ``check_x0``, which also
    words the error for values that are not numbers or ragged).
    """
    try:
        arr = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):  # not numbers, or ragged: the single env's message
        arr = None
    if arr is None or arr.ndim <= 1:
        return [check(x0, "options['x0']")] * len(idx)
    if arr.shape != shape:
        raise ConfigError(f"options['x0'] must have shape ({shape[1]},) or {shape}, "
                          f"got {arr.shape}")
    return [check(arr[i], f"options['x0'][{i}]") for i in idx.tolist()]


FEW_ROWS = 16  # up to this many rows, Python's checks of a list beat a numpy call's fixed cost


def step_actions(actions: Any, n: int, pending: np.ndarray, mode: AutoresetMode
                 ) -> tuple[np.ndarray, bool]:
    """``step``'s actions as (n,) float64 u, and whether rows in ``pending`` (ended in the
    last step) are reset in this one (their actions are then ignored, set to 0).

    Raises ValueError for a wrong shape or a non-finite action, RuntimeError for ended rows
    in ``DISABLED`` mode (reset them with ``reset_mask`` first).
    """
    u = np.asarray(actions, dtype=np.float64)
    if u.size != n:
        raise ValueError(f"actions must have shape ({n}, 1), got {np.shape(actions)}")
    u = u.reshape(n)
    few = n <= FEW_ROWS
    any_pending = True in pending.tolist() if few else bool(pending.any())
    if any_pending and mode is AutoresetMode.DISABLED:
        raise RuntimeError("autoreset_mode is DISABLED: reset the ended sub-environments "
                           f"{np.flatnonzero(pending).tolist()} with reset(options="
                           "{'reset_mask': ...}) before stepping them")
    if any_pending:  # NEXT_STEP: these rows are reset in the step; their actions are ignored
        u = np.where(pending, 0.0, u)
    if not (all(map(math.isfinite, u.tolist())) if few else np.isfinite(u).all()):
        bad = np.flatnonzero(~np.isfinite(u)).tolist()
        raise ValueError(f"action must be finite, got non-finite actions in sub-env(s) {bad}")
    return u, any_pending


def with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Add the ``_key`` masks of Gymnasium's vector info convention (one copy per key)."""
    out: dict[str, Any] = {}
    # One (keys, n) block: its rows are the masks (one allocation, not one per key).
    for (key, value), rows in zip(info.items(), np.repeat(mask[None], len(info), axis=0)):
        out[key] = value
        out["_" + key] = rows
    return out


def stack_infos(infos: Sequence[dict[str, Any] | None],
                 dtypes: Mapping[str, Any] = INFO_DTYPES) -> dict[str, np.ndarray]:
    """Single-env infos as (n,) arrays of the vector dtypes (None: a zero placeholder row)."""
    return {key: np.array([0 if inf is None else inf[key] for inf in infos], dtype=dtype)
            for key, dtype in dtypes.items()}


def stack_values(values: Sequence[tuple | None], dtypes: Mapping[str, Any]) -> dict[str, Any]:
    """The vector info, with all-True ``_key`` masks, of n rows of single-env info values
    (tuples in dtypes' key order; None: a zero placeholder row): :func:`stack_infos` and
    :func:`with_masks` in one pass, without a key look-up per row.

    One float64 table holds all values: floats pass exactly, and so do flags and integer
    counts (below 2**53); its rows are the float arrays, cast for the others.
    """
    zero = (0.0,) * len(dtypes)
    table = np.array([zero if v is None else v for v in values], dtype=np.float64).T.copy()
    masks = np.ones(table.shape, dtype=np.bool_)
    out: dict[str, Any] = {}
    for (key, dtype), row, mask in zip(dtypes.items(), table, masks):
        out[key] = row if dtype is np.float64 else row.astype(dtype)
        out["_" + key] = mask
    return out


def scatter_rows(info: dict[str, np.ndarray], idx: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Infos of rows idx as (n,) arrays, zero elsewhere (as SyncVectorEnv with reset_mask)."""
    out = {}
    for key, value in info.items():
        full = np.zeros(n, dtype={**INFO_DTYPES, **CONSTRAINT_INFO_DTYPES}.get(
            key, np.asarray(value).dtype))
        full[idx] = value
        out[key] = full
    return out


def final_entries(obs: np.ndarray, info: Mapping[str, np.ndarray], done: np.ndarray,
                  keys: Iterable[str]) -> dict[str, Any]:
    """``SAME_STEP``'s entries for the rows in ``done`` before they are reset: ``final_obs``
    (an object array: their observations, None elsewhere) and ``final_info`` (their values
    of ``keys`` in ``info``, zero elsewhere), with masks."""
    final_obs = np.full(len(done), None, dtype=object)
    for i in np.flatnonzero(done).tolist():
        final_obs[i] = obs[i].copy()
    final_info = {key: np.where(done, info[key], np.zeros((), info[key].dtype)) for key in keys}
    return {"final_obs": final_obs, "_final_obs": done.copy(),
            "final_info": with_masks(final_info, done), "_final_info": done.copy()}
