"""Robustness sweep: every policy under parameter mismatch, load disturbance, measurement noise
and coarser quantization, on the same seeded episodes; one table (Markdown and CSV).

Each scenario is a set of environment overrides on top of the run config (the controllers
keep their nominal design; ``rho`` of the quantizer also reaches the analytic controllers'
kappa, as :func:`agents.run_config.make_controller` matches them to the environment)::

    nominal          the run config as is
    param+-10%       param_randomization 0.1: each plant parameter x U(0.9, 1.1) per episode
    param+-30%       param_randomization 0.3
    load dist.       load_disturbance bias 2 rad/s^2 + 5 sin(2 t) rad/s^2 on x2' (random phase)
    noise low        measurement noise std (1e-3 rad, 1e-2 rad/s, 0.1 rad/s^2) on x1, x2, x3
    noise high       10 x the low noise
    rho 0.9          hysteresis quantizer density 0.9 (u_min unchanged)
    rho 0.8          density 0.8

Usage (from the repository root)::

    python studies/reproduction/robustness.py --config configs/dawson1994.yaml \\
        --policies analytic configs/controller/classical.yaml --episodes 10 --seed 0 \\
        --out results/robustness/dawson1994

Writes ``table.md`` and ``table.csv`` (one row per scenario and policy) to ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from agents.experiments.compare import (
    COMPARE_COLUMNS,
    TRUNCATED_METRICS,
    compare,
    diverged_fraction,
    format_value,
)
from agents.run_config import RunConfig, load_run_config

NOISE_LOW = [1e-3, 1e-2, 1e-1]  # rad, rad/s, rad/s^2


def scenarios(run_cfg: RunConfig) -> dict[str, dict[str, Any]]:
    """Scenario name -> environment overrides (see the module docstring)."""
    q = run_cfg.env.get("quantizer", {"rho": 0.96, "u_min": 0.99})
    q = dict(q) if isinstance(q, Mapping) else {"rho": 0.96, "u_min": 0.99}
    return {
        "nominal": {},
        "param+-10%": {"param_randomization": 0.1},
        "param+-30%": {"param_randomization": 0.3},
        "load dist.": {"load_disturbance": {"bias": 2.0, "amplitude": 5.0, "omega": 2.0,
                                            "random_phase": True}},
        "noise low": {"measurement_noise": NOISE_LOW},
        "noise high": {"measurement_noise": [10 * s for s in NOISE_LOW]},
        "rho 0.9": {"quantizer": {**q, "rho": 0.9}},
        "rho 0.8": {"quantizer": {**q, "rho": 0.8}},
    }


COLUMNS = [c for c in COMPARE_COLUMNS
           if c[1] in ("iae", "rmse", "max_abs_error_after_T", "settled_by_T", "diverged",
                       "peak_abs_u", "quantizer_switches")]


def sweep(config: str | Path, policies: Sequence[str], episodes: int = 10, seed: int = 0,
          only: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Rows (scenario, policy, compare statistics) for every scenario and policy."""
    base = load_run_config(config)
    rows = []
    for name, env in scenarios(base).items():
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        for r in compare(base.with_overrides(env=env), policies, None, episodes, seed):
            rows.append({"scenario": name, **r})
        print(f"{name}: {time.perf_counter() - t0:.1f} s", flush=True)
    return rows


def markdown(rows: Sequence[Mapping[str, Any]], header: str) -> str:
    """The sweep as one Markdown table (dagger: sums cut short by a divergence)."""
    head = ["scenario", "policy"] + [c.replace("|", "\\|") for c, *_ in COLUMNS]
    lines = [header, "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    any_div = False
    for r in rows:
        div = diverged_fraction(r) > 0
        any_div |= div
        cells = [format_value(r[c], f) + ("†" if div and key in TRUNCATED_METRICS else "")
                 for c, key, _, f in COLUMNS]
        lines.append("| " + " | ".join([r["scenario"], r["policy"]] + cells) + " |")
    if any_div:
        lines += ["", "† some episodes diverged: the value covers only the time until divergence."]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="run config YAML")
    p.add_argument("--policies", nargs="+", default=["analytic"], help="policy specs")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--only", nargs="*", default=None, help="subset of scenario names")
    p.add_argument("--out", required=True, help="output folder")
    args = p.parse_args(argv)
    rows = sweep(args.config, args.policies, args.episodes, args.seed, args.only)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "table.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    md = markdown(rows, f"<!-- {args.config}, {args.episodes} episodes, seed {args.seed}; means "
                        "over episodes -->")
    (out / "table.md").write_text(md)
    print(md, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
