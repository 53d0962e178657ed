"""``predef sweep-tj``: is T_j a settling-time setting? A Monte Carlo at each predefined time.

The paper's claim (Theorem 1, Remark 4) is that the user sets the settling time T_j in
advance. :func:`sweep_tj` measures it: for each T_j in a list it runs the batched Monte Carlo
of :mod:`agents.experiments.batch` (:func:`~agents.experiments.batch.run_batch`;
the same start states for every T_j: ||x0|| log-uniform on 1e-2..3, random direction,
eta_hat0 ~ U(0, 5), as ``predef montecarlo``) with the run config's controller, its
predefined time set to T_j and

* ``hold="p"``: p unchanged, so tau2 = pi/(p T_j) and the loop gain scale as 1/T_j;
* ``hold="pT"``: p T_j held at the config's value, p = p0 T0/T_j, so tau2 (and nearly the
  gain) stay fixed and only the exponents 1 +- 2p move. A T_j that needs p >= 0.5 is outside
  Lemma 1 and gets an ``inadmissible`` row instead of a run.

The environment's T_j (metrics, reward, observation) is set to the same T_j. The horizon is
max(t_final, 2 T_j), or T_j + ``t_final_after`` when given (cheaper fine-rate sweeps).

Writes ``table.csv`` and ``table.md`` (one row per T_j: p, tau2, the settled-by-T_j fraction,
T_s median and max, T_s/T_j, median and worst max |e| after T_j, peak |u| and |v0|, diverged),
``summary.json`` (the rows plus every run's T_s) and ``tj_sweep.png`` (T_s against T_j with
the identity line T_s = T_j; worst error after T_j against the band).

Units: T_j, T_s, t in s; tau2 in 1/s; e and the band in rad; u in rad/s^3; v0 in V.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.batch import run_batch
from agents.experiments.montecarlo import ETA_RANGE, NORM_RANGE, montecarlo_start_states
from agents.experiments.plots import plot_tj_sweep
from agents.experiments.seeding import episode_seeds
from agents.outputs import check_run_dir, run_directory, write_json
from agents.provenance import portable_values
from agents.run_config import RunConfig, controller_dict, load_run_config, make_env
from predef_env.config import ConfigError

__all__ = ["sweep_tj", "check_tj_values", "tj_markdown", "HOLDS", "TABLE_COLUMNS",
           "MIN_TIME_COLUMNS", "TJ_KINDS"]

HOLDS = ("p", "pT")

# (column, row key, format) of table.md; table.csv has every row key unformatted.
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("T_j [s]", "T_j", "g"),
    ("p", "p", ".4g"),
    ("tau2 [1/s]", "tau2", ".3g"),
    ("settled by T_j", "settled_by_Tj", ".0%"),
    ("T_s median [s]", "T_s_median", ".3g"),
    ("T_s max [s]", "T_s_max", ".3g"),
    ("T_s/T_j median", "ratio_median", ".3g"),
    ("T_s/T_j max", "ratio_max", ".3g"),
    ("max|e| t>=T_j median [rad]", "max_err_after_Tj_median", ".3g"),
    ("max|e| t>=T_j worst [rad]", "max_err_after_Tj_worst", ".3g"),
    ("peak|u| max [rad/s^3]", "peak_u_max", ".3g"),
    ("peak|v0| max [V]", "peak_v0_max", ".3g"),
    ("diverged", "diverged", "d"),
    ("ended early", "ended_early", "d"),
)

# Columns added by ``min_time=True`` (T_min of each start: :mod:`agents.experiments.min_time`).
MIN_TIME_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("T_min max [s]", "T_min_max", ".3g"),
    ("T_s/T_min median", "ratio_min_median", ".3g"),
    ("T_s < T_min - dt", "below_T_min", "d"),
    ("starts T_min<=0.8T_j", "feasible_08", "d"),
    ("of those settled by T_j", "settled_feasible_08", ".1%"),
)


def check_tj_values(tj: Sequence[float]) -> list[float]:
    """The T_j list as floats; ConfigError for an empty list or a T_j that is not > 0."""
    values = list(tj) if tj is not None else []
    if not values:
        raise ConfigError("--tj needs at least one predefined time T_j > 0 (s)")
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"--tj: T_j must be a number > 0 (s), got {v!r}") from None
        if not (math.isfinite(f) and f > 0.0):
            raise ConfigError(f"--tj: T_j must be finite and > 0 (allowed range (0, inf) s), "
                              f"got {v!r}")
        out.append(f)
    return out


# Controller kinds whose design takes T_j: the paper's (p, T_j) and the prescribed-time one.
TJ_KINDS = ("predefined_time", "prescribed_time")


def _design_pT(run_cfg: RunConfig, env_T: float) -> tuple[str, float, float]:
    """(kind, p, T_j) of the run config's controller (p NaN for the prescribed-time kind,
    whose T_j ``env`` is the environment's ``env_T``); ConfigError for other kinds."""
    from agents.control.backstepping import BacksteppingConfig  # noqa: PLC0415
    from agents.control.prescribed_time import PrescribedTimeConfig  # noqa: PLC0415

    data = dict(controller_dict(run_cfg))
    kind = data.pop("kind", "predefined_time")
    if kind not in TJ_KINDS:
        raise ConfigError(f"sweep-tj needs a controller whose design takes T_j (kind one of "
                          f"{list(TJ_KINDS)}); the run config's controller has kind {kind!r}")
    if kind == "prescribed_time":
        tj = PrescribedTimeConfig.from_dict(data).predefined_time
        return kind, math.nan, env_T if tj == "env" else tj
    cfg = BacksteppingConfig.from_dict(data)
    return kind, cfg.p, cfg.predefined_time


def _fmt(v: Any, f: str) -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return format(v, f)


def sweep_tj(run_cfg: RunConfig | str | Path, tj: Sequence[float], hold: str = "p",
             n: int = 100, seed: int = 0, out: str | Path | None = None,
             band: float | None = None, t_final_after: float | None = None,
             norm_range: tuple[float, float] = NORM_RANGE,
             eta_range: tuple[float, float] | None = ETA_RANGE,
             vector: str = "auto", plots: bool = True,
             dt: float | None = None, overwrite: bool = False,
             min_time: bool = False) -> list[dict[str, Any]]:
    """Monte Carlo of the run config's controller at each predefined time in ``tj``.

    Args:
        run_cfg: a RunConfig or the path of a run config YAML with a predefined-time
            controller.
        tj: predefined times T_j (s), each > 0.
        hold: ``"p"`` (p fixed) or ``"pT"`` (p T_j fixed at the config's value).
        n: start states (drawn once, :func:`montecarlo_start_states` with ``seed``).
        out: folder for table.csv/.md, summary.json and tj_sweep.png (None: write nothing).
        band: settling band (rad; default the run config's).
        t_final_after: horizon T_j + this (s) instead of max(t_final, 2 T_j).
        norm_range, eta_range, vector: as :func:`agents.experiments.montecarlo.montecarlo`.
        plots: write tj_sweep.png.
        dt: control period (s) of environment and controller (None: the run config's).
        overwrite: replace an ``out`` that holds files (else refused before any run);
            written through :func:`agents.outputs.run_directory`.
        min_time: also solve each start's minimum settling time T_min
            (:func:`agents.experiments.min_time.min_times`, the same episodes) and add the
            columns of :data:`MIN_TIME_COLUMNS`: the gap T_s/T_min, the starts settled
            faster than physics allows (a check: 0), and of the starts with
            T_min <= 0.8 T_j (T_j is physically possible with a 20 % margin) the share
            settled by T_j.

    Returns one row per T_j (keys of :data:`TABLE_COLUMNS` plus ``status``, ``n``,
    ``t_final``, ``T_s`` (every run's settling time); with ``min_time`` also the keys of
    :data:`MIN_TIME_COLUMNS`).

    Every argument is checked (ConfigError) before any run starts.
    """
    values = check_tj_values(tj)
    if out is not None:
        check_run_dir(out, overwrite)
    if hold not in HOLDS:
        raise ConfigError(f"hold must be one of {list(HOLDS)}, got {hold!r}")
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ConfigError(f"n must be an integer >= 1, got {n!r}")
    if t_final_after is not None and not (math.isfinite(t_final_after) and t_final_after > 0):
        raise ConfigError(f"t_final_after must be > 0 (s), got {t_final_after!r}")
    path = None if isinstance(run_cfg, RunConfig) else str(run_cfg)
    run_cfg = run_cfg if isinstance(run_cfg, RunConfig) else load_run_config(run_cfg)
    if dt is not None:
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be > 0 (s), got {dt!r}")
        run_cfg = run_cfg.with_overrides(env={"dt": float(dt)})
    band = run_cfg.band if band is None else float(band)
    env0 = make_env(run_cfg)
    kind, p0, T0 = _design_pT(run_cfg, env0.T)
    if kind == "prescribed_time":  # a T_j the sampling does not allow is refused before any run
        from agents.control.prescribed_time import PrescribedTimeConfig  # noqa: PLC0415

        data = {k: v for k, v in controller_dict(run_cfg).items() if k != "kind"}
        for T in values:
            PrescribedTimeConfig.from_dict({**data, "dt": env0.dt, "predefined_time": T})
    t_final0 = env0.n_steps * env0.dt
    to_volt = getattr(env0.plant, "voltage_from_u", None)
    x0, eta0 = montecarlo_start_states(int(n), seed, env0.order, norm_range, eta_range)
    seeds = episode_seeds(seed, int(n))
    tmin = None
    if min_time:
        from agents.experiments.min_time import min_times  # noqa: PLC0415  (CasADi)

        tmin, _, _ = min_times(run_cfg, x0, seeds, band)

    rows = []
    for T in values:
        p = p0 if hold == "p" else p0 * T0 / T
        t_final = max(t_final0, 2.0 * T) if t_final_after is None else T + t_final_after
        row: dict[str, Any] = {"T_j": T, "p": p, "tau2": math.nan, "n": int(n),
                               "t_final": t_final, "status": "ok"}
        if kind == "prescribed_time":  # T_j is its one setting (checked against dt on build)
            ctrl: dict[str, Any] = {"predefined_time": T}
        elif not 0.0 < p < 0.5:
            row["status"] = f"inadmissible: p = {p:.3g} outside (0, 0.5)"
            rows.append({**row, **{k: math.nan for _, k, _ in TABLE_COLUMNS if k not in row},
                         "T_s": []})
            continue
        else:
            ctrl = {"p": p, "predefined_time": T}
        cfg_T = run_cfg.with_overrides(env={"predefined_time": T, "t_final": t_final},
                                       controller=ctrl)
        res = run_batch(cfg_T, x0, eta0, seeds, "analytic", band, vector)
        ts = res.settling_time
        emax = res.max_abs_error_after_T
        peak = res.peak_abs_u
        row.update({
            "tau2": math.pi / (p * T) if kind == "predefined_time" else math.nan,
            "settled_by_Tj": float(np.mean(ts <= T)),
            "T_s_median": float(np.median(ts)),
            "T_s_max": float(np.max(ts)),
            "ratio_median": float(np.median(ts)) / T,
            "ratio_max": float(np.max(ts)) / T,
            "max_err_after_Tj_worst": float(np.max(emax)),
            "max_err_after_Tj_median": float(np.median(emax)),
            "peak_u_max": float(np.max(peak)),
            "peak_v0_max": (float(abs(to_volt(float(np.max(peak))))) if to_volt is not None
                            else math.nan),
            "diverged": int(res.diverged.sum()),
            "ended_early": int(res.ended_early.sum()),
            "T_s": ts.tolist(),
        })
        if tmin is not None:
            row.update(_min_time_stats(ts, tmin, T, env0.dt))
        rows.append(row)
    if out is not None:
        with run_directory(out, overwrite, config=run_cfg) as tmp:
            _write(rows, tmp, path, hold, seed, band, p0, T0, env0.dt)
            if plots:
                plot_tj_sweep(rows, tmp / "tj_sweep.png", f"{path or ''}, dt {env0.dt:g} s",
                              hold, band)
    return rows


def _min_time_stats(ts: np.ndarray, tmin: np.ndarray, T: float, dt: float) -> dict[str, Any]:
    """The :data:`MIN_TIME_COLUMNS` of one T_j: T_s of every start against its T_min."""
    ok = np.isfinite(tmin)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = ts[ok] / tmin[ok]
    feas = ok & (tmin <= 0.8 * T)
    return {
        "T_min_max": float(np.max(tmin[ok])) if ok.any() else math.nan,
        "ratio_min_median": float(np.median(ratio)) if ratio.size else math.nan,
        "below_T_min": int(np.sum(ts[ok] < tmin[ok] - dt - 1e-9)),
        "feasible_08": int(feas.sum()),
        "settled_feasible_08": float(np.mean(ts[feas] <= T)) if feas.any() else math.nan,
        "T_min": tmin.tolist(),
    }


def _columns(rows: Sequence[dict[str, Any]]) -> tuple[tuple[str, str, str], ...]:
    with_min = any("T_min_max" in r for r in rows)
    return TABLE_COLUMNS + (MIN_TIME_COLUMNS if with_min else ())


def tj_markdown(rows: Sequence[dict[str, Any]], header: str = "") -> str:
    """The sweep as a Markdown table (inadmissible rows say why)."""
    columns = _columns(rows)
    head = [c.replace("|", "\\|") for c, *_ in columns]
    lines = ([header] if header else []) + ["| " + " | ".join(head) + " |",
                                            "|" + "---|" * len(head)]
    for r in rows:
        if r["status"] != "ok":
            cells = [_fmt(r["T_j"], "g"), _fmt(r["p"], ".4g"), r["status"]]
            cells += [""] * (len(head) - len(cells))
        else:
            cells = [_fmt(r.get(k, math.nan), f) for _, k, f in columns]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write(rows: list[dict[str, Any]], out: Path, path: str | None, hold: str, seed: int,
           band: float, p0: float, T0: float, dt: float) -> None:
    out.mkdir(parents=True, exist_ok=True)
    keys = ["T_j", "p", "tau2", "status", "n", "t_final"] + [
        k for _, k, _ in _columns(rows) if k not in ("T_j", "p", "tau2")]
    with (out / "table.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    n = rows[0]["n"]
    design = (f"hold {hold} (config p = {p0:g}, T_j = {T0:g} s)" if math.isfinite(p0) else
              "prescribed-time controller (T_j its one setting)")
    header = (f"<!-- {path}, {design}, n = {n} start states (seed {seed}), dt {dt:g} s, "
              f"band {band:g} rad -->")
    (out / "table.md").write_text(tj_markdown(rows, header))
    write_json({"config": portable_values(path), "dt": dt, "hold": hold, "seed": seed, "band": band,
                "p0": p0, "T0": T0, "rows": rows}, out / "summary.json")
