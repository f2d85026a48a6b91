"""The renderer of a farm run (``bump-render --workers/--scheduler``): a bpy process that a
Dask worker keeps across the tasks of one run.

:mod:`.farm_task` starts it and talks to it in JSON lines. The first line on stdin is
``{"run": {...}}``: the scene and its times (``infile``, ``initial``, ``increment``,
``number``, ``frame_start``, ``fps``, ``allow_exec``), the render settings (``engine``,
``resolution``, ``samples``, ``format``) and where the frames go (``output``, ``pattern``).
It imports the scene, exactly as ``bump-render`` does, and answers. Every further line is a
task, ``{"frames": [...]}``: it renders those frames with the same atomic write
(:func:`.render._render_frame`), through a temporary name of its own, so that two attempts of
a task (a worker lost, the task run again elsewhere) never write into each other's file; a
frame already whole is not rendered again. It never touches the run manifest: the client adds
the frames it reports. Each answer is one line on stdout, ``bump-farm-result: {json}`` (Blender's
own output, which its C code writes to file descriptor 1, goes to /dev/null): for the run
``{"startup": s}`` or ``{"error": message}``; for a task the frames it rendered, those it found
whole and left alone (``kept``), those it rendered but found whole when done, so did not write
(``again``: another attempt of the task was faster), and its time (``seconds``), or
``{"error": message}`` when a frame could not be written. It exits when its stdin ends, after
:data:`.farm_task.RENDERER_IDLE_S` seconds without a line, or after an error. Arguments
``bump-farm-run=…`` are a label for ``ps`` and are ignored. Exit status: 0, 1 a frame could
not be written, 2 the scene is bad.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import sys
import time
from pathlib import Path

from .farm_task import RENDERER_IDLE_S, RESULT_PREFIX
from .quiet import quiet_blender


class _Lines:
    """Lines of a file descriptor, None at its end or after ``idle`` seconds without one
    (read unbuffered, so select() sees what is waiting)."""

    def __init__(self, fd: int, idle: float) -> None:
        self.fd, self.idle, self.buffer = fd, idle, b""

    def next(self) -> str | None:
        while b"\n" not in self.buffer:
            ready, _, _ = select.select([self.fd], [], [], self.idle)
            chunk = os.read(self.fd, 1 << 16) if ready else b""
            if not chunk:
                return None
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return line.decode()


def main(argv: list[str] | None = None) -> int:
    start = time.monotonic()
    lines = _Lines(sys.stdin.fileno(), RENDERER_IDLE_S)
    sys.stdout.flush()
    answers = os.fdopen(os.dup(1), "w")  # the answers' own descriptor; fd 1 (where Blender's
    os.dup2(2, 1)  # C code writes) is stderr from here on, /dev/null while quiet
    first = lines.next()
    if first is None:
        return 0
    run = json.loads(first)["run"]
    with quiet_blender(run.get("quiet", True)):  # bpy itself may print when imported
        import bpy

        from . import render

        render._register_extension()
        problem = _import_scene(bpy, run)
        if problem:
            _answer(answers, {"error": problem})
            return 2
        _answer(answers, {"startup": time.monotonic() - start})
        while (line := lines.next()) is not None:
            result = _render_task(bpy, run, json.loads(line)["frames"])
            _answer(answers, result)
            if "error" in result:
                return 1
    return 0


def _answer(answers, message: dict) -> None:
    answers.write(RESULT_PREFIX + json.dumps(message) + "\n")
    answers.flush()


def _import_scene(bpy, run: dict) -> str | None:
    """Import the run's scene into an empty file and set up the render; the error, if any."""
    from ..blender import importer
    from ..core.errors import UfoError
    from . import render

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    try:
        importer.import_ug(run["infile"], time_initial=run["initial"],
                           time_increment=run["increment"], frame_count=run["number"],
                           frame_start=run["frame_start"], frame_rate="CUSTOM",
                           fps=run["fps"],
                           allow_exec=run["allow_exec"])
    except (UfoError, OSError, ValueError) as e:
        return str(e)
    width, height = run["resolution"]
    render._setup(bpy.context.scene, bpy, argparse.Namespace(**run), width, height)
    return None


def _render_task(bpy, run: dict, frames: list[int]) -> dict:
    """Render ``frames`` of the imported scene: what was rendered, kept, rendered again."""
    from . import frames as frame_files
    from . import render
    from .output import frame_path

    start = time.monotonic()
    done: dict[str, list[int]] = {"frames": [], "kept": [], "again": []}
    try:
        for frame in frames:
            path = frame_path(Path(run["output"]), frame, run["format"], run["pattern"])
            if frame_files.is_whole(path, run["format"]):
                done["kept"].append(frame)
                continue
            tmp = path.with_name(f".{path.stem}.part-{os.getpid()}{path.suffix}")
            wrote = render._render_frame(bpy, bpy.context.scene, frame, path, run["format"],
                                         None, tmp=tmp)
            done["frames" if wrote else "again"].append(frame)
    except frame_files.FrameWriteError as e:
        return {"error": f"bump-render: {e}"}
    return {**done, "seconds": time.monotonic() - start}


if __name__ == "__main__":
    sys.exit(main())
