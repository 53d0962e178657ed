"""MkDocs hook: links from a page to a file of the repository outside docs/.

Pages cite committed results by their paths (``../results/rl/compare_best/.../error.png``). An
image (or other non-Markdown file) so linked is copied into the site under ``_repo/`` and the
link pointed at the copy; a link to a Markdown or source file outside docs/ becomes its path as
inline code (the site serves docs/ only), so ``mkdocs build --strict`` stays clean either way.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

_LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")
_COPY = (".png", ".svg", ".jpg", ".gif", ".csv", ".json")


def _outside(target: str, page_uri: str, docs: Path, root: Path) -> str | None:
    """The repository-relative path a relative link leaves docs/ for, or None."""
    if re.match(r"^[a-z]+:|^#|^/", target):
        return None
    path = (docs / posixpath.dirname(page_uri) / target.split("#")[0]).resolve()
    if path.is_relative_to(docs) or not path.is_relative_to(root) or not path.exists():
        return None
    return path.relative_to(root).as_posix()


def _links(config) -> tuple[Path, Path]:
    docs = Path(config["docs_dir"]).resolve()
    return docs, docs.parent


def on_files(files, config):
    docs, root = _links(config)
    wanted = set()
    for page in files.documentation_pages():
        text = page.content_string
        for _, _, target in _LINK.findall(text):
            rel = _outside(target, page.src_uri, docs, root)
            if rel and rel.endswith(_COPY):
                wanted.add(rel)
    for rel in sorted(wanted):
        files.append(File.generated(config, f"_repo/{rel}", abs_src_path=str(root / rel)))
    return files


def on_page_markdown(markdown, page, config, files):
    docs, root = _links(config)

    def fix(m: re.Match) -> str:
        bang, text, target = m.groups()
        rel = _outside(target, page.file.src_uri, docs, root)
        if rel is None:
            return m.group(0)
        if rel.endswith(_COPY):
            here = posixpath.dirname(page.file.src_uri) or "."
            return f"{bang}[{text}]({posixpath.relpath('_repo/' + rel, here)})"
        return text if text.startswith("`") else f"{text} (`{rel}`)"

    return _LINK.sub(fix, markdown)
