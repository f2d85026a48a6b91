"""The task a Dask worker runs for ``bump-render --workers/--scheduler``: render a few frames.

Standard library only, and sent to the workers *by value* (the client registers this module
with cloudpickle), so a worker needs neither this package importable under the client's name
nor ``bpy`` in its own process: :func:`render_frames` starts a fresh bpy process for its
frames (``cli/farm_worker.py``), which imports the scene once, renders the frames with the
same atomic write as ``bump-render`` and exits. A fresh process per task means a long-lived
worker never holds Blender, its handlers or its atexit hooks between tasks (bpy 4.5 as a
module hangs at exit while handlers stay registered), and a worker that is killed takes its
renderer with it (Linux: the child gets SIGKILL when the worker dies).

Which renderer a worker starts, first found:

1. ``$BUMP_FARM_RENDER`` on the worker, a command line (e.g. ``/opt/bpy/bin/python -m
   bump_blender.cli.farm_worker``) to which the spec is given on stdin;
2. ``python -m bump_blender.cli.farm_worker`` with the worker's own Python, when the project
   is installed there;
3. the command the client sent (how the client itself would start one: right on the client's
   machine and on machines laid out like it).
"""

from __future__ import annotations

import importlib.util
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time

RESULT_PREFIX = "bump-farm-result: "
RENDER_ENV = "BUMP_FARM_RENDER"


def renderer_command(client_command: list[str]) -> list[str]:
    """The command that starts a renderer on this worker (see the module's docstring)."""
    configured = os.environ.get(RENDER_ENV, "").strip()
    if configured:
        return shlex.split(configured)
    if importlib.util.find_spec("bump_blender") is not None:
        return [sys.executable, "-m", "bump_blender.cli.farm_worker"]
    if client_command and os.path.exists(client_command[0]):
        return list(client_command)
    raise RuntimeError(
        f"no renderer on {socket.gethostname()}: install the project and bpy into the "
        f"worker's Python, or set {RENDER_ENV} to a command that runs "
        f"bump_blender.cli.farm_worker with bpy")


def _die_with_parent():
    """A preexec function (Linux) that has the renderer SIGKILLed when the worker process
    that started it dies, so a lost worker's frames are not still being written while they
    run again elsewhere; None where that cannot be had. libc's prctl is looked up here, in
    the worker: after the fork (a worker has threads) only the call itself is safe."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def render_frames(spec: dict) -> dict:
    """Render ``spec["frames"]`` in a fresh bpy process; returns what it did.

    The result: ``frames`` (rendered now), ``kept`` (already whole: another attempt of this
    task wrote them before its worker was lost), ``again`` (rendered, but whole by then, so
    not written), ``host``, ``pid``, ``startup`` (seconds until
    the scene was imported), ``seconds`` (the renderer's whole run) and ``wall`` (this task's,
    process start included). Raises RuntimeError (a builtin: it travels back to the client
    as it is) if the renderer fails, so that Dask runs the task again (``retries``) or reports it.
    """
    start = time.monotonic()
    command = renderer_command(spec.get("command") or [])
    first, last = spec["frames"][0], spec["frames"][-1]
    preexec = _die_with_parent()
    label = f"frames={first}-{last}"  # shows in ps which frames a renderer is on
    proc = subprocess.Popen([*command, label], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, preexec_fn=preexec)
    try:
        _, err = proc.communicate(json.dumps(spec), timeout=spec.get("timeout"))
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise RuntimeError(f"frames {first}–{last}: the renderer took more than "
                             f"{spec['timeout']:g} s") from None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    result = None
    for line in err.splitlines():
        if line.startswith(RESULT_PREFIX):
            result = json.loads(line[len(RESULT_PREFIX):])
    if proc.returncode != 0 or result is None:
        lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(RESULT_PREFIX)]
        why = lines[-1].strip() if lines else f"exit status {proc.returncode}"
        raise RuntimeError(f"frames {first}–{last} on {socket.gethostname()}: {why}")
    result.update(host=socket.gethostname(), pid=os.getpid(), wall=time.monotonic() - start)
    return result

