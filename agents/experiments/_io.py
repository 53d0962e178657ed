"""Writing experiment outputs: JSON that keeps inf/nan, and CSV rows with exact floats."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from predef_env.config import to_dict

__all__ = ["write_json", "write_csv"]


def write_json(obj: Any, path: str | Path) -> None:
    """JSON with inf/nan kept as the strings JSON can hold (Infinity, NaN)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(to_dict(obj), indent=2, default=float) + "\n")


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """One row per mapping (the first row's keys are the header); floats written by repr."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v)
                        for k, v in r.items()})
