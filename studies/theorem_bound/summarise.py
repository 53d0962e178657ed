"""Theorem 1's bounds next to the measurements: results/bound/table.md from the JSONs that
``predef bound --measure`` wrote here and the Monte Carlo summaries of results/montecarlo/.

Usage (repository root): python studies/theorem_bound/summarise.py
"""

from __future__ import annotations

import math
from pathlib import Path

from agents.outputs import read_json

ROOT = Path(__file__).resolve().parents[2]
HERE = ROOT / "results" / "bound"
RUNS = (("paper", "configs/paper.yaml", "paper"), ("dawson1994", "configs/dawson1994.yaml",
                                                   "dawson1994"),
        ("tuned", "configs/tuned.yaml", "tuned"),
        ("tuned_paper_plant", "studies/reproduction/configs/tuned_paper_plant.yaml", None))


def _g(v) -> str:
    v = float("nan") if v is None else float(v)
    return "inf" if math.isinf(v) else "- (diverged)" if math.isnan(v) else f"{v:.3g}"


def main() -> None:
    lines = ["<!-- python studies/theorem_bound/summarise.py (after bash studies/theorem_bound/run.sh); "
             "eta_s* = eps_s = 0: the smallest bound (60) allows -->",
             "| run config | Delta (60) as printed / + u_min^2/2 | residual bound sqrt(2 p T_j "
             "Delta/pi) [rad] | settling-time bound: T_j / from x0 [s] | measured from x0: "
             "max\\|e\\| t>=T_j [rad], T_s [s] | Monte Carlo (1000 starts): max\\|e\\| t>=T_j "
             "median / worst [rad] | bound holds (x0 run) |", "|---|---|---|---|---|---|---|"]
    for name, config, mc in RUNS:
        d = read_json(HERE / f"{name}.json")
        meas = d["measured"]
        mc_cell = "-"
        if mc is not None and (ROOT / "results/montecarlo" / mc / "summary.json").is_file():
            s = read_json(ROOT / "results/montecarlo" / mc / "summary.json")
            e = sorted(math.inf if v is None or math.isnan(float(v)) else float(v)
                       for v in s["max_abs_error_after_T"])
            mc_cell = f"{_g(e[len(e) // 2])} / {_g(e[-1])}"
        lines.append(
            f"| `{config}` | {d['delta_as_printed']:.4g} / {d['delta']:.4g} | "
            f"{d['residual_bound']:.3g} | {d['settling_time_bound']:g} / "
            f"{d['settling_time_bound_from_x0']:.3g} | {_g(meas['max_abs_error_after_T'])}, "
            f"{_g(meas['settling_time'])} | {mc_cell} | "
            f"{'yes' if meas['bound_holds'] else 'no'} |")
    (HERE / "table.md").write_text("\n".join(lines) + "\n")
    print((HERE / "table.md").read_text(), end="")


if __name__ == "__main__":
    main()
