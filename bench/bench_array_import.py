#!/usr/bin/env python3
"""A 10,000-copy array into Blender: as objects, as Geometry Nodes instances, and against a
script that makes the same 10,000 objects (issue 21, item 3).

    .venv-bpy45/bin/python bench/bench_array_import.py [--copies N] [--rotated] [--repeat K]
        [--out F]

The file is ``def tri`` (one coloured triangle) and ``a row (tri red) N -tx 1.5`` (the issue's
shape: each copy one object), or with ``--rotated`` ``a row (tri red -ry 30) N -tx 1.5 -rz
0.01`` (each copy a chain of three objects: its rotation, and the increment's power as a
matrix pair). Three runs, alternating, each into a fresh empty scene, best of ``--repeat``:

* ``objects``: ``importer.import_ug(…, array_instances=0)``, every copy an object of its own;
* ``instances``: ``importer.import_ug(…)`` with the default threshold (1,000): one object
  whose Geometry Nodes modifier instances the def's mesh on a point per copy;
* ``script``: the baseline, a script a user would write for the same copies as objects: one
  mesh (the triangle, its material), N objects sharing it, each linked and given its matrix
  (the matrices computed with numpy beforehand, the parse not counted).

Each is timed twice: the call alone, and the call with Blender's first evaluation of the scene
(``view_layer.update()``, where instances are made). Goals: objects within 2x of the script,
instances within 0.5x of it (the call with the evaluation). The evaluated instances are
counted so that nothing is left unevaluated. Prints a table, writes
``bench/results/bench_array_import.json``. The parser's lark comes from this venv or from the
wheels the extension build puts in ``wheels/`` (``tools/build_extension.py``).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_common import require_bpy, write_results  # noqa: E402

bpy = require_bpy("bench_array_import")
try:
    import lark  # noqa: F401
except ImportError:  # the wheels the extension ships
    sys.path.extend(str(w) for w in sorted((HERE.parent / "wheels").glob("lark-*.whl")))
import numpy as np  # noqa: E402
from mathutils import Matrix  # noqa: E402

from bump_blender.blender import importer  # noqa: E402

RESULTS = HERE / "results" / "bench_array_import.json"
OBJECTS_GOAL, INSTANCES_GOAL = 2.0, 0.5


def scene_text(copies: int, rotated: bool) -> str:
    row = (f"(tri red -ry 30) {copies} -tx 1.5 -rz 0.01" if rotated
           else f"(tri red) {copies} -tx 1.5")
    return ("c_rgb red 1 0 0;\ndef tri;\n  v a 0 0 0;\n  v b 1 0 0;\n  v c 0 1 0;\n"
            f"  f (a b c) red;\nend;\na row {row};\n")


def copy_matrices(copies: int, rotated: bool) -> list[Matrix]:
    """The copies' matrices (Blender's Z-up world), as the script's author would work them out."""
    base = np.array(Matrix.Rotation(math.radians(30.0 if rotated else 0.0), 4, "Y"))
    step = np.array(Matrix.Translation((1.5, 0, 0))) @ np.array(Matrix.Rotation(
        math.radians(0.01 if rotated else 0.0), 4, "Z"))
    to_blender = np.array(Matrix.Rotation(math.pi / 2, 4, "X"))
    out, power = [], np.eye(4)
    for k in range(copies):
        if k:
            power = step @ power
        out.append(Matrix((to_blender @ power @ base).tolist()))
    return out


def empty_scene() -> None:
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def script(matrices: list[Matrix]) -> None:
    """The baseline: the same copies as objects sharing one mesh, by hand."""
    me = bpy.data.meshes.new("tri")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    mat = bpy.data.materials.new("red")
    mat.diffuse_color = (1, 0, 0, 1)
    me.materials.append(mat)
    col = bpy.data.collections.new("row")
    bpy.context.scene.collection.children.link(col)
    for k, mtx in enumerate(matrices):
        obj = bpy.data.objects.new(f"row [{k}]", me)
        col.objects.link(obj)
        obj.matrix_world = mtx


def evaluated_triangles() -> int:
    dg = bpy.context.evaluated_depsgraph_get()
    return sum(len(inst.object.data.polygons) for inst in dg.object_instances
               if inst.object.type == "MESH")


def timed(run) -> tuple[float, float, int]:
    """(the call, the call and the first evaluation, triangles shown) in a fresh scene."""
    empty_scene()
    start = time.perf_counter()
    run()
    call = time.perf_counter() - start
    bpy.context.view_layer.update()
    total = time.perf_counter() - start
    return call, total, evaluated_triangles()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--copies", type=int, default=10_000)
    ap.add_argument("--rotated", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None, help=f"default {RESULTS} ({RESULTS.stem}_rotated"
                                                ".json with --rotated)")
    ns = ap.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "row.ufo"
        path.write_text(scene_text(ns.copies, ns.rotated))
        matrices = copy_matrices(ns.copies, ns.rotated)
        runs = {"objects": lambda: importer.import_ug(str(path), array_instances=0),
                "instances": lambda: importer.import_ug(str(path)),
                "script": lambda: script(matrices)}
        every: dict[str, list[tuple[float, float, int]]] = {name: [] for name in runs}
        for _ in range(ns.repeat):
            for name, run in runs.items():
                every[name].append(timed(run))
    for name, results in every.items():
        shown = {r[2] for r in results}
        assert shown == {ns.copies}, f"{name}: {shown} triangles shown, not {ns.copies}"
    best = {name: (min(r[0] for r in rs), min(r[1] for r in rs)) for name, rs in every.items()}
    base = best["script"]
    ratios = {name: {"call": round(b[0] / base[0], 3), "with evaluation": round(b[1] / base[1], 3)}
              for name, b in best.items() if name != "script"}
    result = {
        "copies": ns.copies, "rotated": ns.rotated, "repeat": ns.repeat,
        "file": scene_text(ns.copies, ns.rotated).splitlines()[-1],
        "seconds_best": {name: {"call": round(b[0], 4), "with evaluation": round(b[1], 4)}
                         for name, b in best.items()},
        "ratio_to_script": ratios,
        "goals": {
            f"objects within {OBJECTS_GOAL}x of the script": _met(
                ratios["objects"]["with evaluation"] <= OBJECTS_GOAL),
            f"instances within {INSTANCES_GOAL}x of the script": _met(
                ratios["instances"]["with evaluation"] <= INSTANCES_GOAL)},
        "blender": bpy.app.version_string, "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_average_1min": {"before": load_before, "after": os.getloadavg()[0]},
        "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    print(f"{ns.copies} copies, best of {ns.repeat} (call / with the first evaluation):")
    for name, b in best.items():
        ratio = ratios.get(name)
        tail = f"  {ratio['call']:.2f}x / {ratio['with evaluation']:.2f}x the script" if ratio \
            else ""
        print(f"  {name:<10} {b[0]:7.3f} s / {b[1]:7.3f} s{tail}")
    print(result["goals"])
    out = ns.out or RESULTS.with_name(RESULTS.stem + ("_rotated" if ns.rotated else "") + ".json")
    write_results(Path(out), result)
    return 0


def _met(ok: bool) -> str:
    return "met" if ok else "not met"


if __name__ == "__main__":
    sys.exit(main())
