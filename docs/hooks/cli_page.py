"""MkDocs hook: the command-line page (cli.md), generated from ``agents.cli.build_parser()``.

One section per subcommand with its usage line and a table of its arguments, written from the
argparse parsers when the site is built, so the page cannot drift from ``predef --help``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mkdocs.structure.files import File

INTRO = """# Command line

`predef SUBCOMMAND --help` prints the same text. Every subcommand calls one library function;
conventions shared by all of them:

- **Bad input** is one line on stderr, `predef CMD: error: ...` naming the argument or setting
  and its allowed range, exit status 2, no traceback, found before anything runs.
  Ctrl-C exits 130 and keeps no partial run.
- **Outputs**: `--out` must be new or empty (`--overwrite` replaces it, only once the new run
  completes). A run is written into a hidden `.NAME.partial-*` folder and renamed to `NAME`
  when complete, so a folder named `NAME` is always a finished result.
- **JSON** files are strict JSON: infinity and NaN are the strings `"Infinity"`, `"-Infinity"`,
  `"NaN"`.
- **Progress bars** appear only on a terminal; `--quiet` turns them off.
- **Configs by name**: `--config tuned` and `configs/...` paths work from any directory.

*This page is generated from the argparse parsers when the site is built
(`docs/hooks/cli_page.py`).*
"""


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    names = ", ".join(f"`{s}`" for s in action.option_strings)
    if action.nargs == 0:
        return names
    meta = action.metavar or action.dest.upper()
    meta = " ".join(meta) if isinstance(meta, tuple) else meta
    if action.nargs in ("*", "+"):
        meta += " ..."
    return f"{names} `{meta}`"


def _default(action: argparse.Action) -> str:
    if action.required or action.nargs == 0 or action.default in (None, argparse.SUPPRESS):
        return "required" if action.required else ""
    return f"`{_cell(action.default)}`"


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Name -> parser of each ``predef`` subcommand, in the order ``predef --help`` lists them."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def render(parser: argparse.ArgumentParser) -> str:
    """The Markdown of the command-line page."""
    out = [INTRO]
    for name, sub in subcommands(parser).items():
        out += [f"## `predef {name}`", "", _cell(sub.description or ""), "",
                "```text", sub.format_usage().strip().removeprefix("usage: "), "```", "",
                "| argument | default | meaning |", "|---|---|---|"]
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
                continue
            out.append(f"| {_flags(action)} | {_default(action)} | {_cell(action.help or '')} |")
        out.append("")
    return "\n".join(out)


def on_files(files, config):
    root = str(Path(config["docs_dir"]).resolve().parent)
    if root not in sys.path:
        sys.path.insert(0, root)
    from agents.cli import build_parser

    files.append(File.generated(config, "cli.md", content=render(build_parser())))
    return files
