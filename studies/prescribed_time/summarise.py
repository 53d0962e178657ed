"""The study's answer in numbers: results/prescribed_time/summary.md from the run folders.

Reads the sweep-tj folders (``summary.json``: every start's T_s, and T_min on RL-v0) and the
compare folder (``table.csv``) that studies/prescribed_time/run.sh writes, and prints and
writes one Markdown page: T_j against the worst T_s on each setting, the RL-v0 goal (every
start with T_min <= 0.8 T_j settled by T_j, no episode ended at a limit), the T_min
distribution and the gap T_s/T_min of every controller.

Usage (repository root): python studies/prescribed_time/summarise.py runs/prescribed_time \
    results/prescribed_time/summary.md
"""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

from agents.outputs import read_json

SETTINGS = (("tj_dawson1994", "dawson1994, quantizer on"),
            ("tj_param30", "dawson1994, +-30 % parameters"),
            ("tj_rl", "RL-v0 (24 V, 4.8 A)"))


def _g(v: float, f: str = ".3g") -> str:
    return "inf" if isinstance(v, float) and math.isinf(v) else format(v, f)


def tj_table(runs: Path) -> list[str]:
    """One row per setting and T_j: settled by T_j, worst T_s/T_j, ended early."""
    lines = ["| setting | T_j [s] | settled by T_j | worst T_s [s] | worst T_s/T_j | in [0.5, 1] "
             "| ended early |", "|---|---|---|---|---|---|---|"]
    for name, label in SETTINGS:
        f = runs / name / "summary.json"
        if not f.is_file():
            continue
        for r in read_json(f)["rows"]:
            ok = 0.5 <= r["ratio_max"] <= 1.0
            lines.append(f"| {label} | {r['T_j']:g} | {r['settled_by_Tj']:.1%} | "
                         f"{_g(r['T_s_max'])} | {_g(r['ratio_max'])} | {'yes' if ok else 'no'} | "
                         f"{r['ended_early']} |")
    return lines


def rl_goal(runs: Path) -> list[str]:
    """The RL-v0 goal per T_j, the starts that miss it, and the T_min distribution."""
    f = runs / "tj_rl" / "summary.json"
    if not f.is_file():
        return []
    rows = read_json(f)["rows"]
    tmin = np.array(rows[0]["T_min"], dtype=float)
    dt = read_json(f)["dt"]
    finite = tmin[np.isfinite(tmin)]
    lines = [f"T_min on the 1,000 RL-v0 starts: median {np.median(finite):.3g} s, 90 % "
             f"{np.quantile(finite, 0.9):.3g} s, max {finite.max():.3g} s; {int(np.sum(tmin <= dt))} "
             f"starts can be in the band from the first sample (T_min = dt); "
             f"{int(np.sum(np.isnan(tmin)))} solver failures, {int(np.sum(np.isinf(tmin)))} "
             "not reachable within 2 s.", "",
             "| T_j [s] | starts with T_min <= 0.8 T_j | of those settled by T_j | missed "
             "| ended early | goal met | largest T_min missed [s] | their T_s [s] "
             "| T_s < T_min - dt |",
             "|---|---|---|---|---|---|---|---|---|"]
    met = []
    for r in rows:
        T = r["T_j"]
        ts = np.array(r["T_s"], dtype=float)
        feas = np.isfinite(tmin) & (tmin <= 0.8 * T)
        missed = feas & (ts > T)
        goal = not missed.any() and r["ended_early"] == 0
        if goal:
            met.append(T)
        worst = np.argsort(tmin[missed])[-3:]  # the missed starts with the largest T_min
        miss_tmin = ", ".join(f"{v:.2f}" for v in tmin[missed][worst]) or "-"
        miss_ts = ", ".join(_g(v, ".2f") for v in ts[missed][worst]) or "-"
        lines.append(f"| {T:g} | {int(feas.sum())} | {np.mean(ts[feas] <= T):.1%} | "
                     f"{int(missed.sum())} | {r['ended_early']} | {'yes' if goal else 'no'} | "
                     f"{miss_tmin} | {miss_ts} | {r['below_T_min']} |")
    lines += ["", f"Shortest T_j of the sweep that meets the goal: {min(met):g} s." if met else
              "No T_j of the sweep meets the goal."]
    return lines


def compare_table(runs: Path) -> list[str]:
    """T_s median and T_s/T_min of every controller on the same RL-v0 episodes."""
    f = runs / "compare_rl" / "table.csv"
    if not f.is_file():
        return []
    rows = list(csv.DictReader(f.open()))
    lines = ["| policy | T_s median [s] | settled by T_j | ended early | T_s/T_min median "
             "| T_s < T_min - dt |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['policy']} | {_g(float(r['T_s median [s]']))} | "
                     f"{float(r['settled by T_j']):.0%} | {float(r['ended early']):.0%} | "
                     f"{_g(float(r['T_s/T_min median']))} | {r['T_s < T_min - dt']} |")
    return lines


def main(runs: str, out: str) -> None:
    runs_dir = Path(runs)
    parts = ["<!-- python studies/prescribed_time/summarise.py runs/prescribed_time "
             "results/prescribed_time/summary.md -->", "",
             "### T_j against the worst settling time (1,000 starts each)", "",
             *tj_table(runs_dir), "",
             "### RL-v0: T_j kept wherever T_min <= 0.8 T_j", "", *rl_goal(runs_dir), "",
             "### Every controller against T_min (10 RL-v0 episodes)", "",
             *compare_table(runs_dir), ""]
    text = "\n".join(parts)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(text)
    print(text, end="")


if __name__ == "__main__":
    main(*sys.argv[1:3])
