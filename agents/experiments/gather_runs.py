"""Fold a results folder's per-model files into the tables :mod:`agents.experiments.stored_runs` reads.

Named for its one job, as its command line ``studies/gather_runs.py`` and its :func:`gather`
are: this module writes the tables and :mod:`agents.experiments.stored_runs` (what is stored)
reads them and gives their format (a name such as ``run_tables`` would not say which of the
two a module does).

The commands write one folder per model: ``predef train`` a run directory (``model.zip``,
``train_summary.json``, ``resolved_config.yaml``, the EvalCallback's ``evaluations.npz`` and
``best_model.zip``), ``predef evaluate`` an ``evaluation/`` (``episodes.csv``, ``summary.json``)
and ``predef montecarlo`` a ``montecarlo/`` (``summary.json``, ``start_states.npy``,
``timing.json``) inside it (the older layout: ``eval/`` and ``mc/``; the EvalCallback's best
model evaluated in ``RUN/best/``). A campaign of a few hundred models is thousands of such
files. :func:`gather` folds the per-model files of one results FOLDER (a ``predef sweep``
``out:`` folder or a folder of ``predef train`` run directories) into the five tables beside
them (``runs.csv``, ``episodes.csv``, ``montecarlo.csv.gz``, ``curves.csv``, ``runs.json``;
:data:`agents.experiments.stored_runs.TABLES`), keyed by ``dir``, the model's folder relative
to FOLDER.

What the tables drop is recomputed on reading, so :func:`gather` checks it against the files
before it writes anything: the evaluation summary's statistics against
:func:`agents.experiments.metrics.summarize` of the episodes, the Monte Carlo's ``norms`` and
start states against :func:`agents.experiments.montecarlo.montecarlo_start_states` of its n
and seed (to :data:`START_ATOL`: numpy builds differ in the last bit of the norm). It then
reads the tables back and compares them with every file they replace. Model files
(``model.zip``, VecNormalize statistics) are not gathered: a kept model stays a model
directory that ``predef evaluate`` loads.
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.stored_runs import StoredRuns, _float, is_gathered
from agents.paths import PROJECT_ROOT, portable_path
from predef_env.config import ConfigError

__all__ = ["gather", "model_dirs", "portable_value"]

EVAL_DIRS, MC_DIRS = ("evaluation", "eval"), ("montecarlo", "mc")
_MARKERS = {"resolved_config.yaml", "train_summary.json", "model.zip", "evaluations.npz",
            "best_model.zip", "episodes.csv"}
_MC_ARRAYS = ("settling_times", "max_abs_error_after_T")
START_ATOL = 1e-12  # how close a stored start state is to the one the sampler draws again


def model_dirs(folder: str | os.PathLike) -> list[Path]:
    """The model folders below ``folder`` (sorted): each holds a model, a run's files, or an
    evaluation (``episodes.csv``) of its own; ``evaluation/``-style sub-folders belong to
    their parent."""
    folder = Path(folder)
    out = []
    for d in sorted([folder, *(p for p in folder.rglob("*") if p.is_dir())]):
        if d.name in EVAL_DIRS + MC_DIRS or d.name.startswith("."):
            continue
        names = {p.name for p in d.iterdir()}
        if names & _MARKERS or any((d / s).is_dir() for s in EVAL_DIRS + MC_DIRS):
            out.append(d)
    return [d for d in out if d != folder]


def _sub(d: Path, names: tuple[str, ...]) -> Path | None:
    for n in names:
        if (d / n).is_dir():
            return d / n
    return None


def portable_value(obj: Any, old_roots: Iterable[str] = ()) -> Any:
    """``obj`` with every absolute path inside one of ``old_roots`` (checkouts of this project
    elsewhere, e.g. the root of another clone) or inside this one recorded as
    :func:`agents.paths.portable_path` records it (project-relative; ``configs/...``)."""
    roots = [str(PROJECT_ROOT), *old_roots]
    if isinstance(obj, dict):
        return {k: portable_value(v, old_roots) for k, v in obj.items()}
    if isinstance(obj, list):
        return [portable_value(v, old_roots) for v in obj]
    if isinstance(obj, str):
        return _portable_text(obj, roots)
    return obj


def _portable_text(text: str, roots: list[str]) -> str:
    for root in sorted(roots, key=len, reverse=True):
        prefix = root.rstrip("/") + "/"
        while prefix in text:
            i = text.index(prefix)
            j = i + len(prefix)
            while j < len(text) and text[j] not in " \t\n\"',;:)]}":
                j += 1
            rel = text[i + len(prefix):j]
            text = text[:i] + portable_path(PROJECT_ROOT / rel) + text[j:]
    return text


def _read_json(path: Path) -> Any:
    from agents.outputs import read_json

    return read_json(path)


def _same(a: Any, b: Any) -> bool:
    """Equal, with NaN equal to NaN (summaries of episodes that diverged)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def _check_eval_summary(d: Path, summary: dict[str, Any], rows: list[dict[str, str]]) -> None:
    """The summary's per-metric statistics are what predef evaluate computes from the rows."""
    from agents.experiments.evaluate import LOW_IS_WORSE
    from agents.experiments.metrics import summarize

    for k, stats in summary.items():
        if not (isinstance(stats, dict) and rows and k in rows[0]):
            continue
        vals = [_float({"True": "1", "False": "0"}.get(r[k], r[k])) for r in rows]
        fresh = summarize(vals, worst="low" if k in LOW_IS_WORSE else "high")
        stored = {s: float(v) if v is not None else math.nan for s, v in stats.items()}
        if stored.keys() != fresh.keys() or not all(_same(fresh[s], stored[s]) for s in stored):
            raise ConfigError(f"{d}: summary.json's {k} is not the summary of episodes.csv "
                              f"({stored} against {fresh})")


def _check_starts(d: Path, mc: dict[str, Any], starts: Path) -> None:
    from agents.experiments.montecarlo import montecarlo_start_states

    stored = np.load(starts)
    x0, eta0 = montecarlo_start_states(int(mc["n"]), int(mc["seed"]), stored.shape[1] // 2)
    fresh = np.column_stack([x0, eta0]) if eta0 is not None else x0
    # to the last bit of a float64 (1e-12 here): numpy builds differ there in the norm's sum
    if fresh.shape != stored.shape or not np.allclose(fresh, stored, rtol=0.0, atol=START_ATOL):
        raise ConfigError(f"{starts}: not montecarlo_start_states(n={mc['n']}, seed={mc['seed']})")
    norms = mc.get("norms")
    if norms is not None and not np.allclose(np.linalg.norm(x0, axis=1), np.asarray(norms, float),
                                             rtol=0.0, atol=START_ATOL):
        raise ConfigError(f"{d}: its Monte Carlo norms are not those of its start states")


def _record(folder: Path, d: Path, old_roots: tuple[str, ...]) -> tuple[dict, list, list, list, list]:
    """One model folder: its runs.json record, episode rows, MC rows, curve rows, files held."""
    import yaml

    rec: dict[str, Any] = {}
    held: list[Path] = []
    nested = _nested(d)
    files = sorted(p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()
                   and not any(q in nested for q in p.parents))
    rec["files"] = files
    for name, key in (("train_summary.json", "train_summary"), ("sweep_point.json", "sweep_point")):
        if (d / name).is_file():
            rec[key] = portable_value(_read_json(d / name), old_roots)
            held.append(d / name)
    if (d / "resolved_config.yaml").is_file():
        rec["resolved_config"] = portable_value(yaml.safe_load((d / "resolved_config.yaml").read_text()),
                                                old_roots)
        held.append(d / "resolved_config.yaml")
    if (d / "command.txt").is_file():
        rec["command"] = portable_value((d / "command.txt").read_text().rstrip("\n"), old_roots)
        held.append(d / "command.txt")
    ep_rows: list[dict[str, str]] = []
    ev = _sub(d, EVAL_DIRS) or (d if (d / "episodes.csv").is_file() else None)
    if ev is not None and (ev / "episodes.csv").is_file():
        with (ev / "episodes.csv").open(newline="") as fh:
            reader = csv.DictReader(fh)
            ep_rows = list(reader)
            cols = list(reader.fieldnames or [])
        summary = _read_json(ev / "summary.json") if (ev / "summary.json").is_file() else {}
        _check_eval_summary(ev, summary, ep_rows)
        # the per-metric statistics are recomputed from the episodes; the env's resolved
        # config is the run config's (the training one is kept above)
        kept = {k: v for k, v in summary.items()
                if not (isinstance(v, dict) and (k in cols or k == "resolved_config"))}
        rec["evaluation"] = portable_value({"folder": ev.relative_to(d).as_posix(), "columns": cols,
                                            **kept}, old_roots)
        held += [ev / "episodes.csv"] + ([ev / "summary.json"] if summary else [])
    mc_rows: list[list[str]] = []
    mc_dir = _sub(d, MC_DIRS)
    if mc_dir is not None and (mc_dir / "summary.json").is_file():
        mc = _read_json(mc_dir / "summary.json")
        if (mc_dir / "start_states.npy").is_file():
            _check_starts(d, mc, mc_dir / "start_states.npy")
            held.append(mc_dir / "start_states.npy")
        ts, err = mc["settling_times"], mc["max_abs_error_after_T"]
        mc_rows = [[str(i), _cell(t), _cell(e)] for i, (t, e) in enumerate(zip(ts, err))]
        rec["montecarlo"] = portable_value(
            {"folder": mc_dir.relative_to(d).as_posix(),
             **{k: v for k, v in mc.items() if k not in (*_MC_ARRAYS, "norms")}}, old_roots)
        held.append(mc_dir / "summary.json")
        if (mc_dir / "timing.json").is_file():
            rec["montecarlo_timing"] = _read_json(mc_dir / "timing.json")
            held.append(mc_dir / "timing.json")
    curve_rows: list[list[str]] = []
    if (d / "evaluations.npz").is_file():
        z = np.load(d / "evaluations.npz")
        if set(z.files) != {"timesteps", "results", "ep_lengths"}:
            raise ConfigError(f"{d / 'evaluations.npz'}: unexpected arrays {sorted(z.files)}")
        rec["curve_dtypes"] = {k: str(z[k].dtype) for k in z.files}
        curve_rows = [[str(int(t)), " ".join(repr(float(v)) for v in r), " ".join(str(int(v)) for v in n)]
                      for t, r, n in zip(z["timesteps"], z["results"], z["ep_lengths"])]
        held.append(d / "evaluations.npz")
    return rec, ep_rows, mc_rows, curve_rows, held


def _nested(d: Path) -> set[Path]:
    """Model folders inside ``d`` (e.g. ``best/``): their files are theirs."""
    return {p for p in d.iterdir() if p.is_dir() and p.name not in EVAL_DIRS + MC_DIRS
            and ({q.name for q in p.iterdir()} & _MARKERS or _sub(p, EVAL_DIRS + MC_DIRS))}


def _cell(v: Any) -> str:
    return "" if v is None else repr(float(v))


def _which(key: str) -> tuple[str, str]:
    return (key[: -len("/best")], "best") if key.endswith("/best") or key == "best" else (key, "final")


def gather(folder: str | os.PathLike, old_roots: Iterable[str] = ()) -> list[Path]:
    """Fold the per-model files below ``folder`` into its tables (module docstring).

    Each value is checked before anything is written (the evaluation summaries against their
    episodes, the Monte Carlo start states against the sampler), and the tables are read back
    and compared with the files. Returns the per-model files the tables now hold (which may be
    deleted); model files and anything else are left alone. A second call adds the model
    folders that are new since the first.

    Args:
        folder: a results folder of trained runs.
        old_roots: absolute roots of other checkouts of this project whose paths the files
            record (e.g. the root of another clone); they are stored project-relative.

    Raises:
        ConfigError: a value that does not check, or ``folder`` is not a folder.
    """
    folder = Path(folder).resolve()
    if not folder.is_dir():
        raise ConfigError(f"{folder}: no such folder")
    old_roots = tuple(old_roots)
    prev = StoredRuns(folder) if is_gathered(folder) else None
    meta: dict[str, dict[str, Any]] = dict(prev.meta) if prev else {}
    episodes: dict[str, list[dict[str, str]]] = {}
    mc: dict[str, list[list[str]]] = {}
    curves: dict[str, list[list[str]]] = {}
    if prev is not None:  # keep what an earlier call gathered
        for k in meta:
            rows = prev.episode_rows(k)
            if rows:
                episodes[k] = rows
            m = prev.montecarlo(k)
            if m is not None:
                mc[k] = [[str(i), repr(float(t)), repr(float(e))] for i, (t, e) in
                         enumerate(zip(m["settling_times"], m["max_abs_error_after_T"]))]
            c = prev.curve(k)
            if c is not None:
                curves[k] = [[str(int(t)), " ".join(repr(float(v)) for v in r),
                              " ".join(str(int(v)) for v in n)]
                             for t, r, n in zip(c["timesteps"], c["results"], c["ep_lengths"])]
    held: list[Path] = []
    for d in model_dirs(folder):
        k = d.relative_to(folder).as_posix()
        rec, ep_rows, mc_rows, curve_rows, files = _record(folder, d, old_roots)
        if k in meta:  # gathered before: files seen then stay listed
            rec["files"] = sorted(set(meta[k].get("files", [])) | set(rec["files"]))
            for key in ("train_summary", "sweep_point", "resolved_config", "resolved_config_of",
                        "command", "evaluation", "montecarlo", "montecarlo_timing", "curve_dtypes"):
                if key not in rec and key in meta[k]:
                    rec[key] = meta[k][key]
        meta[k] = rec
        if ep_rows:
            episodes[k] = ep_rows
        if mc_rows:
            mc[k] = mc_rows
        if curve_rows:
            curves[k] = curve_rows
        held += files
    for k, rec in meta.items():  # a best/ folder's copy of its run's config is stored once
        run, which = _which(k)
        if which == "best" and run in meta and rec.get("resolved_config") is not None and \
                rec["resolved_config"] == meta[run].get("resolved_config"):
            del rec["resolved_config"]
            rec["resolved_config_of"] = run
    meta = dict(sorted(meta.items()))
    _write_tables(folder, meta, episodes, mc, curves)
    _verify(folder, held)
    return held


def _write_tables(folder: Path, meta: dict, episodes: dict, mc: dict, curves: dict) -> None:
    from agents.outputs import dumps_json

    (folder / "runs.json").write_text(dumps_json(meta, indent=1) + "\n")
    cols = ["dir"] + list(dict.fromkeys(c for k in episodes for c in
                                        meta[k].get("evaluation", {}).get("columns", episodes[k][0])))
    with (folder / "episodes.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for k, rows in episodes.items():
            for r in rows:
                w.writerow({"dir": k, **r})
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(["dir", "start", "settling_time", "max_abs_error_after_T"])
    for k, rows in mc.items():
        w.writerows([k, *r] for r in rows)
    with gzip.GzipFile(folder / "montecarlo.csv.gz", "wb", compresslevel=9, mtime=0) as fh:
        fh.write(buf.getvalue().encode())
    with (folder / "curves.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["dir", "timesteps", "returns", "lengths"])
        for k, rows in curves.items():
            w.writerows([k, *r] for r in rows)
    _write_runs_csv(folder, meta, StoredRuns(folder))


def _write_runs_csv(folder: Path, meta: dict, store: StoredRuns) -> None:
    """runs.csv: the numbers of each model a reader looks for first."""
    out = []
    for k, rec in meta.items():
        run, which = _which(k)
        rc = store.resolved_config(k) or (store.resolved_config(run) if run in meta else None) or {}
        ts = rec.get("train_summary") or meta.get(run, {}).get("train_summary") or {}
        row: dict[str, Any] = {"dir": k, "run": run, "which": which, "algo": rc.get("algo", ""),
                               "seed": rc.get("seed", ""), "budget": rc.get("timesteps", ""),
                               "timesteps": ts.get("timesteps", ""), "stopped_by": ts.get("stopped_by") or "",
                               "wall_clock_s": ts.get("wall_clock_s", "")}
        eps = store.episode_rows(k)
        for col in ("iae", "normalized_score"):
            vals = [_float(r[col]) for r in eps or [] if col in r]
            row[f"eval_{col}_mean"] = repr(float(np.mean(vals))) if vals else ""
        m = store.montecarlo(k)
        if m is not None:
            settled = m["settling_times"] <= float(m["predefined_time"])
            err = np.where(np.isfinite(m["max_abs_error_after_T"]), m["max_abs_error_after_T"], np.inf)
            row.update(mc_n=len(settled), mc_settled=repr(float(settled.mean())),
                       mc_worst_max_error=repr(float(err.max())))
        else:
            row.update(mc_n="", mc_settled="", mc_worst_max_error="")
        out.append(row)
    with (folder / "runs.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(out[0]) if out else ["dir"])
        w.writeheader()
        w.writerows(out)


def _verify(folder: Path, held: list[Path]) -> None:
    """Read the tables back and compare them with every file they replace."""
    import yaml

    store = StoredRuns(folder)
    for f in held:
        d = next(p for p in f.parents if p.relative_to(folder).as_posix() in store.meta or p == folder)
        k = d.relative_to(folder).as_posix()
        rel = f.relative_to(d).as_posix()
        if f.name == "episodes.csv":
            with f.open(newline="") as fh:
                if list(csv.DictReader(fh)) != store.episode_rows(k):
                    raise ConfigError(f"{f}: the gathered episodes differ")
        elif f.name == "summary.json" and rel.split("/")[0] in MC_DIRS:
            m, s = _read_json(f), store.montecarlo(k)
            for a in _MC_ARRAYS:
                if not np.array_equal(np.array(m[a], dtype=float), s[a], equal_nan=True):
                    raise ConfigError(f"{f}: the gathered {a} differ")
        elif f.name == "evaluations.npz":
            z, c = np.load(f), store.curve(k)
            for a in z.files:
                if z[a].dtype != c[a].dtype or not np.array_equal(z[a], c[a]):
                    raise ConfigError(f"{f}: the gathered {a} differ")
        elif f.name == "train_summary.json" and store.train_summary(k).keys() != _read_json(f).keys():
            raise ConfigError(f"{f}: the gathered train summary differs")
        elif f.name == "resolved_config.yaml" and (store.resolved_config(k) or {}).keys() != (
                yaml.safe_load(f.read_text()) or {}).keys():
            raise ConfigError(f"{f}: the gathered resolved config differs")
