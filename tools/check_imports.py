#!/usr/bin/env python3
"""Lint: inside ``bump_blender/`` every import of the package itself is relative.

    python3 tools/check_imports.py            # checks bump_blender/; exit 1 on any finding

Installed from the extension zip the package is ``bl_ext.<repo>.bump_blender``: an absolute
``import bump_blender…`` there fails with "No module named 'bump_blender'", or, where a second
copy is importable, loads it beside the first (two ``UfoError`` classes, two handler tables).
Ruff cannot say this (its banned-api rule also bans the relative form, which it resolves to the
same name), so this small check runs beside it in ``tools/test_all.py``. Standard library only.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "bump_blender"


def absolute_self_imports(source: str, filename: str) -> Iterator[tuple[int, int, str]]:
    """(line, column, module) of every absolute import of the package in ``source``."""
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            if name == PACKAGE or name.startswith(PACKAGE + "."):
                yield node.lineno, node.col_offset + 1, name


def findings(package_dir: Path) -> list[str]:
    """``file:line:col: message`` for each absolute self-import below ``package_dir``."""
    out = []
    for path in sorted(package_dir.rglob("*.py")):
        for line, col, name in absolute_self_imports(path.read_text(encoding="utf-8"), str(path)):
            out.append(f"{path}:{line}:{col}: absolute import of {name!r} inside the package; "
                       "import it relatively (from . / from ..)")
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    package_dir = Path(args[0]) if args else ROOT / PACKAGE
    found = findings(package_dir)
    for line in found:
        print(line)
    print(f"check_imports: {len(found)} absolute self-import(s) in {package_dir}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
