"""The repository itself: no absolute machine path in any tracked file, results/ holds data only
and stays within its budget.

Every tracked file is read, with no exemption (zip members included: an SB3 model's ``data``
member records its ``tensorboard_log``, so a model file trained here and committed as is fails).
"""

from __future__ import annotations

import gzip
import re
import subprocess
import zipfile
from pathlib import Path

import pytest

from agents.paths import PROJECT_ROOT

# an absolute path on a machine: a folder below /work, /root, /home, /tmp, /Users or /mnt
ABSOLUTE = re.compile(rb"(?<![\w.~-])/(?:" + b"|".join((b"work", b"root", b"home", b"tmp", b"Users", b"mnt"))
                      + rb")/[\w.+-]+")
# results/ now: 546 tracked files, 21.0 MB (tables, summaries, figures and the few model files a
# doc, a test or results/rl/best loads); the budget leaves room for a few more studies' tables.
MAX_RESULTS_FILES = 1000
MAX_RESULTS_MB = 40.0


def _tracked() -> list[str]:
    if not (PROJECT_ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=PROJECT_ROOT, check=True,
                         capture_output=True).stdout.decode()
    return [f for f in out.split("\0") if f and (PROJECT_ROOT / f).is_file()]


def _absolute_paths(path: Path) -> list[str]:
    """The absolute machine paths in a file (in each member of a zip, in a gzip's text)."""
    data = path.read_bytes()
    if path.suffix == ".zip" or data[:4] == b"PK\x03\x04":
        with zipfile.ZipFile(path) as z:
            return [f"{m}: {h.decode(errors='replace')}" for m in z.namelist()
                    for h in ABSOLUTE.findall(z.read(m))]
    if path.suffix == ".gz":
        data = gzip.decompress(data)
    return [h.decode(errors="replace") for h in ABSOLUTE.findall(data)]


def test_no_tracked_file_holds_an_absolute_machine_path():
    found = {}
    for f in _tracked():
        hits = _absolute_paths(PROJECT_ROOT / f)
        if hits:
            found[f] = hits[:3]
    assert not found, "\n".join(f"{f}: {h}" for f, h in list(found.items())[:30])


def test_the_absolute_path_check_sees_paths_in_text_and_zip_members(tmp_path):
    work, root = "/" + "work/main", "/" + "root/runs"  # not written whole: this file is tracked
    (tmp_path / "a.json").write_text(f'{{"config": "{work}/results/x.yaml", "ok": "results/y"}}')
    with zipfile.ZipFile(tmp_path / "m.zip", "w") as z:
        z.writestr("data", f'{{"tensorboard_log": "{root}/tb"}}')
    assert _absolute_paths(tmp_path / "a.json") == [work]
    assert _absolute_paths(tmp_path / "m.zip") == [f"data: {root}"]
    (tmp_path / "b.txt").write_text('assert "/work/" not in text; see results/rl/x and a/tmp/b')
    assert _absolute_paths(tmp_path / "b.txt") == []


def test_results_hold_data_only_within_budget():
    files = [f for f in _tracked() if f.startswith("results/")]
    code = [f for f in files if f.endswith((".py", ".sh"))]
    assert not code, f"code under results/ (it belongs in studies/): {code}"
    assert len(files) <= MAX_RESULTS_FILES, f"{len(files)} files under results/"
    megabytes = sum((PROJECT_ROOT / f).stat().st_size for f in files) / 1e6
    assert megabytes <= MAX_RESULTS_MB, f"results/ holds {megabytes:.1f} MB"


def test_the_citation_file_names_this_version_and_the_paper():
    import yaml

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    cff = yaml.safe_load((PROJECT_ROOT / "CITATION.cff").read_text())
    project = tomllib.loads((PROJECT_ROOT / "pyproject.toml").read_text())["project"]
    assert cff["cff-version"] == "1.2.0" and cff["version"] == project["version"]
    assert cff["license"] == project["license"]["text"] and (PROJECT_ROOT / "LICENSE").is_file()
    assert [r["doi"] for r in cff["references"]] == ["10.3390/act13090366"]  # Zhang & Yu 2024
