"""Env-steps per second of the training runs of a campaign, and the hours a grid still needs.

Reads each run directory's TensorBoard log (SB3's ``time/fps`` and the wall time of every
logged step: the whole ``learn()``, evaluations and checkpoints included) and the grid's
points (``predef sweep --status`` counts), then estimates the remaining hours per algorithm
at the measured rates on this machine, for one worker::

    python benchmarks/campaign_throughput.py --runs results/rl/verdict results/rl/short \\
        --grid studies/rl_leaderboard/grids/shipped_configs.yaml --json results/rl/verdict/throughput.json
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

from agents.outputs import write_json


def run_rates(folders: list[str]) -> list[dict]:
    """One record per run directory with a TensorBoard log: algo, steps, wall s, steps/s."""
    import yaml
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = []
    for folder in folders:
        for cfg in sorted(Path(folder).rglob("resolved_config.yaml")):
            events = sorted(glob.glob(str(cfg.parent / "tb" / "*" / "events*")))
            if not events:
                continue
            scal = []
            for f in events:
                ea = EventAccumulator(f, size_guidance={"scalars": 0})
                ea.Reload()
                if "time/fps" in ea.Tags()["scalars"]:
                    scal += ea.Scalars("time/fps")
            if len(scal) < 2:
                continue
            scal.sort(key=lambda e: e.wall_time)
            steps, wall = scal[-1].step - scal[0].step, scal[-1].wall_time - scal[0].wall_time
            r = yaml.safe_load(cfg.read_text())
            out.append({"run": str(cfg.parent), "algo": r["algo"], "residual": bool(r.get("residual_agent")),
                        "task": (r.get("run_config_resolved") or {}).get("env_id"),
                        "steps": int(scal[-1].step), "wall_s": round(wall, 1),
                        "steps_per_s": round(steps / wall, 1) if wall > 0 else None})
    return out


def remaining(grid: str, rates: list[dict]) -> dict:
    """Env steps and hours left per (algo, task) of the grid at the measured rates (one worker).

    A block without a measured rate of its own takes its algorithm's rate on another task
    (marked ``"rate_from"``); a finished point (``train_summary.json``) has nothing left, a
    running one its logged steps done. Points that will stop on the plateau rule count at
    their full budget (an upper bound).
    """
    from agents.learning.sweep import load_grid

    g = load_grid(grid)
    done = {Path(r["run"]).resolve(): r["steps"] for r in rates}
    measured: dict[tuple[str, str], list[float]] = {}
    for r in rates:
        if r["steps_per_s"]:
            measured.setdefault((r["algo"], r["task"]), []).append(r["steps_per_s"])
    est: dict[str, dict] = {}
    for p in g.points:
        run = (Path(g.out) / p.key).resolve()
        e = est.setdefault(f"{p.algo} {p.task.split('/')[-1]}", {"algo": p.algo, "task": p.task,
                                                                 "points": 0, "env_steps_left": 0})
        e["points"] += 1
        finished = (run / "train_summary.json").exists()  # at its budget or by the plateau rule
        e["env_steps_left"] += 0 if finished else max(p.timesteps - done.get(run, 0), 0)
    total = 0.0
    for e in est.values():
        own = measured.get((e["algo"], e["task"]))
        other = [v for (a, _), vs in measured.items() if a == e["algo"] for v in vs]
        rate = sum(own) / len(own) if own else (sum(other) / len(other) if other else None)
        if not own and other:
            e["rate_from"] = "the same algorithm on another task"
        e["measured_steps_per_s"] = round(rate, 1) if rate else None
        e["hours_left_one_worker"] = round(e["env_steps_left"] / rate / 3600, 1) if rate else None
        total += e["hours_left_one_worker"] or 0.0
    return {"blocks": est, "total_hours_one_worker": round(total, 1)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", nargs="+", required=True, help="folders holding run directories")
    p.add_argument("--grid", default=None, help="grid YAML: estimate its remaining hours")
    p.add_argument("--json", default=None, help="write the records here")
    args = p.parse_args(argv)
    rates = run_rates(args.runs)
    for r in rates:
        print(f"{r['run']}: {r['algo']}{' residual' if r['residual'] else ''} {r['steps']} steps, "
              f"{r['steps_per_s']} env steps/s")
    result = {"runs": rates}
    if args.grid:
        result["remaining"] = remaining(args.grid, rates)
        for name, e in result["remaining"]["blocks"].items():
            print(f"{name}: {e['points']} points, {e['env_steps_left']} env steps left, "
                  f"{e['hours_left_one_worker']} h at {e['measured_steps_per_s']} steps/s (one worker)"
                  + (f" ({e['rate_from']})" if "rate_from" in e else ""))
        print(f"total: {result['remaining']['total_hours_one_worker']} h (one worker)")
    if args.json:
        write_json(result, args.json, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
