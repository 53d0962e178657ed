"""The targets of the learned-against-analytic study, read by ``predef report --targets``.

1. The precision target (RL-v0): the best learned policy settles 100 % of 1000 Monte Carlo
   starts with a worst max |e| after T_j <= 0.01 rad.
2. The residual-IAE target (RL-v0): a residual on the tuned controller cuts its IAE by >= 50 %
   at 100 % settled.
3. The Robust-v0 target: the best learned IQM normalised score above every analytic
   controller's.

``bash studies/rl_leaderboard/summarise.sh`` passes this file; ``predef report`` has no
targets of its own.
"""

from __future__ import annotations

import numpy as np

from agents.experiments.policy_runs import RL_TASKS
from agents.experiments.report import Row, run_interval

MAX_ERROR_TARGET = 0.01  # rad: the precision target's worst max |e| after T_j


def targets(rows: list[Row], st: dict) -> list[tuple[str, str, str]]:
    """The learned-against-analytic targets: (target, verdict, measurement) each."""
    out = []
    v0, robust = RL_TASKS
    learned = [r for r in rows if r.task == v0 and r.learned]
    t1 = ("RL-v0: best learned policy settles 100 % of 1000 MC starts, worst max|e| after T_j <= "
          "0.01 rad")
    if not learned:
        out.append((t1, "not yet measured", "no learned run on RL-v0"))
    else:
        # a policy is one run (one seed's model): the best over every run of every row
        runs_ok = [(r.agent, x.seed, float(np.mean(e["mc_settled"])), float(np.nanmax(e["mc_max_error"])))
                   for r in learned for x, e in zip(r.runs, r.evals)]
        top = max(runs_ok, key=lambda t: (t[2], -t[3]))
        met = top[2] == 1.0 and top[3] <= MAX_ERROR_TARGET
        out.append((t1, "met" if met else "not met",
                    f"best run {top[0]} seed {top[1]}: {100 * top[2]:.1f} % settled, worst "
                    f"max|e| after T_j {top[3]:.3g} rad"))
    tuned = next((r for r in rows if r.task == v0 and r.agent == "tuned"), None)
    res = [r for r in rows if r.task == v0 and r.learned and "_res_tuned" in r.agent]
    t2 = "RL-v0: a residual on the tuned controller cuts its IAE by >= 50 % at 100 % settled"
    if tuned is None or not res:
        out.append((t2, "not yet measured", "no residual-on-tuned run on RL-v0 finished"))
    else:
        t2_verdict, t2_text = residual_target(res, tuned, st, v0)
        out.append((t2, t2_verdict, t2_text))
    t3 = "Robust-v0: best learned IQM normalised score above every analytic controller's"
    learned_r = [r for r in rows if r.task == robust and r.learned]
    analytic_r = [r for r in rows if r.task == robust and not r.learned]
    if not learned_r or not analytic_r:
        out.append((t3, "not yet measured", "no learned run on Robust-v0"))
    else:
        from agents.experiments.stats import iqm, probability_of_improvement

        # a policy is one run: its IQM over its own episodes; the analytic rows are one run each
        runs = [(r.agent, x.seed, iqm(m), m)
                for r in learned_r for x, m in zip(r.runs, r.matrix("normalized_score"))]
        top_run = max(runs, key=lambda t: t[2])
        top = max(analytic_r, key=lambda r: st[(robust, r.agent)]["score"].point)
        a_iqm = iqm(top.matrix("normalized_score"))
        best = max(learned_r, key=lambda r: st[(robust, r.agent)]["score"].point)
        b, a = st[(robust, best.agent)]["score"], st[(robust, top.agent)]["score"]
        run_ci = run_interval(top_run[3])
        overlaps = run_ci is not None and run_ci.low <= a.high and a.low <= run_ci.high
        overlap = "; the run's interval overlaps the analytic one's: no clear difference" if overlaps else ""
        if top_run[3].size >= 2:  # rliable's P(X > Y) on the same episodes: 0.5 is a tie
            poi = probability_of_improvement(top_run[3][None, :], top.matrix("normalized_score"), 2000)
            p_text = f"P(run's score > {top.agent}'s) {poi.format('.2f')}"
            if overlaps and not poi.low <= 0.5 <= poi.high:
                overlap = f"; the IQM intervals overlap, but {p_text} excludes a tie (0.5)"
            else:
                overlap += f"; {p_text}"
        out.append((t3, "met" if top_run[2] > a_iqm else "not met",
                    f"best run {top_run[0]} seed {top_run[1]}: IQM "
                    f"{run_ci.format('.2f') if run_ci is not None else f'{top_run[2]:.2f}'} against "
                    f"the best analytic ({top.agent}) {a_iqm:.2f} [{a.low:.2f}, {a.high:.2f}]{overlap}; "
                    f"best row {best.agent} {b.format('.1f')}"))
    return out


def residual_target(res: list[Row], tuned: Row, st: dict, task: str) -> tuple[str, str]:
    """The residual-on-tuned target per policy (one run) and per row: each run's IQM IAE over
    its 20 episodes against the tuned controller's, with the run's own Monte Carlo settled
    fraction."""
    from agents.experiments.stats import iqm

    t_iae = iqm(tuned.matrix("iae"))
    runs = [(r.agent, x.seed, 1 - iqm(m) / t_iae, float(np.mean(e["mc_settled"])))
            for r in res for x, e, m in zip(r.runs, r.evals, r.matrix("iae"))]
    ok = [c for c in runs if c[2] >= 0.5 and c[3] == 1.0]
    # the run closest to the target: a >= 50 % cut first, then the settled fraction, then the cut
    best = max(ok or runs, key=lambda c: (c[2] >= 0.5, c[3], c[2]))
    row = next(r for r in res if r.agent == best[0])
    n_ok = sum(c[0] == best[0] for c in ok)
    s = st[(task, row.agent)]
    text = (f"best run {best[0]} seed {best[1]}: IQM IAE {100 * best[2]:.1f} % below tuned's "
            f"{t_iae:.3g}, {100 * best[3]:.1f} % settled; {n_ok} of the row's {len(row.runs)} runs "
            f"meet it (row IQM: IAE {100 * (1 - s['iae'].point / t_iae):.1f} % below, "
            f"{100 * s['settled'].point:.1f} % settled)")
    return ("met" if ok else "not met"), text
