#!/usr/bin/env python3
"""Set up everything from nothing and run every test: the README's test command.

    python3 tools/test_all.py            # venv, lint, core tests, both bpy venvs, Blender tests
    python3 tools/test_all.py --core     # only the core (no Blender download)

Steps: ``.venv`` (CPython of ``python3``) with the project and its test extras; ruff; the import
lints; mypy (its config in ``pyproject.toml``); pytest on ``tests/core``; ``tools/bpy_env.py``
(bpy 4.5 on CPython 3.11, bpy 5.2 on CPython 3.13 when one is found); pytest on
``tests/blender`` once per bpy venv. The last line sums every run as ``N passed, N failed, N
skipped``. Standard library only, so a fresh machine needs nothing but python3 and pip.
``BUMP_CONVERT_ALL=1`` also reads back the examples test_convert.py marks ``slow`` (~5 more
minutes per Blender version).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv"
RESULTS = ROOT / "build" / "test-results"


def say(msg: str) -> None:
    print(f"[test_all] {msg}", flush=True)


def run(cmd: list[str], **kw) -> int:
    say("$ " + " ".join(str(c) for c in cmd))
    return subprocess.call([str(c) for c in cmd], cwd=ROOT, **kw)


def setup_core() -> Path:
    py = VENV / "bin" / "python"
    if not py.exists():
        if run([sys.executable, "-m", "venv", VENV]) != 0:
            sys.exit("cannot create .venv")
    if run([py, "-m", "pip", "install", "-q", "--upgrade", "pip"]) != 0:
        sys.exit("pip upgrade failed")
    if run([py, "-m", "pip", "install", "-q", "-e", ".[test]"]) != 0:
        sys.exit("installing the project into .venv failed")
    return py


def pytest(py: Path, name: str, paths: list[str], isolated: bool = False
           ) -> tuple[int, dict[str, int]]:
    """``isolated``: ``python -P`` (the checkout, the current folder, is not on sys.path), for
    the bpy venvs, where only the installed extension zip may provide the package."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    xml = RESULTS / f"{name}.xml"
    xml.unlink(missing_ok=True)
    flags = ["-P"] if isolated else []
    code = run([py, *flags, "-m", "pytest", *paths, "-q", f"--junitxml={xml}",
                "-p", "no:cacheprovider"])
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


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--core", action="store_true", help="core only: no bpy venvs")
    args = ap.parse_args()
    start = time.monotonic()
    py = setup_core()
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
