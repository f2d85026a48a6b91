"""Running a mexecute command: only when allowed, with a timeout and an output limit.

semantics §17: the command runs with ``/bin/sh -c`` (so ``~`` and ``$HOME`` expand, fixing the
report's BUGS entry), in the folder of the file that holds it, and only when the user allowed
it. A command that fails, times out or prints too much stops the run with a message naming
the statement, the frame and the command's stderr.
"""

from __future__ import annotations

import enum
import os
import re
import selectors
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
from typing import IO, cast

from ..errors import UfoError
from ..reading import FileReadError, read_capped
from ..ufo.model import Template
from .launchers import command_env
from .launchers import folder as launcher_folder


class ExecNotAllowed(UfoError):
    """A mexecute was reached but running commands was not allowed."""


class ExecPolicy(enum.Enum):
    """What a mexecute does when the scene reaches it: the one rule of ``bump``,
    ``bump-render`` and the import (semantics §17).

    Its command runs only when the user allowed commands (``--allow-exec``, the import's Allow
    mexecute): RUN. Otherwise SKIP: the statement gives no geometry, the run goes on, and it
    is listed once in ``CompiledScene.skipped_exec``, which every front end shows as
    :func:`skipped_warning` (``file:line:col: warning: …``). REFUSE is for a saved .blend that
    Blender does not trust (semantics §21): a located error, so the def keeps its last mesh
    and says why."""

    RUN = "run"  # run its command (the user allowed it, and Blender trusts the file)
    SKIP = "skip"  # contribute nothing, listed in skipped_exec (commands not allowed)
    REFUSE = "refuse"  # ExecNotAllowed, a located error (the .blend is not trusted)

    @classmethod
    def allowing(cls, allowed: bool) -> ExecPolicy:
        """RUN if the user allowed commands, else SKIP (with a warning)."""
        return cls.RUN if allowed else cls.SKIP


def skipped_warning(node: Template) -> str:
    """What is said of a mexecute skipped because commands were not allowed (ExecPolicy.SKIP),
    by bump, bump-render and the import alike."""
    filename, line, column = node.source.where(node.offset)
    return (f"{filename}:{line}:{column}: warning: mexecute not run, so it gives no geometry: "
            "shell commands run only when allowed (--allow-exec, or the import's Allow "
            "mexecute)")


# --- the project's own filters, in process -----------------------------------------------------
# name -> run(name, argv, stdin bytes, folder) -> its standard output, or None: not done here
# (filters/inprocess.py registers ugtrunc, ugstar and mkrobot; the core knows none of them)
_IN_PROCESS: dict[str, Callable[[str, list[str], bytes, str], str | None]] = {}
IN_PROCESS_ON = True  # (the tests compare the two ways)
_PLAIN_COMMAND = re.compile(r"[A-Za-z0-9_./+\-| \t]*")  # words, blanks and '|': nothing else
_CAT_MAX_BYTES = 4 << 20  # what cat may read for a filter run here (a bigger one: the shell)


def register_in_process(name: str, run: Callable[[str, list[str], bytes, str], str | None]
                        ) -> None:
    _IN_PROCESS[name] = run


def _pipeline(command: str) -> list[list[str]] | None:
    """The commands of ``command`` if it is exactly ``[cat FILE… |] filter args [| filter
    args]…`` of registered filters, in ``( )`` or not, with backslash-newlines: what /bin/sh
    would run the same way without quoting, expansion, redirection or globbing; else None."""
    text = command.replace("\\\n", "").strip(" \t\n")
    while text.startswith("(") and text.endswith(")"):  # a subshell: the same output
        text = text[1:-1].strip(" \t\n")
    if not text or not _PLAIN_COMMAND.fullmatch(text):
        return None
    stages = [seg.split() for seg in text.split("|")]
    if not all(stages):  # '||', or '|' with nothing on a side
        return None
    for k, words in enumerate(stages):
        if words[0] == "cat" and k == 0 and len(words) > 1 and len(stages) > 1:
            if any(w.startswith("-") for w in words[1:]):
                return None
        elif words[0] not in _IN_PROCESS:
            return None
    return stages


def _run_in_process(command: str, cwd: str | None, path: str) -> str | None:
    """The output of a pipeline of the project's filters run here, or None to use the shell
    (not such a pipeline, or a run that did not end cleanly: the shell says what happened).
    Each name must be what the shell would run: on the command's ``path``, the project's
    launcher of that filter (another program of the same name may come first), and the
    system's cat."""
    stages = _pipeline(command) if IN_PROCESS_ON and _IN_PROCESS else None
    if stages is None:
        return None
    for words in stages:
        found = shutil.which(words[0], path=path)
        if found is None:
            return None
        if words[0] == "cat":
            if os.path.dirname(os.path.realpath(found)) not in ("/bin", "/usr/bin"):
                return None
        elif found != os.path.join(launcher_folder(), words[0]):
            return None
    folder = cwd or os.getcwd()
    data = b""
    if stages[0][0] == "cat":
        parts = []
        for name in stages.pop(0)[1:]:
            try:
                part = read_capped(os.path.join(folder, name), _CAT_MAX_BYTES, regular=True)
            except (OSError, FileReadError):
                return None
            if part is None:
                return None
            parts.append(part)
        data = b"".join(parts)
        if len(data) > _CAT_MAX_BYTES:
            return None
    out = None
    for words in stages:
        out = _IN_PROCESS[words[0]](words[0], words[1:], data, folder)
        if out is None or not out.isascii():  # (a filter prints UTF-8; run_command reads bytes)
            return None
        data = out.encode("latin-1")
    return out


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
    # The project's own UG filters (ugtrunc, ugstar, mkrobot) are found first, with this
    # interpreter and this copy of the package, inside Blender too (launchers.py).
    env = command_env()
    when = f"T={T:g}" if frame is None else f"frame {frame}, T={T:g}"
    shown = " ".join(command.split())
    if len(shown) > 200:
        shown = shown[:197] + "..."
    started = time.monotonic()
    in_process = _run_in_process(command, cwd, env.get("PATH", ""))
    if in_process is not None:  # the shell's limits, and its messages
        if time.monotonic() - started > timeout:
            raise node.error(_timed_out(when, timeout, shown, "")) from None
        if len(in_process) > max_output:
            raise node.error(_printed_too_much(when, max_output, shown))
        return in_process, ""
    try:
        proc = subprocess.Popen(
            ["/bin/sh", "-c", command], cwd=cwd or None, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, env=env,
        )
    except OSError as e:
        raise node.error(f"mexecute ({when}) could not start /bin/sh: {e}") from None
    # Read both pipes, each up to a cap, until both close or the time is up, so neither a
    # chatty generator nor one that never stops can fill memory. When the shell ends, its whole
    # process group is killed: a background child (`(sleep 60) & cat cube`) neither outlives
    # the command nor keeps the pipes open past the timeout (the timeout bypass).
    out_buf, err_buf = bytearray(), bytearray()
    timed_out = _communicate(proc, out_buf, err_buf, max_output + 1, timeout)
    if timed_out:
        err = err_buf.decode("latin-1", "replace").strip()
        raise node.error(_timed_out(when, timeout, shown, err)) from None
    out = bytes(out_buf)
    stderr = err_buf.decode("latin-1", "replace").strip()
    if len(out) > max_output:
        raise node.error(_printed_too_much(when, max_output, shown))
    if proc.returncode != 0:
        detail = f"; stderr: {stderr[-2000:]}" if stderr else ""
        raise node.error(f"mexecute ({when}) failed with exit status {proc.returncode}: "
                         f"{shown}{detail}")
    return out.decode("latin-1"), stderr


def _timed_out(when: str, timeout: float, shown: str, stderr: str) -> str:
    detail = f"; stderr: {stderr[-2000:]}" if stderr else ""
    return f"mexecute ({when}) timed out after {timeout:g} s: {shown}{detail}"


def _printed_too_much(when: str, max_output: int, shown: str) -> str:
    return (f"mexecute ({when}) printed more than {max_output} bytes, the limit "
            f"(max_text_bytes): {shown}")


def _communicate(proc: subprocess.Popen[bytes], out_buf: bytearray, err_buf: bytearray,
                 out_cap: int, timeout: float) -> bool:
    """Read the command's output (stdout up to ``out_cap`` bytes, stderr's first 64 KiB) until
    both pipes close; kill the process group when the shell ends, when stdout passes its cap
    and at the deadline. Returns whether the deadline came first. The shell is reaped here."""
    deadline = time.monotonic() + timeout
    sel = selectors.DefaultSelector()
    assert proc.stdout is not None and proc.stderr is not None  # both pipes
    caps = {proc.stdout: (out_buf, out_cap), proc.stderr: (err_buf, 64 * 1024)}
    for pipe in caps:
        sel.register(pipe, selectors.EVENT_READ)
    group_killed = timed_out = False
    try:
        while sel.get_map():
            if not group_killed and _has_ended(proc):
                _kill_group(proc)  # what the shell left running in the background goes too
                group_killed = True
            left = deadline - time.monotonic()
            if left <= 0:
                timed_out = True
                break
            for key, _ in sel.select(min(left, 0.05)):
                buf, cap = caps[cast(IO[bytes], key.fileobj)]
                chunk = os.read(key.fd, 65536)
                if not chunk:
                    sel.unregister(key.fileobj)
                    continue
                if len(buf) < cap:
                    buf.extend(chunk[: cap - len(buf)])
                if len(buf) >= cap and buf is out_buf:
                    _kill_group(proc)  # enough: the output is over the limit whatever follows
                    group_killed = True
                    sel.unregister(key.fileobj)
    finally:
        sel.close()
        _kill_group(proc)  # before the shell is reaped, while its pid names the group
        for pipe in caps:
            pipe.close()
        proc.wait()
    return timed_out


def _has_ended(proc: subprocess.Popen[bytes]) -> bool:
    """Whether the shell has exited, without reaping it (so its process group id cannot be
    given to another process before the group is killed)."""
    try:
        info = os.waitid(os.P_PID, proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return True
    return info is not None


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the whole pipeline, background jobs included
    except (ProcessLookupError, PermissionError):
        pass  # the group is gone already
