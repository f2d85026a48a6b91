"""What every benchmark in bench/ does alike: write its JSON, silence Blender's per-frame lines.

Imported by the benchmark scripts as ``bench_common`` (a script's own folder is on sys.path).
Standard library only.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path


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
