"""Refresh the generated blocks of docs/RESULTS.md from the files under results/.

Two kinds of block, each between an opening marker and ``<!-- /generated -->``:

* ``<!-- include: results/compare/paper/table.md -->`` pastes that file verbatim;
* ``<!-- montecarlo: results/montecarlo/paper results/montecarlo/tuned ... -->`` builds the
  Monte Carlo verdict table from each folder's ``summary.json`` (and ``timing.json``).

Usage (repository root): ``python studies/reproduction/summarise.py [docs/RESULTS.md]``. Only the blocks
change; the prose around them is left alone. Numbers are never typed by hand.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

from agents.outputs import read_json

ROOT = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"(<!-- (include|montecarlo): ([^>]*?) -->\n)(.*?)(<!-- /generated -->)", re.S)


def _num(v: float, fmt: str) -> str:
    return ("inf" if v > 0 else "nan") if not math.isfinite(v) else format(v, fmt)


def montecarlo_table(folders: list[str]) -> str:
    """One row per Monte Carlo folder: config, policy, n, T_j, band, fractions, verdict."""
    head = ("| config | policy | n | T_j [s] | band [rad] | settled by T_j | never settle | diverged | "
            "T_s median / max [s] | max\\|e\\| t>=T_j median / worst [rad] | wall [s] | verdict |")
    lines = [head, "|" + "---|" * head.count(" | ") + "---|"]
    for folder in folders:
        s = read_json(ROOT / folder / "summary.json")
        timing = read_json(ROOT / folder / "timing.json")
        ts = [float(v) for v in s["settling_times"]]
        fin = [v for v in ts if math.isfinite(v)]
        emax = sorted(math.inf if v is None or math.isnan(float(v)) else float(v)
                      for v in s["max_abs_error_after_T"])
        med_e = emax[len(emax) // 2]
        ts_sorted = sorted(ts)
        verdict = "**holds**" if s["fraction_settled_by_T"] >= 1.0 else "**violated**"
        lines.append(" | ".join([
            f"| {s['config']}", s["policy"], str(s["n"]), f"{s['predefined_time']:g}", f"{s['band']:g}",
            f"{s['fraction_settled_by_T']:.1%}", f"{s['fraction_never_settled']:.1%}",
            str(s["diverged"]),
            f"{_num(ts_sorted[len(ts) // 2], '.3g')} / {_num(max(fin), '.3g') if fin else '-'}",
            f"{_num(med_e, '.3g')} / {_num(emax[-1], '.3g')}",
            f"{timing['wall_s']:.1f}", verdict + " |"]))
    return "\n".join(lines) + "\n"


def render(text: str) -> str:
    def repl(m: re.Match) -> str:
        kind, arg = m.group(2), m.group(3).strip()
        if kind == "include":
            body = (ROOT / arg).read_text()
        else:
            body = montecarlo_table(arg.split())
        return m.group(1) + body + m.group(5)

    return BLOCK.sub(repl, text)


def main(argv: list[str]) -> int:
    path = Path(argv[0]) if argv else ROOT / "docs" / "RESULTS.md"
    path.write_text(render(path.read_text()))
    print(f"updated {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
