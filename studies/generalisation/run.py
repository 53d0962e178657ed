"""Does the tuned set generalise? Other references, finer sampling, the printed plant, robustness.

The tuned set (configs/controller/tuned.yaml) was searched on the dawson1994 plant at
dt = 0.01 s tracking y_r = sin t. Here it meets, each on a batch of Monte Carlo start states
(``montecarlo_start_states``: ||x0|| log-uniform on 1e-2..3, eta_hat0 ~ U(0, 5); batched by
:func:`agents.experiments.batch.run_batch`; T_j = 14.68 s, band 0.05 rad, 40 s):

* references on dawson1994 at 0.01 s: sin 3t, a multisine (0.7 sin t + 0.3 sin 2.5t), a
  random smooth signal (3 sines in 0.2..2 rad/s, redrawn per run), a smooth step 0 -> 1 at
  t = 5 s and one at t = 20 s (after T_j), both of width 1 s;
* the printed plant (``plant: paper``) with y_r = sin t at dt 0.01, 1e-3 and 1e-4 s;
* the parameter, disturbance, noise and quantizer scenarios of studies/reproduction/robustness.py on
  both presets at 0.01 s.

Usage (repository root; about 6-10 min of one core)::

    python studies/generalisation/run.py --n 64 --n-fine 8 --seed 0

Writes results/generalisation/table.md and rows.json. Units: e in rad, T_s in s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "reproduction"))
from robustness import scenarios as robustness_scenarios  # noqa: E402

from agents.experiments.batch import run_batch  # noqa: E402
from agents.experiments.evaluate import episode_seeds  # noqa: E402
from agents.experiments.montecarlo import montecarlo_start_states  # noqa: E402
from agents.outputs import write_json  # noqa: E402
from agents.run_config import load_run_config, make_env  # noqa: E402

CONFIG = "configs/tuned.yaml"
OUT = Path("results/generalisation")
PARTS = ("references", "printed", "robustness")

REFERENCES: dict[str, Any] = {
    "sin t (tuned for)": "sine",
    "sin 3t": {"kind": "sine", "omega": 3.0},
    "multisine 0.7 sin t + 0.3 sin 2.5t": {"kind": "multisine", "amplitudes": [0.7, 0.3],
                                           "omegas": [1.0, 2.5]},
    "random smooth (3 sines, 0.2-2 rad/s)": {"kind": "random"},
    "smooth step at 5 s": {"kind": "step", "amplitude": 1.0, "t_step": 5.0, "width": 1.0},
    "smooth step at 20 s (after T_j)": {"kind": "step", "amplitude": 1.0, "t_step": 20.0,
                                        "width": 1.0},
}


def batch_row(group: str, label: str, env_over: Mapping[str, Any], n: int, seed: int
              ) -> dict[str, Any]:
    """One batch of the tuned set under ``env_over``: settled fraction, max |e| after T_j."""
    cfg = load_run_config(CONFIG).with_overrides(env=dict(env_over))
    env = make_env(cfg)
    x0, eta0 = montecarlo_start_states(n, seed, env.order)
    t0 = time.perf_counter()
    res = run_batch(cfg, x0, eta0, episode_seeds(seed, n))
    ts, emax = res.settling_time, res.max_abs_error_after_T
    row = {"group": group, "case": label, "dt": env.dt, "n": n,
           "settled": float(np.mean(ts <= env.T)), "err_median": float(np.median(emax)),
           "err_worst": float(np.max(emax)), "T_s_median": float(np.median(ts)),
           "diverged": int(res.diverged.sum()), "wall_s": time.perf_counter() - t0}
    print(f"{group} | {label}: settled {row['settled']:.0%}, max|e| median "
          f"{row['err_median']:.3g} worst {row['err_worst']:.3g} ({row['wall_s']:.0f} s)",
          flush=True)
    return row


def _f(v: float) -> str:
    return "inf" if math.isinf(v) else f"{v:.3g}"


def markdown(rows: Sequence[Mapping[str, Any]], header: str) -> str:
    lines = [header, "| group | case | dt [s] | n | settled by T_j | max\\|e\\| t>=T_j median / "
             "worst [rad] | T_s median [s] | diverged |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['group']} | {r['case']} | {r['dt']:g} | {r['n']} | "
                     f"{r['settled']:.0%} | {_f(r['err_median'])} / {_f(r['err_worst'])} | "
                     f"{_f(r['T_s_median'])} | {r['diverged']} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=64, help="start states per case at dt >= 1e-3")
    p.add_argument("--n-fine", type=int, default=8, help="start states at dt = 1e-4")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--parts", nargs="+", default=list(PARTS), choices=PARTS,
                   help="which groups to run (default all)")
    p.add_argument("--out", default=str(OUT), help="output folder")
    args = p.parse_args(argv)
    n, seed = args.n, args.seed
    rows = []
    if "references" in args.parts:
        for label, ref in REFERENCES.items():
            rows.append(batch_row("reference (dawson1994)", label, {"reference": ref}, n, seed))
    if "printed" in args.parts:
        for dt, nn in ((0.01, n), (1e-3, n), (1e-4, args.n_fine)):
            rows.append(batch_row("printed plant, sin t", f"dt {dt:g} s",
                                  {"plant": "paper", "dt": dt}, nn, seed))
    if "robustness" in args.parts:
        base = load_run_config(CONFIG)
        for preset in ("dawson1994", "paper"):
            for name, env in robustness_scenarios(base).items():
                rows.append(batch_row(f"robustness ({preset})", name,
                                      {"plant": preset, **env}, n, seed))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(rows, out / "rows.json", indent=1)
    md = markdown(rows, f"<!-- python studies/generalisation/run.py --n {n} --n-fine "
                        f"{args.n_fine} --seed {seed}; {CONFIG}, T_j 14.68 s, band 0.05 rad, "
                        "40 s -->")
    (out / "table.md").write_text(md)
    print(md, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
