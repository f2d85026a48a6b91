"""The task a Dask worker runs for ``bump-render --workers/--scheduler``: render a few frames.

Standard library only, and sent to the workers *by value* (the client registers this module
with cloudpickle), so a worker needs neither this package importable under the client's name
nor ``bpy`` in its own process: the frames are rendered by a bpy process of their own, the
*renderer* (``cli/farm_worker.py``), which imports the scene once and then renders the frames
of every task of the same run that reaches this worker, with the same atomic write as
``bump-render``. The renderer is kept on the Dask worker (:func:`render_frames`), so a task
costs a line of JSON each way, not a bpy start and an import; it is stopped when the run ends
(:func:`release_renderers`, called by the client on every worker), when a task of another run
arrives, when it has had nothing to do for :data:`RENDERER_IDLE_S` seconds, and when the
worker dies (Linux: it is started from a thread of its own that lives as long as the worker,
with ``PR_SET_PDEATHSIG``, so it gets SIGKILL with the worker; its stdin closes too). Still a
process of its own: the worker never holds Blender, its handlers or its atexit hooks (bpy 4.5
as a module hangs at exit while handlers stay registered). A renderer found dead (killed,
crashed) is started again; one that dies in a task it was kept for is started again once for
that task, and one just started that fails makes the task fail (Dask retries it).

Which renderer a worker starts, first found:

1. ``$BUMP_FARM_RENDER`` on the worker, a command line (e.g. ``/opt/bpy/bin/python -m
   bump_blender.cli.farm_worker``) that speaks :mod:`.farm_worker`'s protocol on stdin/stdout;
2. ``python -m bump_blender.cli.farm_worker`` with the worker's own Python, when the project
   is installed there;
3. the command the client sent (how the client itself would start one: right on the client's
   machine and on machines laid out like it); first of all when the task runs in the client's
   own process (``--workers``), whose ``sys.path`` a fresh Python would not share.
"""

from __future__ import annotations

import collections
import concurrent.futures
import importlib.util
import json
import os
import queue
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time

RESULT_PREFIX = "bump-farm-result: "
RENDER_ENV = "BUMP_FARM_RENDER"
RENDERER_IDLE_S = 600.0  # a kept renderer with no task for this long exits by itself
START_TIMEOUT_S = 600.0  # a renderer's bpy start and the scene's import, at most
STOP_WAIT_S = 10.0  # a renderer asked to stop (its stdin closed) is killed after this
RUN_KEYS = ("infile", "initial", "increment", "number", "frame_start", "fps", "allow_exec",
            "engine", "resolution", "samples", "format", "output", "pattern", "quiet")
REGISTRY_ATTR = "_bump_farm_renderers"


def renderer_command(client_command: list[str], client_pid: int | None = None) -> list[str]:
    """The command that starts a renderer on this worker (see the module's docstring); in
    the client's own process (``--workers``: its workers are threads of it) the client's."""
    configured = os.environ.get(RENDER_ENV, "").strip()
    if configured:
        return shlex.split(configured)
    if client_pid == os.getpid() and client_command:
        return list(client_command)
    if importlib.util.find_spec("bump_blender") is not None:
        return [sys.executable, "-m", "bump_blender.cli.farm_worker"]
    if client_command and os.path.exists(client_command[0]):
        return list(client_command)
    raise RuntimeError(
        f"no renderer on {socket.gethostname()}: install the project and bpy into the "
        f"worker's Python, or set {RENDER_ENV} to a command that runs "
        f"bump_blender.cli.farm_worker with bpy")


def _die_with_parent():
    """A preexec function (Linux) that has the renderer SIGKILLed when the thread that
    started it ends (the spawner thread: the worker process's life), so a lost worker's
    frames are not still being written while they run again elsewhere; None where that
    cannot be had. libc's prctl is looked up here, in the worker: after the fork (a worker
    has threads) only the call itself is safe."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


class RendererLost(RuntimeError):
    """The renderer ended (or broke its protocol) before it answered."""


class Renderer:
    """One renderer process of one run: JSON lines to its stdin, answers on its stdout (a
    reader thread queues them), its stderr drained by another thread (the last lines kept
    for the message when it fails)."""

    def __init__(self, command: list[str], run: dict, spawner) -> None:
        self.run_key = run_key(run)
        self.answers: queue.Queue = queue.Queue()
        self.starting = False  # the run was sent, its answer not yet read (see begin)
        self.errors: collections.deque[str] = collections.deque(maxlen=40)
        label = f"bump-farm-run={run.get('run', '')}"  # shows in ps which run it serves
        self.proc = spawner.submit(
            subprocess.Popen, [*command, label], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=_die_with_parent()).result()
        for stream, sink in ((self.proc.stdout, self._answer_or_noise),
                             (self.proc.stderr, self.errors.append)):
            threading.Thread(target=_pump, args=(stream, sink), daemon=True).start()

    def _answer_or_noise(self, line: str | None) -> None:
        if line is None or line.startswith(RESULT_PREFIX):
            self.answers.put(line)
        else:
            self.errors.append(line)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def ask(self, message: dict, timeout: float | None) -> dict:
        """Send one message; its answer (RendererLost if the renderer ends first)."""
        self.send(message)
        return self.answer(timeout)

    def send(self, message: dict) -> None:
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write(json.dumps(message) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):
            raise RendererLost(self.why()) from None

    def answer(self, timeout: float | None) -> dict:
        try:
            line = self.answers.get(timeout=timeout)
        except queue.Empty:
            self.stop(wait=0)
            raise TimeoutError(f"the renderer took more than {timeout:g} s") from None
        if line is None:
            self.stop(wait=STOP_WAIT_S)
            raise RendererLost(self.why())
        return json.loads(line[len(RESULT_PREFIX):])

    def begin(self, spec: dict) -> Renderer:
        """Send the run (the renderer starts importing its scene); :meth:`ready` waits."""
        self.send({"run": {k: v for k, v in spec.items() if k not in ("frames", "command")}})
        self.starting = True
        return self

    def ready(self, spec: dict) -> None:
        """Wait until the scene is imported (RendererLost; RuntimeError: the scene's error)."""
        answer = self.answer(spec.get("start_timeout", START_TIMEOUT_S))
        self.starting = False
        if "error" in answer:
            self.stop()
            raise RuntimeError(answer["error"])

    def why(self) -> str:
        """The renderer's last words, or its exit status."""
        self.proc.poll()
        lines = [ln.strip() for ln in self.errors if ln and ln.strip()]
        return lines[-1] if lines else f"the renderer ended (exit status {self.proc.returncode})"

    def stop(self, wait: float = STOP_WAIT_S, background: bool = False) -> None:
        """Close its stdin (it exits between frames), then kill it if it is still there
        after ``wait`` seconds (waited for in a thread of its own with ``background``: the
        worker's event loop does not wait)."""
        try:
            if self.proc.stdin is not None:
                self.proc.stdin.close()
        except OSError:
            pass
        if background:
            threading.Thread(target=self._end, args=(wait,), daemon=True).start()
        else:
            self._end(wait)

    def _end(self, wait: float) -> None:
        try:
            self.proc.wait(wait)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _pump(stream, sink) -> None:
    """Every line of ``stream`` into ``sink``, then None (the stream ended)."""
    try:
        for line in stream:
            sink(line.rstrip("\n"))
    except (OSError, ValueError):
        pass
    sink(None)


def run_key(spec: dict) -> str:
    """What makes two tasks the same run (they may share a renderer)."""
    return json.dumps([spec.get("run"), *(spec.get(k) for k in RUN_KEYS)])


class Renderers:
    """A worker's kept renderer (one at a time: a worker runs one task at a time), the runs
    that have ended (a task of theirs still running stops its renderer when done) and the
    thread that starts renderers (see :func:`_die_with_parent`)."""

    def __init__(self) -> None:
        self.spawner = concurrent.futures.ThreadPoolExecutor(
            max_workers=1, thread_name_prefix="bump-farm-spawner")
        self.kept: Renderer | None = None
        self.ended: set[str] = set()
        self.lock = threading.Lock()

    def take(self, spec: dict) -> Renderer | None:
        """The renderer kept for this run, still alive (else None: any other one stopped)."""
        with self.lock:
            kept, self.kept = self.kept, None
        if kept is not None and kept.run_key == run_key(spec) and kept.alive():
            return kept
        if kept is not None:
            kept.stop()
        return None

    def keep(self, renderer: Renderer, spec: dict) -> None:
        """Keep ``renderer`` for the run's next task, unless the run has ended."""
        with self.lock:
            unwanted: Renderer | None = renderer
            if spec.get("run") not in self.ended:
                unwanted, self.kept = self.kept, renderer
        if unwanted is not None:
            unwanted.stop()

    def release(self, run: str | None) -> int:
        """The run ``run`` has ended (None: any run): stop its renderer; how many stopped."""
        with self.lock:
            if run is not None:
                self.ended.add(run)
            kept = self.kept
            if kept is None or (run is not None and json.loads(kept.run_key)[0] != run):
                return 0
            self.kept = None
        kept.stop(background=True)
        return 1


def _registry() -> Renderers | None:
    """This worker's :class:`Renderers` (made on its first task), None outside a Dask worker
    (then each task starts and stops a renderer of its own)."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    registry = getattr(worker, REGISTRY_ATTR, None)
    if registry is None:
        registry = Renderers()
        setattr(worker, REGISTRY_ATTR, registry)
    return registry


def starting_renderer(spec: dict, spawner) -> Renderer:
    """A new renderer for the run of ``spec``, importing its scene (not waited for)."""
    command = renderer_command(spec.get("command") or [], spec.get("client_pid"))
    return Renderer(command, spec, spawner).begin(spec)


def _start(spec: dict, registry: Renderers | None) -> Renderer:
    """A new renderer for the run of ``spec``, its scene imported (RuntimeError if not)."""
    spawner = registry.spawner if registry is not None else _one_shot_spawner()
    renderer = starting_renderer(spec, spawner)
    try:
        renderer.ready(spec)
    except RendererLost as e:
        raise RuntimeError(f"the renderer could not start: {e}") from None
    return renderer


def _one_shot_spawner():
    return concurrent.futures.ThreadPoolExecutor(max_workers=1)


def render_frames(spec: dict) -> dict:
    """Render ``spec["frames"]`` with this worker's renderer of the run (started if there is
    none, or it was lost); returns what it did.

    The result: ``frames`` (rendered now), ``kept`` (already whole: another attempt of this
    task wrote them before its worker was lost), ``again`` (rendered, but whole by then, so
    not written), ``host``, ``pid``, ``started`` (renderers this task started: 0 when it
    found the run's renderer alive), ``startup`` (seconds of it until a started renderer had
    imported the scene), ``seconds`` (the renderer's time on the frames, plus ``startup``)
    and ``wall`` (this task's, from its start). Raises RuntimeError (a builtin: it travels
    back to the client as it is) if the renderer fails, so that Dask runs the task again
    (``retries``) or reports it.
    """
    start = time.monotonic()
    first, last = spec["frames"][0], spec["frames"][-1]
    try:
        result = _on_renderer(spec, _registry())
    except (RuntimeError, TimeoutError) as e:
        raise RuntimeError(f"frames {first}–{last} on {socket.gethostname()}: {e}") from None
    result.update(host=socket.gethostname(), pid=os.getpid(), wall=time.monotonic() - start)
    return result


def _on_renderer(spec: dict, registry: Renderers | None) -> dict:
    """The task's frames through the run's kept renderer or, when there is none or it is
    lost meanwhile, a started one; the renderer is kept again for the run's next task (or
    stopped, outside a Dask worker)."""
    renderer = registry.take(spec) if registry is not None else None
    message = {"frames": spec["frames"]}
    result = None
    started, startup, began = 0, 0.0, time.monotonic()
    if renderer is not None:
        try:
            if renderer.starting:  # started ahead of the run's tasks (--workers): it is ours
                started = 1
                renderer.ready(spec)
                startup = time.monotonic() - began
            result = renderer.ask(message, timeout=spec.get("timeout"))
        except RendererLost:  # killed between tasks or in this one: start one again
            renderer = None
    if renderer is None:
        began = time.monotonic()
        renderer = _start(spec, registry)
        started, startup = started + 1, startup + time.monotonic() - began
    if result is None:
        try:
            result = renderer.ask(message, timeout=spec.get("timeout"))
        except RendererLost as e:
            raise RuntimeError(str(e)) from None
    if "error" in result:
        renderer.stop()
        raise RuntimeError(result["error"])
    if registry is not None:
        registry.keep(renderer, spec)
    else:
        renderer.stop()
    result.update(started=started, startup=startup, seconds=result["seconds"] + startup)
    return result


def release_renderers(run: str | None = None, dask_worker=None) -> int:
    """The run ``run`` has ended: stop this worker's renderer of it (of any run when None);
    how many stopped. The client calls it on every worker (``Client.run``)."""
    registry = getattr(dask_worker, REGISTRY_ATTR, None) if dask_worker is not None else None
    return registry.release(run) if registry is not None else 0
