#!/usr/bin/env python3
"""F-curve benchmark: 10,000 keys on 1,000 animated objects, against ``keyframe_insert``.

The scene (generated): 1,000 instances of a triangle, each with its own ``move`` of one
``linear -tx`` component with 10 keys — 10,000 keys in all. In the same bpy process:

* **ours**: the import's keying step, ``fcurves.animate`` (timed inside a real
  ``importer.import_ug`` by wrapping it), which writes each curve's keys in bulk through
  ``action_api`` (``keyframe_points.add`` + ``foreach_set``) into one action for the file, a
  slot per object;
* **baseline**: 1,000 empties keyed with ``obj.keyframe_insert("location", index=0,
  frame=…)`` once per key, the way a script usually animates (only the key insertion is timed),
  and again with the per-key interpolation and FREE handles such a script must then set to get
  curves like ours (exact Bézier handles, flat outer handles);
* **frame change**: the mean ``scene.frame_set`` time of the imported scene over its frames.

Best of ``--repeat`` runs each (5), the three alternating; prints a table and the ratio,
writes ``bench/results/bench_fcurves.json``.
Run it with a bpy venv:

    .venv-bpy45/bin/python bench/bench_fcurves.py [--objects N] [--keys N]
        [--profile [--profile-sort cumulative]] [--results PATH]

(the README's row is bpy 4.5's, in bench_fcurves.json; bpy 5.2's goes to
bench_fcurves_bpy52.json with ``--results``).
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

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def scene_text(objects: int, keys: int) -> str:
    lines = ["def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;"]
    for k in range(objects):
        lines.append(f"i o{k} (tri -ty {k % 40} -tz {k // 40});")
        pts = " ".join(f"({t} {((t * 7 + k) % 11) / 2})" for t in range(keys))
        lines.append(f"(move o{k} 0 {keys - 1} (linear -tx {pts}))")
    return "\n".join(lines) + "\n"


def ours(bpy, importer, fcurves, path: Path) -> tuple[float, float, int]:
    """(seconds in animate, seconds for the whole import, keys written)."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    real = fcurves.animate
    spent = []

    def timed(*a, **kw):
        t = time.perf_counter()
        try:
            return real(*a, **kw)
        finally:
            spent.append(time.perf_counter() - t)

    fcurves.animate = timed
    try:
        t = time.perf_counter()
        root = importer.import_ug(path)
        whole = time.perf_counter() - t
    finally:
        fcurves.animate = real
    keys = sum(len(fc.keyframe_points) for fc in _fcurves(root))
    return sum(spent), whole, keys


def _fcurves(root):
    """The location curves of every object below root, through its own action slot."""
    from bump_blender.blender import action_api

    for obj in root.children_recursive:
        yield from (fc for fc in action_api.fcurves_of(obj) if fc.data_path == "location")


def baseline(bpy, objects: int, keys: int, handles: bool = False) -> float:
    """Seconds for keyframe_insert of the same keys on as many objects; with ``handles`` also
    the per-key interpolation and FREE handles a script must set for exact curves like ours."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    coll = bpy.context.scene.collection
    objs = []
    for k in range(objects):
        o = bpy.data.objects.new(f"o{k}", None)
        coll.objects.link(o)
        objs.append(o)
    t = time.perf_counter()
    for k, o in enumerate(objs):
        for f in range(keys):
            o.location.x = ((f * 7 + k) % 11) / 2
            o.keyframe_insert("location", index=0, frame=f + 1)
        if handles:
            fc = next(iter(_fcurves_of(o)))
            for kp in fc.keyframe_points:
                kp.interpolation = "LINEAR"
                kp.handle_left_type = kp.handle_right_type = "FREE"
                x, y = kp.co
                kp.handle_left = (x - 1.0 / 3.0, y)
                kp.handle_right = (x + 1.0 / 3.0, y)
    return time.perf_counter() - t


def _fcurves_of(obj):
    action = obj.animation_data.action
    if hasattr(action, "layers") and len(action.layers):
        for layer in action.layers:
            for strip in layer.strips:
                for bag in strip.channelbags:
                    yield from bag.fcurves
    else:
        yield from action.fcurves


def frame_change(bpy, frames: int) -> float:
    scene = bpy.context.scene
    scene.frame_set(1)
    t = time.perf_counter()
    for f in range(1, frames + 1):
        scene.frame_set(f)
    return (time.perf_counter() - t) / frames


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", type=int, default=1000)
    ap.add_argument("--keys", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="print a cProfile of one animate")
    ap.add_argument("--profile-sort", default="tottime", help="cProfile sort key (cumulative …)")
    ap.add_argument("--results", type=Path,
                    default=ROOT / "bench" / "results" / "bench_fcurves.json")
    args = ap.parse_args()

    import bpy

    from bump_blender.blender import fcurves, importer

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "keys.ufo"
        path.write_text(scene_text(args.objects, args.keys))
        runs, plain, exact = [], [], []
        for _ in range(args.repeat):  # alternating, so a burst of load hits all three alike
            runs.append(ours(bpy, importer, fcurves, path))
            plain.append(baseline(bpy, args.objects, args.keys))
            exact.append(baseline(bpy, args.objects, args.keys, True))
        animate_s = min(r[0] for r in runs)
        import_s = min(r[1] for r in runs)
        ours(bpy, importer, fcurves, path)  # the imported scene, for frame changes
        per_frame = min(frame_change(bpy, args.keys) for _ in range(args.repeat))
        if args.profile:
            import cProfile
            import pstats

            real = fcurves.animate
            prof = cProfile.Profile()

            def profiled(*a, **kw):
                return prof.runcall(real, *a, **kw)

            fcurves.animate = profiled
            bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
            try:
                importer.import_ug(path)
            finally:
                fcurves.animate = real
            pstats.Stats(prof).sort_stats(args.profile_sort).print_stats(22)
    keys = runs[-1][2]
    base_s, exact_s = min(plain), min(exact)
    # each curve also has its identity key a frame before the motion acts (nothing before),
    # except where the track starts at the identity (core/plan/fcurves.py): object k's first
    # value is (k % 11) / 2, so every 11th object has none (1,000 objects: 10,909 keys)
    expected = sum(args.keys + (k % 11 != 0) for k in range(args.objects))
    result = {
        "benchmark": "F-curves: keys on animated objects vs keyframe_insert",
        "blender": bpy.app.version_string,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "objects": args.objects,
        "source_keys": args.objects * args.keys,
        "keys": keys,
        "keys_expected": expected,
        "ours_animate_seconds": round(animate_s, 4),
        "ours_whole_import_seconds": round(import_s, 3),
        "keyframe_insert_seconds": round(base_s, 4),
        "ratio_keyframe_insert_over_ours": round(base_s / animate_s, 2),
        "keyframe_insert_with_handles_seconds": round(exact_s, 4),
        "ratio_keyframe_insert_with_handles_over_ours": round(exact_s / animate_s, 2),
        "frame_change_ms": round(per_frame * 1e3, 3),
        "ours_animate_all_seconds": [round(r[0], 4) for r in runs],
        "keyframe_insert_all_seconds": [round(t, 4) for t in plain],
        "keyframe_insert_with_handles_all_seconds": [round(t, 4) for t in exact],
        "floor": "ours at most keyframe_insert with handles (ratio >= 1)",
        "floor_met": bool(exact_s / animate_s >= 1),
        "goal": "ours at most a third of plain keyframe_insert (ratio >= 3)",
        "goal_met": bool(base_s / animate_s >= 3),
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    out = args.results
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"{keys} keys on {args.objects} objects (Blender {result['blender']})")
    print(f"  ours: fcurves.animate   {animate_s:8.3f} s "
          f"(whole import {import_s:.2f} s)")
    print(f"  keyframe_insert, same keys        {base_s:8.3f} s")
    print(f"  keyframe_insert / ours            {result['ratio_keyframe_insert_over_ours']}×")
    print(f"  keyframe_insert + handles         {exact_s:8.3f} s "
          f"({result['ratio_keyframe_insert_with_handles_over_ours']}× ours)")
    print(f"  frame change of the imported scene {result['frame_change_ms']} ms")
    print(f"wrote {out}")
    return 0 if keys == expected else 1


if __name__ == "__main__":
    sys.exit(main())
