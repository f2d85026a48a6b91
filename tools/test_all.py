#!/usr/bin/env python3
"""Set up everything from nothing and run every test: the README's test command.

    python3 tools/test_all.py            # venv, lint, core tests, both bpy venvs, Blender tests
    python3 tools/test_all.py --core     # only the core (no Blender download)

Steps: the locks agree with ``pyproject.toml`` (``tools/lock.py --check``; else one message
and nothing else runs); ``.venv`` (CPython 3.11, else that of ``python3``) holding exactly
``requirements/core.txt`` and the project (editable); ruff; the import lints; mypy (its config
in ``pyproject.toml``); pytest on ``tests/core``; the lowest-versions run (``.venv-lowest``:
CPython 3.11 with ``requirements/lowest.txt``, the oldest numpy, lark and pyserial that
pyproject allows, and ``LOWEST_TESTS``); ``tools/bpy_env.py`` (bpy 4.5 on CPython 3.11, bpy 5.2
on CPython 3.13 when one is found, each from its lock); pytest on ``tests/blender`` once per
bpy venv. The last line sums every run as ``N passed, N failed, N
skipped``. Standard library only, so a fresh machine needs nothing but python3 and pip.
``BUMP_CONVERT_ALL=1`` also reads back the examples test_convert.py marks ``slow`` (~5 more
minutes per Blender version).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import lock
from bpy_env import find_python, python_version

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
LOWEST_VENV = ROOT / ".venv-lowest"
RESULTS = ROOT / "build" / "test-results"
# the lowest-versions run: the core tests, less the few marked slow, with a tenth of the
# property tests' examples (tests/core/conftest.py's "brief"): it asks whether the oldest numpy,
# lark and pyserial allowed work, not the engine's own logic again
LOWEST_TESTS = ["tests/core", "-m", "not slow"]
LOWEST_ENV = {"HYPOTHESIS_PROFILE": "brief"}


def say(msg: str) -> None:
    print(f"[test_all] {msg}", flush=True)


def run(cmd: list[str], **kw) -> int:
    say("$ " + " ".join(str(c) for c in cmd))
    return subprocess.call([str(c) for c in cmd], cwd=ROOT, **kw)


def interpreter(version: str) -> str:
    """A CPython ``version`` ("3.11") to make a venv with, else this one (said so)."""
    major, minor = map(int, version.split("."))
    found = find_python((major, minor))
    if found is None:
        say(f"python{version} not found: using {sys.executable} (its lock is for {version})")
    return found or sys.executable


def setup_venv(venv: Path, lock_name: str) -> Path:
    """``venv`` holding exactly the lock ``lock_name`` and the project, editable (built with
    the lock's setuptools, no other download)."""
    locked = lock.lock_named(lock_name)
    py = venv / "bin" / "python"
    base = interpreter(locked.python)
    if py.exists() and python_version(py) != python_version(base):
        say(f"{venv.name}: another Python than {base}; making it again")
        shutil.rmtree(venv)
    if not py.exists() and run([base, "-m", "venv", venv]) != 0:
        sys.exit(f"cannot create {venv.name}")
    try:
        lock.sync(py, locked, keep=("bump-blender",))
    except (lock.LockError, subprocess.CalledProcessError) as exc:
        sys.exit(f"installing {locked.path.name} into {venv.name} failed: {exc}")
    if run([py, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "-e",
            "."]) != 0:
        sys.exit(f"installing the project into {venv.name} failed")
    return py


def pytest(py: Path, name: str, paths: list[str], isolated: bool = False,
           env: dict[str, str] | None = None) -> tuple[int, dict[str, int]]:
    """``isolated``: ``python -P`` (the checkout, the current folder, is not on sys.path), for
    the bpy venvs, where only the installed extension zip may provide the package."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    xml = RESULTS / f"{name}.xml"
    xml.unlink(missing_ok=True)
    flags = ["-P"] if isolated else []
    code = run([py, *flags, "-m", "pytest", *paths, "-q", f"--junitxml={xml}",
                "-p", "no:cacheprovider"], env={**os.environ, **env} if env else None)
    counts = {"passed": 0, "failed": 0, "skipped": 0}
    if xml.exists():
        for suite in ET.parse(xml).getroot().iter("testsuite"):
            tests = int(suite.get("tests", 0))
            failed = int(suite.get("failures", 0)) + int(suite.get("errors", 0))
            skipped = int(suite.get("skipped", 0))
            counts["passed"] += tests - failed - skipped
            counts["failed"] += failed
            counts["skipped"] += skipped
    elif code != 0:
        counts["failed"] += 1
    return code, counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--core", action="store_true", help="core only: no bpy venvs")
    args = ap.parse_args(argv)
    start = time.monotonic()
    stale = lock.check()
    if stale:
        say(f"FAILED: {stale}")
        return 2
    py = setup_venv(VENV, "core")
    total = {"passed": 0, "failed": 0, "skipped": 0}
    failures: list[str] = []
    if run([py, "-m", "ruff", "check", "."]) != 0:
        failures.append("ruff")
    if run([py, "tools/check_imports.py"]) != 0:
        failures.append("check_imports (absolute self-imports)")
    if run([py, "tools/import_graph.py"]) != 0:
        failures.append("import_graph (a cycle or a stage importing a later one)")
    if run([py, "-m", "mypy"]) != 0:  # the config: pyproject.toml's [tool.mypy]
        failures.append("mypy")
    code, counts = pytest(py, "core", ["tests/core"])
    for k in total:
        total[k] += counts[k]
    if code != 0:
        failures.append("core tests")
    lowest = setup_venv(LOWEST_VENV, "lowest")
    code, counts = pytest(lowest, "lowest", LOWEST_TESTS, env=LOWEST_ENV)
    for k in total:
        total[k] += counts[k]
    if code != 0:
        failures.append("lowest-versions core tests (requirements/lowest.txt)")
    if not args.core:
        if run([sys.executable, "tools/bpy_env.py"]) != 0:
            failures.append("bpy venvs")
        for venv in (".venv-bpy45", ".venv-bpy52"):
            bpy_py = ROOT / venv / "bin" / "python"
            if not bpy_py.exists():
                say(f"{venv} not available: its Blender tests did not run")
                continue
            code, counts = pytest(bpy_py, venv.lstrip("."), ["tests/blender"], isolated=True)
            for k in total:
                total[k] += counts[k]
            if code != 0:
                failures.append(f"Blender tests ({venv})")
    say(f"finished in {time.monotonic() - start:.0f} s"
        + (f"; FAILED: {', '.join(failures)}" if failures else ""))
    print(f"bump_blender: {total['passed']} passed, {total['failed']} failed, "
          f"{total['skipped']} skipped")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
