#!/usr/bin/env python3
"""Run ``pytest tests/blender`` once per bpy venv (.venv-bpy45, .venv-bpy52) and summarise.

    python3 tools/run_blender_tests.py                # every venv that exists
    python3 tools/run_blender_tests.py --setup        # first run tools/bpy_env.py
    python3 tools/run_blender_tests.py -- -k action   # extra arguments go to pytest

One pytest process per venv (bpy can be imported only once per process, and each venv has its
own CPython).  Exit status: 0 if every run passed, 1 if any failed, 2 if no venv was found.
Standard library only.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENVS = [".venv-bpy45", ".venv-bpy52"]
COUNTS = re.compile(r"(\d+) (passed|failed|errors?|skipped|xfailed|xpassed|deselected)")


def run_one(venv: Path, extra: list[str]) -> tuple[int, str, float]:
    """Run pytest in ``venv``, echoing its output; returns (exit code, summary, seconds)."""
    # -P: the checkout (the current folder) is not on sys.path; only the installed zip is
    cmd = [str(venv / "bin" / "python"), "-P", "-m", "pytest", "tests/blender", *extra]
    print(f"\n[run_blender_tests] === {venv.name}: {' '.join(cmd)}", flush=True)
    start = time.monotonic()
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    last_counts = ""
    assert proc.stdout is not None
    for line in proc.stdout:
        sys.stdout.write(line)
        if COUNTS.search(line) and (" in " in line or line.startswith("=")):
            last_counts = ", ".join(f"{n} {what}" for n, what in COUNTS.findall(line))
    code = proc.wait()
    return code, last_counts or "no summary line", time.monotonic() - start


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--setup", action="store_true", help="create/complete the venvs first with tools/bpy_env.py"
    )
    ap.add_argument("pytest_args", nargs="*", help="passed to pytest (put them after --)")
    args = ap.parse_args(argv)
    if args.setup:
        subprocess.run([sys.executable, str(ROOT / "tools" / "bpy_env.py")], check=True)

    results = []
    for name in VENVS:
        venv = ROOT / name
        if not (venv / "bin" / "python").exists():
            results.append((name, None, "not found (run tools/bpy_env.py)", 0.0))
            continue
        code, summary, took = run_one(venv, args.pytest_args)
        results.append((name, code, summary, took))

    print("\n[run_blender_tests] summary:")
    for name, code, summary, took in results:
        status = "SKIP" if code is None else ("ok" if code == 0 else f"FAIL (exit {code})")
        print(
            f"  {name:<12} {status:<14} {summary}"
            + (f" [{took:.1f} s]" if code is not None else "")
        )
    ran = [r for r in results if r[1] is not None]
    if not ran:
        print("[run_blender_tests] no bpy venv found: nothing was tested")
        return 2
    return 0 if all(r[1] == 0 for r in ran) else 1


if __name__ == "__main__":
    sys.exit(main())
