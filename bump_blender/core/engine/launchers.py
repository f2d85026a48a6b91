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
PACKAGE_DIR = Path(__file__).resolve().parents[2]  # the folder holding core/ and filters/

_folder: str | None = None


def dependency_paths() -> list[str]:
    """The folders holding the pure-Python dependencies (lark, pyserial): inside Blender they are
    extension wheels that only Blender's own sys.path knows. numpy is not among them: every
    Python that runs this package has its own (Blender's comes with it), built for itself."""
    import lark
    import serial

    paths: list[str] = []
    for module in (lark, serial):
        assert module.__file__ is not None  # both are packages on disk
        where = str(Path(module.__file__).resolve().parent.parent)
        if where not in paths:
            paths.append(where)
    return paths


def bootstrap_code(module: str, package_parent: str | None = None,
                   package: str = PACKAGE_DIR.name, deps: list[str] | None = None) -> str:
    """Python code (for ``python -c`` or ``blender --python-expr``) that runs
    ``<package>.<module>.main()`` from this copy of the package, in any interpreter: the package's
    folder first on sys.path, the dependencies last (after the interpreter's own)."""
    parent = str(PACKAGE_DIR.parent) if package_parent is None else package_parent
    deps = dependency_paths() if deps is None else deps
    return (f"import sys; sys.path.insert(0, {parent!r}); sys.path.extend({deps!r}); "
            f"from {package}.{module} import main; sys.exit(main())")


def module_command(module: str, args: list[str], python: str | None = None,
                   blender: str | None = None) -> list[str]:
    """The command that runs ``<package>.<module>.main()`` from this copy of the package with
    ``args``: in a Blender binary in the background (``blender``), else in a ``python`` that
    has bpy (default: this one)."""
    code = bootstrap_code(module)
    if blender:
        return [blender, "-b", "--factory-startup", "--python-expr", code, "--", *args]
    return [python or sys.executable, "-c", code, *args]


def launcher_text(python: str, code: str) -> str:
    """A ``/bin/sh`` script that runs ``code`` with ``python``, passing its arguments on."""
    return f'#!/bin/sh\nexec {shlex.quote(python)} -c {shlex.quote(code)} "$@"\n'


def folder() -> str:
    """The launcher folder of this process, made on first use."""
    global _folder
    if _folder is None or not os.path.isdir(_folder):
        made = tempfile.mkdtemp(prefix="bump-filters-")
        deps = dependency_paths()
        for name in FILTERS:
            path = Path(made) / name
            path.write_text(launcher_text(sys.executable, bootstrap_code(f"filters.{name}",
                                                                         deps=deps)))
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
