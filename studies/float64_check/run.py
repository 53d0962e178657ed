"""Does the float32 observation change the reported digits? The same runs with a float64 loop.

The environment's observation (and action) space is float32, as Gymnasium and SB3 expect, so
``predef simulate`` feeds the controller x and y_r rounded to 7 significant digits and
applies u rounded to float32. Here the same episode is run a second time with the law fed
float64 states (the environment's own state and the reference's derivatives) and a float64
u (``Env.step`` takes float64 actions), and the metrics that docs/REPRODUCTION.md reports
are compared at the digits it prints (4 significant for Table 2, 3 for errors and times).

Usage (repository root; the three run configs at dt 0.01 s take about 10 s)::

    python studies/float64_check/run.py                      # configs/{paper,dawson1994,tuned}.yaml
    python studies/float64_check/run.py --dt 1e-4 --config configs/paper.yaml   # fine rate, slow

Prints a Markdown table and exits 1 when a reported digit differs.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.experiments.metrics import compute_metrics
from agents.experiments.rollout import run_episode
from agents.run_config import load_run_config, make_controller, make_env

CONFIGS = ("configs/paper.yaml", "configs/dawson1994.yaml", "configs/tuned.yaml")
# metric -> significant digits docs/REPRODUCTION.md prints
REPORTED = {"u_mean": 4, "u_var": 4, "q_mean": 4, "q_var": 4, "max_abs_error_after_T": 3,
            "rmse": 3, "settling_time": 2, "peak_abs_u": 5}


def _setup(config: str, dt: float | None, t_final: float | None) -> tuple[Any, Any, Any]:
    """The run config (with ``dt``/``t_final`` where given), its env and its controller."""
    over = {k: v for k, v in (("dt", dt), ("t_final", t_final)) if v is not None}
    cfg = load_run_config(config).with_overrides(env=over)
    env = make_env(cfg)
    return cfg, env, make_controller(cfg, env)


def float64_metrics(config: str, dt: float | None = None, t_final: float | None = None
                    ) -> dict[str, Any]:
    """Metrics of the run config's episode with float64 observation and action throughout."""
    cfg, env, ctl = _setup(config, dt, t_final)
    env.reset(seed=cfg.seed, options=None if cfg.x0 is None else {"x0": list(cfg.x0)})
    m, n = env.order, env.n_steps
    eta = np.array(ctl.eta_hat0, dtype=float)
    t, e, u, q = (np.zeros(n) for _ in range(4))
    diverged = False
    k = 0
    for k in range(n):
        yr = np.asarray(env.reference.derivatives_list(k * env.dt, m), dtype=float)
        x = np.asarray(env.state, dtype=float)
        uk, eta_dot, diag = ctl.control_law(k * env.dt, x, eta, yr)
        eta = ctl.advance_eta(eta, diag["eta_growth"], eta_dot)
        _, _, term, trunc, info = env.step(np.array([float(uk)], dtype=np.float64))
        t[k], e[k], u[k], q[k] = info["t"], info["e"], info["u"], info["q"]
        if term or trunc:
            diverged = bool(info["diverged"])
            break
    k += 1
    return compute_metrics(t[:k], e[:k], u[:k], q[:k], env.dt, env.T, band=cfg.band,
                           diverged=diverged)


def float32_metrics(config: str, dt: float | None = None, t_final: float | None = None
                    ) -> dict[str, Any]:
    """Metrics of the same episode through the float32 observation (``predef simulate``)."""
    cfg, env, ctl = _setup(config, dt, t_final)
    return run_episode(env, ctl, seed=cfg.seed,
                       x0=None if cfg.x0 is None else list(cfg.x0)).metrics(cfg.band)


def rounded(v: float, digits: int) -> str:
    """``v`` at ``digits`` significant digits (inf as 'inf')."""
    if not math.isfinite(v):
        return "inf" if v > 0 else "nan"
    return f"{v:.{digits}g}"


def compare(config: str, dt: float | None = None, t_final: float | None = None
            ) -> list[tuple[str, str, str, bool]]:
    """(metric, float32 value, float64 value, same digits) for every reported metric."""
    a = float32_metrics(config, dt, t_final)
    b = float64_metrics(config, dt, t_final)
    return [(k, rounded(a[k], d), rounded(b[k], d), rounded(a[k], d) == rounded(b[k], d))
            for k, d in REPORTED.items()]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", nargs="+", default=list(CONFIGS))
    p.add_argument("--dt", type=float, default=None)
    args = p.parse_args(argv)
    ok = True
    print("| run config | dt | metric | float32 obs | float64 loop | same digits |")
    print("|---|---|---|---|---|---|")
    for config in args.config:
        for k, a, b, same in compare(config, args.dt):
            ok &= same
            print(f"| {config} | {args.dt or 'config'} | {k} | {a} | {b} | "
                  f"{'yes' if same else '**no**'} |", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
