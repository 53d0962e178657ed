"""Every ``python`` and ``bash`` block of the README, the site (docs/) and the study READMEs runs.

A page's Python blocks run in order in one interpreter (as a reader runs them in one session);
each shell block runs on its own under ``bash -euo pipefail``. Both run in a scratch directory
whose top-level entries link to the checkout's (``configs/``, ``results/``, ...), so the
commands' repository-relative paths work and their ``runs/`` output stays in the scratch
directory.

Markers, on the lines just above a block (blank lines between are allowed):

* ``<!-- skip: WHY -->``: not run; WHY is required (hours of training, the whole suite, an
  install). Its shorter twin, where there is one, is a block of its own.
* ``<!-- ci: OLD => NEW -->``: OLD is replaced by NEW before the block runs, so a page shows
  the real budget and CI runs a small one; OLD must occur in the block (a stale marker fails).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from agents.paths import PROJECT_ROOT as ROOT

LANGS = {"python": "python", "py": "python", "bash": "bash", "sh": "bash", "shell": "bash"}
_FENCE = re.compile(r"^(?P<indent> *)(?P<fence>```+|~~~+)\s*(?P<lang>[\w+-]*)[^\n]*$")
_MARKER = re.compile(r"^\s*<!--\s*(?P<kind>skip|ci):(?P<body>.*?)-->\s*$")
TIMEOUT = 600  # s per block: the tiny budgets take seconds; a hang fails instead of stalling CI


@dataclass
class Block:
    """One fenced block: its page, first line, language, code and markers."""

    page: Path
    line: int
    lang: str
    code: str
    skip: str | None = None
    replace: list[tuple[str, str]] = field(default_factory=list)

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT).as_posix()}:{self.line}"

    def ci_code(self) -> str:
        code = self.code
        for old, new in self.replace:
            assert old in code, f"{self.id}: ci marker's {old!r} is not in the block"
            code = code.replace(old, new)
        return code


def pages() -> list[Path]:
    """README.md, every Markdown file under docs/, and each study's README (if studies/ exists)."""
    out = [ROOT / "README.md"]
    out += sorted(p for p in (ROOT / "docs").rglob("*.md") if "hooks" not in p.parts)
    out += sorted((ROOT / "studies").glob("*/README.md"))
    return [p for p in out if p.is_file()]


def blocks(page: Path) -> list[Block]:
    """The fenced code blocks of ``page`` with the markers just above each."""
    lines = page.read_text(encoding="utf-8").splitlines()
    out, i = [], 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        start, body = i, []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i][indent:])
            i += 1
        i += 1
        lang = LANGS.get(m["lang"].lower())
        if lang is None:
            continue
        block = Block(page, start + 1, lang, "\n".join(body) + "\n")
        j = start - 1
        while j >= 0 and (not lines[j].strip() or _MARKER.match(lines[j])):
            mk = _MARKER.match(lines[j])
            if mk and mk["kind"] == "skip":
                block.skip = mk["body"].strip()
                assert block.skip, f"{block.id}: a skip marker needs its reason"
            elif mk:
                old, sep, new = mk["body"].partition("=>")
                assert sep, f"{block.id}: a ci marker reads <!-- ci: OLD => NEW -->"
                block.replace.insert(0, (old.strip(), new.strip()))
            j -= 1
        out.append(block)
    return out


ALL = [b for p in pages() for b in blocks(p)]
PYTHON_PAGES = sorted({b.page for b in ALL if b.lang == "python" and b.skip is None})
SHELL = [b for b in ALL if b.lang == "bash" and b.skip is None]


@pytest.fixture
def scratch(tmp_path: Path) -> Path:
    """A directory that looks like the checkout (links to its top-level entries) but is empty
    of runs: what the commands write stays in ``tmp_path``."""
    for entry in ROOT.iterdir():
        if entry.name not in ("runs", "site", ".git") and not entry.name.startswith("."):
            (tmp_path / entry.name).symlink_to(entry)
    return tmp_path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    # no windows, no GPU, one thread: the examples share CI's two cores with nothing else
    env.update(MPLBACKEND="Agg", SDL_VIDEODRIVER="dummy", CUDA_VISIBLE_DEVICES="",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", PATH=f"{Path(sys.executable).parent}"
               f"{os.pathsep}{env.get('PATH', '')}")
    return env


def _run(cmd: list[str], cwd: Path, what: str) -> None:
    res = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True, timeout=TIMEOUT)
    assert res.returncode == 0, (f"{what} failed ({res.returncode}):\n{res.stdout[-3000:]}\n"
                                 f"{res.stderr[-3000:]}")


def test_pages_have_runnable_blocks_and_markers_parse():
    """The collector finds the blocks (an unrecognised fence would silently test nothing), and
    every skip says why."""
    assert len(ALL) >= 20 and SHELL and PYTHON_PAGES
    assert all(b.skip for b in ALL if b.skip is not None)
    for b in ALL:
        b.ci_code()  # every ci marker's OLD is in its block


@pytest.mark.slow
@pytest.mark.parametrize("page", PYTHON_PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_python_blocks_run(page: Path, scratch: Path):
    code = "\n".join(f"# --- {b.id}\n{b.ci_code()}" for b in blocks(page)
                     if b.lang == "python" and b.skip is None)
    script = scratch / "page_blocks.py"
    script.write_text(code)
    _run([sys.executable, str(script)], scratch, f"python blocks of {page.name}")


@pytest.mark.slow
@pytest.mark.parametrize("block", SHELL, ids=lambda b: b.id)
def test_shell_block_runs(block: Block, scratch: Path):
    _run(["bash", "-euo", "pipefail", "-c", block.ci_code()], scratch, f"shell block {block.id}")
