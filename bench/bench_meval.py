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

Besides, the issue's baseline (issue 14): numpy computing the same positions (the wave's
formula on the grid's arrays) put into the mesh with ``foreach_set("co")`` and ``update()``,
per frame, against our ``update_root`` alone (the handler's work: read the scene's text, which
is how it notices an edit of it, evaluate the def, build its mesh arrays, check the mesh still
holds what it wrote, write them). Floor: at most 5× that baseline and at most 10 ms a frame;
goal 2×. The same baseline written through the ``position`` attribute (as our update writes)
and the text read alone are printed too. Each pass measures each over all the frames in turn,
the passes alternate, and each measure takes its best pass, by the clock and by this thread's
CPU time (which the other processes on the machine do not inflate). Prints a table and
writes ``bench/results/bench_meval.json`` (with the load average). Run it with a bpy venv:

    .venv-bpy45/bin/python bench/bench_meval.py [--side N] [--frames N] [--profile]

The extension is registered as Blender enables it and unregistered at the end, whatever
happens: bpy as a module does not exit while a Python handler stays registered.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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


def updates(live, root, frames: list[int]) -> float:
    """Seconds per ``update_root`` (the handler's work alone) over ``frames``."""
    start = time.perf_counter()
    for f in frames:
        live.update_root(root, f)
    return (time.perf_counter() - start) / len(frames)


class NumpyBaseline:
    """The issue's baseline: numpy computes the wave's positions (its formula on the grid's
    arrays), ``foreach_set`` puts them into a mesh, ``update()``; ``attribute=True`` writes
    them through the ``position`` attribute instead of ``vertices`` (as our update does). The
    mesh is a copy of the live one on an object of its own, so that our update finds its mesh
    as it left it."""

    def __init__(self, bpy, obj, side: int, frame_count: int):
        ii, jj = np.meshgrid(np.arange(side, dtype=float), np.arange(side, dtype=float))
        self.ii, self.jj, self.frame_count = ii.ravel(), jj.ravel(), frame_count
        self.me = obj.data.copy()
        other = bpy.data.objects.new("numpy baseline", self.me)
        bpy.context.scene.collection.objects.link(other)

    def frame(self, f: int, attribute: bool = False) -> None:
        T = (f - 1) / self.frame_count  # (the import's map: frame 1 is T = 0)
        co = np.column_stack([self.ii, self.jj,
                              np.sin(0.3 * self.ii + 6.283 * T) * np.cos(0.2 * self.jj)])
        flat = co.astype(np.float32).ravel()
        if attribute:
            self.me.attributes["position"].data.foreach_set("vector", flat)
        else:
            self.me.vertices.foreach_set("co", flat)
        self.me.update()


def blocks(bpy, live, root, numpy: NumpyBaseline, frames: list[int]
           ) -> dict[str, tuple[float, float]]:
    """(wall, this thread's CPU) seconds per frame of our update, the two baselines and the
    text read, each over all the frames in turn."""
    txt = bpy.data.texts[root["bump_scene_text"]]
    steps = {"update": lambda f: live.update_root(root, f), "numpy": numpy.frame,
             "numpy_attribute": lambda f: numpy.frame(f, attribute=True),
             "text": lambda f: txt.as_string()}
    out = {}
    for name, run in steps.items():
        wall, cpu = time.perf_counter(), time.thread_time()
        for f in frames:
            run(f)
        out[name] = ((time.perf_counter() - wall) / len(frames),
                     (time.thread_time() - cpu) / len(frames))
    return out


def profile(live, root, frames: list[int]) -> None:
    """cProfile of ``update_root`` over the frames: the 25 costliest functions."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    for _ in range(5):
        updates(live, root, frames)
    prof.disable()
    pstats.Stats(prof).sort_stats("tottime").print_stats(25)


def measure(args) -> dict:
    """Import the grid, then time the handler, Blender's frame change without it, update_root
    alone and the numpy baselines, alternating, best of ``args.passes`` each."""
    import bpy

    from bump_blender.blender import handlers, importer, live

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "wave.ufo"
        path.write_text(grid_scene(args.side))
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        t0 = time.perf_counter()
        root = importer.import_ug(path, time_increment=1.0 / args.frames,
                                  frame_count=args.frames + 1)
        import_s = time.perf_counter() - t0
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    frames = list(range(2, args.frames + 2))
    step(bpy, frames[:3])  # warm: the scene is compiled on the first update
    z_moves = obj.data.vertices[5].co.z
    if args.profile:
        profile(live, root, frames)
    numpy = NumpyBaseline(bpy, obj, args.side, args.frames)
    runs: dict[str, list[float]] = {k: [] for k in ("handler", "blender", "update", "numpy",
                                                    "numpy_attribute", "text")}
    cpu_runs: dict[str, list[float]] = {k: [] for k in ("update", "numpy", "numpy_attribute",
                                                        "text")}
    for _ in range(args.passes):  # alternating, so that a change of load hits all alike
        runs["handler"].append(step(bpy, frames))
        handlers.remove()
        try:
            runs["blender"].append(step(bpy, frames))
        finally:
            handlers.add()
        for name, (wall, cpu) in blocks(bpy, live, root, numpy, frames).items():
            runs[name].append(wall)
            cpu_runs[name].append(cpu)
    live.update_root(root, frames[-1])
    best = {k: min(v) for k, v in runs.items()}
    update, numpy_s = best["update"], best["numpy"]
    return {
        "benchmark": "meval handler, in-place update of a grid def",
        "blender": bpy.app.version_string,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "vertices": len(obj.data.vertices),
        "faces": len(obj.data.polygons),
        "frames": len(frames),
        "passes": args.passes,
        "import_seconds": round(import_s, 3),
        "frame_change_with_handler_ms": round(best["handler"] * 1e3, 2),
        "frame_change_baseline_ms": round(best["blender"] * 1e3, 3),
        "handler_ms_per_frame": round((best["handler"] - best["blender"]) * 1e3, 2),
        "update_alone_ms_per_frame": round(update * 1e3, 2),
        "vertex_moved": bool(abs(z_moves - obj.data.vertices[5].co.z) > 0),
        "numpy_foreach_set_update_ms": round(numpy_s * 1e3, 3),
        "ratio_update_over_numpy": round(update / numpy_s, 2),
        "numpy_attribute_foreach_set_update_ms": round(best["numpy_attribute"] * 1e3, 3),
        "ratio_update_over_numpy_attribute": round(update / best["numpy_attribute"], 2),
        "text_bytes": len(bpy.data.texts[root["bump_scene_text"]].as_string()),
        "text_read_ms": round(best["text"] * 1e3, 3),
        "cpu_update_ms": round(min(cpu_runs["update"]) * 1e3, 3),
        "cpu_numpy_ms": round(min(cpu_runs["numpy"]) * 1e3, 3),
        "cpu_ratio_update_over_numpy": round(min(cpu_runs["update"]) / min(cpu_runs["numpy"]), 2),
        "cpu_ratio_update_over_numpy_attribute": round(
            min(cpu_runs["update"]) / min(cpu_runs["numpy_attribute"]), 2),
        "all_runs_ms": {k: [round(x * 1e3, 3) for x in v] for k, v in runs.items()},
        "floor": "update_root at most 5x the numpy baseline and at most 10 ms",
        "floor_met": bool(update / numpy_s <= 5 and update <= 0.010),
        "goal_met": bool(update / numpy_s <= 2),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }


def report(result: dict, out: Path) -> None:
    print(f"meval def: {result['vertices']} vertices, {result['faces']} faces, "
          f"{result['frames']} frames (Blender {result['blender']}, numpy {result['numpy']}, "
          f"best of {result['passes']}, load {result['load_average_1min']})")
    print(f"  frame change with the handler  {result['frame_change_with_handler_ms']:8.2f} ms")
    print(f"  frame change without it        {result['frame_change_baseline_ms']:8.3f} ms")
    print(f"  update_root alone              {result['update_alone_ms_per_frame']:8.2f} ms")
    print(f"  numpy + foreach_set + update   {result['numpy_foreach_set_update_ms']:8.2f} ms "
          f"(baseline)  ratio {result['ratio_update_over_numpy']}× (floor 5× and 10 ms: "
          f"{'met' if result['floor_met'] else 'not met'}; goal 2×: "
          f"{'met' if result['goal_met'] else 'not met'})")
    print(f"  the same through 'position'    "
          f"{result['numpy_attribute_foreach_set_update_ms']:8.2f} ms "
          f"ratio {result['ratio_update_over_numpy_attribute']}×")
    print(f"  by CPU time: ours {result['cpu_update_ms']:.2f} ms, baseline "
          f"{result['cpu_numpy_ms']:.2f} ms: {result['cpu_ratio_update_over_numpy']}× "
          f"({result['cpu_ratio_update_over_numpy_attribute']}× through 'position')")
    print(f"  of which the text read         {result['text_read_ms']:8.2f} ms "
          f"({result['text_bytes']:,} bytes)")
    print(f"wrote {out}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--side", type=int, default=100, help="grid side (side² vertices)")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--passes", type=int, default=7)
    ap.add_argument("--profile", action="store_true", help="print cProfile of update_root")
    ap.add_argument("--results", type=Path, default=ROOT / "bench" / "results" / "bench_meval.json")
    args = ap.parse_args()

    import bump_blender

    # the extension as Blender enables it, and disabled again whatever happens: bpy as a
    # module does not exit while a Python handler of it stays registered
    bump_blender.register()
    try:
        result = measure(args)
    finally:
        bump_blender.unregister()
    out = args.results
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    report(result, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
