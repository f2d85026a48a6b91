"""Running a mexecute command: only when allowed, with a timeout and an output limit.

semantics §17: the command runs with ``/bin/sh -c`` (so ``~`` and ``$HOME`` expand, fixing the
report's BUGS entry), in the folder of the file that holds it, and only when the user allowed
it. A command that fails, times out or prints too much stops the run with a message naming
the statement, the frame and the command's stderr.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading

from .errors import UfoError
from .launchers import command_env
from .model import Template


class ExecNotAllowed(UfoError):
    """A mexecute was reached but running commands was not allowed."""


def run_command(
    node: Template,
    command: str,
    *,
    T: float,
    cwd: str | None,
    timeout: float,
    max_output: int,
    frame: int | None = None,
) -> tuple[str, str]:
    """Run ``command``; return its standard output and (the end of) its standard error."""
    when = f"T={T:g}" if frame is None else f"frame {frame}, T={T:g}"
    shown = " ".join(command.split())
    if len(shown) > 200:
        shown = shown[:197] + "..."
    # The project's own UG filters (ugtrunc, ugstar, mkrobot) are found first, with this
    # interpreter and this copy of the package, inside Blender too (launchers.py).
    env = command_env()
    try:
        proc = subprocess.Popen(
            ["/bin/sh", "-c", command], cwd=cwd or None, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, env=env,
        )
    except OSError as e:
        raise node.error(f"mexecute ({when}) could not start /bin/sh: {e}") from None
    # Read both pipes in threads, each up to a cap, so neither a chatty generator nor one that
    # never stops can fill memory; the timeout covers the whole run.
    out_buf, err_buf = bytearray(), bytearray()
    readers = [
        threading.Thread(target=_drain, args=(proc.stdout, out_buf, max_output + 1, proc)),
        threading.Thread(target=_drain, args=(proc.stderr, err_buf, 64 * 1024, None)),
    ]
    for r in readers:
        r.start()
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill(proc)
        for r in readers:
            r.join()
        err = err_buf.decode("latin-1", "replace").strip()
        detail = f"; stderr: {err[-2000:]}" if err else ""
        raise node.error(f"mexecute ({when}) timed out after {timeout:g} s: {shown}"
                         f"{detail}") from None
    for r in readers:
        r.join()
    out = bytes(out_buf)
    stderr = err_buf.decode("latin-1", "replace").strip()
    if len(out) > max_output:
        raise node.error(f"mexecute ({when}) printed more than {max_output} bytes, the limit "
                         f"(max_text_bytes): {shown}")
    if proc.returncode != 0:
        detail = f"; stderr: {stderr[-2000:]}" if stderr else ""
        raise node.error(f"mexecute ({when}) failed with exit status {proc.returncode}: "
                         f"{shown}{detail}")
    return out.decode("latin-1"), stderr


def _drain(pipe, buf: bytearray, cap: int, proc: subprocess.Popen | None) -> None:
    while True:
        chunk = pipe.read1(65536) if hasattr(pipe, "read1") else pipe.read(65536)
        if not chunk:
            break
        if len(buf) < cap:
            buf.extend(chunk[: cap - len(buf)])
        if len(buf) >= cap and proc is not None:
            _kill(proc)  # enough: the output is over the limit whatever follows
            break
    pipe.close()


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole pipeline, not only the shell
    except OSError:
        proc.kill()
