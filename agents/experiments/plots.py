"""Every figure of the experiments, drawn with matplotlib's Agg backend (no display needed).

* :func:`save_figures` (``predef simulate``): the paper's Figures 3-8 of one trajectory
  (:data:`FIGURES`) and ``overview.png`` with all six panels; T_j marked in each.
* :func:`plot_montecarlo` (``predef montecarlo``): ``settling_vs_norm.png``,
  ``settling_hist.png`` and ``maxerr_vs_norm.png`` from a Monte Carlo summary.
* :func:`plot_compare` (``predef compare``): ``error.png`` and ``control.png``, the first
  episode of each policy overlaid.

Curves longer than ``PLOT_MAX_POINTS`` are drawn as a min/max envelope (:func:`envelope`).
Units: t in s, e in rad, u and Q(u) in rad/s^3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.rollout import Trajectory

__all__ = ["save_figures", "plot_montecarlo", "plot_compare", "envelope", "FIGURES", "PLOT_MAX_POINTS"]


FIGURES = ("fig3_tracking_error.png", "fig4_x1_yr.png", "fig5_x2.png", "fig6_x3.png",
           "fig7_eta_hat.png", "fig8_u_q.png", "overview.png")
PLOT_MAX_POINTS = 8_000  # per curve; longer curves are drawn as a min/max envelope


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def envelope(t: np.ndarray, y: np.ndarray, n_max: int = PLOT_MAX_POINTS):
    """(t, y) decimated for plotting: a min/max envelope per bin when longer than n_max."""
    n = len(y)
    if n <= n_max:
        return t[:n], y
    k = math.ceil(n / (n_max // 2))
    nb = n // k
    yb = y[:nb * k].reshape(nb, k)
    tb = t[:nb * k].reshape(nb, k)[:, 0]
    tt = np.repeat(tb, 2)
    yy = np.column_stack([yb.min(axis=1), yb.max(axis=1)]).ravel()
    return tt, yy


def _mark_T(ax, T: float) -> None:
    ax.axvline(T, color="0.4", ls="--", lw=0.8)
    ymin, ymax = ax.get_ylim()
    ax.text(T, ymax, " $T_j$", va="top", ha="left", fontsize=7, color="0.3")
    ax.set_ylim(ymin, ymax)


def _panels(traj: Trajectory):
    """The six panels of Figs. 3-8 as (name, title, ylabel, draw(ax))."""
    t, T = traj.t, traj.predefined_time
    tu = traj.t[:len(traj.u)]

    def fig3(ax):
        ax.plot(*envelope(t, traj.e), lw=0.8, color="C0", label="$e = x_1 - y_r$")
        ax.axhspan(-0.05, 0.05, color="C2", alpha=0.15, lw=0, label="±0.05 rad")
        ax.legend(fontsize=7, loc="upper right")

    def fig4(ax):
        ax.plot(*envelope(t, traj.x[:, 0]), lw=0.8, label="$x_1$")
        ax.plot(*envelope(t, traj.yr), lw=0.8, ls="--", label="$y_r$")
        ax.legend(fontsize=7, loc="upper right")

    def fig5(ax):
        ax.plot(*envelope(t, traj.x[:, 1]), lw=0.8, color="C1")

    def fig6(ax):
        ax.plot(*envelope(t, traj.x[:, 2]), lw=0.8, color="C3")

    def fig7(ax):
        if traj.eta_hat is None:
            return
        for i in range(traj.eta_hat.shape[1]):
            ax.plot(*envelope(t, traj.eta_hat[:, i]), lw=0.8, label=f"$\\hat\\eta_{i + 1}$")
        ax.legend(fontsize=7, loc="upper right")

    def fig8(ax):
        ax.plot(*envelope(tu, traj.u), lw=0.8, label="$u$")
        ax.plot(*envelope(tu, traj.q), lw=0.6, ls="--", label="$Q(u)$")
        ax.set_yscale("symlog", linthresh=10.0)
        ax.legend(fontsize=7, loc="upper right")

    del T
    return [("fig3_tracking_error.png", "Fig. 3: tracking error", "e (rad)", fig3),
            ("fig4_x1_yr.png", "Fig. 4: $x_1$ and $y_r$", "rad", fig4),
            ("fig5_x2.png", "Fig. 5: $x_2$", "rad/s", fig5),
            ("fig6_x3.png", "Fig. 6: $x_3$", "rad/s$^2$", fig6),
            ("fig7_eta_hat.png", "Fig. 7: adaptive estimates", "$\\hat\\eta$", fig7),
            ("fig8_u_q.png", "Fig. 8: $u$ and $Q(u)$ (symlog)", "rad/s$^3$", fig8)]


def save_figures(traj: Trajectory, out_dir: str | Path, title: str = "", dpi: int = 80) -> list[Path]:
    """Write the six figures of the paper's layout and ``overview.png``; returns the paths."""
    plt = pyplot()
    out = Path(out_dir)
    paths = []
    panels = _panels(traj)
    T = traj.predefined_time
    sub = f"dt = {traj.dt:g} s"
    for name, ttl, ylab, draw in panels:
        fig, ax = plt.subplots(figsize=(6.0, 3.2))
        draw(ax)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylab)
        ax.set_title(f"{ttl}  [{sub}]", fontsize=9)
        ax.grid(alpha=0.3)
        _mark_T(ax, T)
        fig.tight_layout()
        fig.savefig(out / name, dpi=dpi)
        plt.close(fig)
        paths.append(out / name)
    fig, axes = plt.subplots(3, 2, figsize=(10.0, 8.0))
    for ax, (_, ttl, ylab, draw) in zip(axes.ravel(), panels):
        draw(ax)
        ax.set_title(ttl, fontsize=9)
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
        _mark_T(ax, T)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(f"{title}  [{sub}]", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "overview.png", dpi=dpi)
    plt.close(fig)
    paths.append(out / "overview.png")
    return paths


def plot_montecarlo(summary: Mapping[str, Any], t_final: float, out: Path) -> None:
    plt = pyplot()
    ts = np.asarray(summary["settling_times"], dtype=float)
    norms = np.asarray(summary["norms"], dtype=float)
    T, band = summary["predefined_time"], summary["band"]
    fin = np.isfinite(ts)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.scatter(norms[fin], ts[fin], s=8, alpha=0.6, label="settled (T_s)")
    if (~fin).any():
        ax.scatter(norms[~fin], np.full((~fin).sum(), t_final * 1.03), s=12, marker="x",
                   color="tab:red", label=f"never settles ({(~fin).sum()})")
    ax.axhline(T, color="k", ls="--", lw=1, label=f"T_j = {T:g} s")
    ax.set_xscale("log")
    ax.set_ylim(0, t_final * 1.08)
    ax.set_xlabel("||x(0)||_2")
    ax.set_ylabel(f"settling time T_s (band {band:g} rad) [s]")
    ax.set_title(f"Monte Carlo, n = {ts.size}: {summary['fraction_settled_by_T']:.1%} settled by T_j")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "settling_vs_norm.png", dpi=110)
    plt.close(fig)

    # max |e| over t >= T_j against the start norm (diverged runs: inf, drawn at the top)
    emax = np.asarray(summary["max_abs_error_after_T"], dtype=float)
    ok = np.isfinite(emax) & (emax > 0)
    if ok.any():
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        ax.scatter(norms[ok], emax[ok], s=8, alpha=0.6, label="max |e|, t >= T_j")
        top = emax[ok].max() * 2.0
        bad = ~np.isfinite(emax)
        if bad.any():
            ax.scatter(norms[bad], np.full(bad.sum(), top), s=12, marker="x", color="tab:red",
                       label=f"diverged ({bad.sum()})")
        ax.axhline(band, color="k", ls=":", lw=1, label=f"band {band:g} rad")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("||x(0)||_2")
        ax.set_ylabel("max |e(t)|, t >= T_j [rad]")
        ax.set_title("worst error after the predefined time")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "maxerr_vs_norm.png", dpi=110)
        plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if fin.any():
        ax.hist(ts[fin], bins=40, range=(0, t_final))
    ax.axvline(T, color="k", ls="--", lw=1, label=f"T_j = {T:g} s")
    ax.set_xlabel("settling time T_s [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"{fin.sum()} settled, {(~fin).sum()} never settle (inf)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "settling_hist.png", dpi=110)
    plt.close(fig)


def plot_compare(trajs: Mapping[str, Trajectory], band: float, out: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    T = None
    for label, tr in trajs.items():
        axes[0].plot(tr.t, tr.e, lw=0.9, label=label)
        axes[1].semilogy(tr.t, np.maximum(np.abs(tr.e), 1e-8), lw=0.9, label=label)
        T = tr.predefined_time
    axes[0].set_ylabel("e = y - y_r [rad]")
    axes[1].set_ylabel("|e| [rad]")
    axes[1].axhline(band, color="k", ls=":", lw=1, label=f"band {band:g} rad")
    for ax in axes:
        if T is not None:
            ax.axvline(T, color="k", ls="--", lw=1)
    axes[1].set_xlabel("t [s] (dashed: T_j)")
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title("tracking error, first episode")
    fig.tight_layout()
    fig.savefig(out / "error.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    for label, tr in trajs.items():
        ax.plot(tr.t[:-1], tr.u, lw=0.8, label=label)
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u [rad/s^3] (symlog)")
    ax.set_title("control input before quantization, first episode")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(out / "control.png", dpi=110)
    plt.close(fig)
