"""The documentation site builds with ``mkdocs build --strict`` (a broken link, a missing
reference or a page left out of the nav fails it), and its command-line page covers every
``predef`` subcommand and flag."""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from agents.paths import PROJECT_ROOT as ROOT

pytest.importorskip("mkdocs", reason="the docs extra: pip install -e '.[docs]'")
pytest.importorskip("mkdocstrings_handlers.python", reason="the docs extra: pip install -e '.[docs]'")


def _cli_page_module():
    spec = importlib.util.spec_from_file_location("cli_page", ROOT / "docs/hooks/cli_page.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    return out


@pytest.mark.slow
def test_site_builds_strict_with_every_page(site: Path):
    for page in ("index.html", "getting-started/index.html", "cli/index.html",
                 "results/paper/index.html", "results/tj/index.html", "results/learned/index.html",
                 "results/speed/index.html", "api/predef_env/index.html", "api/agents/index.html",
                 "api/configs/index.html", "RL_RESULTS/index.html"):
        assert (site / page).is_file(), page
    api = (site / "api/predef_env/index.html").read_text()
    assert 'id="predef_env.QuantizedElectromechEnv"' in api  # the reference is generated
    assert ":class:`" not in api and ":func:`" not in api  # Sphinx roles became links or code
    # a figure a page links outside docs/ is copied into the site
    assert any((site / "_repo").rglob("*.png"))
    shutil.rmtree(site / "_repo")  # keep the temporary site small


@pytest.mark.slow
def test_cli_page_has_every_subcommand_and_flag(site: Path):
    from agents.cli import build_parser

    text = (site / "cli/index.html").read_text()
    subs = _cli_page_module().subcommands(build_parser())
    assert len(subs) >= 10
    for name, parser in subs.items():
        assert f"predef {name}" in text, name
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
                continue
            for flag in action.option_strings:
                assert re.search(rf"<code>{re.escape(flag)}</code>", text), (name, flag)


def test_cli_page_markdown_from_the_parser():
    """The page is written from the parsers at build time: a flag added to a subcommand appears
    without touching docs/ (checked on a copy of the real parser, fast)."""
    from agents.cli import build_parser

    module = _cli_page_module()
    parser = build_parser()
    sub = module.subcommands(parser)["simulate"]
    sub.add_argument("--made-up-flag", type=int, default=3, help="a flag the page never saw")
    md = module.render(parser)
    assert "## `predef simulate`" in md
    assert "| `--made-up-flag` `MADE_UP_FLAG` | `3` | a flag the page never saw |" in md


# A repository path as the pages write it (`studies/tj_sweep/run.sh`, results/rl/best/...): it
# must exist, so a moved script or a pruned result cannot leave a page pointing at nothing.
_REPO_PATH = re.compile(r"(?<![\w./\]-])(?<!\]\()"
                        r"((?:results|studies|configs|benchmarks|docs|predef_env|agents|tests)"
                        r"/[\w./-]*\w)(?![\w*{<\[])")
# the diary records what each day ran, under the names of that day
HISTORICAL = {"docs/RL_RESULTS.md"}


def _named_paths(text: str) -> set[str]:
    out = set()
    for m in _REPO_PATH.finditer(text):
        path = m.group(1)
        if path.startswith("predef_env/Quantized") or re.search(r"[A-Z]{3,}", path):
            continue  # an env id, or a placeholder such as results/rl/NAME
        out.add(path)
    return out


@pytest.mark.parametrize("page", ["README.md", *sorted(
    p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").rglob("*.md")
    if p.relative_to(ROOT).as_posix() not in HISTORICAL)])
def test_paths_the_pages_name_exist(page: str):
    missing = sorted(p for p in _named_paths((ROOT / page).read_text(encoding="utf-8"))
                     if not (ROOT / p).exists())
    assert not missing, f"{page} names paths that do not exist: {missing}"
