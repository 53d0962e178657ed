"""Fold the per-model files of results folders into their tables (agents.experiments.gather_runs).

    python studies/gather_runs.py results/rl/NAME [...] [--delete]

After a campaign's runs are trained and evaluated (their run directories hold evaluation/,
montecarlo/, train_summary.json, ...), this writes the folder's runs.csv, episodes.csv,
montecarlo.csv.gz, curves.csv and runs.json, checks them against the files, and prints the
files they now hold; ``--delete`` removes those (model files are never touched). A folder
gathered before keeps its earlier rows and gets the new ones.
"""

from __future__ import annotations

import argparse

from agents.experiments.gather_runs import gather
from agents.paths import rel_path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", help="results folders of trained runs")
    p.add_argument("--delete", action="store_true", help="delete the files the tables now hold")
    args = p.parse_args(argv)
    for folder in args.folders:
        held = gather(folder)
        print(f"{folder}: the tables hold {len(held)} files")
        for f in held:
            if args.delete:
                f.unlink()
            else:
                print("  ", rel_path(f))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
