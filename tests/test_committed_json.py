"""Every committed JSON file is strict JSON (no bare Infinity/NaN; see agents/outputs.py)."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from agents.paths import PROJECT_ROOT as ROOT


def _committed_json() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z", "*.json"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return [f for f in out.split("\0") if f and (ROOT / f).is_file()]


def _refuse(name: str):
    raise ValueError(f"bare {name} (write it with agents.outputs.write_json)")


def test_every_committed_json_file_is_strict() -> None:
    files = _committed_json()
    assert len(files) > 100  # results/, docs/figures/, predef_env/data/
    bad = []
    for f in files:
        try:
            json.loads((ROOT / f).read_text(), parse_constant=_refuse)
        except ValueError as exc:
            bad.append(f"{f}: {exc}")
    assert not bad, "\n".join(bad[:20])


def test_restrict_json_file_keeps_values_and_indent(tmp_path) -> None:
    from agents.outputs import read_json, restrict_json_file

    path = tmp_path / "a.json"
    path.write_text('{\n "a": Infinity,\n "b": [NaN, -Infinity, 1.5],\n "c": "x"\n}\n')
    assert restrict_json_file(path) is True
    assert path.read_text() == ('{\n "a": "Infinity",\n "b": [\n  "NaN",\n  "-Infinity",\n  1.5\n ],\n'
                                ' "c": "x"\n}\n')
    data = read_json(path)
    assert data["a"] == float("inf") and data["b"][1] == float("-inf") and data["b"][0] != data["b"][0]
    assert restrict_json_file(path) is False  # already strict: untouched
