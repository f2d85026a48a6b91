"""``bump-render --quiet``: Blender's own output silenced, its real errors kept.

Blender's C code writes to the process's file descriptors, not to Python's ``sys.stdout``:
its tile logs and "Saved:" lines (and, on 5.2 with ``$OCIO`` set, a ``color_management |
Using OCIO=…`` line when bpy is imported) on descriptor 1, and the GPU probe's ``EGL Error
(0x3009): EGL_BAD_MATCH …`` lines on descriptor 2 when there is no display. With --quiet,
descriptor 1 goes to /dev/null; descriptor 2 goes through a pipe that drops the lines of
:data:`NOISE` and passes everything else on; Python's own ``sys.stderr`` (bump-render's
messages and warnings) writes straight to the real standard error.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import threading
from collections.abc import Iterator

__all__ = ["NOISE", "quiet_blender"]

# what Blender prints on stderr that says nothing to a user (a render that fails still says so)
NOISE = (re.compile(rb"EGL Error \(0x[0-9A-Fa-f]+\): EGL_[A-Z_]+: "),)
_JOIN_SECONDS = 5.0  # how long the end of the run waits for the last of Blender's stderr


@contextlib.contextmanager
def quiet_blender(quiet: bool) -> Iterator[None]:
    """With ``quiet``: Blender's stdout to /dev/null and its stderr filtered (module doc)."""
    if not quiet:
        yield
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved_out, saved_err = os.dup(1), os.dup(2)
    _point(1, os.open(os.devnull, os.O_WRONLY))
    read_end, write_end = os.pipe()
    _point(2, write_end)
    forward = threading.Thread(target=_forward, args=(read_end, os.dup(saved_err)),
                               daemon=True)
    forward.start()
    python_err = sys.stderr
    sys.stderr = open(os.dup(saved_err), "w", buffering=1, encoding=python_err.encoding,
                      errors="backslashreplace")
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.close()
        sys.stderr = python_err
        _point(1, saved_out)
        os.dup2(saved_err, 2)  # the pipe's last write end closes: the forwarder sees its end
        forward.join(_JOIN_SECONDS)
        os.close(saved_err)


def _point(fd: int, to: int) -> None:
    """Make descriptor ``fd`` a copy of ``to``, and close ``to``."""
    os.dup2(to, fd)
    os.close(to)


def _forward(read_end: int, out: int) -> None:
    """Copy the pipe's lines to ``out``, less those of NOISE, until the pipe closes; then
    close both."""
    pending = b""
    with os.fdopen(out, "wb", buffering=0) as sink, contextlib.suppress(OSError):
        while chunk := os.read(read_end, 65536):
            *lines, pending = (pending + chunk).split(b"\n")
            sink.write(b"".join(line + b"\n" for line in lines if not is_noise(line)))
        if pending and not is_noise(pending):
            sink.write(pending)
    os.close(read_end)


def is_noise(line: bytes) -> bool:
    """Whether a line of Blender's stderr is one --quiet drops."""
    return any(pattern.match(line) for pattern in NOISE)
