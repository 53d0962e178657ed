"""Where do the networks matter? The paper's design against four ablations on the same episodes.

Variants of one predefined-time controller (the run config's), each stepped on the same
batch of Monte Carlo start states (``montecarlo_start_states``: ||x0|| log-uniform on
1e-2..3, eta_hat0 ~ U(0, 5)) through :func:`agents.experiments.batch.run_batch`:

    full          the design as configured
    no networks   a_s = 1e6: Gamma_s = chi_s eta^_s Phi^T Phi/(2 a_s^2) ~ 0 (and no growth)
    frozen        eta^_s held at its start value (adaptive law (25), (41), (54) switched off)
    linear        p = 1e-4 with T_j chosen so that K = tau1/2^(1+p) + tau2/2^(1-p), the gain
                  of zeta_s at |chi_s| = 1, is the configured one: exponents 1 +- 2e-4
    classical     adaptive neural backstepping (Remark 6; agents.control.classical) with
                  k_s = K and sigma_s = tau2 of the configured set, same a, d, lambda, networks

Subcommands:

``ablate``  the table for the scenarios of :data:`SCENARIOS` (results/ablation/table.md).
``search``  random search inside the paper's structure (0 < p < 0.5, T_j <= 20 s, positive
            a, d, lambda) on the scenario built to need the networks, for a set whose full
            design beats both "no networks" and "frozen" (results/ablation/search.md); the
            best set is written to results/ablation/searched_set.yaml and ``ablate`` adds it.

Usage (repository root, about 10 min of one core in all)::

    python studies/networks_ablation/run.py search --n 8 --trials 24 --seed 0
    python studies/networks_ablation/run.py ablate --n 64 --seed 0

Units: T_j, T_s in s; e in rad; K, tau2 in 1/s.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.control.backstepping import PredefinedTimeBackstepping
from agents.experiments.batch import run_batch
from agents.experiments.evaluate import episode_seeds
from agents.experiments.montecarlo import montecarlo_start_states
from agents.outputs import write_json
from agents.run_config import RunConfig, controller_dict, load_run_config, make_controller, make_env
from predef_env.config import dump_yaml

OUT = Path("results/ablation")
VARIANTS = ("full", "no networks", "frozen", "linear", "classical")
P_LINEAR = 1e-4
A_OFF = 1e6

# A plant the fixed-gain cascade of the paper's constants cannot absorb: the consistent
# plant with a load 4 x heavier (M0 = 1.736 kg: N/M 35.5 -> 71 1/s^2) and a load
# disturbance on x2' of 20 + 20 sin(2 t + phase) rad/s^2. Without its networks the tuned
# set misses the band there (median max |e| after T_j 0.063 rad on 8 start states).
NEEDS_NETWORKS_ENV = {
    "plant": {"preset": "dawson1994", "M0": 4 * 0.434},
    "load_disturbance": {"bias": 20.0, "amplitude": 20.0, "omega": 2.0, "random_phase": True},
}

# (label, run config, environment overrides)
SCENARIOS: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
    ("paper constants, printed plant", "configs/paper.yaml", {}),
    ("paper constants, dawson1994", "configs/dawson1994.yaml", {}),
    ("tuned set, dawson1994", "configs/tuned.yaml", {}),
    ("paper constants, heavy load + disturbance", "configs/dawson1994.yaml", NEEDS_NETWORKS_ENV),
    ("tuned set, heavy load + disturbance", "configs/tuned.yaml", NEEDS_NETWORKS_ENV),
)


class FrozenAdaptation(PredefinedTimeBackstepping):
    """The paper's controller with eta^ held at its start value (an ablation, not the paper)."""

    def advance_eta(self, eta_hat, eta_growth, eta_hat_dot, dt=None):  # noqa: D102
        return np.array(eta_hat, dtype=float)

    def _advance_scalar(self, eta, growth, etadot):  # noqa: D102
        return list(eta)


def cascade_gain(p: float, T: float, m: int = 3) -> float:
    """K = tau1/2^(1+p) + tau2/2^(1-p) (1/s): zeta_s/chi_s at |chi_s| = 1 without Gamma_s."""
    tau2 = math.pi / (p * T)
    return (2.0 * m) ** p * tau2 / 2.0 ** (1.0 + p) + tau2 / 2.0 ** (1.0 - p)


def linear_T(K: float, p: float = P_LINEAR, m: int = 3) -> float:
    """T_j for which ``cascade_gain(p, T_j) == K`` (s)."""
    return cascade_gain(p, 1.0, m) / K


def variant_policy(name: str, run_cfg: RunConfig, env: Any) -> Any:
    """The controller of variant ``name`` (see the module docstring) for ``env``."""
    data = dict(controller_dict(run_cfg))
    data.pop("kind", None)
    base = make_controller(run_cfg, env)
    cfg = base.config
    m = cfg.m
    if name == "full":
        return base
    if name == "no networks":
        return PredefinedTimeBackstepping(dataclasses.replace(cfg, a=(A_OFF,) * m))
    if name == "frozen":
        return FrozenAdaptation(cfg)
    K = cascade_gain(cfg.p, cfg.predefined_time, m)
    if name == "linear":
        return PredefinedTimeBackstepping(dataclasses.replace(
            cfg, p=P_LINEAR, predefined_time=linear_T(K, P_LINEAR, m)))
    if name == "classical":
        classical = {"kind": "classical", "m": m, "k": [K] * m, "sigma": [cfg.tau2] * m,
                     "a": list(cfg.a), "d": list(cfg.d), "lambda": list(cfg.lam),
                     "eta_hat0": list(cfg.eta_hat0), "rbf": dataclasses.asdict(cfg.rbf),
                     "x1_includes_eta": cfg.x1_includes_eta, "eta_scheme": cfg.eta_scheme}
        return make_controller(dataclasses.replace(run_cfg, controller=classical,
                                                   controller_overrides={}), env)
    raise ValueError(f"unknown variant {name!r}; expected one of {VARIANTS}")


def measure(run_cfg: RunConfig, variants: Sequence[str], n: int, seed: int) -> dict[str, dict]:
    """Batch statistics of each variant on the same n start states."""
    env = make_env(run_cfg)
    x0, eta0 = montecarlo_start_states(n, seed, env.order)
    seeds = episode_seeds(seed, n)
    T = env.T
    out = {}
    for name in variants:
        res = run_batch(run_cfg, x0, eta0, seeds, variant_policy(name, run_cfg, env))
        ts, emax = res.settling_time, res.max_abs_error_after_T
        out[name] = {"settled": float(np.mean(ts <= T)), "T_s_median": float(np.median(ts)),
                     "err_median": float(np.median(emax)), "err_worst": float(np.max(emax)),
                     "iae_median": float(np.median(res.iae)), "diverged": int(res.diverged.sum()),
                     "peak_u_median": float(np.median(res.peak_abs_u))}
    return out


def _f(v: float, fmt: str = ".3g") -> str:
    return "inf" if isinstance(v, float) and math.isinf(v) else format(v, fmt)


def ablate(n: int, seed: int, extra: Sequence[tuple[str, str | RunConfig, Mapping]] = ()) -> str:
    """The ablation table (Markdown) of :data:`SCENARIOS` plus ``extra``."""
    lines = [f"<!-- python studies/networks_ablation/run.py ablate --n {n} --seed {seed}; "
             f"{n} start states per scenario (same for every variant) -->",
             "| scenario | variant | settled by T_j | max\\|e\\| t>=T_j median / worst [rad] | "
             "T_s median [s] | IAE median [rad s] | diverged |", "|---|---|---|---|---|---|---|"]
    for label, cfg, env_over in list(SCENARIOS) + list(extra):
        t0 = time.perf_counter()
        base = cfg if isinstance(cfg, RunConfig) else load_run_config(cfg)
        res = measure(base.with_overrides(env=dict(env_over)), VARIANTS, n, seed)
        for name, r in res.items():
            lines.append(f"| {label} | {name} | {r['settled']:.0%} | {_f(r['err_median'])} / "
                         f"{_f(r['err_worst'])} | {_f(r['T_s_median'])} | {_f(r['iae_median'])} | "
                         f"{r['diverged']} |")
        print(f"{label}: {time.perf_counter() - t0:.0f} s", flush=True)
    return "\n".join(lines) + "\n"


def _candidate(rng: np.random.Generator) -> dict[str, Any]:
    """A random set inside the paper's structure (0 < p < 0.5, T_j <= 20 s, positive a, lambda).

    The gain K of the sig terms is drawn log-uniform on [20, 150] 1/s (below, no set tracks
    this plant; above, the sampled loop goes unstable, docs/REPRODUCTION.md 2.3), p
    log-uniform on [0.003, 0.1] and T_j follows from K (redrawn while T_j > 20 s); a_s on
    [0.3, 30] (strong to weak networks) and lambda_s on [0.01, 10], log-uniform.
    """
    while True:
        K = float(np.exp(rng.uniform(math.log(20.0), math.log(150.0))))
        p = float(np.exp(rng.uniform(math.log(0.003), math.log(0.1))))
        T = cascade_gain(p, 1.0) / K
        if T <= 20.0:
            break
    return {"p": round(p, 6), "predefined_time": round(T, 4),
            "a": np.exp(rng.uniform(math.log(0.3), math.log(30.0), 3)).round(4).tolist(),
            "lambda": np.exp(rng.uniform(math.log(0.01), math.log(10.0), 3)).round(4).tolist()}


def help_score(res: Mapping[str, Mapping[str, float]]) -> float:
    """How much the full design beats the better of "no networks" and "frozen" (> 0: it helps).

    Settled fraction first (difference), then log10 of the median error ratio.
    """
    full = res["full"]
    best = max((res["no networks"], res["frozen"]),
               key=lambda r: (r["settled"], -r["err_median"]))
    ratio = math.log10(max(best["err_median"], 1e-12) / max(full["err_median"], 1e-12))
    if not math.isfinite(ratio):
        ratio = 0.0 if math.isinf(best["err_median"]) and math.isinf(full["err_median"]) else (
            10.0 if math.isinf(best["err_median"]) else -10.0)
    return (full["settled"] - best["settled"]) * 10.0 + ratio


def search(n: int, trials: int, seed: int) -> tuple[dict[str, Any], str]:
    """Random search for a set whose networks and adaptation help on the needs-networks plant."""
    base = load_run_config("configs/dawson1994.yaml").with_overrides(env=NEEDS_NETWORKS_ENV)
    rng = np.random.default_rng(seed)
    lines = [f"<!-- python studies/networks_ablation/run.py search --n {n} --trials {trials} "
             f"--seed {seed}; plant dawson1994 with M0 x4 and load disturbance 20 + 20 sin 2t -->",
             "| trial | p | T_j | a | lambda | K [1/s] | settled full / no-net / frozen | "
             "median max\\|e\\| t>=T_j full / no-net / frozen [rad] | help score |",
             "|---|---|---|---|---|---|---|---|---|"]
    best: dict[str, Any] = {"score": -math.inf}
    for i in range(trials):
        cand = _candidate(rng)
        cfg = base.with_overrides(env={"predefined_time": cand["predefined_time"]},
                                  controller=cand)
        res = measure(cfg, ("full", "no networks", "frozen"), n, seed)
        score = help_score(res)
        K = cascade_gain(cand["p"], cand["predefined_time"])
        lines.append(f"| {i} | {cand['p']:.4g} | {cand['predefined_time']:.3g} | "
                     f"{cand['a']} | {cand['lambda']} | {K:.3g} | "
                     f"{res['full']['settled']:.0%} / {res['no networks']['settled']:.0%} / "
                     f"{res['frozen']['settled']:.0%} | {_f(res['full']['err_median'])} / "
                     f"{_f(res['no networks']['err_median'])} / {_f(res['frozen']['err_median'])} | "
                     f"{score:.2f} |")
        print(lines[-1], flush=True)
        if score > best["score"]:
            best = {"score": score, "set": cand, "result": res, "trial": i}
    return best, "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("ablate", help="the ablation table")
    a.add_argument("--n", type=int, default=64)
    a.add_argument("--seed", type=int, default=0)
    s = sub.add_parser("search", help="search for a set whose networks help")
    s.add_argument("--n", type=int, default=8)
    s.add_argument("--trials", type=int, default=24)
    s.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    if args.cmd == "search":
        best, md = search(args.n, args.trials, args.seed)
        (OUT / "search.md").write_text(md)
        write_json(best, OUT / "search_best.json")
        dump_yaml({"description": f"best set of networks_ablation.py search (trial "
                                  f"{best['trial']}, help score {best['score']:.2f})",
                   **best["set"]}, OUT / "searched_set.yaml")
        print(md, end="")
        return 0
    extra = []
    searched = OUT / "searched_set.yaml"
    if searched.is_file():
        from predef_env.config import load_yaml  # noqa: PLC0415

        cand = {k: v for k, v in load_yaml(searched).items() if k != "description"}
        cfg = load_run_config("configs/dawson1994.yaml").with_overrides(
            env={"predefined_time": cand["predefined_time"]}, controller=cand)
        extra = [("searched set, heavy load + disturbance", cfg, NEEDS_NETWORKS_ENV),
                 ("searched set, dawson1994 nominal", cfg, {})]
    md = ablate(args.n, args.seed, extra)
    (OUT / "table.md").write_text(md)
    print(md, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
