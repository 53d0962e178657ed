"""``predef simulate``: one closed-loop run of a run config, with metrics, trajectory and figures.

:func:`simulate` runs the analytic controller of a run config (``configs/*.yaml``) through
:class:`predef_env.QuantizedElectromechEnv` with :func:`agents.experiments.rollout.run_episode` and writes

* ``metrics.json``: :meth:`agents.experiments.rollout.Trajectory.metrics` (Table 2's ``u_mean``,
  ``u_var``, ``q_mean``, ``q_var``; ``max_abs_error_after_T``, ``rmse``, ``settling_time``,
  ...) plus the diagnostics of :func:`extra_metrics` (time outside the networks' compact
  set, peak voltage, ...);
* ``trajectory.npz`` (every control sample) and ``trajectory.csv`` (decimated to at most
  ``CSV_MAX_ROWS`` rows in fine-rate mode; the stride is in ``metrics.json``);
* ``resolved_config.yaml``: the run config, ``env.resolved_config()`` and the controller
  config actually used;
* PNG figures in the layout of the paper's Figures 3-8 (``fig3_tracking_error.png``,
  ``fig4_x1_yr.png``, ``fig5_x2.png``, ``fig6_x3.png``, ``fig7_eta_hat.png``,
  ``fig8_u_q.png``) and ``overview.png`` with all six panels; T_j is marked in each.

Fine-rate mode (``dt=...``, CLI ``--dt``): the environment's period and the controller's
period both become ``dt`` (the controller follows the environment, see
:func:`agents.run_config.make_controller`); ``t_final`` and T_j are unchanged. It separates
sampled-data effects from the continuous-time design.

Golden data for the regression test: ``python -m agents.experiments.simulation --write-golden
tests/data/golden_paper.npz`` (:func:`write_golden`).

Units: t, dt in s; x1 rad, x2 rad/s, x3 = I/M rad/s^2; u, Q(u) rad/s^3; v0 = u M L in V.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.plots import DPI, save_figures
from agents.experiments.rollout import Trajectory, run_episode
from agents.outputs import dumps_json, run_directory, write_json
from agents.run_config import (
    RunConfig,
    controller_dict,
    load_run_config,
    make_controller,
    make_env,
)
from predef_env.config import ConfigError, dump_yaml, to_dict

__all__ = ["simulate", "run", "extra_metrics", "write_golden", "settling_verdict", "GOLDEN_KEYS"]

CSV_MAX_ROWS = 50_000  # fine-rate runs: the CSV is decimated to at most this many rows
GOLDEN_KEYS = ("t", "x", "e", "u", "q", "eta_hat")
GOLDEN_CONFIG = "configs/paper.yaml"
GOLDEN_T_FINAL = 2.0  # s


# --------------------------------------------------------------------------- running


def run(run_config: RunConfig | str | Path, dt: float | None = None,
        t_final: float | None = None, progress: bool = False):
    """Build env and controller of a run config and run one episode.

    Args:
        run_config: a :class:`RunConfig` or the path of a run config YAML.
        dt: fine-rate mode: control period and env period in s (None: the config's).
        t_final: horizon in s (None: the config's).
        progress: show a tqdm progress bar.

    Returns:
        ``(cfg, env, controller, trajectory)``.
    """
    cfg = load_run_config(run_config) if isinstance(run_config, (str, Path)) else run_config
    overrides: dict[str, Any] = {}
    if dt is not None:
        overrides["dt"] = float(dt)
    if t_final is not None:
        overrides["t_final"] = float(t_final)
    env = make_env(cfg, **overrides)
    ctl = make_controller(cfg, env)
    traj = run_episode(env, ctl, seed=cfg.seed, x0=cfg.x0, progress=progress)
    return cfg, env, ctl, traj


def simulate(run_config: RunConfig | str | Path, out_dir: str | Path, dt: float | None = None,
             progress: bool = True, t_final: float | None = None,
             figures: bool = True, dpi: int = DPI, overwrite: bool = False) -> dict[str, Any]:
    """Run a run config and write metrics, trajectory, resolved config and figures to out_dir.

    Args:
        run_config: a :class:`RunConfig` or the path of a run config YAML.
        out_dir: output folder (created).
        dt: fine-rate mode: env and controller period in s; t_final unchanged.
        progress: show a tqdm progress bar.
        t_final: horizon in s (None: the config's).
        figures: write the PNG figures.
        dpi: resolution of the PNGs.
        overwrite: replace an ``out_dir`` that already holds files (else a ConfigError,
            raised before running); written through :func:`agents.outputs.run_directory`.

    Returns:
        The metrics dict written to ``metrics.json``.
    """
    if isinstance(dpi, bool) or not isinstance(dpi, int) or dpi < 1:
        raise ConfigError(f"dpi must be an integer >= 1, got {dpi!r}")
    with run_directory(out_dir, overwrite, config=run_config) as out:
        return _simulate_into(out, run_config, dt, progress, t_final, figures, dpi)


def _simulate_into(out: Path, run_config: RunConfig | str | Path, dt: float | None,
                   progress: bool, t_final: float | None, figures: bool, dpi: int
                   ) -> dict[str, Any]:
    t0 = time.perf_counter()
    cfg, env, ctl, traj = run(run_config, dt=dt, t_final=t_final, progress=progress)
    wall = time.perf_counter() - t0
    metrics = traj.metrics(cfg.band)
    metrics.update(extra_metrics(traj, env, ctl))
    metrics["wall_time_s"] = wall
    metrics["n_steps"] = int(len(traj.u))
    metrics["dt"] = float(traj.dt)
    metrics["predefined_time"] = float(traj.predefined_time)
    metrics["band"] = float(cfg.band)
    stride = max(1, math.ceil((len(traj.t)) / CSV_MAX_ROWS))
    metrics["csv_stride"] = stride
    write_json(metrics, out / "metrics.json")
    traj.save(out / "trajectory.npz")
    _decimated(traj, stride).save_csv(out / "trajectory.csv")
    resolved = {
        "run": {k: v for k, v in to_dict(dataclasses.asdict(cfg)).items() if k != "base_dir"},
        "mode": {"dt": float(env.dt), "t_final": float(env.config.t_final),
                 "fine_rate": dt is not None, "controller_dt": float(ctl.config.dt)},
        "env": env.resolved_config(),
        "controller": ctl.config.to_dict(),
    }
    dump_yaml(json.loads(dumps_json(resolved)), out / "resolved_config.yaml")
    if figures:
        save_figures(traj, out, title=cfg.description or str(run_config), dpi=dpi, band=cfg.band)
    return metrics


def _decimated(traj: Trajectory, stride: int) -> Trajectory:
    """Every ``stride``-th sample (u, q of the kept steps); the trajectory itself if 1."""
    if stride <= 1:
        return traj
    idx = np.arange(0, len(traj.t), stride)
    uidx = idx[:-1]  # save_csv pads u, q of the last row with NaN
    return dataclasses.replace(
        traj, t=traj.t[idx], x=traj.x[idx], yr=traj.yr[idx], e=traj.e[idx], u=traj.u[uidx],
        q=traj.q[uidx], reward=traj.reward[uidx],
        eta_hat=None if traj.eta_hat is None else traj.eta_hat[idx], dt=traj.dt * stride)


# --------------------------------------------------------------------------- diagnostics


def network_inputs(traj: Trajectory, ctl: Any) -> list[np.ndarray]:
    """The inputs X_1..X_m of the controller's networks along a trajectory.

    X_1 = [x_1, y_r, y_r'] (+ eta^_1 with ``x1_includes_eta``), X_s = [x_1..x_s,
    y_r..y_r^(s), eta^_1..eta^_s]; each an array (n+1, dim_s). Computed from the true
    states (the controller sees them rounded to float32).
    """
    m = traj.x.shape[1]
    yr = ctl.reference_derivatives(traj.t)  # (n+1, m+1)
    eta = traj.eta_hat if traj.eta_hat is not None else np.zeros_like(traj.x)
    out = []
    for s in range(1, m + 1):
        cols = [traj.x[:, :s], yr[:, :s + 1]]
        if s > 1 or ctl.config.x1_includes_eta:
            cols.append(eta[:, :s])
        out.append(np.concatenate(cols, axis=1))
    return out


def extra_metrics(traj: Trajectory, env: Any, ctl: Any) -> dict[str, Any]:
    """Diagnostics beyond :meth:`Trajectory.metrics` (all JSON-safe).

    * ``outside_compact_frac`` [m]: fraction of samples with X_s outside the networks'
      centre box [low, high]^dim (config ``rbf``; paper [-2, 2]) in any coordinate;
      ``outside_compact_frac_x``: the same for the states x alone (any |x_i| > high).
    * ``outside_compact_frac_after_T``: ``outside_compact_frac`` for t >= T_j.
    * ``phi_sq_min`` [m]: smallest Phi_s^T Phi_s seen (the networks' excitation).
    * ``u0`` (rad/s^3): first control sample; ``peak_abs_v0`` (V): max |u| M L, and
      ``peak_abs_v0_after_1s``; ``u_var_excl_first``: variance of u without u(0).
    * ``eta_hat_final`` [m], ``eta_hat_min`` [m], ``eta_hat_max`` [m].
    * ``x_final`` [m], ``e_final`` (rad).
    """
    lo, hi = ctl.config.rbf.low, ctl.config.rbf.high
    X = network_inputs(traj, ctl)
    after = traj.t >= traj.predefined_time - 1e-9
    out_frac, out_frac_T, phi_min = [], [], []
    for Xs in X:
        outside = np.any((Xs < lo) | (Xs > hi), axis=1)
        out_frac.append(float(np.mean(outside)))
        out_frac_T.append(float(np.mean(outside[after])) if after.any() else math.nan)
    if traj.eta_hat is not None:
        _, _, diag = ctl.control_law(traj.t, traj.x, traj.eta_hat)
        phi_min = [float(v) for v in np.min(diag["phi_sq"], axis=0)]
    xs_out = np.any((traj.x < lo) | (traj.x > hi), axis=1)
    res: dict[str, Any] = {
        "outside_compact_frac": out_frac,
        "outside_compact_frac_after_T": out_frac_T,
        "outside_compact_frac_x": float(np.mean(xs_out)),
        "phi_sq_min": phi_min,
        "u0": float(traj.u[0]) if len(traj.u) else math.nan,
        "u_var_excl_first": float(np.var(traj.u[1:])) if len(traj.u) > 2 else math.nan,
        "x_final": [float(v) for v in traj.x[-1]],
        "e_final": float(traj.e[-1]),
    }
    base = env.unwrapped if hasattr(env, "unwrapped") else env
    if hasattr(base.plant, "voltage_from_u") and len(traj.u):
        v = np.abs(np.asarray(base.plant.voltage_from_u(traj.u)))
        res["peak_abs_v0"] = float(np.max(v))
        late = traj.t[:len(traj.u)] >= 1.0
        res["peak_abs_v0_after_1s"] = float(np.max(v[late])) if late.any() else math.nan
        res["M_L"] = float(base.plant.voltage_from_u(1.0))
    if traj.eta_hat is not None:
        res["eta_hat_final"] = [float(v) for v in traj.eta_hat[-1]]
        res["eta_hat_min"] = [float(v) for v in traj.eta_hat.min(axis=0)]
        res["eta_hat_max"] = [float(v) for v in traj.eta_hat.max(axis=0)]
    return res


# --------------------------------------------------------------------------- golden data


def golden_arrays(config: str | Path = GOLDEN_CONFIG, t_final: float = GOLDEN_T_FINAL) -> dict:
    """The arrays of the golden-trajectory regression test (``GOLDEN_KEYS``)."""
    _, _, _, traj = run(config, t_final=t_final)
    return {k: np.asarray(getattr(traj, k)) for k in GOLDEN_KEYS}


def write_golden(path: str | Path = "tests/data/golden_paper.npz",
                 config: str | Path = GOLDEN_CONFIG, t_final: float = GOLDEN_T_FINAL) -> Path:
    """Regenerate the golden data: ``python -m agents.experiments.simulation --write-golden [PATH]``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = golden_arrays(config, t_final)
    np.savez_compressed(path, config=str(config), t_final=t_final, **arrays)
    return path

# The paper's design values (Section 4): a run with these is the documented reproduction.
_PAPER_DESIGN = {"p": 0.07, "predefined_time": 20.0, "a": [1.0, 2.0, 2.0],
                 "d": [0.001, 0.01, 0.01], "lambda": [1.0, 0.07, 0.01]}


def settling_verdict(metrics: dict[str, Any], cfg: RunConfig) -> str:
    """One line: did the run settle in the band by T_j? For the paper's constants, say that
    not settling is the documented finding (docs/REPRODUCTION.md), not a broken install."""
    T, band = metrics["predefined_time"], metrics["band"]
    err = metrics["max_abs_error_after_T"]
    settled = bool(metrics.get("settled_by_T"))
    line = (f"settled by T_j = {T:g} s: {'yes' if settled else 'no'} (max |e| for t >= T_j = "
            f"{err:.3g} rad, band {band:g} rad; the band, not Theorem 1's bound, which "
            f"`predef bound` prints)")
    try:
        ctrl = controller_dict(cfg)
    except ConfigError:
        return line
    paper = ctrl.get("kind", "predefined_time") == "predefined_time" and all(
        ctrl.get(k) == v for k, v in _PAPER_DESIGN.items())
    if paper and not settled:
        line += ("\nthis is the documented finding: with the paper's constants the controller "
                 "does not settle by T_j on either plant preset (docs/REPRODUCTION.md, section 1; "
                 "configs/tuned.yaml is a set that does)")
    return line


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.experiments.simulation --write-golden [PATH]``."""
    p = argparse.ArgumentParser(prog="python -m agents.experiments.simulation")
    p.add_argument("--write-golden", nargs="?", const="tests/data/golden_paper.npz", default=None,
                   metavar="PATH", help="regenerate the golden trajectory (2 s of configs/paper.yaml)")
    args = p.parse_args(argv)
    if args.write_golden is None:
        p.print_help()
        return 1
    print(f"wrote {write_golden(args.write_golden)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
