"""Every figure of the experiments, drawn with matplotlib's Agg backend (no display needed).

* :func:`save_figures` (``predef simulate``): the paper's Figures 3-8 of one trajectory
  (:data:`FIGURES`) and ``overview.png`` with all six panels; T_j marked in each.
* :func:`plot_montecarlo` (``predef montecarlo``): ``settling_vs_norm.png``,
  ``settling_hist.png`` and ``maxerr_vs_norm.png`` from a Monte Carlo summary.
* :func:`plot_compare` (``predef compare``): ``error.png`` and ``control.png``, the first
  episode of each policy overlaid, each policy's own T_j marked in its colour.
* :func:`plot_tj_sweep` (``predef sweep-tj``): ``tj_sweep.png``, T_s against T_j with the
  identity line, and the error after T_j against the band.

Every figure is saved at ``DPI`` (150) unless told otherwise; T_j labels sit inside the axes
(a blended transform, so they stay put on log axes); the 0.05 rad band stays visible when
the error is large (an inset in Fig. 3, a log panel in the compare plot).

Curves longer than ``PLOT_MAX_POINTS`` are drawn as a min/max envelope (:func:`envelope`).
Units: t in s, e in rad, u and Q(u) in rad/s^3.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.experiments.rollout import Trajectory

__all__ = ["save_figures", "plot_montecarlo", "plot_compare", "plot_tj_sweep", "envelope",
           "FIGURES", "PLOT_MAX_POINTS", "DPI"]


FIGURES = ("fig3_tracking_error.png", "fig4_x1_yr.png", "fig5_x2.png", "fig6_x3.png",
           "fig7_eta_hat.png", "fig8_u_q.png", "overview.png")
PLOT_MAX_POINTS = 8_000  # per curve; longer curves are drawn as a min/max envelope
DPI = 150  # default resolution of every saved figure
LEGEND = {"fontsize": 8, "framealpha": 0.9}  # legible legends on every figure
ETA_FLOOR = 1e-12  # Fig. 7 is on a log axis: eta_hat below this is drawn at the floor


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


def _save(fig, file: Path, dpi: int = DPI, tight_box: bool = False) -> None:
    """Lay ``fig`` out, write it to ``file`` (creating its folder) and close it.

    ``tight_box``: crop to everything drawn (a legend outside the axes included)."""
    if not tight_box:
        fig.tight_layout()
    file.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(file, dpi=dpi, bbox_inches="tight" if tight_box else None)
    pyplot().close(fig)


def _row_styles(n: int) -> list[dict[str, Any]]:
    """Distinct colour and dash per line for the report's many rows (tab20, 4 dashes)."""
    cmap = pyplot().get_cmap("tab20")
    dashes = ["-", "--", "-.", ":"]
    return [{"color": cmap(i % 20), "ls": dashes[(i // 20) % 4]} for i in range(n)]


def _outside_legend(ax, n: int) -> None:
    """Legend to the right of the axes, in columns of at most 20 entries."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=6, framealpha=0.9,
              ncol=max(1, math.ceil(n / 20)))


def _mark_T(ax, T: float, label: str = "$T_j$", color: str = "0.3", y: float = 0.97) -> None:
    """A dashed line at t = T and its label inside the axes (at axes height ``y``)."""
    ax.axvline(T, color=color, ls="--", lw=0.9)
    ax.text(T, y, f" {label}", transform=ax.get_xaxis_transform(), va="top", ha="left",
            fontsize=8, color=color, clip_on=True)


def _panels(traj: Trajectory, band: float = 0.05):
    """The six panels of Figs. 3-8 as (name, title, ylabel, draw(ax)); ``band`` in rad."""
    t, T = traj.t, traj.predefined_time
    tu = traj.t[:len(traj.u)]

    def fig3(ax):
        ax.plot(*envelope(t, traj.e), lw=0.8, color="C0", label="$e = x_1 - y_r$")
        ax.axhspan(-band, band, color="C2", alpha=0.25, lw=0, label=f"±{band:g} rad")
        ax.legend(loc="upper right", **LEGEND)
        emax = float(np.nanmax(np.abs(traj.e))) if traj.e.size else 0.0
        if emax > 4 * band:  # the band is a hairline at this scale: zoom in an inset
            ins = ax.inset_axes([0.45, 0.08, 0.5, 0.38])
            ins.plot(*envelope(t, np.clip(traj.e, -4 * band, 4 * band)), lw=0.6, color="C0")
            ins.axhspan(-band, band, color="C2", alpha=0.25, lw=0)
            ins.set_ylim(-4 * band, 4 * band)
            ins.set_title(f"zoom ±{4 * band:g} rad (clipped)", fontsize=7, pad=2)
            ins.tick_params(labelsize=6)
            ins.axvline(T, color="0.3", ls="--", lw=0.7)

    def fig4(ax):
        ax.plot(*envelope(t, traj.x[:, 0]), lw=0.8, label="$x_1$")
        ax.plot(*envelope(t, traj.yr), lw=0.8, ls="--", label="$y_r$")
        ax.legend(loc="upper right", **LEGEND)

    def fig5(ax):
        ax.plot(*envelope(t, traj.x[:, 1]), lw=0.8, color="C1")

    def fig6(ax):
        ax.plot(*envelope(t, traj.x[:, 2]), lw=0.8, color="C3")

    def fig7(ax):
        if traj.eta_hat is None:
            return
        for i in range(traj.eta_hat.shape[1]):
            ax.plot(*envelope(t, np.maximum(traj.eta_hat[:, i], ETA_FLOOR)), lw=0.8,
                    label=f"$\\hat\\eta_{i + 1}$")
        ax.set_yscale("log")
        ax.legend(loc="upper right", **LEGEND)

    def fig8(ax):
        ax.plot(*envelope(tu, traj.u), lw=0.8, label="$u$")
        ax.plot(*envelope(tu, traj.q), lw=0.6, ls="--", label="$Q(u)$")
        ax.set_yscale("symlog", linthresh=10.0)
        ax.legend(loc="upper right", **LEGEND)

    return [("fig3_tracking_error.png", "Fig. 3: tracking error", "e (rad)", fig3),
            ("fig4_x1_yr.png", "Fig. 4: $x_1$ and $y_r$", "rad", fig4),
            ("fig5_x2.png", "Fig. 5: $x_2$", "rad/s", fig5),
            ("fig6_x3.png", "Fig. 6: $x_3$", "rad/s$^2$", fig6),
            ("fig7_eta_hat.png", "Fig. 7: adaptive estimates (log)", "$\\hat\\eta$", fig7),
            ("fig8_u_q.png", "Fig. 8: $u$ and $Q(u)$ (symlog)", "rad/s$^3$", fig8)]


def save_figures(traj: Trajectory, out_dir: str | Path, title: str = "", dpi: int = DPI,
                 band: float = 0.05) -> list[Path]:
    """Write the six figures of the paper's layout and ``overview.png``; returns the paths.

    ``band`` (rad) is shaded in Fig. 3; when the error exceeds 4 x band an inset zooms in.
    """
    plt = pyplot()
    out = Path(out_dir)
    paths = []
    panels = _panels(traj, band)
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
        _save(fig, out / name, dpi)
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
    _save(fig, out / "overview.png", dpi)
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
    ax.legend(loc="best", **LEGEND)
    _save(fig, out / "settling_vs_norm.png")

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
        ax.legend(loc="best", **LEGEND)
        _save(fig, out / "maxerr_vs_norm.png")

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if fin.any():
        ax.hist(ts[fin], bins=40, range=(0, t_final))
    ax.axvline(T, color="k", ls="--", lw=1, label=f"T_j = {T:g} s")
    ax.set_xlabel("settling time T_s [s]")
    ax.set_ylabel("runs")
    ax.set_title(f"{fin.sum()} settled, {(~fin).sum()} never settle (inf)")
    ax.legend(**LEGEND)
    _save(fig, out / "settling_hist.png")


def plot_compare(trajs: Mapping[str, Trajectory], band: float, out: Path) -> None:
    """``error.png`` (e, and |e| on a log axis with the band) and ``control.png`` (u, symlog).

    Each policy's own T_j (its trajectory's ``predefined_time``) is a dashed line in the
    policy's colour, labelled inside the axes.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.4), sharex=True)
    marks: dict[float, list[tuple[str, str]]] = {}
    for i, (label, tr) in enumerate(trajs.items()):
        color = f"C{i % 10}"
        axes[0].plot(tr.t, tr.e, lw=0.9, color=color, label=label)
        axes[1].semilogy(tr.t, np.maximum(np.abs(tr.e), 1e-8), lw=0.9, color=color, label=label)
        marks.setdefault(float(tr.predefined_time), []).append((label, color))
    axes[0].axhspan(-band, band, color="0.5", alpha=0.25, lw=0)
    axes[0].set_ylabel("e = y - y_r [rad]")
    axes[1].set_ylabel("|e| [rad] (log)")
    axes[1].axhline(band, color="k", ls=":", lw=1.2, label=f"band {band:g} rad")
    for j, (T, who) in enumerate(sorted(marks.items())):
        color = who[0][1] if len(who) == 1 else "0.3"
        name = who[0][0] if len(who) == 1 else "all" if len(marks) == 1 else ", ".join(
            w for w, _ in who)
        for k, ax in enumerate(axes):
            _mark_T(ax, T, f"$T_j$ = {T:g} s ({name})" if k == 0 else "$T_j$", color,
                    y=0.97 - 0.08 * j)
    axes[1].set_xlabel("t [s] (dashed: each policy's T_j)")
    axes[0].legend(loc="lower right", **LEGEND)
    axes[1].legend(loc="lower right", **LEGEND)
    axes[0].set_title("tracking error, first episode")
    _save(fig, out / "error.png")

    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    for i, (label, tr) in enumerate(trajs.items()):
        ax.plot(tr.t[:-1], tr.u, lw=0.8, color=f"C{i % 10}", label=label)
    ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u [rad/s^3] (symlog)")
    ax.set_title("control input before quantization, first episode")
    ax.legend(loc="best", **LEGEND)
    _save(fig, out / "control.png")


def plot_tj_sweep(rows: Sequence[Mapping[str, Any]], file: Path, title: str, hold: str,
                  band: float) -> None:
    """``tj_sweep.png``: T_s of every run against T_j with the identity line T_s = T_j (left),
    and the median and worst max |e| after T_j against T_j with the band (right).

    ``rows`` are :func:`agents.experiments.tj_sweep.sweep_tj` rows (inadmissible ones are
    skipped); runs that never settle are drawn as crosses at the top with their count, runs
    that start inside the band (T_s = 0) at 0.01 s.
    """
    plt = pyplot()
    ok = [r for r in rows if r["status"] == "ok"]
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10.5, 4.4))
    tj_all = [r["T_j"] for r in rows]
    lo, hi = min(tj_all) / 2.0, max(tj_all) * 2.0
    top = hi
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="T_s = T_j (claim: on or below)")
    first_never = True
    for i, r in enumerate(ok):
        ts = np.asarray(r["T_s"], dtype=float)
        fin = ts[np.isfinite(ts)]
        if fin.size:
            ax.scatter(np.full(fin.size, r["T_j"]), np.maximum(fin, 1e-2), s=8, alpha=0.3,
                       color="tab:blue", label="runs" if i == 0 else None)
        never = int(np.sum(~np.isfinite(ts)))
        if never:
            ax.scatter([r["T_j"]], [top], marker="x", color="tab:red", s=40,
                       label="never settle (at top)" if first_never else None)
            first_never = False
            ax.annotate(f"{never}/{ts.size}", (r["T_j"], top), textcoords="offset points",
                        xytext=(0, -13), ha="center", fontsize=8, color="tab:red")
    med = [(r["T_j"], r["T_s_median"]) for r in ok if np.isfinite(r["T_s_median"])]
    if med:
        ax.plot(*zip(*med), "o-", color="tab:orange", ms=5, label="median T_s")
    mx = [(r["T_j"], r["T_s_max"]) for r in ok if np.isfinite(r["T_s_max"])]
    if mx:
        ax.plot(*zip(*mx), "v:", color="tab:green", ms=5, label="max T_s")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(1e-2, top * 1.6)
    ax.set_xlabel("predefined time T_j [s]")
    ax.set_ylabel(f"settling time T_s (band {band:g} rad) [s], T_s < 0.01 at 0.01")
    ax.set_title(f"T_s against T_j (hold {hold})", fontsize=10)
    ax.legend(loc="lower right", **LEGEND)

    errs = [(r["T_j"], r["max_err_after_Tj_worst"], r["max_err_after_Tj_median"]) for r in ok]
    if errs:
        t, worst, median = (np.asarray(v, dtype=float) for v in zip(*errs))
        ax2.plot(t, np.where(np.isfinite(worst), worst, np.nan), "v-", color="tab:red",
                 label="worst run (diverged omitted)")
        ax2.plot(t, np.where(np.isfinite(median), median, np.nan), "o-", color="tab:blue",
                 label="median run")
    ax2.axhline(band, color="k", ls=":", lw=1.2, label=f"band {band:g} rad")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlim(lo, hi)
    ax2.set_xlabel("predefined time T_j [s]")
    ax2.set_ylabel("max |e(t)|, t >= T_j [rad]")
    ax2.set_title("error after T_j", fontsize=10)
    ax2.legend(loc="best", **LEGEND)
    from matplotlib.ticker import NullFormatter  # noqa: PLC0415

    for a in (ax, ax2):
        a.set_xticks(sorted(set(tj_all)))
        a.set_xticklabels([f"{v:g}" for v in sorted(set(tj_all))])
        a.xaxis.set_minor_formatter(NullFormatter())
        a.grid(alpha=0.3)
    fig.suptitle(title, fontsize=9)
    _save(fig, file)


def plot_performance_profiles(profiles: Mapping[str, np.ndarray], cis: Mapping[str, np.ndarray],
                              taus: np.ndarray, file: Path, title: str) -> None:
    """``predef report``: fraction of (run, episode) scores above tau, with 95 % bands."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for (name, prof), style in zip(profiles.items(), _row_styles(len(profiles))):
        (line,) = ax.plot(taus, prof, label=name, lw=1.5, **style)
        ax.fill_between(taus, cis[name][0], cis[name][1], color=line.get_color(), alpha=0.08)
    ax.set_xlabel("normalised score tau (0: zero voltage, 100: oracle)")
    ax.set_ylabel("fraction of episodes with score > tau")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    _outside_legend(ax, len(profiles))
    ax.set_title(title, fontsize=10)
    _save(fig, file, tight_box=True)


def plot_learning_curves(curves: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
                         file: Path, title: str) -> None:
    """``predef report``: IQM over runs of the evaluation score against env steps, 95 % band."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for (name, (t, point, band)), style in zip(curves.items(), _row_styles(len(curves))):
        (line,) = ax.plot(t, point, label=name, lw=1.5, **style)
        ax.fill_between(t, band[0], band[1], color=line.get_color(), alpha=0.12)
    ax.set_xlabel("env steps")
    ax.set_ylabel("normalised score (EvalCallback episodes)")
    ax.grid(alpha=0.3)
    _outside_legend(ax, len(curves))
    ax.set_title(title, fontsize=10)
    _save(fig, file, tight_box=True)
