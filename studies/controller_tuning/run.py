"""Search for a tuned parameter set of the Zhang & Yu controller.

Target: on the ``dawson1994`` plant at dt = 0.01 s with the hysteresis quantizer
on, from every start state of a wide set (||x0|| log-uniform on [1e-2, 3], random
directions, eta_hat0 ~ U(0, 5) per component: the distribution of ``predef montecarlo``,
:func:`start_states`) the tracking error |e| = |x1 - sin t| is inside 0.05 rad from the
configuration's own T_j (<= 20 s) on, up to t_final, and no run diverges.

Rerun (about 5-10 min on one core; every number is printed and written to --out)::

    python studies/controller_tuning/run.py --out results/controller_tuning
    python studies/controller_tuning/run.py --out results/controller_tuning --write-configs

``--write-configs`` also writes configs/controller/tuned.yaml (the best set found) and
configs/controller/tuned_unmodified.yaml (the best set strictly inside the paper's
structure, if the two differ). The stages:

A. *Gain sweep* (the analysis of docs/REPRODUCTION.md): with p small the two sig^(1+-2p)
   terms of zeta_s act as one linear gain K ~ tau2 = pi/(p T_j) per step, so the closed loop
   is a cascade u ~ -K^3 e - K^2 x2 - K x3 with the sampled-data limit K < ~200 at
   dt = 0.01 s (dawson1994, linearised). Sweep p at T_j = 20 s with the neural terms
   weak (a_s large) and strong (the paper's a_s).
B. *Random local search* inside the paper's structure (0 < p < 0.5, positive a, d, lambda,
   epsilon, T_j <= 20 s, the same networks): log-normal perturbations of the best set.
C. *Validation* of the best set on a fresh, larger start-state sample over the full 40 s,
   with peak |u| and v0 = u M L, and the same set under voltage limits v0_max.

Score of a parameter set (lexicographic, :func:`score`): fraction of runs that stay in the
band after T_j (higher is better), then how far the worst max |e| after T_j exceeds
0.7 x band (a margin for start states outside the search sample), then the median peak |u|
(lower is better: the least control effort that does the job).

Batched closed loop: :class:`predef_env.vector.QuantizedElectromechVectorEnv` with the
controller's batched ``predict`` (eta_hat (N, m)), as ``predef montecarlo`` runs it. If the
vector env is not importable, a TEMPORARY local loop (:func:`_local_batch_loop`) over
``HeldInputIntegrator.advance`` + ``Quantizer.batch`` is used instead.
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from agents.control.backstepping import BacksteppingConfig, PredefinedTimeBackstepping  # noqa: E402
from agents.outputs import dumps_json, read_json, write_json  # noqa: E402
from agents.run_config import controller_dict, load_run_config  # noqa: E402
from predef_env import QuantizedElectromechEnv  # noqa: E402

BAND = 0.05  # rad
NORM_RANGE = (1e-2, 3.0)  # ||x0||_2, log-uniform (as predef montecarlo)
ETA_RANGE = (0.0, 5.0)  # eta_hat0 per component, uniform (as predef montecarlo)
T_MAX = 20.0  # s, the paper's T_j: the tuned T_j may not exceed it
ENV_BASE: dict[str, Any] = {"plant": "dawson1994", "quantizer": {"rho": 0.96, "u_min": 0.99},
                            "dt": 0.01, "t_final": 40.0, "reference": "sine"}


# --------------------------------------------------------------------------- start states


def start_states(n: int, seed: int, norm_range: tuple[float, float] = NORM_RANGE,
                 eta_range: tuple[float, float] = ETA_RANGE, m: int = 3):
    """x0 (n, m) and eta_hat0 (n, m): the distribution of ``predef montecarlo``.

    ||x0||_2 log-uniform on ``norm_range``, direction uniform on the sphere, eta_hat0 uniform
    on ``eta_range`` per component, drawn in that order from default_rng(SeedSequence(seed)).
    """
    try:  # the harness's own draw, when the evaluation module is there
        from agents.experiments.montecarlo import montecarlo_start_states

        return montecarlo_start_states(n, seed, m, norm_range, eta_range)
    except ImportError:
        rng = np.random.default_rng(np.random.SeedSequence(seed))
        norms = np.exp(rng.uniform(math.log(norm_range[0]), math.log(norm_range[1]), n))
        d = rng.standard_normal((n, m))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d * norms[:, None], rng.uniform(*eta_range, (n, m))


# --------------------------------------------------------------------------- batched loop


def batch_errors(ctl_cfg: dict[str, Any], env_kw: dict[str, Any], x0: np.ndarray,
                 eta0: np.ndarray) -> dict[str, np.ndarray]:
    """Run N closed loops of the controller ``ctl_cfg`` (YAML mapping) together.

    Returns per-run arrays: ``e`` (N, n_steps) error after each step (inf once diverged),
    ``u_peak`` (N,) max |u| (rad/s^3, after the env's clipping), ``diverged`` (N,), and
    ``t`` (n_steps,) s.
    """
    env1 = QuantizedElectromechEnv(**env_kw)
    cfg = {**ctl_cfg, "dt": env1.dt, "rho": getattr(env1.quantizer, "rho", None)}
    ctl = PredefinedTimeBackstepping(BacksteppingConfig.from_dict(cfg))
    n, n_steps = x0.shape[0], env1.n_steps
    try:
        from predef_env.vector import QuantizedElectromechVectorEnv
    except ImportError:
        return _local_batch_loop(ctl, env1, x0, eta0)
    venv = QuantizedElectromechVectorEnv(n, **env_kw)
    obs, _ = venv.reset(seed=list(range(n)), options={"x0": x0})
    ctl.reset()
    ctl.eta_hat = np.array(eta0, dtype=float)
    E = np.full((n, n_steps), np.inf)
    peak = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    div = np.zeros(n, dtype=bool)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            a, _ = ctl.predict(obs)
            obs, _, term, trunc, info = venv.step(a)
            E[alive, k] = info["e"][alive]
            peak = np.where(alive, np.maximum(peak, np.abs(info["u"])), peak)
            div |= alive & info["diverged"]
            alive &= ~(term | trunc)
            if not alive.any():
                break
    venv.close()
    return {"e": E, "u_peak": peak, "diverged": div, "t": (np.arange(n_steps) + 1) * env1.dt}


def _local_batch_loop(ctl: PredefinedTimeBackstepping, env1: QuantizedElectromechEnv,
                      x0: np.ndarray, eta0: np.ndarray) -> dict[str, np.ndarray]:
    """TEMPORARY fallback while predef_env.vector is missing: the env's step as arrays.

    Same order as QuantizedElectromechEnv.step: the controller sees float32 observations,
    u is clipped to u_max, Q(u) by Quantizer.batch, the plant by HeldInputIntegrator.advance;
    a row whose state leaves the divergence bounds is frozen (e = inf from then on).
    """
    from predef_env.dynamics import HeldInputIntegrator

    n, n_steps, dt = x0.shape[0], env1.n_steps, env1.dt
    integ = HeldInputIntegrator(env1.plant, dt, env1.config.substeps, env1.config.integrator)
    qz = env1.quantizer
    qstate = qz.init_batch(n)
    bound = np.array(env1.divergence_bound)
    x = np.array(x0, dtype=float)
    eta = np.array(eta0, dtype=float)
    E = np.full((n, n_steps), np.inf)
    peak = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    m = env1.order
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            yr = np.asarray(env1.reference.derivatives_list(k * dt, m), dtype=np.float32)
            xo = x.astype(np.float32).astype(float)
            u, eta_dot, diag = ctl.control_law(k * dt, xo, eta, np.broadcast_to(yr, (n, m + 1)))
            eta = ctl.advance_eta(eta, diag["eta_growth"], eta_dot)
            u = np.clip(np.asarray(u, dtype=np.float32).astype(float), -env1.u_max, env1.u_max)
            q = qz.batch(u, qstate)
            x = np.where(alive[:, None], integ.advance(x, q), x)
            ok = np.all(np.isfinite(x) & (np.abs(x) <= bound), axis=1)
            alive &= ok
            e = x[:, 0] - env1.reference.derivatives_list((k + 1) * dt, 0)[0]
            E[alive, k] = e[alive]
            peak = np.where(alive, np.maximum(peak, np.abs(u)), peak)
    return {"e": E, "u_peak": peak, "diverged": ~alive, "t": (np.arange(n_steps) + 1) * dt}


def evaluate(ctl_cfg: dict[str, Any], x0: np.ndarray, eta0: np.ndarray,
             t_final: float | None = None, env_over: dict[str, Any] | None = None) -> dict[str, Any]:
    """Score one controller mapping on the start states (see the module docstring).

    ``t_final`` None: 40 s (or 2 T_j, if larger). Returns the summary dict (JSON-safe).
    """
    T = float(ctl_cfg["predefined_time"])
    env_kw = {**ENV_BASE, "predefined_time": T, **(env_over or {})}
    env_kw["t_final"] = float(t_final) if t_final is not None else max(40.0, 2 * T)
    t0 = time.perf_counter()
    r = batch_errors(ctl_cfg, env_kw, x0, eta0)
    t, E = r["t"], np.abs(r["e"])
    E[np.isnan(E)] = np.inf
    after = t >= T - 1e-9
    maxe = E[:, after].max(axis=1)
    ok = (maxe <= BAND) & ~r["diverged"]
    env1 = QuantizedElectromechEnv(plant=env_kw["plant"])
    ML = env1.plant.voltage_from_u(1.0)
    # settling time: first sample after which |e| <= band for good
    out = ~(E <= BAND)
    last = np.where(out.any(axis=1), len(t) - 1 - np.argmax(out[:, ::-1], axis=1), -1)
    ts = np.where(last < 0, 0.0, np.where(last == len(t) - 1, np.inf, t[np.minimum(last + 1,
                                                                                   len(t) - 1)]))
    return {
        "frac_settled": float(np.mean(ok)),
        "n": int(len(ok)),
        "n_diverged": int(np.sum(r["diverged"])),
        "max_err_after_T_p90": float(np.quantile(maxe, 0.9)),
        "max_err_after_T_worst": float(np.max(maxe)),
        "max_err_after_T_median": float(np.median(maxe)),
        "settling_time_worst": float(np.max(ts)),
        "settling_time_median": float(np.median(ts)),
        "peak_u_median": float(np.median(r["u_peak"])),
        "peak_u_max": float(np.max(r["u_peak"])),
        "peak_v0_max": float(np.max(r["u_peak"]) * ML),
        "peak_v0_median": float(np.median(r["u_peak"]) * ML),
        "failed_x0": [list(map(float, v)) for v in x0[~ok][:5]],
        "wall_s": time.perf_counter() - t0,
        "t_final": env_kw["t_final"],
    }


MARGIN = 0.7  # the search asks for max |e| after T_j <= MARGIN * BAND (robustness margin)


def score(res: dict[str, Any]) -> tuple[float, float, float]:
    """Sort key, smaller is better: settled fraction, then the worst error after T_j above
    MARGIN * BAND, then the median peak |u| (the control effort of a typical start)."""
    excess = max(0.0, res["max_err_after_T_worst"] - MARGIN * BAND)
    return (-res["frac_settled"], excess, res["peak_u_median"])


# --------------------------------------------------------------------------- search


def paper_controller() -> dict[str, Any]:
    """configs/controller/paper.yaml as a mapping (without dt, rho: they follow the env)."""
    cfg = controller_dict(load_run_config(ROOT / "configs" / "paper.yaml"))
    return {k: v for k, v in cfg.items() if k not in ("dt", "rho")}


def within_structure(c: dict[str, Any]) -> bool:
    """0 < p < 0.5, T_j <= 20 s, positive constants, the paper's networks."""
    ok = 0.0 < c["p"] < 0.5 and 0.0 < c["predefined_time"] <= T_MAX
    ok &= all(v > 0 for k in ("a", "d", "lambda") for v in c[k]) and c["epsilon"] > 0
    return bool(ok and c.get("rbf", paper_controller()["rbf"]) == paper_controller()["rbf"])


def perturb(c: dict[str, Any], rng: np.random.Generator, scale: float) -> dict[str, Any]:
    """Log-normal perturbation of the searched constants, clipped to the paper's ranges."""
    c = copy.deepcopy(c)
    f = lambda: float(np.exp(rng.normal(0.0, scale)))  # noqa: E731
    c["p"] = float(np.clip(c["p"] * f(), 1e-4, 0.45))
    c["predefined_time"] = float(np.clip(c["predefined_time"] * f(), 2.0, T_MAX))
    for key, lo, hi in (("a", 1e-2, 1e4), ("d", 1e-5, 10.0), ("lambda", 1e-4, 1e2)):
        c[key] = [float(np.clip(v * f(), lo, hi)) for v in c[key]]
    c["epsilon"] = float(np.clip(c["epsilon"] * f(), 1e-5, 0.02))
    return c


def log(msg: str, fh) -> None:
    print(msg, flush=True)
    fh.write(msg + "\n")
    fh.flush()


def describe(c: dict[str, Any]) -> str:
    tau2 = math.pi / (c["p"] * c["predefined_time"])
    return (f"p={c['p']:.4g} T={c['predefined_time']:.3g} tau2={tau2:.3g} "
            f"a={[round(v, 3) for v in c['a']]} d={[float(f'{v:.3g}') for v in c['d']]} "
            f"lam={[float(f'{v:.3g}') for v in c['lambda']]} eps={c['epsilon']:.3g}")


def summary_line(r: dict[str, Any]) -> str:
    return (f"settled={r['frac_settled']:.3f} div={r['n_diverged']} "
            f"maxe90={r['max_err_after_T_p90']:.3g} worst={r['max_err_after_T_worst']:.3g} "
            f"ts_worst={r['settling_time_worst']:.3g} peak_u_med={r['peak_u_median']:.3g} "
            f"peak_u_max={r['peak_u_max']:.3g} ({r['wall_s']:.0f}s)")


def run_search(args: argparse.Namespace) -> dict[str, Any]:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fh = (out / "log.txt").open("w")
    rng = np.random.default_rng(args.seed)
    x0, eta0 = start_states(args.n_search, args.seed)
    # the paper's own start (x0 = 0.1 (1,1,1), eta0 = (4,2,3)) is always in the set
    x0 = np.vstack([[0.1, 0.1, 0.1], x0])
    eta0 = np.vstack([[4.0, 2.0, 3.0], eta0])
    history: list[dict[str, Any]] = []

    def run(c: dict[str, Any], stage: str) -> dict[str, Any]:
        r = evaluate(c, x0, eta0, t_final=min(40.0, c["predefined_time"] + args.hold))
        history.append({"stage": stage, "config": c, "result": r})
        log(f"[{stage}] {describe(c)} -> {summary_line(r)}", fh)
        return r

    base = paper_controller()
    log(f"start states: {len(x0)} (seed {args.seed}), norms {NORM_RANGE}, eta_hat0 U{ETA_RANGE}", fh)
    run(base, "paper")
    # Stage A: the gain sweep.
    cands = []
    for a in ([1.0, 2.0, 2.0], [100.0, 100.0, 100.0]):
        for p in args.p_grid:
            c = {**copy.deepcopy(base), "p": p, "a": list(a)}
            cands.append((score(run(c, "A")), c))
    cands.sort(key=lambda sc: sc[0])
    best_sc, best = cands[0]
    # Stage B: random local search.
    scale = args.scale
    for i in range(args.iters):
        c = perturb(best, rng, scale)
        sc = score(run(c, f"B{i}"))
        if sc < best_sc:
            best_sc, best = sc, c
            log(f"  new best {describe(best)}", fh)
        if (i + 1) % 10 == 0:
            scale *= 0.8
    # Stage C: validation on fresh start states, full 40 s, and under voltage limits.
    xv, ev = start_states(args.n_validate, args.seed + 1000)
    val = evaluate(best, xv, ev)
    log(f"[C] validation ({len(xv)} fresh start states, 40 s): {summary_line(val)}", fh)
    paper_val = evaluate(base, xv, ev)
    log(f"[C] paper controller on the same states: {summary_line(paper_val)}", fh)
    volt = {}
    for v0 in args.v0_max:
        volt[str(v0)] = evaluate(best, xv, ev, env_over={"v0_max": v0})
        log(f"[C] v0_max = {v0} V: {summary_line(volt[str(v0)])}", fh)
    result = {"best": best, "best_score": list(best_sc), "within_structure": within_structure(best),
              "validation": val, "paper_validation": paper_val, "voltage_limits": volt,
              "args": vars(args), "history": history}
    write_json(result, out / "result.json", indent=1)
    fh.close()
    return result


# --------------------------------------------------------------------------- configs


HEADER = """\
# Tuned parameters of the Zhang & Yu (2024) controller for the dawson1994 plant at dt = 0.01 s
# with the hysteresis quantizer (rho 0.96, u_min 0.99). Found by
#   python studies/controller_tuning/run.py --out results/controller_tuning --write-configs
# (search log and scores: results/controller_tuning/; analysis: docs/REPRODUCTION.md).
# Same structure and networks as configs/controller/paper.yaml; only the constants differ.
"""


def _round(v: Any, sig: int = 4) -> Any:
    """Floats (also inside lists) to ``sig`` significant digits, for a readable config."""
    if isinstance(v, list):
        return [_round(x, sig) for x in v]
    if isinstance(v, float) and v != 0.0 and math.isfinite(v):
        return float(f"{v:.{sig - 1}e}")
    return v


def write_configs(best: dict[str, Any], path: Path, note: str = "") -> None:
    """Write the controller YAML; the searched constants rounded to 4 significant digits."""
    best = {k: (_round(v) if k in ("p", "predefined_time", "a", "d", "lambda", "epsilon") else v)
            for k, v in best.items()}
    data = {k: best[k] for k in ("m", "p", "predefined_time", "a", "d", "lambda", "eta_hat0",
                                 "epsilon", "rho", "rbf", "dt", "reference", "zeta_m_switch",
                                 "x1_includes_eta", "eta_scheme") if k in best}
    text = HEADER + (f"# {note}\n" if note else "") + yaml.safe_dump(data, sort_keys=False)
    path.write_text(text)


RUN_CONFIG = """\
# Run: the physically consistent plant (dawson1994), quantizer on, dt = 0.01 s, the tuned
# controller (configs/controller/tuned.yaml, found by studies/controller_tuning/run.py).
# T_j below is the tuned controller's own predefined time (<= the paper's 20 s).
# predef simulate --config configs/tuned.yaml --out runs/tuned
description: "Tuned Zhang & Yu controller on the consistent dawson1994 plant"
env:
  plant: dawson1994
  quantizer: {{rho: 0.96, u_min: 0.99}}
  dt: 0.01
  t_final: 40.0
  predefined_time: {T}
  reference: sine
controller: controller/tuned.yaml
x0: [0.1, 0.1, 0.1]
seed: 0
band: 0.05
"""


def write_run_config(T: float, path: Path) -> None:
    """configs/tuned.yaml: the dawson1994 run of the tuned controller (T_j = its own)."""
    path.write_text(RUN_CONFIG.format(T=T))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="results/controller_tuning")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-search", type=int, default=63, help="start states in the search set")
    p.add_argument("--n-validate", type=int, default=256, help="fresh start states for stage C")
    p.add_argument("--hold", type=float, default=10.0,
                   help="search horizon: T_j + hold seconds (validation uses 40 s)")
    p.add_argument("--p-grid", type=float, nargs="+",
                   default=[0.07, 0.02, 0.01, 0.005, 0.003, 0.0025, 0.002, 0.0015, 0.001])
    p.add_argument("--iters", type=int, default=40, help="stage B iterations")
    p.add_argument("--scale", type=float, default=0.5, help="stage B initial log-std")
    p.add_argument("--v0-max", type=float, nargs="+", default=[12.0, 24.0, 48.0, 100.0, 1000.0])
    p.add_argument("--write-configs", action="store_true")
    p.add_argument("--write-only", action="store_true",
                   help="no search: write the configs from OUT/result.json")
    args = p.parse_args(argv)
    if args.write_only:
        res = read_json(Path(args.out) / "result.json")
        args.write_configs = True
    else:
        res = run_search(args)
    if args.write_configs:
        write_configs(res["best"], ROOT / "configs" / "controller" / "tuned.yaml")
        write_run_config(_round(float(res["best"]["predefined_time"])), ROOT / "configs" / "tuned.yaml")
    print(dumps_json({k: res[k] for k in ("best", "within_structure")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
