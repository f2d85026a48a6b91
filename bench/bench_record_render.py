#!/usr/bin/env python3
"""Record hook against real renders: what recording each frame adds to rendering it.

Runs in a bpy venv (the bpy module), all in one process::

    .venv-bpy45/bin/python bench/bench_record_render.py [--frames N] [--repeat N]
        [--sizes 64x48,640x480] [--engine workbench|cycles] [--dir D]

The scene is tests/fixtures/render/moving_square.ufo (a red square sliding across), rendered
``--frames`` frames at each size of ``--sizes`` with the given engine, two ways:

* ``F12``: ``bpy.ops.render.render(animation=True)`` with the Output Properties ▸ Frame
  Recorder options (bump_blender.blender.record_panel) off, then on;
* ``bump-render``: ``bump_blender/cli/render.py``'s ``main`` without, then with ``--record``
  (it includes the import of the scene, as a run of the command does).

The recorder is tests/fixtures/recorder_sim.py on a pty acknowledging at once, so the hook's
cost is its own: two journal lines (one fsync'd), the command out and the answer back. The
variants are interleaved, ``--repeat`` times on fresh output directories (the journal would
make a rerun skip every frame), and the best run of each is kept. Besides the difference of the
wall times, the time spent inside ``Recorder.record`` is measured directly (summed over the
frames), which is the overhead without the noise of rendering. The journal goes to ``--dir``
(default a temporary directory under bench/results/, on the project's disk: fsync on tmpfs
would be free). Prints a table and writes ``bench/results/bench_record_render.json``.
The defaults take about 6 minutes on two busy cores (headless Workbench at 640x480 is software
OpenGL, about half a second a frame); ``--sizes 64x48`` takes seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))


import bench_record  # noqa: E402
from bench_common import quiet, require_bpy  # noqa: E402

bpy = require_bpy("bench_record_render")

from bump_blender import record  # noqa: E402
from bump_blender.blender import importer, record_panel  # noqa: E402
from bump_blender.cli import render  # noqa: E402

SQUARE = ROOT / "tests" / "fixtures" / "render" / "moving_square.ufo"
RESULTS = HERE / "results" / "bench_record_render.json"
ENGINES = {"workbench": "BLENDER_WORKBENCH", "cycles": "CYCLES"}


def start_simulator(log: Path) -> tuple[subprocess.Popen[str], str]:
    """The simulated recorder, acknowledging every command at once; (process, tty name)."""
    return bench_record.start_simulator(log, "--then", "ack", timeout=20.0)


class HookClock:
    """Sums the time spent in Recorder.record (wrapped for the benchmark's run)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0
        self._original: Callable[..., bool] = record.Recorder.record

    def __enter__(self) -> HookClock:
        original, clock = self._original, self

        def timed(recorder: record.Recorder, frame: int, path: Any) -> bool:
            start = time.perf_counter()
            try:
                return original(recorder, frame, path)
            finally:
                clock.seconds += time.perf_counter() - start
                clock.calls += 1

        record.Recorder.record = timed  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        record.Recorder.record = self._original  # type: ignore[method-assign]

    def take(self) -> tuple[float, int]:
        seconds, calls = self.seconds, self.calls
        self.seconds, self.calls = 0.0, 0
        return seconds, calls




def f12_scene(frames: int, engine: str, width: int, height: int, samples: int) -> Any:
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    importer.import_ug(str(SQUARE), time_initial=0.0, time_increment=3.0 / frames,
                       frame_count=frames)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, frames
    scene.render.engine = ENGINES[engine]
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    if engine == "cycles":
        scene.cycles.samples = samples
        scene.cycles.device = "CPU"
    return scene


def run_f12(scene: Any, out: Path, tty: str | None) -> float:
    s = scene.bump_record
    s.enabled = tty is not None
    if tty is not None:
        s.url, s.send, s.ack, s.timeout = tty, "REC {frame}\\n", "OK\\n", 10.0
    scene.render.filepath = str(out) + os.sep + "frame_"
    start = time.perf_counter()
    with quiet():
        result = bpy.ops.render.render(animation=True)
    seconds = time.perf_counter() - start
    assert result == {"FINISHED"}, result
    return seconds


def run_cli(out: Path, frames: int, engine: str, size: str, samples: int,
            tty: str | None) -> float:
    argv = [str(SQUARE), "0", repr(3.0 / frames), str(frames), "-o", str(out), "--engine",
            engine, "--resolution", size, "--samples", str(samples), "--quiet"]
    if tty is not None:
        argv += ["--record", tty, "--record-send", "REC {frame}\\n", "--record-ack", "OK\\n",
                 "--record-timeout", "10"]
    start = time.perf_counter()
    with quiet():
        code = render.main(argv)
    seconds = time.perf_counter() - start
    assert code == 0, code
    return seconds


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--sizes", default="64x48,640x480", help="comma-separated WxH")
    p.add_argument("--engine", choices=sorted(ENGINES), default="workbench")
    p.add_argument("--samples", type=int, default=2, help="Cycles samples")
    p.add_argument("--dir", type=Path, default=HERE / "results",
                   help="where the temporary frame directories go (its file system matters)")
    args = p.parse_args(argv)
    sizes = [s.strip() for s in args.sizes.split(",") if s.strip()]

    os.environ.pop("BUMP_CONFIG", None)
    os.environ["XDG_CONFIG_HOME"] = tempfile.mkdtemp(prefix="bench_cfg_")  # no user bumprc
    record_panel.register()
    args.dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="bench_record_render_", dir=args.dir))
    sim, tty = start_simulator(work / "sim.jsonl")
    rows = []
    try:
        with HookClock() as clock:
            for size in sizes:
                width, height = (int(x) for x in size.split("x"))
                best: dict[tuple[str, bool], tuple[float, float]] = {}
                # warm up (first render of a size: GPU context, caches), not timed
                run_f12(f12_scene(2, args.engine, width, height, args.samples),
                        work / f"{size}_warmup", None)
                shutil.rmtree(work / f"{size}_warmup")
                clock.take()
                for rep in range(args.repeat):
                    for path_kind in ("F12", "bump-render"):
                        for hooked in (False, True):
                            out = work / f"{size}_{path_kind}_{int(hooked)}_{rep}"
                            sent_before = _sent(work)
                            if path_kind == "F12":
                                scene = f12_scene(args.frames, args.engine, width, height,
                                                  args.samples)
                                seconds = run_f12(scene, out, tty if hooked else None)
                            else:
                                seconds = run_cli(out, args.frames, args.engine, size,
                                                  args.samples, tty if hooked else None)
                            in_hook, calls = clock.take()
                            sent = _sent(work) - sent_before
                            assert len(list(out.glob("frame_*.png"))) == args.frames
                            assert sent == calls == (args.frames if hooked else 0), \
                                (path_kind, hooked, sent, calls)
                            key = (path_kind, hooked)
                            if key not in best or seconds < best[key][0]:
                                best[key] = (seconds, in_hook)
                            shutil.rmtree(out)
                for path_kind in ("F12", "bump-render"):
                    plain, _ = best[(path_kind, False)]
                    hooked_s, in_hook = best[(path_kind, True)]
                    n = args.frames
                    rows.append({
                        "path": path_kind,
                        "resolution": size,
                        "ms_per_frame_no_hook": 1000 * plain / n,
                        "ms_per_frame_hook": 1000 * hooked_s / n,
                        "overhead_ms_per_frame_wall": 1000 * (hooked_s - plain) / n,
                        "overhead_percent_wall": 100 * (hooked_s - plain) / plain,
                        "ms_per_frame_in_hook": 1000 * in_hook / n,
                        "in_hook_percent_of_render": 100 * in_hook / plain,
                        "ratio_hook_to_no_hook": hooked_s / plain,
                    })
    finally:
        sim.terminate()
        sim.wait(10)
        fstype = bench_record.filesystem_of(work.resolve())
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(os.environ["XDG_CONFIG_HOME"], ignore_errors=True)
        record_panel.unregister()

    result = {
        "benchmark": "bench_record_render",
        "frames": args.frames,
        "sizes": sizes,
        "repeat": args.repeat,
        "engine": args.engine,
        "samples": args.samples if args.engine == "cycles" else None,
        "recorder": "tests/fixtures/recorder_sim.py on a pty, immediate acknowledgement",
        "filesystem": fstype,
        "blender": bpy.app.version_string,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "results": rows,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=2) + "\n")

    print(f"{args.frames} frames, {args.engine}, best of {args.repeat}, Blender "
          f"{bpy.app.version_string}, journal on {fstype}")
    print(f"{'path':12} {'size':>8} {'ms/frame':>9} {'+hook':>9} {'+ms wall':>9} "
          f"{'+% wall':>8} {'ms in hook':>10} {'% of render':>11}")
    for r in rows:
        print(f"{r['path']:12} {r['resolution']:>8} {r['ms_per_frame_no_hook']:9.2f} "
              f"{r['ms_per_frame_hook']:9.2f} {r['overhead_ms_per_frame_wall']:9.2f} "
              f"{r['overhead_percent_wall']:8.1f} {r['ms_per_frame_in_hook']:10.3f} "
              f"{r['in_hook_percent_of_render']:11.2f}")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


def _sent(work: Path) -> int:
    log = work / "sim.jsonl"
    return len(log.read_text().splitlines()) if log.exists() else 0


if __name__ == "__main__":
    sys.exit(main())
