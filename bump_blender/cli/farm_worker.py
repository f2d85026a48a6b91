"""The renderer of one farm task (``bump-render --workers/--scheduler``), in a fresh bpy process.

:mod:`.farm_task` starts it on a Dask worker and hands it the task on stdin, as JSON: the
scene and its times (``infile``, ``initial``, ``increment``, ``number``, ``frame_start``,
``fps``, ``allow_exec``), the render settings (``engine``, ``resolution``, ``samples``,
``format``), where the frames go (``output``, ``pattern``) and which to render (``frames``).
It imports the scene once, exactly as ``bump-render`` does, and renders those frames with the
same atomic write (:func:`.render._render_frame`), through a temporary name of its own, so
that two attempts of a task (a worker lost, the task run again elsewhere) never write into
each other's file; a frame already whole is not rendered again. It never touches the run
manifest: the client adds the frames it reports. Its last stderr line is
``bump-farm-result: {json}``: the frames it rendered, those it found whole and left alone
(``kept``), those it rendered but found whole when done, so did not write (``again``: another
attempt of the task was faster), and its times. Arguments ``frames=A-B`` are a label for
``ps`` and are ignored. Exit status: 0,
1 a frame could not be written, 2 the scene is bad.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from .farm_task import RESULT_PREFIX
from .quiet import quiet_blender


def main(argv: list[str] | None = None) -> int:
    start = time.monotonic()
    argv = sys.argv[1:] if argv is None else argv
    argv = [a for a in argv if not a.startswith("frames=")]  # a label for ps, nothing more
    spec = json.loads(Path(argv[0]).read_text() if argv else sys.stdin.read())
    import bpy

    from ..blender import importer
    from ..core.errors import UfoError
    from . import frames as frame_files
    from . import render
    from .output import frame_path

    ns = argparse.Namespace(**spec)
    width, height = spec["resolution"]
    output = Path(spec["output"])
    rendered: list[int] = []
    kept: list[int] = []
    again: list[int] = []  # rendered, but whole by the time it was done: not written
    with quiet_blender(spec.get("quiet", True)):
        render._register_extension()
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        scene = bpy.context.scene
        try:
            importer.import_ug(spec["infile"], time_initial=spec["initial"],
                               time_increment=spec["increment"], frame_count=spec["number"],
                               frame_start=spec["frame_start"], frame_rate="CUSTOM",
                               fps=spec["fps"],
                               allow_exec=spec["allow_exec"])
        except (UfoError, OSError, ValueError) as e:
            print(str(e), file=sys.stderr)
            return 2
        render._setup(scene, bpy, ns, width, height)
        startup = time.monotonic() - start
        try:
            for frame in spec["frames"]:
                path = frame_path(output, frame, spec["format"], spec["pattern"])
                if frame_files.is_whole(path, spec["format"]):
                    kept.append(frame)
                    continue
                tmp = path.with_name(f".{path.stem}.part-{os.getpid()}{path.suffix}")
                wrote = render._render_frame(bpy, scene, frame, path, spec["format"], None,
                                             tmp=tmp)
                (rendered if wrote else again).append(frame)
        except frame_files.FrameWriteError as e:
            print(f"bump-render: {e}", file=sys.stderr)
            return 1
    result = {"frames": rendered, "kept": kept, "again": again, "startup": startup,
              "seconds": time.monotonic() - start}
    print(RESULT_PREFIX + json.dumps(result), file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
