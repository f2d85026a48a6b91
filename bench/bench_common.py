"""What the benchmarks in bench/ do alike: write their JSON, silence Blender's per-frame lines,
need bpy, run the statement-at-a-time frame writer.

Imported by the benchmark scripts as ``bench_common`` (a script's own folder is on sys.path,
the checkout too). Standard library only at import; the package and bpy only when asked for.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def write_results(path: Path, result: dict) -> None:
    """``result`` as indented JSON at ``path`` (its folder made if needed), and say so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {path}")


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """File descriptors 1 and 2 (Blender's C code prints "Saved: …" there, bump-render its
    progress) go to /dev/null for the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def require_bpy(bench: str) -> Any:
    """The bpy module, or the exit a run without it gets (which venvs have it)."""
    try:
        import bpy
    except ImportError:
        raise SystemExit(f"{bench} needs the bpy module: run it with .venv-bpy45/bin/python "
                         "or .venv-bpy52/bin/python") from None
    return bpy


def slow_write(frame: Any) -> str:
    """``frame`` by the statement-at-a-time writer (the reference the vectorised one is tested
    against)."""
    from bump_blender.core.engine import frame_writer

    frame_writer._FAST_WRITER = False
    try:
        return frame_writer.write_frame(frame)
    finally:
        frame_writer._FAST_WRITER = True
