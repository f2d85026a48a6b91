#!/usr/bin/env python3
"""The locks: every environment the README's commands make installs from one of these files.

    python3 tools/lock.py             # refresh every lock (keeps each pin its range still allows)
    python3 tools/lock.py --upgrade   # refresh to the newest releases the ranges allow
    python3 tools/lock.py --check     # do the locks agree with pyproject.toml? (tools/test_all.py)

``pyproject.toml`` declares ranges (what the library accepts); ``requirements/<env>.txt`` holds
exact versions and the sha256 of every file of each pinned version, transitive packages
included, in pip's ``--require-hashes`` format, so installing needs nothing but pip::

    python -m pip install --require-hashes --no-deps -r requirements/core.txt

One lock per environment (hashes differ by Python and platform; each is resolved for CPython
``python`` on linux x86_64, ``PLATFORM``; the files of other platforms are hashed too where the
release has them): ``core`` (``.venv``), ``bpy45`` and ``bpy52`` (the Blender test venvs,
tools/bpy_env.py), ``lowest`` (the lowest versions pyproject allows, for the short
lowest-versions run of tools/test_all.py) and ``lock-tool`` (uv itself). Each file's header keeps
the sha256 of the requirements it was resolved from (``inputs-sha256``): ``--check`` fails with
one message naming the stale lock when pyproject's lists (or an environment's own) changed.

The refresh resolves with ``uv pip compile`` (installed on demand, from ``requirements/
lock-tool.txt``, into the throwaway venv ``build/lock-tool/``): it resolves for a Python and a
platform other than its own, so all the locks are made on any machine. Standard library only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # before Python 3.11
    raise SystemExit(f"{__file__}: needs Python 3.11 or newer (tomllib)") from None

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = ROOT / "pyproject.toml"
LOCKS = ROOT / "requirements"
TOOL_VENV = ROOT / "build" / "lock-tool"
PLATFORM = "x86_64-manylinux_2_28"
REFRESH = "python3 tools/lock.py"
PIN = re.compile(r"^(?P<name>[A-Za-z0-9][A-Za-z0-9._-]*)==(?P<version>[^\s;\\]+)")
HASH = re.compile(r"--hash=sha256:(?P<digest>[0-9a-f]{64})")
STAMP = re.compile(r"^# inputs-sha256: (?P<digest>[0-9a-f]{64})$", re.M)
# the last header line: the sha256 of everything after it, so that a hand edit shows
BODY = re.compile(r"^# body-sha256: (?P<digest>[0-9a-f]{64})\n", re.M)
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*")
# the Blender test venvs (tools/bpy_env.py): lock name -> (CPython, bpy release)
BPY_ENVS = {"bpy45": ("3.11", "4.5.*"), "bpy52": ("3.13", "5.2.*")}


class LockError(Exception):
    """A venv that could not be brought to its lock."""


@dataclass(frozen=True)
class Lock:
    """One environment's lock: what it is resolved from, for which CPython."""

    name: str
    python: str  # "3.11"
    requirements: tuple[str, ...]
    lowest: bool = False  # uv's --resolution lowest-direct

    @property
    def path(self) -> Path:
        return LOCKS / f"{self.name}.txt"

    def inputs_digest(self) -> str:
        data = {"python": self.python, "platform": PLATFORM, "lowest": self.lowest,
                "requirements": list(self.requirements)}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class Pin:
    name: str  # normalised (PEP 503)
    version: str
    hashes: frozenset[str]


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_name(requirement: str) -> str:
    found = NAME.match(requirement.strip())
    if found is None:
        raise ValueError(f"not a requirement: {requirement!r}")
    return normalise(found.group())


def pyproject() -> dict:
    return tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))


def lowest_python(project: dict) -> str:
    """The Python ``requires-python`` starts at (">=3.11" -> "3.11")."""
    found = re.fullmatch(r">=\s*(\d+\.\d+)", project["project"]["requires-python"].strip())
    if found is None:
        raise SystemExit("pyproject.toml: requires-python must read '>=X.Y' (tools/lock.py)")
    return found.group(1)


def pinned_from(lock: str, names: list[str]) -> tuple[str, ...]:
    """``name==version`` for ``names`` as the lock named ``lock`` pins them (or the bare name
    while that lock does not exist yet: its refresh comes first)."""
    pins = read_pins(LOCKS / f"{lock}.txt") if (LOCKS / f"{lock}.txt").exists() else {}
    return tuple(f"{n}=={pins[normalise(n)].version}" if normalise(n) in pins else n
                 for n in names)


def bpy_lock(name: str, python: str, bpy: str, project: dict) -> Lock:
    """A Blender test venv: the bpy module, numpy as the project allows, the test runner and
    the farm's Dask; never the project's own lark and pyserial (the zip brings those)."""
    extras = project["project"]["optional-dependencies"]
    numpy = [r for r in project["project"]["dependencies"] if requirement_name(r) == "numpy"]
    runners = [r for r in extras["test"] if requirement_name(r) in ("pytest", "hypothesis")]
    return Lock(name, python, (f"bpy=={bpy}", *numpy, *runners, *extras["farm"], "pip"))


def all_locks() -> list[Lock]:
    """Every lock, in the order a refresh makes them (``lowest`` takes pins from ``core``)."""
    project = pyproject()
    deps = project["project"]["dependencies"]
    build = project["build-system"]["requires"]
    test = project["project"]["optional-dependencies"]["test"]
    python = lowest_python(project)
    tools = pinned_from("core", ["pytest", "hypothesis", *map(requirement_name, build), "pip"])
    return [
        Lock("lock-tool", python, ("uv",)),
        Lock("core", python, (*deps, *test, *build, "pip")),
        Lock("lowest", python, (*deps, *tools), lowest=True),
        *(bpy_lock(name, *spec, project) for name, spec in BPY_ENVS.items()),
    ]


def lock_named(name: str) -> Lock:
    return next(lock for lock in all_locks() if lock.name == name)


def read_pins(path: Path) -> dict[str, Pin]:
    """name -> Pin of a lock file (each ``name==version`` and the ``--hash`` lines after it)."""
    pins: dict[str, Pin] = {}
    current: tuple[str, str] | None = None
    hashes: set[str] = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        found = PIN.match(line)
        if found:
            if current:
                pins[current[0]] = Pin(*current, frozenset(hashes))
            current, hashes = (normalise(found["name"]), found["version"]), set()
        hashes.update(m["digest"] for m in HASH.finditer(line))
    if current:
        pins[current[0]] = Pin(*current, frozenset(hashes))
    return pins


def problem(lock: Lock) -> str | None:
    """Why ``lock``'s file disagrees with what it is resolved from, or None."""
    rel = f"{LOCKS.name}/{lock.path.name}"
    if not lock.path.exists():
        return f"{rel} is missing"
    text = lock.path.read_text(encoding="utf-8")
    stamp = STAMP.search(text)
    if stamp is None or stamp["digest"] != lock.inputs_digest():
        return f"{rel} was not locked from the requirements pyproject.toml now declares"
    body = BODY.search(text)
    if body is None or body["digest"] != sha256_text(text[body.end():]):
        return f"{rel} was edited by hand (it is not what tools/lock.py wrote)"
    pins = read_pins(lock.path)
    missing = [r for r in lock.requirements if requirement_name(r) not in pins]
    if missing:
        return f"{rel} pins none of {', '.join(missing)}"
    unhashed = sorted(p.name for p in pins.values() if not p.hashes)
    if unhashed:
        return f"{rel} has no hash for {', '.join(unhashed)}"
    return None


def check() -> str | None:
    """One message naming every stale lock and the command that refreshes them, or None."""
    problems = [p for p in map(problem, all_locks()) if p]
    if not problems:
        return None
    return ("the locks disagree with pyproject.toml: " + "; ".join(problems)
            + f". Refresh them with `{REFRESH}` (docs/locks.md) and commit requirements/.")


def installed(python: Path) -> dict[str, str]:
    """name -> version of every distribution in the venv of ``python``."""
    probe = ("import importlib.metadata as m, json\n"
             "print(json.dumps({d.metadata['Name']: d.version for d in m.distributions()}))")
    out = subprocess.run([str(python), "-P", "-c", probe], capture_output=True, text=True,
                         check=True)
    return {normalise(name): version for name, version in json.loads(out.stdout).items()}


def drift(python: Path, lock: Lock, keep: tuple[str, ...] = ()) -> tuple[list[str], list[str]]:
    """(pins the venv lacks or has at another version, packages it has beyond the lock and
    ``keep``)."""
    pins, have = read_pins(lock.path), installed(python)
    wrong = [f"{p.name}=={p.version}" for p in pins.values() if have.get(p.name) != p.version]
    extra = sorted(set(have) - set(pins) - {normalise(k) for k in keep})
    return wrong, extra


def sync(python: Path, lock: Lock, keep: tuple[str, ...] = ()) -> None:
    """Make the venv of ``python`` hold exactly ``lock`` (and ``keep``): install the pins by
    their hashes with pip alone, remove what the lock does not have."""
    wrong, extra = drift(python, lock, keep)
    pip: list[str | Path] = [python, "-m", "pip"]
    if wrong:
        run([*pip, "install", "-q", "--require-hashes", "--no-deps", "-r", lock.path])
    if extra:
        run([*pip, "uninstall", "-q", "-y", *extra])
    wrong, extra = drift(python, lock, keep)
    if wrong or extra:
        raise LockError(f"still differs from {lock.path.name}: {', '.join(wrong + extra)}")


def say(msg: str) -> None:
    print(f"[lock] {msg}", flush=True)


def run(cmd: list[str | Path]) -> None:
    say("$ " + " ".join(str(c) for c in cmd))
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT)


def uv() -> Path:
    """uv in the throwaway venv build/lock-tool/, exactly as its own lock says (the very first
    refresh, with no such lock yet, takes the newest uv)."""
    python, tool = TOOL_VENV / "bin" / "python", lock_named("lock-tool")
    if not python.exists():
        run([sys.executable, "-m", "venv", "--clear", TOOL_VENV])
    if tool.path.exists():
        sync(python, tool, keep=("pip", "setuptools"))
    elif not (TOOL_VENV / "bin" / "uv").exists():
        run([python, "-m", "pip", "install", "-q", "uv"])
    return TOOL_VENV / "bin" / "uv"


def sha256_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def header(lock: Lock, tool: str, body: str) -> str:
    lines = [
        f"# The lock of the {lock.name!r} environment: made by tools/lock.py with {tool}, for "
        f"CPython {lock.python} on {PLATFORM}",
        "# (the hashes cover every file of each pinned version). Do not edit; refresh with",
        f"# `{REFRESH}` (`--upgrade` for the newest releases). Resolved from:",
        *(f"#     {r}" for r in lock.requirements),
        f"# inputs-sha256: {lock.inputs_digest()}",
        f"# body-sha256: {sha256_text(body)}",
    ]
    return "\n".join(lines) + "\n"


def refresh(lock: Lock, upgrade: bool) -> None:
    """Resolve ``lock`` with uv into its file (under a header with its inputs' digest)."""
    exe = uv()
    work = ROOT / "build" / "lock"
    work.mkdir(parents=True, exist_ok=True)
    source = work / f"{lock.name}.in"
    source.write_text("\n".join(lock.requirements) + "\n", encoding="utf-8")
    out = work / f"{lock.name}.txt"
    if lock.path.exists() and not upgrade:
        out.write_text(lock.path.read_text(encoding="utf-8"), encoding="utf-8")  # preferences
    else:
        out.unlink(missing_ok=True)
    cmd: list[str | Path] = [exe, "pip", "compile", source.relative_to(ROOT), "--quiet",
                             "--generate-hashes", "--no-header", "--python-version",
                             lock.python, "--python-platform", PLATFORM, "--output-file", out]
    if lock.lowest:
        cmd += ["--resolution", "lowest-direct"]
    run(cmd)
    tool = subprocess.run([exe, "--version"], capture_output=True, text=True).stdout.strip()
    LOCKS.mkdir(exist_ok=True)
    body = out.read_text(encoding="utf-8")
    lock.path.write_text(header(lock, tool, body) + body, encoding="utf-8")
    say(f"wrote {lock.path.relative_to(ROOT)} ({len(read_pins(lock.path))} packages)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only check the locks, change nothing")
    ap.add_argument("--upgrade", action="store_true", help="newest releases, not kept pins")
    ap.add_argument("only", nargs="*", help="refresh only these locks (e.g. core bpy45)")
    args = ap.parse_args(argv)
    if args.check:
        message = check()
        print(message or "[lock] every lock agrees with pyproject.toml")
        return 2 if message else 0
    for lock in all_locks():  # in order: `lowest` reads the pins of the `core` just made
        if not args.only or lock.name in args.only:
            refresh(lock_named(lock.name), args.upgrade)
    return 0


if __name__ == "__main__":
    sys.exit(main())
