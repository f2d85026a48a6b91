#!/usr/bin/env python3
"""Create the two bpy test environments, idempotently.

    python3 tools/bpy_env.py            # both venvs
    python3 tools/bpy_env.py 45         # only .venv-bpy45
    python3 tools/bpy_env.py --force 52 # recreate .venv-bpy52 from scratch

* ``.venv-bpy45``: CPython 3.11 + ``bpy==4.5.*`` (the lowest supported LTS)
* ``.venv-bpy52``: CPython 3.13 + ``bpy==5.2.*`` (the newest LTS; slotted actions only)

Each installs exactly its lock, ``requirements/bpy45.txt`` or ``requirements/bpy52.txt``
(tools/lock.py: bpy, numpy, pytest, hypothesis and distributed — the farm tests' real ``dask``
scheduler and workers — with every dependency, at fixed versions and hashes; a venv that
differs from its lock is brought back to it), and nothing of this repository: the Blender
tests test the extension zip as a user installs it (``bl_ext.<repo>.bump_blender``, with its
own lark and pyserial wheels), so ``import bump_blender`` must fail in these venvs (a venv
where it works, e.g. an editable install of an earlier layout, is repaired).  Only the
standard library is used, so this runs on a fresh machine where just ``python3`` and pip
exist.  A venv whose interpreter cannot be found is skipped with a message (exit status stays
0); a failed install gives exit status 1.
Each bpy wheel is about 900 MB installed.
"""

from __future__ import annotations

import argparse
import glob
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import lock

ROOT = Path(__file__).resolve().parent.parent
# distributed: the farm tests start real `dask scheduler` / `dask worker` processes from here
IMPORTS = ["bpy", "numpy", "pytest", "hypothesis", "distributed"]
# must NOT be importable there: the checkout, and what the zip's wheels are to provide
ABSENT = ["bump_blender", "lark", "serial"]


@dataclass(frozen=True)
class Env:
    key: str
    dirname: str
    lock_name: str  # requirements/<lock_name>.txt, and its CPython and bpy in lock.BPY_ENVS

    @property
    def python(self) -> tuple[int, int]:
        major, minor = lock.BPY_ENVS[self.lock_name][0].split(".")
        return int(major), int(minor)

    @property
    def bpy_spec(self) -> str:  # e.g. "4.5.*"
        return lock.BPY_ENVS[self.lock_name][1]

    @property
    def lock_path(self) -> Path:
        return lock.lock_named(self.lock_name).path

    @property
    def path(self) -> Path:
        return ROOT / self.dirname

    @property
    def bin_python(self) -> Path:
        return self.path / "bin" / "python"


ENVS = [
    Env("45", ".venv-bpy45", "bpy45"),
    Env("52", ".venv-bpy52", "bpy52"),
]


def say(msg: str) -> None:
    print(f"[bpy_env] {msg}", flush=True)


def run(cmd: list[str | Path], check: bool = True) -> subprocess.CompletedProcess:
    say("$ " + " ".join(str(c) for c in cmd))
    return subprocess.run([str(c) for c in cmd], check=check)


def python_version(exe: str | Path) -> tuple[int, int] | None:
    """The (major, minor) of an interpreter, or None if it does not run (e.g. a pyenv shim
    for a version that is installed but not activated)."""
    try:
        out = subprocess.run(
            [str(exe), "-c", "import sys; print(*sys.version_info[:2])"],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if out.returncode != 0:
        return None
    major, minor = out.stdout.split()
    return int(major), int(minor)


def find_python(version: tuple[int, int]) -> str | None:
    """Find a working interpreter for ``version``: PATH names first, then pyenv's store."""
    name = f"python{version[0]}.{version[1]}"
    candidates: list[str] = []
    for exe in (name, "python3"):
        found = shutil.which(exe)
        if found:
            candidates.append(found)
    pyenv_root = os.environ.get("PYENV_ROOT", str(Path.home() / ".pyenv"))
    candidates += sorted(
        glob.glob(f"{pyenv_root}/versions/{version[0]}.{version[1]}*/bin/{name}"), reverse=True
    )
    candidates += [f"/usr/bin/{name}", f"/usr/local/bin/{name}"]
    for exe in candidates:
        if python_version(exe) == version:
            return exe
    return None


def venv_state(env: Env) -> str | None:
    """None if the venv is complete, else a short reason why it needs work."""
    if not env.bin_python.exists():
        return "missing"
    if python_version(env.bin_python) != env.python:
        return "wrong python"
    prefix = env.bpy_spec.rstrip("*")
    probe = (
        "import importlib, importlib.metadata as m, sys\n"
        f"assert m.version('bpy').startswith({prefix!r}), m.version('bpy')\n"
        f"for mod in {[i for i in IMPORTS if i != 'bpy']!r}: importlib.import_module(mod)\n"
        "import importlib.util\n"
        f"found = [m for m in {ABSENT!r} if importlib.util.find_spec(m)]\n"
        "assert not found, f'importable, would mask the zip: {found}'\n"
    )
    out = subprocess.run([str(env.bin_python), "-P", "-c", probe], capture_output=True,
                         text=True, cwd=env.path)
    if out.returncode != 0:
        return "incomplete (" + (out.stderr.strip().splitlines() or ["?"])[-1] + ")"
    wrong, extra = lock.drift(env.bin_python, lock.lock_named(env.lock_name))
    if wrong or extra:
        return f"not as {env.lock_path.name} says (needs {wrong or '-'}; beyond it {extra or '-'})"
    return None


def du(path: Path) -> str:
    total = sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink())
    return f"{total / 1e6:.0f} MB"


def ensure(env: Env, force: bool) -> str:
    """Create or complete one venv. Returns a one-line status for the summary."""
    say(f"--- {env.dirname}: python {env.python[0]}.{env.python[1]} + bpy=={env.bpy_spec}")
    if not force:
        state = venv_state(env)
        if state is None:
            say(f"{env.dirname} is already complete, nothing to do")
            return f"ok (already there, {du(env.path)})"
        say(f"{env.dirname}: {state}")
    interpreter = find_python(env.python)
    if interpreter is None:
        say(f"python{env.python[0]}.{env.python[1]} not found: SKIPPING {env.dirname}")
        return f"skipped (no python{env.python[0]}.{env.python[1]})"
    say(f"using interpreter {interpreter}")
    start = time.monotonic()
    if env.path.exists() and (force or python_version(env.bin_python) != env.python):
        say(f"removing {env.path}")
        shutil.rmtree(env.path)
    if not env.bin_python.exists():
        run([interpreter, "-m", "venv", env.path])
    try:  # exactly the lock: what an earlier layout left (bump-blender, lark, pyserial) goes
        lock.sync(env.bin_python, lock.lock_named(env.lock_name))
    except lock.LockError as exc:
        return f"FAILED ({exc})"
    state = venv_state(env)
    if state is not None:
        say(f"{env.dirname} still {state}")
        return f"FAILED ({state})"
    took = time.monotonic() - start
    say(f"{env.dirname} ready in {took:.0f} s, {du(env.path)}")
    return f"ok (installed in {took:.0f} s, {du(env.path)})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("which", nargs="*", help="which venvs: 45 and/or 52 (default: all)")
    ap.add_argument("--force", action="store_true", help="delete and recreate the venvs")
    args = ap.parse_args(argv)
    unknown = set(args.which) - {e.key for e in ENVS}
    if unknown:
        ap.error(f"unknown venv(s) {sorted(unknown)}; choose from 45, 52")
    chosen = [e for e in ENVS if not args.which or e.key in args.which]
    results = {}
    for env in chosen:
        try:
            results[env.dirname] = ensure(env, args.force)
        except subprocess.CalledProcessError as exc:
            results[env.dirname] = f"FAILED (exit {exc.returncode})"
    say("summary:")
    for name, status in results.items():
        say(f"  {name}: {status}")
    return 1 if any(s.startswith("FAILED") for s in results.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
