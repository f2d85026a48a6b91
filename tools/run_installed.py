"""Run the extension as installed from its zip, in a bpy process that cannot see the checkout.

Run as a script (``python -P tools/run_installed.py …``, so neither the checkout nor the current
folder is on sys.path; by the Blender tests and by tools/main_job.py), it imports bpy, finds or
adds the local extension repository ``--repo``, installs ``--zip`` into it if given (File ▸
Install from Disk), enables the extension (``bl_ext.<repo>.bump_blender``), checks that ``import
bump_blender`` is *not* possible, and then:

* ``--run MODULE -- ARGS…``: calls ``<package>.MODULE.main(ARGS)`` and exits with its status
  (how ``cli.render`` and ``cli.bump`` run from the installed extension), or
* ``--exec CODE``: runs CODE with ``bpy`` and ``pkg`` (the installed package) bound, then ends
  as a user's script ends, without unregistering anything (so a test sees whether it exits).

bpy as a Python module does not read the saved preferences, so the repository is added again in
each child; the wheels the extension needs (lark, pyserial) are found under
``BLENDER_USER_RESOURCES``, which the caller passes on (the folder the zip was installed from).

Imported by the tests, :func:`command` builds such a child's command line. Standard library
and bpy only.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from pathlib import Path

EXTENSION_ID = "bump_blender"
REPO_NAME = "bump_test_repo"
HERE = Path(__file__).resolve()


def command(repo_dir: Path, *, zip_path: Path | None = None, run: str | None = None,
            code: str | None = None, args: tuple[str, ...] = (), enable: bool = True
            ) -> list[str]:
    """The child's command line (this venv's Python, ``-P``). ``enable=False``: the installed
    files are imported as a top-level ``bump_blender`` with the zip's wheels on sys.path, as a
    pip install lays them out, and not enabled: for a script that calls ``register()`` itself."""
    cmd = [sys.executable, "-P", str(HERE), "--repo", str(repo_dir)]
    if not enable:
        cmd.append("--no-enable")
    if zip_path is not None:
        cmd += ["--zip", str(zip_path)]
    if run is not None:
        cmd += ["--run", run, "--", *args]
    elif code is not None:
        cmd += ["--exec", code]
    return cmd


def child_env(config_home: Path, **extra: str) -> dict[str, str]:
    """The environment of a child: this one (its ``BLENDER_USER_RESOURCES``, where the
    extension and its wheels are installed), with no bumprc.toml unless ``config_home`` holds
    one, and ``extra``."""
    env = dict(os.environ)
    env.pop("BUMP_CONFIG", None)
    env["XDG_CONFIG_HOME"] = str(config_home)
    env.update(extra)
    return env


def _repo(bpy, repo_dir: str):
    """The local repository whose folder is ``repo_dir``, added if it is not there yet."""
    want = os.path.realpath(repo_dir)
    for repo in bpy.context.preferences.extensions.repos:
        if repo.use_custom_directory and os.path.realpath(repo.custom_directory) == want:
            return repo
    result = bpy.ops.preferences.extension_repo_add(
        name=REPO_NAME, type="LOCAL", use_custom_directory=True, custom_directory=repo_dir)
    assert result == {"FINISHED"}, result
    return next(r for r in bpy.context.preferences.extensions.repos
                if r.use_custom_directory and os.path.realpath(r.custom_directory) == want)


def enable(repo_dir: str, zip_path: str | None = None, really: bool = True):
    """Install (if a zip is given) and enable the extension (unless not ``really``); returns
    its package."""
    import bpy

    repo = _repo(bpy, repo_dir)
    if zip_path is not None:
        result = bpy.ops.extensions.package_install_files(
            filepath=zip_path, repo=repo.module, enable_on_install=really)
        assert result == {"FINISHED"}, result
    name = f"bl_ext.{repo.module}.{EXTENSION_ID}"
    if not really:
        return _as_top_level(Path(repo_dir) / EXTENSION_ID)
    if name not in bpy.context.preferences.addons:
        assert bpy.ops.preferences.addon_enable(module=name) == {"FINISHED"}, name
    if importlib.util.find_spec(EXTENSION_ID) is not None:
        raise SystemExit(f"the checkout is importable as {EXTENSION_ID!r}: "
                         f"{importlib.util.find_spec(EXTENSION_ID).origin}")
    return importlib.import_module(name)


def _as_top_level(installed: Path):
    """The installed files as the top-level package a pip install gives (never the checkout)."""
    sys.path[:0] = [str(installed.parent), *map(str, sorted(installed.glob("wheels/*.whl")))]
    pkg = importlib.import_module(EXTENSION_ID)
    assert Path(pkg.__file__).resolve().parent == installed.resolve(), pkg.__file__
    return pkg


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repo", required=True)
    ap.add_argument("--zip")
    ap.add_argument("--run")
    ap.add_argument("--exec", dest="code")
    ap.add_argument("--no-enable", action="store_true")
    ap.add_argument("args", nargs="*")
    ns = ap.parse_args()
    pkg = enable(ns.repo, ns.zip, really=not ns.no_enable)
    if ns.run:
        return int(importlib.import_module(f"{pkg.__name__}.{ns.run}").main(ns.args) or 0)
    if ns.code:
        import bpy

        exec(compile(ns.code, "<user script>", "exec"), {"bpy": bpy, "pkg": pkg})
    return 0


if __name__ == "__main__":
    sys.exit(main())
