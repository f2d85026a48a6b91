"""``bump-render --workers N`` / ``--scheduler tcp://HOST:PORT``: render the frames on Dask.

No ``bpy`` here, and ``distributed`` only when a farm run starts (``pip install
'bump-blender[farm]'``; the extension inside Blender never needs it). The client:

1. checks the scene (parsed, as bump-render's manifest needs it: a bad scene is one line,
   status 2) and reads the run manifest (``bump-render.json``, :mod:`.frames`): the frames it
   keeps are not rendered again; the files of the others are removed, so that a whole file in
   the folder is always one this run wrote;
2. splits the rest into tasks of ``--task-frames`` frames and submits them
   (:func:`.farm_task.render_frames`, sent by value: :func:`task_function`) to a local
   cluster (``--workers``: ``LocalCluster`` of N workers that are threads of this process,
   one task at a time each, on 127.0.0.1, no dashboard; their renderers are started first
   thing, :class:`_Warm`) or to the scheduler given; each worker keeps a renderer, a bpy
   process of its own (:mod:`.farm_worker`), that imports the scene once per run and renders
   the frames of every task it gets with bump-render's atomic write, skipping frames already
   whole (:mod:`.farm_task`);
3. as tasks finish, checks each of their frames whole and adds it to the manifest (only the
   client writes it), prints the progress and the time left, and sends the frames now ready to
   the recorder, in frame order (``--record``: :class:`.record.InOrder`).

A task that fails is run again up to ``--task-retries`` times; a lost worker's tasks run again
elsewhere (Dask reschedules them; the scheduler gives up on a task after it has killed
``distributed.scheduler.allowed-failures`` workers). Exit status as bump-render's: 0 done, 1
a frame, a worker or the recorder failed, 2 bad input, 130 Ctrl-C.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import logging
import math
import os
import re
import sys
import time
from pathlib import Path

__all__ = ["bad_farm_arguments", "chunks", "renderer_command", "run_farm", "task_function"]

_BOOT = ("import glob, importlib, os, sys; d = sys.argv[1]; "
         "sys.path[:0] = [os.path.dirname(d), *sorted(glob.glob(os.path.join(d, 'wheels', "
         "'*.whl')))]; sys.exit(importlib.import_module(os.path.basename(d) + "
         "'.cli.farm_worker').main(sys.argv[2:]))")


def bad_farm_arguments(args: argparse.Namespace) -> str | None:
    """What is wrong with the farm options (None: nothing)."""
    workers, scheduler = getattr(args, "workers", None), getattr(args, "scheduler", None)
    if workers is not None and scheduler:
        return "--workers and --scheduler exclude each other"
    if workers is not None and workers < 1:
        return f"--workers must be 1 or more, not {workers}"
    if scheduler and not re.fullmatch(r"(tcp|tls|inproc|ucx)://\S+", scheduler):
        return f"--scheduler must be an address like tcp://HOST:PORT, not {scheduler!r}"
    if getattr(args, "task_frames", 1) < 1:
        return f"--task-frames must be 1 or more, not {args.task_frames}"
    if getattr(args, "task_retries", 0) < 0:
        return f"--task-retries must be 0 or more, not {args.task_retries}"
    save = getattr(args, "save_blend", None)
    if save and (workers is not None or scheduler):
        return "--save-blend renders nothing: it excludes --workers and --scheduler"
    if save and not save.lower().endswith(".blend"):
        return f"--save-blend must name a .blend file, not {save!r}"
    if save and (args.video or args.record):
        return "--save-blend renders nothing: it excludes --video and --record"
    return None


def chunks(frames: list[int], size: int) -> list[list[int]]:
    """``frames`` in runs of ``size`` (the last may be shorter)."""
    return [frames[i:i + size] for i in range(0, len(frames), size)]


def renderer_command() -> list[str]:
    """How this machine starts :mod:`.farm_worker` of this very package in a fresh process:
    this Python, ``-P``, the package's folder (and its bundled wheels, for the extension as
    installed from its zip) first on sys.path, the package imported as a top-level one."""
    package_dir = Path(__file__).resolve().parents[1]
    return [sys.executable, "-P", "-c", _BOOT, str(package_dir)]


def task_function(name: str = "render_frames"):
    """:func:`.farm_task.render_frames` (or another function of that module, e.g.
    ``release_renderers``), made so that it travels to the workers by value: its module's
    source run in a namespace of its own named ``__main__``, which Dask's pickling sends whole
    (with the helpers it calls) instead of by a module name that a worker may not have (the
    extension's ``bl_ext.<repo>.bump_blender``)."""
    from . import farm_task

    path = Path(farm_task.__file__)
    namespace = {"__name__": "__main__", "__file__": str(path)}
    exec(compile(path.read_text(encoding="utf-8"), str(path), "exec"), namespace)
    return namespace[name]


def _say(args: argparse.Namespace, message: str) -> None:
    if not args.quiet:
        print(f"bump-render: {message}", file=sys.stderr, flush=True)


def run_farm(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("distributed") is None:  # imported once renderers start
        print("bump-render: --workers and --scheduler need Dask's distributed package: "
              "pip install 'bump-blender[farm]'", file=sys.stderr)
        return 2
    from . import frames as frame_files
    from .output import split_output

    width, height = (int(x) for x in str(args.resolution).lower().split("x"))
    output, pattern = split_output(args.output)
    problem = frame_files.unwritable(output)
    if problem:
        print(f"bump-render: -o {args.output}: {problem}", file=sys.stderr)
        return 2
    token = f"{time.time_ns():x}-{os.getpid()}"
    spec = _run_spec(args, (width, height), output, pattern, token)
    tasks_at_most = math.ceil(args.number / args.task_frames)
    warm = _Warm(spec, min(args.workers, tasks_at_most) if not args.scheduler else 0)
    try:
        return _run_farm(args, spec, warm)
    finally:
        warm.discard()


def _run_spec(args: argparse.Namespace, size: tuple[int, int], output: Path, pattern: str,
              token: str) -> dict:
    """What every task of the run is given (its frames besides)."""
    return {"infile": str(Path(args.infile).resolve()), "initial": args.initial,
            "increment": args.increment, "number": args.number,
            "frame_start": args.frame_start, "fps": args.fps,
            "allow_exec": bool(args.allow_exec), "engine": args.engine,
            "resolution": list(size), "samples": args.samples,
            "format": args.format, "output": str(output.resolve()), "pattern": pattern,
            "quiet": True, "command": renderer_command(), "run": token,
            "client_pid": os.getpid()}


class _Warm:
    """``--workers N``: N renderers started at once, importing the scene while the client
    checks it, reads the manifest and starts its cluster, then handed to the cluster's
    workers (threads of this process) as the renderers they keep (:mod:`.farm_task`)."""

    def __init__(self, spec: dict, count: int) -> None:
        from . import farm_task

        self.registries = []
        for _ in range(count):
            registry = farm_task.Renderers()
            registry.kept = farm_task.starting_renderer(spec, registry.spawner)
            self.registries.append(registry)

    def hand_over(self, cluster) -> None:
        from . import farm_task

        workers = list(getattr(cluster, "workers", {}).values())
        for worker, registry in zip(workers, self.registries, strict=False):
            setattr(worker, farm_task.REGISTRY_ATTR, registry)
        self.registries = self.registries[len(workers):]

    def discard(self) -> None:
        """Kill the renderers no worker took (a bad scene, nothing to do, an error)."""
        for registry in self.registries:
            if registry.kept is not None:
                registry.kept.stop(wait=0)
        self.registries = []


def _run_farm(args: argparse.Namespace, spec: dict, warm: _Warm) -> int:
    import distributed

    from ..core.errors import UfoError
    from ..record import JOURNAL_NAME, RecordError
    from . import frames as frame_files
    from .output import frame_path, run_settings
    from .record import InOrder, recorder_for_render

    width, height = spec["resolution"]
    output, pattern, token = Path(spec["output"]), spec["pattern"], spec["run"]
    try:
        settings = run_settings(args, width, height)
    except (UfoError, OSError, ValueError) as e:
        print(str(e), file=sys.stderr)
        return 2
    frames = [args.frame_start + k for k in range(args.number)]
    paths = {f: frame_path(output, f, args.format, pattern) for f in frames}
    manifest = frame_files.Manifest.resume(output, settings)
    if args.overwrite:
        manifest.forget(frames)
    todo = [f for f in frames if not manifest.keeps(f, paths[f], args.format)]
    manifest.forget(todo)
    try:
        for f in todo:
            frame_files.discard(paths[f])
        _discard_parts(paths.values())
        manifest.save()
    except (OSError, frame_files.FrameWriteError) as e:
        why = e if isinstance(e, frame_files.FrameWriteError) else frame_files.why(output, e)
        print(f"bump-render: cannot prepare {output}: {why}", file=sys.stderr)
        return 1
    try:
        recorder = recorder_for_render(args, output / JOURNAL_NAME)
    except (RecordError, ValueError) as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 1
    order = InOrder(recorder, frames, paths.__getitem__, manifest.frames.__contains__)
    cluster = client = None
    try:
        if recorder is not None:
            order.advance()  # frames kept from an earlier run
        if not todo:
            _say(args, f"all {len(frames)} frames are there already")
            return 0
        cluster, client = _connect(distributed, args)
        if cluster is not None:
            warm.hand_over(cluster)
        tasks = chunks(todo, args.task_frames)
        task = task_function()
        futures = [client.submit(task, {**spec, "frames": part},
                                 key=f"bump-frames-{part[0]}-{part[-1]}-{token}",
                                 retries=args.task_retries, pure=False) for part in tasks]
        _say(args, f"{len(todo)} frames in {len(tasks)} tasks on "
                   f"{len(client.scheduler_info().get('workers', {}))} workers "
                   f"({len(frames) - len(todo)} kept)")
        start = time.monotonic()
        finished = 0
        counts = {"frames": 0, "kept": 0, "again": 0, "started": 0}
        overhead: list[float] = []  # per task: its wall time less the time spent rendering
        for future in distributed.as_completed(futures):
            try:
                result = future.result()
            except distributed.KilledWorker as e:
                raise _TaskFailed(f"a task killed every worker it ran on ({e})") from None
            except Exception as e:  # the task's own error, raised again here
                raise _TaskFailed(str(e).splitlines()[0] if str(e) else repr(e)) from None
            for key in ("frames", "kept", "again"):
                counts[key] += len(result.get(key, ()))
            counts["started"] += result.get("started", 1)
            overhead.append(result["wall"] - (result["seconds"] - result["startup"]))
            done = result["frames"] + result["kept"] + result.get("again", [])
            broken = [f for f in done if not frame_files.is_whole(paths[f], args.format)]
            if broken:
                raise _TaskFailed(f"frame {broken[0]}: reported written but "
                                  f"{paths[broken[0]].name} is not whole")
            for f in done:
                manifest.frames.add(f)
            manifest.save()
            finished += len(done)
            if recorder is not None:
                order.advance()
            elapsed = time.monotonic() - start
            left = elapsed / finished * (len(todo) - finished)
            _say(args, f"frames {min(done)}–{max(done)} on {result['host']} (worker pid "
                       f"{result['pid']}) ({finished}/{len(todo)}), {math.ceil(left):.0f} s "
                       f"left")
        _say(args, f"{len(todo)} frames: {counts['frames']} rendered, {counts['kept']} "
                   f"already whole (a lost worker's), {counts['again']} rendered again; "
                   f"{len(overhead)} tasks, {sum(overhead) / len(overhead):.2f} s overhead "
                   f"a task (Dask's, and the renderers' starts and the scene's import: "
                   f"{counts['started']} renderers started), "
                   f"{time.monotonic() - start:.1f} s in all")
    except _TaskFailed as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 1
    except _BadScheduler as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 2
    except (RecordError, frame_files.FrameWriteError) as e:
        print(f"bump-render: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        print(f"bump-render: {output}: {frame_files.why(output, e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("bump-render: interrupted; rerun to resume", file=sys.stderr)
        return 130
    finally:
        if client is not None:
            _release_renderers(client, token)
            client.close()
        if cluster is not None:
            cluster.close()
        if recorder is not None:
            recorder.close()
        _discard_parts(paths.values())
    if args.video:
        return _video(args, list(paths.values()), width, height)
    return 0


class _TaskFailed(Exception):
    pass


class _BadScheduler(Exception):
    pass


def _connect(distributed, args: argparse.Namespace):
    """(cluster or None, client)."""
    if args.scheduler:
        try:
            return None, distributed.Client(args.scheduler, timeout=15)
        except (OSError, TimeoutError, ValueError) as e:
            raise _BadScheduler(f"--scheduler {args.scheduler}: cannot connect ({e})") from None
    cluster = distributed.LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=False, protocol="tcp",
        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR,
        # the scheduler's HTTP server (health, metrics) on a free port of 127.0.0.1, not
        # :8787, which another cluster may hold (Dask then warns on stderr)
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    return cluster, distributed.Client(cluster)


def _release_renderers(client, token: str) -> None:
    """The run has ended: every worker stops the renderer it kept for it (a worker that
    cannot be reached stops it when a task of another run comes, when it has idled
    :data:`.farm_task.RENDERER_IDLE_S` seconds, or when it dies)."""
    try:
        client.run(task_function("release_renderers"), token, wait=True)
    except Exception:  # lost workers, a closing cluster: nothing to stop there
        pass


def _discard_parts(paths) -> None:
    """Temporary files of this run's frames left by tasks that were killed."""
    from . import frames as frame_files

    for path in paths:
        for part in path.parent.glob(f".{glob.escape(path.stem)}.part*{path.suffix}"):
            frame_files.discard(part)


def _video(args: argparse.Namespace, paths: list[Path], width: int, height: int) -> int:
    try:
        import bpy
    except ImportError:
        print("bump-render: --video needs Blender (the bpy module) on this machine; the "
              "frames are done", file=sys.stderr)
        return 1
    from .video import encode_video

    encode_video(bpy, paths, Path(args.video), args.fps, width, height)
    return 0
