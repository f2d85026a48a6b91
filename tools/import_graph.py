#!/usr/bin/env python3
"""The package's import graph, computed from its sources, and the rules it must keep.

    python3 tools/import_graph.py             # check the rules; exit 1 on a breach
    python3 tools/import_graph.py --print     # and print each module's imports

Every import statement counts: at module level, inside functions and under ``TYPE_CHECKING``
(a lazy import hides a cycle from the interpreter, not from a reader). The rules
(docs/architecture.md):

* no cycle;
* ``core`` in stages, each importing only the ones before it:
  ``core.errors``/``core.limits`` → ``core.ufo`` → ``core.engine`` → ``core.plan``;
* nothing under ``core``, ``cli.bump``, ``cli.frames`` or ``filters`` imports ``bpy`` or
  ``mathutils``, and ``core`` imports nothing of the package outside ``core``.

Standard library only.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Collection, Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "bump_blender"
STAGES = ("core.base", "core.ufo", "core.engine", "core.plan")  # in order; base: errors, limits
BLENDER_MODULES = ("bpy", "mathutils", "bmesh", "gpu", "bl_math", "idprop")
BPY_FREE = ("core", "cli.bump", "cli.frames", "filters")

Graph = dict[str, set[str]]


def module_name(path: Path, package_dir: Path) -> str:
    """``core.ufo.lexer`` for ``<package>/core/ufo/lexer.py`` ('' for the package itself)."""
    parts = list(path.relative_to(package_dir).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_package(name: str, package_dir: Path) -> bool:
    return (package_dir.joinpath(*name.split(".")) / "__init__.py").exists() if name else True


def imported(tree: ast.AST, name: str, is_package: bool, modules: Collection[str]
             ) -> Iterator[str]:
    """Every module ``tree`` imports: the package's own as names relative to the package
    ('' the package itself), others as ``ext:<top-level name>``."""
    here = name.split(".") if name else []
    if not is_package:
        here = here[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield from _absolute(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                yield from _absolute(node.module or "")
                continue
            base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
            target = ".".join([*base, *(node.module.split(".") if node.module else [])])
            subs = [f"{target}.{a.name}" if target else a.name for a in node.names]
            subs = [s for s in subs if s in modules]  # ``from . import model``: the submodule
            if len(subs) < len(node.names):  # some name is not a module: the target itself
                yield target
            yield from subs


def _absolute(name: str) -> Iterator[str]:
    if name == PACKAGE or name.startswith(PACKAGE + "."):
        yield name[len(PACKAGE) + 1:]
    else:
        yield "ext:" + name.split(".")[0]


def graph(package_dir: Path = ROOT / PACKAGE) -> Graph:
    """Module → the modules (of the package, or ``ext:…``) it imports. A name that is not a
    module (``from .model import Color``) is dropped; a package stands for its ``__init__``."""
    paths = {module_name(p, package_dir): p for p in package_dir.rglob("*.py")}
    out: Graph = {}
    for name, path in sorted(paths.items()):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        deps = set()
        for target in imported(tree, name, path.name == "__init__.py", paths):
            if target.startswith("ext:") or (target in paths and target != name):
                deps.add(target)
        out[name] = deps
    return out


def cycles(g: Graph) -> list[list[str]]:
    """Every strongly connected group of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in g.get(v, ()):
            if w not in g:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


def stage_of(name: str) -> int | None:
    """The index in STAGES of a core module (None outside core; the ``core`` package's own
    ``__init__`` counts as base)."""
    if name in ("core", "core.errors", "core.limits", "core.reading"):
        return 0
    for k, stage in enumerate(STAGES):
        if name == stage or name.startswith(stage + "."):
            return k
    return None


def _under(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def breaches(g: Graph) -> list[str]:
    """One line per broken rule."""
    out = [f"import cycle: {' -> '.join(group)}" for group in cycles(g)]
    for name, deps in sorted(g.items()):
        for dep in sorted(deps):
            out.extend(_edge_breaches(name, dep))
    return out


def _edge_breaches(name: str, dep: str) -> list[str]:
    out = []
    if dep.startswith("ext:") and dep[4:] in BLENDER_MODULES and _under(name, BPY_FREE):
        out.append(f"{name} imports {dep[4:]} (it must run without Blender)")
    here, there = stage_of(name), stage_of(dep)
    if here is not None and not dep.startswith("ext:"):
        if there is None:
            out.append(f"{name} (core) imports {dep}, which is outside core")
        elif there > here:
            out.append(f"{name} ({STAGES[here]}) imports {dep}, a later stage ({STAGES[there]})")
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    show = "--print" in args
    args = [a for a in args if a != "--print"]
    g = graph(Path(args[0]) if args else ROOT / PACKAGE)
    for name, deps in g.items() if show else ():
        own = sorted(d for d in deps if not d.startswith("ext:"))
        print(f"{name or PACKAGE}: {', '.join(own) or '-'}")
    found = breaches(g)
    for line in found:
        print(line)
    print(f"import_graph: {len(g)} modules, {len(found)} breach(es)")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
