"""``predef compare``: several policies on the same seeded episodes, one table, overlaid plots.

:func:`compare` evaluates each policy spec with
:func:`agents.experiments.evaluate.evaluate_episodes` (same run config, episodes and seed)
and writes ``table.md`` and ``table.csv`` (one row per policy, columns
:data:`COMPARE_COLUMNS`: means of IAE (rad s), RMSE (rad), max |e| after T_j (rad), control
energy ((rad/s^3)^2 s), peak |u| (rad/s^3), switches; the median settling time (s); the
settled, diverged and ended-early fractions: an episode ends early at a physical limit of an RL
id or at a divergence), each policy's ``<label>/summary.json`` and
``<label>/episodes.csv``, and ``error.png``/``control.png`` of the first episode
(:func:`agents.experiments.plots.plot_compare`). With ``min_time`` it also solves each
episode's minimum settling time T_min (:mod:`agents.experiments.min_time`, the physical
limit) and adds :data:`MIN_TIME_COLUMNS`: the median gap T_s/T_min and the episodes a policy
settled faster than T_min allows (beyond one dt; a check: 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.experiments.evaluate import (
    default_run_config,
    evaluate_episodes,
)
from agents.experiments.plots import plot_compare
from agents.outputs import check_run_dir, run_directory, write_csv, write_json
from agents.policy import policy_label, split_label
from agents.provenance import portable_values
from agents.run_config import RunConfig, make_env
from predef_env.config import ConfigError

__all__ = [
    "compare",
    "COMPARE_COLUMNS",
    "compare_markdown",
    "format_value",
    "diverged_fraction",
    "ended_early_fraction",
    "TRUNCATED_METRICS",
    "MIN_TIME_COLUMNS",
]


# (column, summary metric, statistic, format) of the compare table.
COMPARE_COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("IAE [rad s]", "iae", "mean", ".4g"),
    ("RMSE [rad]", "rmse", "mean", ".4g"),
    ("max|e| t>=T_j [rad]", "max_abs_error_after_T", "mean", ".3g"),
    ("T_s median [s]", "settling_time", "median", ".4g"),
    ("settled by T_j", "settled_by_T", "mean", ".0%"),
    ("energy [(rad/s^3)^2 s]", "control_energy", "mean", ".3g"),
    ("peak|u| [rad/s^3]", "peak_abs_u", "mean", ".3g"),
    ("switches", "quantizer_switches", "mean", ".0f"),
    ("diverged", "diverged", "mean", ".0%"),
    # the share of episodes shorter than the run config's t_final (a physical limit or a
    # divergence ended them): their time integrals cover only what they ran
    ("ended early", "ended_early", "mean", ".0%"),
)


# (column, format) added by compare(..., min_time=True); T_s of an episode that ended early is inf.
MIN_TIME_COLUMNS: tuple[tuple[str, str], ...] = (
    ("T_s/T_min median", ".3g"),
    ("T_s < T_min - dt", ".0f"),
)


def format_value(v: float, f: str) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return format(v, f)


def compare(run_cfg: RunConfig | str | Path | None, policies: Sequence[str],
            out: str | Path | None = None, episodes: int = 10, seed: int = 0,
            fixed_x0: bool = False, batched: bool | None = None, overwrite: bool = False,
            progress: bool = False, env_id: str | None = None,
            min_time: bool = False) -> list[dict[str, Any]]:
    """Evaluate several policies on the same seeded episodes; one table, overlaid plots.

    Writes ``table.md`` and ``table.csv`` (one row per policy: means over episodes of IAE,
    RMSE, max|e| after T_j, control energy, peak |u|, switches; median settling time; settled
    and diverged fractions), ``error.png`` and ``control.png`` (first episode, overlaid), and
    each policy's ``<label>/summary.json`` and ``<label>/episodes.csv``. Returns the rows
    (``policy`` plus the summary statistics, unformatted). ``run_cfg`` None: the first
    trained-model directory's own (:func:`~agents.experiments.evaluate.default_run_config`).
    ``batched``: as for :func:`~agents.experiments.evaluate.evaluate` (None: trained-model
    directories batched, the others per episode). ``out`` is refused before computing if it
    holds files (unless ``overwrite``) and written through :func:`agents.outputs.run_directory`;
    ``progress``: a bar over each policy's episodes (on a terminal only). ``min_time``: add
    the :data:`MIN_TIME_COLUMNS` (T_min of each episode's start, its parameter draw and
    reference: :func:`agents.experiments.min_time.min_times`; the per-episode T_min goes to
    ``min_time.csv``).

    Args:
        run_cfg: a run config or its YAML path (None: see above).
        policies: POLICY specs, each optionally ``LABEL=SPEC``.
        out: output folder (None: write nothing).
        episodes: episodes per policy, the same seeded episodes for every policy.
        seed: master seed.
        fixed_x0: start every episode at the run config's ``x0``.
        batched: see above.
        overwrite: replace an ``out`` that already holds files.
        progress: see above.
        env_id: the registered id an SB3 zip was trained on (as for
            :func:`~agents.experiments.evaluate.evaluate`).
        min_time: see above.

    Returns:
        One row per policy: ``policy`` plus its summary statistics, unformatted.
    """
    if out is not None:
        check_run_dir(out, overwrite)
    run_cfg, path = default_run_config(run_cfg, list(policies), env_id)  # env_id: --env
    if not policies:
        raise ConfigError("compare needs at least one policy")
    labels = [policy_label(p) for p in policies]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"policy labels must be unique, got {labels}; use LABEL=SPEC")
    rows, trajs, files = [], {}, []
    for spec, label in zip(policies, labels):
        summary, ep_rows, first = evaluate_episodes(spec, run_cfg, episodes, seed, fixed_x0, path, True,
                                                    batched, progress)
        trajs[label] = first
        rows.append({"policy": label, "policy_spec": portable_values(split_label(spec)[1]),
                     **{col: summary[key][stat] for col, key, stat, _ in COMPARE_COLUMNS},
                     "IAE cvar10": summary["iae"]["cvar10"]})
        files.append((label, ep_rows, summary))
    tmin_rows = None
    if min_time:
        tmin_rows = _add_min_time(rows, files, run_cfg)
    if out is not None:
        with run_directory(out, overwrite, config=run_cfg) as tmp:
            for label, ep_rows, summary in files:
                write_csv(ep_rows, tmp / label / "episodes.csv")
                write_json(summary, tmp / label / "summary.json")
            write_csv(rows, tmp / "table.csv")
            if tmin_rows is not None:
                write_csv(tmin_rows, tmp / "min_time.csv")
            (tmp / "table.md").write_text(compare_markdown(rows, episodes, seed, path, run_cfg.band))
            plot_compare(trajs, run_cfg.band, tmp)
    return rows


def _add_min_time(rows: list[dict[str, Any]], files: list, run_cfg: RunConfig
                  ) -> list[dict[str, Any]]:
    """Add the :data:`MIN_TIME_COLUMNS` to ``rows`` in place; returns the per-episode T_min rows."""
    import numpy as np  # noqa: PLC0415

    from agents.experiments.min_time import min_times  # noqa: PLC0415  (CasADi)

    first = files[0][1]  # every policy met the same episodes: seeds and starts of the first
    m = sum(1 for k in first[0] if k.startswith("x0_"))
    seeds = [int(r["seed"]) for r in first]
    x0 = np.array([[float(r[f"x0_{j + 1}"]) for j in range(m)] for r in first])
    tmin, status, _ = min_times(run_cfg, x0, seeds, run_cfg.band)
    dt = make_env(run_cfg).dt
    ok = np.isfinite(tmin)
    for row, (_, ep_rows, _) in zip(rows, files):
        ts = np.array([math.inf if r["ended_early"] else float(r["settling_time"]) for r in ep_rows])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = ts[ok] / tmin[ok]
        row["T_s/T_min median"] = float(np.median(ratio)) if ratio.size else math.nan
        row["T_s < T_min - dt"] = int(np.sum(ts[ok] < tmin[ok] - dt - 1e-9))
    return [{"episode": i, "seed": s, "T_min": float(t), "status": st}
            for i, (s, t, st) in enumerate(zip(seeds, tmin, status))]


def compare_markdown(rows: Sequence[Mapping[str, Any]], episodes: int, seed: int,
                     config: str | None, band: float) -> str:
    """The compare table as Markdown (columns of :data:`COMPARE_COLUMNS`).

    Time integrals and counts of a policy with episodes that diverged or ended early are marked
    with a dagger: they cover only the time until the episode ended.
    """
    extra = [(c, f) for c, f in MIN_TIME_COLUMNS if rows and c in rows[0]]
    head = ["policy"] + [c.replace("|", "\\|") for c, *_ in COMPARE_COLUMNS] + [c for c, _ in extra]
    lines = [f"<!-- config {config}, {episodes} episodes, seed {seed}, band {band:g} rad; means over "
             "episodes except T_s (median) -->",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    any_div = False
    for r in rows:
        div = diverged_fraction(r) > 0 or ended_early_fraction(r) > 0
        any_div |= div
        cells = [str(r["policy"]).replace("|", "\\|")]
        cells += [format_value(r[c], f) + ("†" if div and key in TRUNCATED_METRICS else "")
                  for c, key, _, f in COMPARE_COLUMNS]
        cells += [format_value(r[c], f) for c, f in extra]
        lines.append("| " + " | ".join(cells) + " |")
    if any_div:
        lines.append("")
        lines.append("† some episodes diverged or ended early (at a physical limit): this value "
                     "covers only the time until the episode ended.")
    return "\n".join(lines) + "\n"


# Metrics summed over time (shorter after a divergence).
TRUNCATED_METRICS = frozenset({"iae", "rmse", "control_energy", "quantizer_switches"})


def _column(row: Mapping[str, Any], metric: str) -> float:
    """A compare row's value of the column of ``metric`` (0 where the row lacks it)."""
    col = next(c for c, key, *_ in COMPARE_COLUMNS if key == metric)
    return float(row.get(col, 0.0))


def diverged_fraction(row: Mapping[str, Any]) -> float:
    return _column(row, "diverged")


def ended_early_fraction(row: Mapping[str, Any]) -> float:
    """The share of a compare row's episodes shorter than the run config's t_final."""
    return _column(row, "ended_early")
