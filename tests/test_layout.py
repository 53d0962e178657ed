"""The package layout keeps its layers: no library module imports the CLI package, and the
library's modules import each other without a cycle (imports inside functions included:
a deferred import hides a cycle, it does not remove it)."""

from __future__ import annotations

import ast

from agents.paths import PROJECT_ROOT

PACKAGES = ("agents", "predef_env")


def _modules() -> dict[str, ast.Module]:
    out = {}
    for package in PACKAGES:
        for path in sorted((PROJECT_ROOT / package).rglob("*.py")):
            if path.is_symlink() or "configs" in path.relative_to(PROJECT_ROOT).parts:
                continue
            parts = list(path.relative_to(PROJECT_ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = ast.parse(path.read_text(), str(path))
    return out


def _imports(tree: ast.Module, top_level_only: bool) -> set[str]:
    """Modules ``tree`` imports (``from a.b import c`` counts as a.b and a.b.c)."""
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return found


def test_no_library_module_imports_the_cli():
    offenders = sorted(name for name, tree in _modules().items()
                       if not name.startswith("agents.cli")
                       and any(m == "agents.cli" or m.startswith("agents.cli.")
                               for m in _imports(tree, top_level_only=False)))
    assert not offenders, f"library modules importing agents.cli: {offenders}"


def test_no_import_cycle_among_library_modules():
    modules = _modules()
    graph = {name: {m for m in _imports(tree, top_level_only=False) if m in modules and m != name}
             for name, tree in modules.items()}
    # a package's __init__ re-exporting its own submodules is not a cycle of the library
    graph = {n: {m for m in deps if not n.startswith(m + ".")} for n, deps in graph.items()}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep):] + [dep] if dep in stack else [node, dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles, f"import cycles: {cycles[:5]}"
