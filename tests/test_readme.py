"""The README is a landing page: short, its layout section names exactly the tracked top-level
folders, its test command is the one CI runs, and nothing a user reads (README, docs/, the
studies/ and configs/ text files) refers to the project's own bookkeeping (issue, session or
target numbers)."""

from __future__ import annotations

import re
import subprocess

import pytest

from agents.paths import PROJECT_ROOT as ROOT

README = (ROOT / "README.md").read_text(encoding="utf-8")
# wording that only makes sense to someone who read the tracker: say what is measured instead
BOOKKEEPING = re.compile(r"\b(issues?|sessions?|targets?|items?)[ -]#?\d+", re.IGNORECASE)
# in studies/ and configs/ a work session is bookkeeping with or without its number
SESSION = re.compile(r"\bsessions?\b", re.IGNORECASE)
# data and binaries: their text is measured output, not wording
NOT_TEXT = (".csv", ".json", ".gz", ".zip", ".pkl")


def _section(title: str) -> str:
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, re.MULTILINE | re.DOTALL)
    assert m, f"README has no '## {title}' section"
    return m.group(1)


def _tracked(*paths: str) -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--", *paths], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [line for line in out.split("\0") if line]


def _tracked_top_level_folders() -> set[str]:
    return {line.split("/", 1)[0] for line in _tracked() if "/" in line} - {""}


def test_readme_is_short():
    assert len(README.splitlines()) <= 100


def test_layout_names_the_tracked_top_level_folders():
    block = re.search(r"```\n(.*?)```", _section("Layout"), re.DOTALL).group(1)
    listed = {m.group(1) for m in re.finditer(r"^(\S+)/\s", block, re.MULTILINE)}
    tracked = {d for d in _tracked_top_level_folders() if not d.startswith(".")}
    assert listed == tracked, f"missing: {sorted(tracked - listed)}, not tracked: {sorted(listed - tracked)}"


def test_test_command_is_what_ci_runs():
    ci = (ROOT / ".ci/run").read_text(encoding="utf-8")
    cmd = re.search(r"\*\*Run the tests\*\*.*?```bash\n(.*?)\n```", README, re.DOTALL).group(1).strip()
    assert cmd in ci.splitlines(), f"README's test command {cmd!r} is not a line of .ci/run"


@pytest.mark.parametrize("path", ["README.md", *sorted(
    p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").rglob("*.md"))])
def test_no_bookkeeping_wording(path: str):
    text = (ROOT / path).read_text(encoding="utf-8")
    hits = [m.group(0) for m in BOOKKEEPING.finditer(text)]
    assert not hits, f"{path}: {hits[:5]}"


def test_studies_and_configs_have_no_bookkeeping_wording():
    # grid comments, scripts and study READMEs say what a grid or target asks, not which issue,
    # item or work session it came from
    hits = {}
    for path in _tracked("studies", "configs"):
        if path.endswith(NOT_TEXT) or not (ROOT / path).is_file():
            continue
        text = (ROOT / path).read_text(encoding="utf-8")
        found = [m.group(0) for pattern in (BOOKKEEPING, SESSION) for m in pattern.finditer(text)]
        if found:
            hits[path] = found[:5]
    assert hits == {}, hits
