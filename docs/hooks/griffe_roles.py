"""Griffe extension: the Sphinx roles of the docstrings as mkdocstrings cross-references.

The docstrings are Google style but name other objects with Sphinx roles
(``:class:`~predef_env.config.ConfigError```, ``:func:`run```). Each role becomes an optional
autorefs link: it links where the target is in the API reference and stays inline code where it
is not (a private helper, a third-party name), so ``mkdocs build --strict`` never fails on one.
A reST ``::`` that opens a literal block becomes ``:`` (the indented block renders as code),
and a reST simple table (rows between ``=====  =====`` borders) is shown as preformatted text.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(class|func|mod|data|meth|attr|obj|exc):`(~?)([^`<]+?)(?:\s*<([^>]+)>)?`")
_LITERAL = re.compile(r"(\S)::$", re.MULTILINE)
_BORDER = re.compile(r"^\s*=+( +=+)+\s*$")


def _table_ends(lines: list[str], k: int) -> bool:
    """Line k is a border followed by a blank line or the end: a simple table's last line."""
    return bool(_BORDER.match(lines[k])) and (k + 1 == len(lines) or not lines[k + 1].strip())


def _tables(text: str) -> str:
    """Each reST simple table (from its top border to the border before a blank line) in a
    fenced text block, so its columns keep their alignment."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        if not _BORDER.match(lines[i]):
            out.append(lines[i])
            i += 1
            continue
        indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
        j = i + 1
        while j < len(lines) and not _table_ends(lines, j):
            j += 1
        out += [f"{indent}```text", *lines[i : j + 1], f"{indent}```"]
        i = j + 1
    return "\n".join(out)


def _qualify(target: str, obj: griffe.Object) -> str:
    """A dotted path autorefs knows: relative names are looked up from the object's module."""
    target = target.strip().rstrip("()")
    if target.startswith("."):
        target = target.lstrip(".")
    if "." in target and target.split(".")[0] in ("predef_env", "agents"):
        return target
    module = obj if obj.is_module else obj.module
    return f"{module.path}.{target}"


def _replace(match: re.Match, obj: griffe.Object) -> str:
    _, tilde, text, explicit = match.groups()
    target = (explicit or text).strip()
    shown = target.rstrip("()").split(".")[-1] if tilde else (text if not explicit else text.strip())
    if match.group(1) in ("func", "meth"):
        shown = shown if shown.endswith(")") else f"{shown}()"
    ident = _qualify(target, obj)
    return f'<autoref identifier="{ident}" optional><code>{shown}</code></autoref>'


class SphinxRoles(griffe.Extension):
    """Rewrite each docstring's Sphinx roles when griffe has loaded its object."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:  # noqa: D102
        if obj.is_alias or obj.docstring is None:
            return
        text = _ROLE.sub(lambda m: _replace(m, obj), obj.docstring.value)
        obj.docstring.value = _tables(_LITERAL.sub(r"\1:", text))
