"""The measurements behind docs/REPRODUCTION.md: why the printed example does (not) settle.

Every number in docs/REPRODUCTION.md's factor tables comes from this script::

    python studies/reproduction_factors/run.py factors --dt 0.01 0.001 1e-4   # ~25 min, 1 core
    python studies/reproduction_factors/run.py linear                         # < 1 s
    python studies/reproduction_factors/run.py diagnose                       # ~2 min
    python studies/reproduction_factors/run.py gains                          # ~4 min
    python studies/reproduction_factors/run.py voltage                        # ~2 min

``factors``: one closed-loop run per (plant preset, control period, variant) of
configs/paper.yaml / configs/dawson1994.yaml with one reading or parameter changed (the
candidate causes: sampling rate, eta_hat0, epsilon, the zeta_m switch, the eta scheme, the
quantizer readings, X_1 with eta_1, a wider network grid, the model misprints one by one).
Writes results/reproduction_factors/factors.json and a Markdown table (factors.md).

``linear``: the paper's cascade linearised at x = 0 with one gain K per step (for p -> 0,
zeta_s ~ K chi_s with K = tau1/2^(1+p) + tau2/2^(1-p)): the spectral radius of the sampled
closed loop (ZOH) and |e/y_r| at omega = 1 rad/s (sin t) of the continuous one.
Writes results/reproduction_factors/linear.json / linear.md.

Also the input u that exact tracking of y_r = sin t needs on each plant (mean, variance,
peak, voltage): a floor for Table 2's var u and for a voltage limit.

``diagnose``: along the base runs (both presets, dt 0.01 and 1e-4) the effective gain
|zeta_s / chi_s| of each step, the share of the neural term Gamma_s in zeta_s, the time
spent outside the networks' compact set, and the paper preset's false equilibrium.
Writes results/reproduction_factors/diagnose.json / diagnose.md.

``gains``: the paper's structure with the neural terms made weak (a_s = 100), p swept at
T_j = 20 s, on the Monte Carlo start states, for both plants at dt = 0.01 s
(gain_sweep.json / .md). ``voltage``: the tuned controller under voltage limits v0_max
(voltage.json / .md).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from agents.experiments.simulation import extra_metrics, run  # noqa: E402
from agents.outputs import read_json, write_json  # noqa: E402
from agents.run_config import load_run_config  # noqa: E402
from predef_env.plant import make_plant  # noqa: E402

RESULTS = ROOT / "results" / "reproduction_factors"
PRESETS = {"paper": ROOT / "configs" / "paper.yaml", "dawson1994": ROOT / "configs" / "dawson1994.yaml"}
TUNED = ROOT / "configs" / "tuned.yaml"
Q = {"rho": 0.96, "u_min": 0.99}

# name -> (env overrides, controller overrides, presets it applies to)
VARIANTS: dict[str, tuple[dict, dict, tuple[str, ...]]] = {
    "base (printed readings)": ({}, {}, ("paper", "dawson1994")),
    "eta_hat0 = 0": ({}, {"eta_hat0": [0.0, 0.0, 0.0]}, ("paper", "dawson1994")),
    "eta_hat0 = (1, 1, 1)": ({}, {"eta_hat0": [1.0, 1.0, 1.0]}, ("paper", "dawson1994")),
    "epsilon = 1e-2": ({}, {"epsilon": 1e-2}, ("paper", "dawson1994")),
    "epsilon = 1e-5": ({}, {"epsilon": 1e-5}, ("paper", "dawson1994")),
    "zeta_m switch off (literal (52))": ({}, {"zeta_m_switch": False}, ("paper", "dawson1994")),
    "eta scheme: explicit Euler": ({}, {"eta_scheme": "euler"}, ("paper", "dawson1994")),
    "X_1 includes eta_1": ({}, {"x1_includes_eta": True}, ("paper", "dawson1994")),
    "no quantizer": ({"quantizer": None}, {}, ("paper", "dawson1994")),
    "quantizer: magnitude direction": ({"quantizer": {**Q, "direction": "magnitude"}}, {},
                                       ("paper", "dawson1994")),
    "quantizer: relay memory": ({"quantizer": {**Q, "memory": "relay"}}, {}, ("paper", "dawson1994")),
    "quantizer: logarithmic (memoryless)": ({"quantizer": {**Q, "kind": "logarithmic"}}, {},
                                            ("paper", "dawson1994")),
    "networks on [-10, 10], width 8": ({}, {"rbf": {"n_centres": 6, "low": -10.0, "high": 10.0,
                                                    "width": 8.0}}, ("paper", "dawson1994")),
    "plant: N with L0 (consistent)": ({"plant": {"preset": "paper", "n_form": "consistent"}}, {},
                                      ("paper",)),
    "plant: L = 25 mH": ({"plant": {"preset": "paper", "L": 0.025}}, {}, ("paper",)),
    "plant: R/L in x3' (consistent)": ({"plant": {"preset": "paper", "x3_resistance": "consistent"}},
                                       {}, ("paper",)),
}


def _fmt(v: Any, nd: int = 3) -> str:
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(_fmt(x, nd) for x in v) + ")"
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    a = abs(v)
    if a != 0 and (a >= 1e4 or a < 1e-3):
        return f"{v:.{nd - 1}e}"
    return f"{v:.{nd}g}"


def one_run(preset: str, dt: float, env_over: dict, ctl_over: dict) -> dict[str, Any]:
    """One closed loop of a preset's run config with overrides; the metrics that matter."""
    cfg = load_run_config(PRESETS[preset]).with_overrides(env=env_over, controller=ctl_over)
    t0 = time.perf_counter()
    _, env, ctl, traj = run(cfg, dt=dt)
    m = traj.metrics(cfg.band)
    x = extra_metrics(traj, env, ctl)
    return {"max_abs_error_after_T": m["max_abs_error_after_T"], "rmse": m["rmse"],
            "settling_time": m["settling_time"], "u_mean": m["u_mean"], "u_var": m["u_var"],
            "q_mean": m["q_mean"], "q_var": m["q_var"], "peak_abs_u": m["peak_abs_u"],
            "diverged": m["diverged"], "clipped_steps": m["clipped_steps"],
            "outside_compact_frac": x["outside_compact_frac"],
            "outside_compact_frac_after_T": x["outside_compact_frac_after_T"],
            "x_final": x["x_final"], "wall_s": time.perf_counter() - t0}


def factors(dts: list[float], only: list[str] | None = None) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / "factors.json"
    data = read_json(path) if path.exists() else {}
    for dt in dts:
        for preset in PRESETS:
            for name, (env_over, ctl_over, presets) in VARIANTS.items():
                if preset not in presets or (only and name not in only):
                    continue
                key = f"{preset}|{dt:g}|{name}"
                r = one_run(preset, dt, env_over, ctl_over)
                data[key] = r
                print(f"{key:70s} max|e|>=T {_fmt(r['max_abs_error_after_T'])} rmse {_fmt(r['rmse'])} "
                      f"out {_fmt(r['outside_compact_frac'], 2)} div {r['diverged']} "
                      f"({r['wall_s']:.0f}s)", flush=True)
                write_json(data, path, indent=1)
    write_factor_table(data)


def write_factor_table(data: dict[str, Any]) -> None:
    dts = sorted({float(k.split("|")[1]) for k in data}, reverse=True)
    lines = []
    for preset in PRESETS:
        lines += [f"### {preset}", "",
                  "| variant | " + " | ".join(f"max\\|e\\| after T_j, dt={dt:g}" for dt in dts)
                  + " | rmse (dt=0.01) | X_s outside [-2,2] (dt=0.01) |",
                  "|---|" + "---|" * (len(dts) + 2)]
        for name, (_, _, presets) in VARIANTS.items():
            if preset not in presets:
                continue
            cells = []
            for dt in dts:
                r = data.get(f"{preset}|{dt:g}|{name}")
                if r is None:
                    cells.append("")
                else:
                    cells.append("diverged" if r["diverged"] else _fmt(r["max_abs_error_after_T"]))
            r01 = data.get(f"{preset}|0.01|{name}", {})
            lines.append(f"| {name} | " + " | ".join(cells) + f" | {_fmt(r01.get('rmse'))} | "
                         f"{_fmt(r01.get('outside_compact_frac'), 2)} |")
        lines.append("")
    (RESULTS / "factors.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


# --------------------------------------------------------------------------- linear analysis


def linearised(preset: str) -> tuple[np.ndarray, np.ndarray]:
    """A, B of the plant linearised at x = 0 (sin x1 ~ x1)."""
    p = make_plant(preset)
    A = p.A.copy()
    A[1, 0] = -p.n_over_m
    return A, p.b.copy()


def cascade_gain(p: float, T: float, m: int = 3) -> float:
    """K = tau1/2^(1+p) + tau2/2^(1-p): zeta_s / chi_s at |chi_s| = 1 without Gamma_s."""
    tau2 = math.pi / (p * T)
    tau1 = (2 * m) ** p * tau2
    return tau1 / 2 ** (1 + p) + tau2 / 2 ** (1 - p)


def linear() -> None:
    from scipy.linalg import expm

    RESULTS.mkdir(parents=True, exist_ok=True)
    Ks = [2.39, 10.0, 30.0, 50.0, 63.0, 78.5, 100.0, 150.0, 200.0, 300.0]
    out: dict[str, Any] = {"K": Ks, "K_paper": cascade_gain(0.07, 20.0)}
    lines = [f"K of the paper's p = 0.07, T_j = 20 s: {cascade_gain(0.07, 20.0):.3f}", "",
             "| preset | quantity | " + " | ".join(f"K={k:g}" for k in Ks) + " |",
             "|---|---|" + "---|" * len(Ks)]
    for preset in PRESETS:
        A, B = linearised(preset)
        rows = {}
        sens = []
        for K in Ks:
            kv = np.array([K**3, K**2, K])
            H = np.linalg.solve(1j * np.eye(3) - (A - np.outer(B, kv)), B * K**3)
            sens.append(float(abs(H[0] - 1.0)))
        rows["\\|e/y_r\\| at 1 rad/s (continuous)"] = sens
        for dt in (0.01, 1e-3, 1e-4):
            big = np.zeros((4, 4))
            big[:3, :3], big[:3, 3] = A, B
            Ed = expm(big * dt)
            F, G = Ed[:3, :3], Ed[:3, 3]
            rad = [float(max(abs(np.linalg.eigvals(F - np.outer(G, [K**3, K**2, K]))))) for K in Ks]
            rows[f"spectral radius, ZOH dt={dt:g}"] = rad
            rows[f"decay rate -ln(radius)/dt (1/s; < 0 unstable), dt={dt:g}"] = [
                -math.log(r) / dt for r in rad]
        out[preset] = rows
        for name, vals in rows.items():
            lines.append(f"| {preset} | {name} | " + " | ".join(f"{v:.4g}" for v in vals) + " |")
    # The input that exact tracking of y = sin t needs (x1 = sin t, x2, x3 from (11)):
    # a lower bound on the steady part of Table 2's var u for any controller that tracks.
    t = np.arange(0.0, 40.0, 0.01)
    lines += ["", "| preset | u for exact tracking of sin t, 0-40 s: mean | var | max\\|u\\| | "
              "max\\|v0\\| (V) |", "|---|---|---|---|---|"]
    for preset in PRESETS:
        pl = make_plant(preset)
        P = pl.params
        a, b, c, r = pl.n_over_m, P.B / P.M, P.K_B / (P.M * P.L), P.c_R
        x1, x2, x2d = np.sin(t), np.cos(t), -np.sin(t)
        x3 = x2d + a * np.sin(x1) + b * x2
        x3d = -np.cos(t) + a * np.cos(x1) * x2 + b * x2d
        u = x3d + c * x2 + r * x3
        req = {"mean": float(u.mean()), "var": float(u.var()), "max_abs": float(np.abs(u).max()),
               "max_abs_v0": float(np.abs(pl.voltage_from_u(u)).max())}
        out[preset]["u_required_exact_tracking"] = req
        lines.append(f"| {preset} | {req['mean']:.4g} | {req['var']:.4g} | {req['max_abs']:.4g} | "
                     f"{req['max_abs_v0']:.4g} |")
    write_json(out, RESULTS / "linear.json", indent=1)
    (RESULTS / "linear.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


# --------------------------------------------------------------------------- diagnostics


def diagnose() -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    out: dict[str, Any] = {}
    lines = ["| run | median \\|zeta_s/chi_s\\| (s=1,2,3) | median Gamma_s share of zeta_s | "
             "time X_s outside [-2,2] | same, t >= T_j | max\\|e\\| after T_j | "
             "linear cascade with these gains: \\|e/y_r\\| at 1 rad/s |", "|---|---|---|---|---|---|---|"]
    for preset, path in {**PRESETS, "tuned": TUNED}.items():
        for dt in (0.01, 1e-4):
            cfg = load_run_config(path)
            _, env, ctl, traj = run(cfg, dt=dt)
            n = len(traj.u)
            _, _, d = ctl.control_law(traj.t[:n], traj.x[:n], traj.eta_hat[:n])
            chi, zeta = d["chi"], d["zeta"]
            a = np.array(ctl.config.a)
            gamma = chi * np.clip(traj.eta_hat[:n], 0, None) * d["phi_sq"] / (2 * a * a)
            with np.errstate(divide="ignore", invalid="ignore"):
                gain = np.abs(zeta / chi)
                share = np.abs(gamma) / np.abs(zeta)
            x = extra_metrics(traj, env, ctl)
            m = traj.metrics(cfg.band)
            key = f"{preset}|{dt:g}"
            K = np.nanmedian(gain, axis=0)
            A, B = linearised(env.plant.preset)
            kv = np.array([K[0] * K[1] * K[2], K[1] * K[2], K[2]])
            H = np.linalg.solve(1j * np.eye(3) - (A - np.outer(B, kv)), B * kv[0])
            out[key] = {"median_gain": K.tolist(), "linear_prediction_e_over_yr": float(abs(H[0] - 1)),
                        "median_gamma_share": np.nanmedian(share, axis=0).tolist(),
                        "outside_compact_frac": x["outside_compact_frac"],
                        "outside_compact_frac_after_T": x["outside_compact_frac_after_T"],
                        "max_abs_error_after_T": m["max_abs_error_after_T"],
                        "x_final": x["x_final"], "u_final": float(traj.u[-1]),
                        "eta_hat_final": x["eta_hat_final"]}
            r = out[key]
            lines.append(f"| {preset}, dt={dt:g} | {_fmt(r['median_gain'])} | "
                         f"{_fmt(r['median_gamma_share'], 2)} | {_fmt(r['outside_compact_frac'], 2)} | "
                         f"{_fmt(r['outside_compact_frac_after_T'], 2)} | "
                         f"{_fmt(r['max_abs_error_after_T'])} | {_fmt(r['linear_prediction_e_over_yr'])} |")
    # The paper preset at dt = 0.01 s: the false equilibrium near x1 = 2 pi.
    p = make_plant("paper")
    r = out["paper|0.01"]
    x1, x2, x3 = r["x_final"]
    eq = {"x1_final": x1, "x1_minus_2pi": x1 - 2 * math.pi, "x3_final": x3, "u_final": r["u_final"],
          "x3_static_u_over_cR": r["u_final"] / p.params.c_R,
          "x3_gravity_N_over_M_sin_x1": p.n_over_m * math.sin(x1),
          "u_to_hold_link_horizontal_cR_N_over_M": p.params.c_R * p.n_over_m}
    out["paper_false_equilibrium"] = eq
    lines += ["", "paper preset, dt = 0.01 s, final state: " + ", ".join(
        f"{k} = {_fmt(v, 4)}" for k, v in eq.items())]
    write_json(out, RESULTS / "diagnose.json", indent=1)
    (RESULTS / "diagnose.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _tuning():
    """The controller-tuning study's script (studies/controller_tuning/run.py) as a module."""
    import importlib.util  # noqa: PLC0415

    spec = importlib.util.spec_from_file_location(
        "controller_tuning", ROOT / "studies" / "controller_tuning" / "run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def voltage(v0s: list[float], n: int, seed: int) -> None:
    """The tuned controller (and the paper's) under voltage limits v0_max, Monte Carlo set."""
    evaluate, start_states = _tuning().evaluate, _tuning().start_states

    from agents.run_config import controller_dict  # noqa: PLC0415

    RESULTS.mkdir(parents=True, exist_ok=True)
    x0, eta0 = start_states(n, seed)
    tuned = {k: v for k, v in controller_dict(load_run_config(TUNED)).items() if k not in ("dt", "rho")}
    out: dict[str, Any] = {"n": n, "seed": seed, "v0_max": v0s, "tuned": {}}
    lines = [f"tuned controller, dawson1994, dt 0.01 s, {n} start states (seed {seed}), t_final 40 s", "",
             "| v0_max (V) | u_max (rad/s^3) | fraction settled by T_j | worst max\\|e\\| after T_j | "
             "worst settling time (s) | median settling time (s) |", "|---|---|---|---|---|---|"]
    ML = make_plant("dawson1994").voltage_from_u(1.0)
    for v0 in [None, *v0s]:
        r = evaluate(tuned, x0, eta0, env_over=None if v0 is None else {"v0_max": v0})
        out["tuned"][str(v0)] = r
        umax = 1e6 if v0 is None else v0 / ML
        lines.append(f"| {'none (u_max 1e6)' if v0 is None else _fmt(v0)} | {_fmt(umax)} | "
                     f"{_fmt(r['frac_settled'])} | {_fmt(r['max_err_after_T_worst'])} | "
                     f"{_fmt(r['settling_time_worst'])} | {_fmt(r['settling_time_median'])} |")
        print(lines[-1], flush=True)
    write_json(out, RESULTS / "voltage.json", indent=1)
    (RESULTS / "voltage.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def gain_sweep(n: int, seed: int) -> None:
    """The paper's structure with weak neural terms (a_s = 100): sweep p at T_j = 20 s for both
    plants at dt = 0.01 s on the Monte Carlo set (is there a working gain window?)."""
    t = _tuning()
    evaluate, paper_controller, start_states = t.evaluate, t.paper_controller, t.start_states

    RESULTS.mkdir(parents=True, exist_ok=True)
    x0, eta0 = start_states(n, seed)
    ps = [0.02, 0.01, 0.007, 0.005, 0.004, 0.003, 0.0025, 0.002, 0.0015, 0.001]
    out: dict[str, Any] = {"n": n, "seed": seed, "p": ps}
    lines = [f"a_s = 100, T_j = 20 s, dt = 0.01 s, {n} start states (seed {seed}), horizon 30 s", "",
             "| plant | p | K (zeta/chi at \\|chi\\|=1) | fraction settled | median max\\|e\\| after T_j | "
             "diverged |", "|---|---|---|---|---|---|"]
    for plant in ("dawson1994", "paper"):
        out[plant] = {}
        for p in ps:
            c = {**paper_controller(), "p": p, "a": [100.0, 100.0, 100.0]}
            r = evaluate(c, x0, eta0, t_final=30.0, env_over={"plant": plant})
            out[plant][str(p)] = r
            lines.append(f"| {plant} | {p:g} | {cascade_gain(p, 20.0):.3g} | {_fmt(r['frac_settled'])} | "
                         f"{_fmt(r['max_err_after_T_median'])} | {r['n_diverged']} |")
            print(lines[-1], flush=True)
    write_json(out, RESULTS / "gain_sweep.json", indent=1)
    (RESULTS / "gain_sweep.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("factors")
    f.add_argument("--dt", type=float, nargs="+", default=[0.01, 1e-3, 1e-4])
    f.add_argument("--only", nargs="*", default=None, help="variant names to (re)run")
    sub.add_parser("linear")
    sub.add_parser("diagnose")
    sub.add_parser("table", help="rewrite factors.md from factors.json")
    v = sub.add_parser("voltage")
    v.add_argument("--v0-max", type=float, nargs="+", default=[6.0, 8.0, 10.0, 12.0, 24.0, 48.0])
    v.add_argument("--n", type=int, default=256)
    v.add_argument("--seed", type=int, default=1000)
    g = sub.add_parser("gains")
    g.add_argument("--n", type=int, default=64)
    g.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.cmd == "factors":
        factors(args.dt, args.only)
    elif args.cmd == "linear":
        linear()
    elif args.cmd == "diagnose":
        diagnose()
    elif args.cmd == "voltage":
        voltage(args.v0_max, args.n, args.seed)
    elif args.cmd == "gains":
        gain_sweep(args.n, args.seed)
    else:
        write_factor_table(read_json(RESULTS / "factors.json"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
