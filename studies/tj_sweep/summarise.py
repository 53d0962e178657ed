"""One table over all T_j sweeps under results/tj_sweep/ (written to overview.md).

Each cell is "settled by T_j / max T_s / median max|e| after T_j" of one T_j of one sweep
(from its summary.json). Usage (repository root): python studies/tj_sweep/summarise.py
"""

from __future__ import annotations

import math
from pathlib import Path

from agents.outputs import read_json

HERE = Path(__file__).resolve().parents[2] / "results" / "tj_sweep"
ORDER = ("paper", "dawson1994", "tuned", "tuned_paper_plant")
LABEL = {"paper": "paper constants, printed plant", "dawson1994": "paper constants, dawson1994",
         "tuned": "tuned set, dawson1994", "tuned_paper_plant": "tuned set, printed plant"}


def _g(v) -> str:
    v = float("nan") if v is None else float(v)
    return "inf" if math.isinf(v) else "-" if math.isnan(v) else f"{v:.3g}"


def main() -> None:
    folders = sorted((p for p in HERE.iterdir() if (p / "summary.json").is_file()),
                     key=lambda p: (ORDER.index(p.name.split("_dt")[0]), p.name))
    tjs = sorted({r["T_j"] for f in folders
                  for r in read_json(f / "summary.json")["rows"]})
    head = "| run | dt [s] | hold | n | " + " | ".join(f"T_j = {t:g} s" for t in tjs) + " |"
    lines = ["<!-- python studies/tj_sweep/summarise.py; cell: settled by T_j / max T_s [s] / "
             "median max|e| after T_j [rad] -->", head, "|" + "---|" * (4 + len(tjs))]
    for f in folders:
        s = read_json(f / "summary.json")
        rows = {r["T_j"]: r for r in s["rows"]}
        cells = []
        for t in tjs:
            r = rows.get(t)
            if r is None:
                cells.append("")
            elif r["status"] != "ok":
                cells.append(f"p = {r['p']:.3g} > 0.5")
            else:
                cells.append(f"{r['settled_by_Tj']:.0%} / {_g(r['T_s_max'])} / "
                             f"{_g(r['max_err_after_Tj_median'])}")
        n = s["rows"][0]["n"]
        label = LABEL[f.name.split("_dt")[0]] + (" (short T_j)" if f.name.endswith("_short") else "")
        lines.append(f"| {label} | {s['dt']:g} | {s['hold']} | {n} | "
                     + " | ".join(cells) + " |")
    (HERE / "overview.md").write_text("\n".join(lines).replace("max|e|", "max\\|e\\|") + "\n")
    print((HERE / "overview.md").read_text(), end="")


if __name__ == "__main__":
    main()
