#!/usr/bin/env python3
"""Build and validate the Blender extension zip, without a Blender binary.

    python tools/build_extension.py                 # -> dist/bump_blender-0.1.0.zip
    python tools/build_extension.py --output X.zip  # somewhere else
    python tools/build_extension.py --blender-ext .../bl_pkg/cli/blender_ext.py

Blender's builder (``blender_ext.py build``) zips its source directory as the zip root, and an
add-on zip must have the add-on's ``__init__.py`` at that root.  Our add-on package is the
``bump_blender/`` sub-folder, so this script stages a directory laid out as the zip will be::

    blender_manifest.toml      (from the repository root)
    wheels/*.whl               (the manifest's "wheels", fetched with pip download if missing)
    __init__.py, core/, ...    (the contents of bump_blender/)

then runs ``blender_ext.py validate`` on it, ``build`` (the manifest's
``[build] paths_exclude_pattern`` applies to the staged tree), and ``validate`` on the zip.

``blender_ext.py`` comes from a bpy wheel: the current interpreter's if it has bpy, else the
newest of the repository's ``.venv-bpy*`` venvs (see tools/bpy_env.py).  Standard library only.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "blender_manifest.toml"
PACKAGE = ROOT / "bump_blender"
BLENDER_EXT_GLOB = "*/scripts/addons_core/bl_pkg/cli/blender_ext.py"
WHEEL_RE = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)-.+\.whl$")


def say(msg: str) -> None:
    print(f"[build_extension] {msg}", flush=True)


def run(cmd: list[str | Path]) -> None:
    say("$ " + " ".join(str(c) for c in cmd))
    subprocess.run([str(c) for c in cmd], check=True)


def _version_key(path: Path) -> tuple[int, ...]:
    # .../site-packages/bpy/<major.minor>/scripts/addons_core/bl_pkg/cli/blender_ext.py
    return tuple(int(p) for p in path.parents[4].name.split(".") if p.isdigit())


def find_blender_ext() -> tuple[Path, str]:
    """(blender_ext.py, python to run it with): the current interpreter's bpy first."""
    spec = importlib.util.find_spec("bpy")  # locates bpy without importing it
    if spec is not None and spec.origin:
        found = sorted(Path(spec.origin).parent.glob(BLENDER_EXT_GLOB), key=_version_key)
        if found:
            return found[-1], sys.executable
    candidates = []
    for venv in ROOT.glob(".venv-bpy*"):
        for site in venv.glob("lib/python3*/site-packages/bpy"):
            for script in site.glob(BLENDER_EXT_GLOB):
                candidates.append((script, str(venv / "bin" / "python")))
    if not candidates:
        raise SystemExit("blender_ext.py not found: run tools/bpy_env.py, or pass --blender-ext")
    return max(candidates, key=lambda c: _version_key(c[0]))


def ensure_wheels(wheels: list[str]) -> None:
    """Download each manifest wheel that is missing (exact pinned file, no dependencies)."""
    for rel in wheels:
        path = ROOT / rel
        if path.exists():
            continue
        match = WHEEL_RE.match(path.name)
        if match is None:
            raise SystemExit(f"not a wheel file name: {rel}")
        path.parent.mkdir(parents=True, exist_ok=True)
        run(
            [
                sys.executable,
                "-m",
                "pip",
                "download",
                "--no-deps",
                "--only-binary=:all:",
                "--dest",
                path.parent,
                f"{match['name']}=={match['version']}",
            ]
        )
        if not path.exists():
            raise SystemExit(f"pip download did not produce {rel}")


def stage(into: Path, wheels: list[str]) -> None:
    """Lay out the zip root in ``into``: manifest, wheels, contents of bump_blender/."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    shutil.copytree(PACKAGE, into, ignore=ignore)
    shutil.copy2(MANIFEST, into / MANIFEST.name)
    for rel in wheels:
        (into / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, into / rel)


def build(output: Path, blender_ext: Path | None = None, python: str | None = None) -> Path:
    """Stage, validate, build and validate; returns the zip path."""
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    wheels = list(manifest.get("wheels", []))
    ensure_wheels(wheels)
    if blender_ext is None:
        blender_ext, python = find_blender_ext()
    python = python or sys.executable
    say(f"using {blender_ext}")
    output = output.resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bump_ext_") as tmp:
        staged = Path(tmp) / manifest["id"]
        stage(staged, wheels)
        say(f"staged {sum(1 for p in staged.rglob('*') if p.is_file())} files in {staged}")
        run([python, blender_ext, "validate", staged])
        run([python, blender_ext, "build", "--source-dir", staged, "--output-filepath", output])
    run([python, blender_ext, "validate", output])
    with zipfile.ZipFile(output) as zf:
        names = zf.namelist()
    for required in ("__init__.py", "blender_manifest.toml", "core/__init__.py", *wheels):
        if required.removeprefix("./") not in names:
            raise SystemExit(f"{output.name} lacks {required}")
    say(f"{output} ({output.stat().st_size} bytes, {len(names)} entries):")
    for name in names:
        print(f"    {name}")
    return output


def main(argv: list[str] | None = None) -> int:
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    default = ROOT / "dist" / f"{manifest['id']}-{manifest['version']}.zip"
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--output", type=Path, default=default, help=f"zip to write ({default})")
    ap.add_argument("--blender-ext", type=Path, help="blender_ext.py to use")
    args = ap.parse_args(argv)
    try:
        build(args.output, args.blender_ext)
    except subprocess.CalledProcessError as exc:
        say(f"FAILED: {' '.join(map(str, exc.cmd))} exited {exc.returncode}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
