"""``predef sweep``: argument parsing for :mod:`agents.learning.sweep`."""

from __future__ import annotations

import argparse

from agents.cli._base import add_db_outage_limit, command
from agents.learning.sweep import fetch, sweep, sweep_status
from predef_env.config import ConfigError


def _add_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("--grid", required=True,
                   help="grid YAML (a study's, e.g. studies/rl_baselines/grid.yaml, or "
                        "configs/sweeps/tiny.yaml)")
    p.add_argument("--storage", default=None,
                   help="SQLAlchemy URL shared by all workers, e.g. postgresql://user:pw@host/db "
                        "(default: OUT/study.log)")
    p.add_argument("--out", default=None, help="run directories (default: the grid's out)")
    p.add_argument("--status", action="store_true", help="print done/running/left and exit")
    p.add_argument("--max-points", type=int, default=None, help="stop after this many points")
    p.add_argument("--wait", action="store_true",
                   help="while other workers' points run, keep polling (re-runs a dead worker's point)")
    p.add_argument("--artifacts", default=None, metavar="DIR",
                   help="artifact store shared by all workers: a folder every machine mounts, or "
                        "s3://BUCKET; checkpoints and finished runs go there, so a point resumes on "
                        "any machine (default: run files stay on the worker's machine)")
    p.add_argument("--fetch", default=None, metavar="DEST",
                   help="download every finished point's run files from --artifacts into DEST and exit")
    add_db_outage_limit(p)


@command("sweep", "run an experiment grid as workers over a shared Optuna study (resumable)")(_add_sweep)
def _run_sweep(args: argparse.Namespace) -> int:
    if args.max_points is not None and args.max_points <= 0:
        raise ConfigError(f"--max-points must be a positive integer, got {args.max_points}")
    if args.fetch is not None:
        if args.artifacts is None:
            raise ConfigError("--fetch needs --artifacts (the store the workers uploaded to)")
        got = fetch(args.grid, args.fetch, args.artifacts, args.storage, args.out)
        print(f"fetched {len(got['fetched'])} finished points into {got['dest']}"
              + (f"; not uploaded: {', '.join(got['not_uploaded'])}" if got["not_uploaded"] else ""))
        return 0
    if args.status:
        st = sweep_status(args.grid, args.storage, args.out)
    else:
        st = sweep(args.grid, args.storage, args.out, args.max_points, args.wait,
                   artifacts=args.artifacts, db_outage_limit=args.db_outage_limit)
    print(f"{st['study']}: {st['done']} done, {st['running']} running, {st['left']} left "
          f"of {st['points']} ({st['failed_attempts']} failed attempts)  [{st['out']}]")
    for key, worker in st["running_points"].items():
        print(f"  running  {key}  ({worker})")
    for key in st["left_points"]:
        print(f"  left     {key}")
    return 0
