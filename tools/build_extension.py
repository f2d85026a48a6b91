#!/usr/bin/env python3
"""Build the Blender extension zip with python3 alone: the same bytes wherever it is built.

    python3 tools/build_extension.py                 # -> dist/bump_blender-0.1.0.zip
    python3 tools/build_extension.py --output X.zip  # somewhere else
    python3 tools/build_extension.py --no-blender    # skip Blender's checks even where found
    python3 tools/build_extension.py --blender-ext .../bl_pkg/cli/blender_ext.py

An add-on zip has the add-on's ``__init__.py`` at its root, and ours is the ``bump_blender/``
sub-folder, so the zip holds::

    blender_manifest.toml      (from the repository root)
    wheels/*.whl               (the manifest's "wheels": lark and pyserial)
    __init__.py, core/, ...    (the contents of bump_blender/, less the manifest's
                                [build] paths_exclude_pattern)

Each wheel is the version ``requirements/core.txt`` pins, and its sha256 one that lock holds
for it: a file in ``wheels/`` that is not is fetched again (``pip download --require-hashes``).
This script writes the zip itself, reproducibly: the entries in sorted order, each dated
1980-01-01 00:00 with mode 0644, deflated at level 9 (the wheels stored, as Blender's builder
does); neither the files' dates, nor the umask, nor the Python or the machine changes a byte.
No ``bpy`` is needed. Where Blender's own builder is found (``blender_ext.py`` of the current
interpreter's bpy, else of the newest ``.venv-bpy*`` venv; see tools/bpy_env.py), it checks
the result: ``validate`` on the staged tree, ``build`` of it into a scratch zip that must hold
the same entries with the same bytes, and ``validate`` on our zip. Standard library only.
"""

from __future__ import annotations

import argparse
import fnmatch
import hashlib
import importlib.util
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # before Python 3.11
    raise SystemExit(f"{__file__}: needs Python 3.11 or newer (tomllib)") from None

import lock

ROOT = Path(__file__).resolve().parent.parent
MANIFEST = ROOT / "blender_manifest.toml"
PACKAGE = ROOT / "bump_blender"
BLENDER_EXT_GLOB = "*/scripts/addons_core/bl_pkg/cli/blender_ext.py"
WHEEL_RE = re.compile(r"^(?P<name>[^-]+)-(?P<version>[^-]+)-.+\.whl$")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest a zip can say
ZIP_MODE = 0o100644  # a regular file, rw-r--r--


def say(msg: str) -> None:
    print(f"[build_extension] {msg}", flush=True)


def run(cmd: list[str | Path]) -> None:
    say("$ " + " ".join(str(c) for c in cmd))
    subprocess.run([str(c) for c in cmd], check=True)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --- what goes in ---------------------------------------------------------------------------


def excluded(rel: str, patterns: list[str]) -> bool:
    """Whether ``rel`` (a file, relative to the zip root) matches one of the manifest's
    ``paths_exclude_pattern`` (gitignore-like: ``/x`` from the root only, ``x/`` directories
    only, else any one part of the path)."""
    parts = rel.split("/")
    for pattern in patterns:
        core = pattern.strip("/")
        if "/" in core or "**" in core:
            raise SystemExit(f"blender_manifest.toml: unsupported exclude pattern {pattern!r}")
        candidates = parts[:-1] if pattern.endswith("/") else parts  # "x/": directories only
        if pattern.startswith("/"):  # "/x": from the root only
            candidates = candidates[:1]
        if any(fnmatch.fnmatchcase(part, core) for part in candidates):
            return True
    return False


def package_files(patterns: list[str]) -> dict[str, Path]:
    """zip name -> source file, for the contents of bump_blender/."""
    found = {p.relative_to(PACKAGE).as_posix(): p for p in PACKAGE.rglob("*") if p.is_file()}
    return {rel: path for rel, path in found.items() if not excluded(rel, patterns)}


def locked_wheel(rel: str, pins: dict[str, lock.Pin]) -> lock.Pin:
    """The core lock's pin of the manifest's wheel ``rel``; it must be that very version."""
    match = WHEEL_RE.match(Path(rel).name)
    if match is None:
        raise SystemExit(f"blender_manifest.toml: not a wheel file name: {rel}")
    pin = pins.get(lock.normalise(match["name"]))
    if pin is None or pin.version != match["version"]:
        now = pin.version if pin else "nothing"
        raise SystemExit(f"blender_manifest.toml bundles {Path(rel).name} but "
                         f"requirements/core.txt pins {now}: make them agree")
    return pin


def fetch_wheel(path: Path, pin: lock.Pin) -> None:
    """Download the wheel at ``path`` with pip, accepting only the lock's hashes."""
    with tempfile.TemporaryDirectory(prefix="bump_wheel_") as tmp:
        spec = Path(tmp) / "wheel.txt"
        hashes = " ".join(f"--hash=sha256:{h}" for h in sorted(pin.hashes))
        spec.write_text(f"{pin.name}=={pin.version} {hashes}\n", encoding="utf-8")
        run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", "--only-binary=:all:",
             "--require-hashes", "--dest", tmp, "-r", spec])
        got = Path(tmp) / path.name
        if not got.exists():
            raise SystemExit(f"pip download did not produce {path.name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(got, path)


def wheel_files(wheels: list[str]) -> dict[str, Path]:
    """zip name -> the checked wheel file, for each wheel the manifest lists."""
    pins = lock.read_pins(lock.lock_named("core").path)
    out: dict[str, Path] = {}
    for rel in wheels:
        pin, path = locked_wheel(rel, pins), ROOT / rel
        if not path.exists() or sha256(path) not in pin.hashes:
            if path.exists():
                say(f"{rel}: not a file requirements/core.txt hashes; fetching it again")
            fetch_wheel(path, pin)
        if sha256(path) not in pin.hashes:
            raise SystemExit(f"{rel}: its sha256 is none of requirements/core.txt's")
        out[rel.removeprefix("./")] = path
    return out


def zip_contents(manifest: dict) -> dict[str, Path]:
    """zip name -> source file: the manifest, the wheels, the package."""
    patterns = list(manifest.get("build", {}).get("paths_exclude_pattern", []))
    files = {MANIFEST.name: MANIFEST, **wheel_files(list(manifest.get("wheels", [])))}
    return {**files, **package_files(patterns)}


# --- the zip --------------------------------------------------------------------------------


def write_zip(files: dict[str, Path], output: Path) -> None:
    """The reproducible zip of ``files``, written to a temporary name and renamed."""
    partial = output.with_name(output.name + ".partial")
    with zipfile.ZipFile(partial, "w") as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.create_system = 3  # unix, so that the mode below is read
            info.external_attr = ZIP_MODE << 16
            stored = name.endswith(".whl")
            info.compress_type = zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED
            zf.writestr(info, files[name].read_bytes(), compresslevel=None if stored else 9)
    partial.replace(output)


def entries(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {name: zf.read(name) for name in zf.namelist() if not name.endswith("/")}


# --- Blender's own checks -------------------------------------------------------------------


def _version_key(path: Path) -> tuple[int, ...]:
    # .../site-packages/bpy/<major.minor>/scripts/addons_core/bl_pkg/cli/blender_ext.py
    return tuple(int(p) for p in path.parents[4].name.split(".") if p.isdigit())


def find_blender_ext() -> tuple[Path, str] | None:
    """(blender_ext.py, python to run it with): the current interpreter's bpy first, else the
    newest .venv-bpy*'s; None where there is none."""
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
    return max(candidates, key=lambda c: _version_key(c[0])) if candidates else None


def blender_checks(files: dict[str, Path], output: Path, blender_ext: Path, python: str) -> None:
    """Blender's validate on the staged tree and on ``output``; its build of the staged tree
    must hold exactly ``output``'s entries."""
    with tempfile.TemporaryDirectory(prefix="bump_ext_") as tmp:
        staged, theirs = Path(tmp) / "bump_blender", Path(tmp) / "blender-built.zip"
        for name, source in files.items():
            (staged / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, staged / name)
        run([python, blender_ext, "validate", staged])
        run([python, blender_ext, "build", "--source-dir", staged, "--output-filepath", theirs])
        ours, built = entries(output), entries(theirs)
        if ours != built:
            differ = sorted(set(ours) ^ set(built)) or [n for n in ours if ours[n] != built[n]]
            raise SystemExit(f"Blender's build of the same tree differs from {output.name}: "
                             f"{differ[:10]}")
    run([python, blender_ext, "validate", output])


def build(output: Path, blender_ext: Path | None = None, python: str | None = None,
          use_blender: bool = True) -> Path:
    """Write the zip; check it with Blender's builder where there is one. Returns its path."""
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    files = zip_contents(manifest)
    output = output.resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    write_zip(files, output)
    found = (blender_ext, python or sys.executable) if blender_ext else find_blender_ext()
    if use_blender and found:
        say(f"checking with Blender's builder {found[0]}")
        blender_checks(files, output, *found)
    else:
        say("not checked by Blender's builder (" + ("--no-blender" if found else "none found: "
            "tools/bpy_env.py makes a bpy venv that has one") + ")")
    names = sorted(entries(output))
    for required in ("__init__.py", "blender_manifest.toml", "core/__init__.py"):
        if required not in names:
            raise SystemExit(f"{output.name} lacks {required}")
    for name in names:
        print(f"    {name}")
    say(f"{output}: {output.stat().st_size} bytes, {len(names)} entries, "
        f"sha256 {sha256(output)}")
    return output


def main(argv: list[str] | None = None) -> int:
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    default = ROOT / "dist" / f"{manifest['id']}-{manifest['version']}.zip"
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--output", type=Path, default=default, help=f"zip to write ({default})")
    ap.add_argument("--blender-ext", type=Path, help="blender_ext.py to check the zip with")
    ap.add_argument("--no-blender", action="store_true",
                    help="do not check with Blender's builder even where one is found")
    args = ap.parse_args(argv)
    try:
        build(args.output, args.blender_ext, use_blender=not args.no_blender)
    except subprocess.CalledProcessError as exc:
        say(f"FAILED: {' '.join(map(str, exc.cmd))} exited {exc.returncode}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
