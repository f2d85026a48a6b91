#!/usr/bin/env python3
"""Import benchmark: the 10 MB mesh of 200,000 vertices and 200,000 triangles into Blender.

Our importer (``importer.import_ug``: parse, resolve, plan, then the bulk Blender build) against
Blender's own C++ OBJ importer (``bpy.ops.wm.obj_import``) reading the same mesh written as OBJ,
in the same bpy process, each best of 3 (the runs
alternate) and each run into a fresh empty scene. The mesh is
:func:`bench_parse.generate`'s (the parse benchmark's file, byte for byte); the OBJ holds the same
vertices and triangles in the same order (no normals, no UVs, no materials).

Prints a table and writes ``bench/results/bench_import.json``. Floor: at most 3× the OBJ
importer's time; goal 2× (issue 14). Above the floor (or with ``--profile``) it runs cProfile on
one import
and prints where the time goes.

    .venv-bpy45/bin/python bench/bench_import.py [--vertices N] [--faces N] [--repeat K] [--profile]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import bpy  # noqa: E402
from bench_common import write_results  # noqa: E402
from bench_parse import generate, mesh, profile  # noqa: E402

from bump_blender.blender import importer, meshes  # noqa: E402
from bump_blender.core.engine.compiled_scene import CompiledScene  # noqa: E402
from bump_blender.core.engine.execute import ExecPolicy  # noqa: E402
from bump_blender.core.plan import import_plan  # noqa: E402
from bump_blender.core.plan.options import ImportOptions  # noqa: E402
from bump_blender.core.ufo.parser import parse_file  # noqa: E402

FLOOR_RATIO = 3.0  # issue 14 (it was 8 before)
GOAL_RATIO = 2.0


def write_obj(path: Path, n_vertices: int, n_faces: int) -> int:
    """The same mesh as :func:`bench_parse.generate`, as OBJ (1-based indices)."""
    verts, tris = mesh(n_vertices, n_faces)
    lines = ["# bench_import: the bench_parse mesh as OBJ\n", "o mesh_200k\n"]
    lines += [f"v {x} {y} {z}\n" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris]
    text = "".join(lines)
    path.write_text(text, encoding="ascii")
    return len(text)


def empty_scene() -> None:
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def ours(path: Path) -> bpy.types.Object:
    return importer.import_ug(path)


def theirs(path: Path) -> set[str]:
    return bpy.ops.wm.obj_import(filepath=str(path))


def timed(fn) -> float:
    empty_scene()
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def prepare_only(path: Path) -> None:
    """The pure phase alone (parse, resolve, plan, mesh arrays; no bpy)."""
    import_plan.prepare(path, ImportOptions(), meshes.tessellate)


def core_only(path: Path) -> None:
    """What the core alone costs: parse and resolve (``CompiledScene``), as the importer calls
    it."""
    CompiledScene(parse_file(path), exec_policy=ExecPolicy.SKIP)


def best_of_all(k: int, ug: Path, obj: Path) -> dict[str, list[float]]:
    """k runs of each importer, of our pure phase alone and of the core alone, alternating, so
    that a change in the machine's load hits all of them."""
    runs: dict[str, list[float]] = {"ours": [], "obj": [], "prepare": [], "core": []}
    for _ in range(k):
        runs["ours"].append(timed(lambda: ours(ug)))
        runs["obj"].append(timed(lambda: theirs(obj)))
        runs["prepare"].append(timed(lambda: prepare_only(ug)))
        runs["core"].append(timed(lambda: core_only(ug)))
    return runs


def mesh_counts() -> tuple[int, int]:
    verts = sum(len(me.vertices) for me in bpy.data.meshes)
    polys = sum(len(me.polygons) for me in bpy.data.meshes)
    return verts, polys


def profile_import(path: Path, top: int = 30) -> str:
    empty_scene()
    return profile(lambda: ours(path), top)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=int, default=200_000)
    ap.add_argument("--faces", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="always print a cProfile of an import")
    ap.add_argument("--results", type=Path, default=HERE / "results" / "bench_import.json")
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench_import_") as tmp:
        ug = Path(tmp) / "mesh_200k.ufo"
        obj = Path(tmp) / "mesh_200k.obj"
        ug_size = generate(ug, args.vertices, args.faces)
        obj_size = write_obj(obj, args.vertices, args.faces)

        # warm-up (first operator call, first import of our modules' lazy parts)
        empty_scene()
        theirs(obj)
        obj_counts = mesh_counts()
        empty_scene()
        ours(ug)
        our_counts = mesh_counts()
        if our_counts != obj_counts or our_counts[1] != args.faces:
            print(f"mesh mismatch: ours {our_counts}, OBJ {obj_counts}", file=sys.stderr)
            return 2

        runs = best_of_all(args.repeat, ug, obj)
        our_all, obj_all = runs["ours"], runs["obj"]
        our_s, obj_s = min(our_all), min(obj_all)
        prepare_s, core_s = min(runs["prepare"]), min(runs["core"])
        ratio = our_s / obj_s
        profile = profile_import(ug) if args.profile or ratio > FLOOR_RATIO else None
    empty_scene()

    verdict = ("above the floor" if ratio > FLOOR_RATIO else
               "at or below the goal" if ratio <= GOAL_RATIO else
               "below the floor, above the goal")
    print(f"bench_import: {ug_size / 1e6:.2f} MB UFO / {obj_size / 1e6:.2f} MB OBJ, "
          f"{args.vertices:,} vertices, {args.faces:,} triangles; bpy {bpy.app.version_string}; "
          f"best of {args.repeat}, fresh empty scene each")
    print(f"{'importer':<32}{'seconds':>10}  all runs")
    print(f"{'import_ug (ours)':<32}{our_s:>10.3f}  {', '.join(f'{t:.3f}' for t in our_all)}")
    print(f"{'  prepare (pure phase) alone':<32}{prepare_s:>10.3f}  best of {args.repeat}")
    print(f"{'  core parse + resolve alone':<32}{core_s:>10.3f}  best of {args.repeat}")
    print(f"{'wm.obj_import (C++)':<32}{obj_s:>10.3f}  {', '.join(f'{t:.3f}' for t in obj_all)}")
    print(f"ratio {ratio:.2f}×; floor {FLOOR_RATIO:g}×, goal {GOAL_RATIO:g}×: {verdict}")
    if profile:
        print(profile)

    result = {
        "benchmark": "bench_import",
        "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "bpy": bpy.app.version_string,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "ufo_mb": round(ug_size / 1e6, 3),
        "obj_mb": round(obj_size / 1e6, 3),
        "vertices": args.vertices,
        "faces": args.faces,
        "repeat": args.repeat,
        "ours_s": our_s,
        "ours_all_s": our_all,
        "ours_prepare_s": prepare_s,
        "core_parse_resolve_s": core_s,
        "ours_minus_core_s": our_s - core_s,
        "obj_import_s": obj_s,
        "obj_import_all_s": obj_all,
        "ratio": ratio,
        "floor_ratio": FLOOR_RATIO,
        "goal_ratio": GOAL_RATIO,
        "verdict": verdict,
    }
    write_results(args.results, result)
    return 0 if ratio <= FLOOR_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
