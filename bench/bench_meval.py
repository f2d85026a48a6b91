#!/usr/bin/env python3
"""meval handler benchmark: the live frame-change update of a 10,000-vertex meval def.

The scene (generated): a 100 × 100 grid of vertices, every one with a ``$…$`` height (a wave
that moves with T), and its 99 × 99 quads, all in one meval def instanced once. It is imported
through ``bump_blender.blender.importer`` in real bpy, and the same frames are stepped with
``scene.frame_set`` twice in the same process:

* **with the handler**: the persistent frame-change handler re-evaluates the def from its
  compiled template and writes the coordinates in place (the topology holds);
* **baseline**: the same scene with the handler removed, so a frame change costs only what
  Blender does itself (the F-curves, the depsgraph).

Each is the median of several passes over the frames. Besides, the issue's baseline (issue 14):
numpy computing the same positions (the wave's formula on the grid's arrays) put into the mesh
with ``foreach_set("co")`` and ``update()``, per frame, against our ``update_root`` alone (the
handler's work: evaluate the def, build its mesh arrays, write them). Floor: at most 5× that
baseline and at most 10 ms a frame; goal 2×. Prints a table and writes
``bench/results/bench_meval.json`` (with the load average). Run it with a bpy venv:

    .venv-bpy45/bin/python bench/bench_meval.py [--side N] [--frames N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def grid_scene(side: int) -> str:
    """A side × side grid whose heights follow a travelling wave."""
    lines = ["def wave;", "  (meval"]
    for j in range(side):
        for i in range(side):
            lines.append(f"    v p{i}_{j} {i} {j} $sin(0.3*{i} + 6.283*T) * cos(0.2*{j})$;")
    for j in range(side - 1):
        for i in range(side - 1):
            lines.append(f"    f (p{i}_{j} p{i + 1}_{j} p{i + 1}_{j + 1} p{i}_{j + 1});")
    lines += ["  )", "end;", "i (wave);", ""]
    return "\n".join(lines)


def step(bpy, frames: list[int]) -> float:
    """Seconds per frame change over ``frames``."""
    scene = bpy.context.scene
    start = time.perf_counter()
    for f in frames:
        scene.frame_set(f)
    return (time.perf_counter() - start) / len(frames)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--side", type=int, default=100, help="grid side (side² vertices)")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--results", type=Path, default=ROOT / "bench" / "results" / "bench_meval.json")
    args = ap.parse_args()

    import bpy

    from bump_blender.blender import handlers, importer, live

    handlers.add()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "wave.ufo"
        path.write_text(grid_scene(args.side))
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        t0 = time.perf_counter()
        root = importer.import_ug(path, time_increment=1.0 / args.frames,
                                  frame_count=args.frames + 1)
        import_s = time.perf_counter() - t0
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    verts = len(obj.data.vertices)
    frames = list(range(2, args.frames + 2))
    step(bpy, frames[:3])  # warm: the scene is compiled on the first update

    with_handler = statistics.median(step(bpy, frames) for _ in range(args.passes))
    z_moves = obj.data.vertices[5].co.z
    handlers.remove()
    baseline = statistics.median(step(bpy, frames) for _ in range(args.passes))
    handlers.add()
    direct = []
    scene = bpy.context.scene
    for _ in range(args.passes):  # the update alone, without Blender's frame change
        t = time.perf_counter()
        for f in frames:
            live.update_root(root, f)
        direct.append((time.perf_counter() - t) / len(frames))
    update = statistics.median(direct)
    scene.frame_set(1)
    # the baseline: numpy computes the same positions, foreach_set + update put them in
    me = obj.data
    n = args.side
    ii, jj = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    ii, jj = ii.ravel(), jj.ravel()
    fps = scene.render.fps / scene.render.fps_base
    numpy_runs = []
    for _ in range(args.passes):
        t = time.perf_counter()
        for f in frames:
            T = (f - 1) / args.frames  # (the import's map: frame 1 is T = 0)
            co = np.column_stack([ii, jj, np.sin(0.3 * ii + 6.283 * T) * np.cos(0.2 * jj)])
            me.vertices.foreach_set("co", co.astype(np.float32).ravel())
            me.update()
        numpy_runs.append((time.perf_counter() - t) / len(frames))
    numpy_s = statistics.median(numpy_runs)
    live.update_root(root, frames[-1])
    ours_co = np.empty(3 * verts, dtype=np.float32)
    me.vertices.foreach_get("co", ours_co)
    del fps

    result = {
        "benchmark": "meval handler, in-place update of a grid def",
        "blender": bpy.app.version_string,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "vertices": verts,
        "faces": len(obj.data.polygons),
        "frames": len(frames),
        "import_seconds": round(import_s, 3),
        "frame_change_with_handler_ms": round(with_handler * 1e3, 2),
        "frame_change_baseline_ms": round(baseline * 1e3, 3),
        "handler_ms_per_frame": round((with_handler - baseline) * 1e3, 2),
        "update_alone_ms_per_frame": round(update * 1e3, 2),
        "ratio_with_vs_without": round(with_handler / baseline, 1) if baseline else None,
        "vertex_moved": bool(abs(z_moves) > 0),
        "numpy_foreach_set_update_ms": round(numpy_s * 1e3, 3),
        "ratio_update_over_numpy": round(update / numpy_s, 2),
        "update_alone_all_ms": [round(x * 1e3, 2) for x in direct],
        "numpy_all_ms": [round(x * 1e3, 3) for x in numpy_runs],
        "floor": "update_root at most 5x the numpy baseline and at most 10 ms",
        "floor_met": bool(update / numpy_s <= 5 and update <= 0.010),
        "goal_met": bool(update / numpy_s <= 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    out = args.results
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"meval def: {verts} vertices, {result['faces']} faces, {len(frames)} frames "
          f"(Blender {result['blender']})")
    print(f"  frame change with the handler  {result['frame_change_with_handler_ms']:8.2f} ms")
    print(f"  frame change without it        {result['frame_change_baseline_ms']:8.3f} ms")
    print(f"  handler per frame              {result['handler_ms_per_frame']:8.2f} ms")
    print(f"  update_root alone              {result['update_alone_ms_per_frame']:8.2f} ms")
    print(f"  ratio                          {result['ratio_with_vs_without']}×")
    print(f"  numpy + foreach_set + update   {result['numpy_foreach_set_update_ms']:8.2f} ms "
          f"(baseline)")
    print(f"  update_root / baseline         {result['ratio_update_over_numpy']}× (floor 5× and "
          f"10 ms: {'met' if result['floor_met'] else 'not met'})")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
