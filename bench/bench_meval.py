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

Each is the median of several passes over the frames. Prints a table, the handler's time per
frame and the ratio, and writes ``bench/results/bench_meval.json``.  Run it with a bpy venv:

    .venv-bpy45/bin/python bench/bench_meval.py [--side N] [--frames N]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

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
    }
    out = ROOT / "bench" / "results" / "bench_meval.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"meval def: {verts} vertices, {result['faces']} faces, {len(frames)} frames "
          f"(Blender {result['blender']})")
    print(f"  frame change with the handler  {result['frame_change_with_handler_ms']:8.2f} ms")
    print(f"  frame change without it        {result['frame_change_baseline_ms']:8.3f} ms")
    print(f"  handler per frame              {result['handler_ms_per_frame']:8.2f} ms")
    print(f"  update_root alone              {result['update_alone_ms_per_frame']:8.2f} ms")
    print(f"  ratio                          {result['ratio_with_vs_without']}×")
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
