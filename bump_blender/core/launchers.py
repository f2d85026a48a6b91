"""Launchers for the project's own UG filters, so that mexecute finds them anywhere.

``ugtrunc``, ``ugstar`` and ``mkrobot`` are modules of this package (``filters/``) and, after a
pip install, console scripts too. Inside Blender neither is on PATH: the extension zip has no
console scripts, and Blender's Python is not the one on PATH. So the commands that mexecute
runs get, first on their PATH, a folder of small ``/bin/sh`` launchers (made once per process,
removed at exit) that start each filter with the running interpreter (``sys.executable``:
Blender's bundled Python inside Blender) and this very copy of the package, whatever it is
called where it is installed (``bl_ext.<repo>.bump_blender`` inside Blender).
"""

from __future__ import annotations

import atexit
import os
import shlex
import shutil
import sys
import tempfile
from pathlib import Path

FILTERS = ("ugtrunc", "ugstar", "mkrobot")
PACKAGE_DIR = Path(__file__).resolve().parent.parent  # the folder holding core/ and filters/

_folder: str | None = None


def _import_paths() -> list[str]:
    """What a filter process needs on sys.path: the folder holding this package, then the
    folders holding its dependencies (lark may be an extension wheel only Blender's sys.path
    knows; numpy comes with Blender's Python)."""
    import lark
    import numpy

    paths = [str(PACKAGE_DIR.parent)]
    for module in (lark, numpy):
        where = str(Path(module.__file__).resolve().parent.parent)
        if where not in paths:
            paths.append(where)
    return paths


def launcher_text(name: str, python: str, paths: list[str], package: str) -> str:
    """The ``/bin/sh`` script that runs filter ``name`` with ``python``."""
    code = (f"import sys; sys.path[:0] = {paths!r}; "
            f"from {package}.filters.{name} import main; sys.exit(main())")
    return f'#!/bin/sh\nexec {shlex.quote(python)} -c {shlex.quote(code)} "$@"\n'


def folder() -> str:
    """The launcher folder of this process, made on first use."""
    global _folder
    if _folder is None or not os.path.isdir(_folder):
        made = tempfile.mkdtemp(prefix="bump-filters-")
        paths = _import_paths()
        for name in FILTERS:
            path = Path(made) / name
            path.write_text(launcher_text(name, sys.executable, paths, PACKAGE_DIR.name))
            path.chmod(0o755)
        atexit.register(shutil.rmtree, made, True)
        _folder = made
    return _folder


def command_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a mexecute command: ``base`` (default: this process's) with the
    launcher folder first on PATH."""
    env = dict(os.environ if base is None else base)
    env["PATH"] = os.pathsep.join(p for p in (folder(), env.get("PATH", "")) if p)
    return env
