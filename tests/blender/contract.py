"""The contract between Blender and the core engine, written once.

At a time T the Blender scene, evaluated by real Blender (depsgraph, world matrices, animated
visibility), must show the same faces as the core's flattened frame at T: every visible face's
world-space vertices, taken back through the root object's inverse into UG coordinates, within
a tolerance relative to the scene's size. :func:`compare` does exactly that and returns the
worst deviation, so every test states its own bound.
"""

from __future__ import annotations

import numpy as np


def shown_meshes(bpy, root):
    """(object, evaluated mesh, its vertices in UG coordinates, object → UG matrix) for every
    visible mesh object of ``root`` (the root included), as Blender evaluates them now."""
    dg = bpy.context.evaluated_depsgraph_get()
    inv = np.array(root.evaluated_get(dg).matrix_world.inverted())
    for obj in [root, *root.children_recursive]:
        if obj.type != "MESH" or obj.hide_render or obj.hide_viewport:
            continue
        ev = obj.evaluated_get(dg)
        me = ev.data
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        mtx = inv @ np.array(ev.matrix_world)
        yield obj, me, co.reshape(-1, 3) @ mtx[:3, :3].T + mtx[:3, 3], mtx


def blender_faces(bpy, root) -> list[np.ndarray]:
    """Every UG face that the visible mesh objects below ``root`` show, in UG coordinates:
    each polygon, and again reversed where it also shows a UG face on its back (a two-sided
    pair merged into one polygon: its ``ug_back_face`` attribute is that face, else -1)."""
    out: list[np.ndarray] = []
    for _obj, me, world, _mtx in shown_meshes(bpy, root):
        loops = np.empty(len(me.loops), dtype=np.int64)
        me.loops.foreach_get("vertex_index", loops)
        starts = np.empty(len(me.polygons), dtype=np.int64)
        totals = np.empty(len(me.polygons), dtype=np.int64)
        me.polygons.foreach_get("loop_start", starts)
        me.polygons.foreach_get("loop_total", totals)
        back = np.full(len(me.polygons), -1, dtype=np.int64)
        if "ug_back_face" in me.attributes:
            me.attributes["ug_back_face"].data.foreach_get("value", back)
        for s, t, b in zip(starts.tolist(), totals.tolist(), back.tolist(), strict=True):
            out.append(world[loops[s : s + t]])
            if b >= 0:
                out.append(world[loops[s : s + t]][::-1])
    return out


def core_faces(frame) -> list[np.ndarray]:
    """Every visible face of a core frame (outline only: fixtures here have no holes)."""
    return [contours[0] for _, contours, _ in frame.faces()]


def _cyclic_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest max-vertex distance between two polygons over rotations and reversal."""
    if len(a) != len(b):
        return np.inf
    best = np.inf
    for seq in (b, b[::-1]):
        for k in range(len(seq)):
            d = float(np.abs(a - np.roll(seq, k, axis=0)).max())
            best = min(best, d)
    return best


def compare(core: list[np.ndarray], blender: list[np.ndarray]) -> float:
    """The worst deviation between two lists of faces, matched one to one (inf if the counts
    differ or a face has no partner). Faces are paired by nearest centroid."""
    if len(core) != len(blender):
        return np.inf
    if not core:
        return 0.0
    cc = np.array([f.mean(axis=0) for f in core])
    bc = np.array([f.mean(axis=0) for f in blender])
    free = np.ones(len(blender), dtype=bool)
    worst = 0.0
    order = np.lexsort(cc.T[::-1])
    for i in order:
        d = np.abs(bc - cc[i]).max(axis=1)
        d[~free] = np.inf
        candidates = np.argsort(d)[:4]
        best, pick = np.inf, -1
        for j in candidates:
            if not free[j]:
                continue
            dist = _cyclic_distance(core[i], blender[j])
            if dist < best:
                best, pick = dist, j
        if pick < 0:
            return np.inf
        free[pick] = False
        worst = max(worst, best)
    return worst


def scene_size(frames) -> float:
    pts = [c for fr in frames for f in core_faces(fr) for c in f]
    if not pts:
        return 1.0
    pts = np.array(pts)
    return float(max(np.ptp(pts, axis=0).max(), 1e-9))


def check_frames(bpy, anim, root, t0: float, dt: float, frames, subframes=(0.0,),
                 label: str = "") -> float:
    """Blender's scene at every (frame, subframe) against the engine at T = t0 + (f+s-1)·dt
    (frame 1 is t0); asserts a deviation within 1e-5 of the scene's size, returns the worst."""
    scene = bpy.context.scene
    samples = [(f, s) for f in frames for s in subframes]
    cores = {fs: anim.frame(t0 + (fs[0] + fs[1] - 1) * dt) for fs in samples}
    size = scene_size(cores.values())
    worst = 0.0
    for f, s in samples:
        scene.frame_set(f, subframe=s)
        dev = compare(core_faces(cores[(f, s)]), blender_faces(bpy, root))
        assert dev <= 1e-5 * size, f"{label}: frame {f}+{s}: deviation {dev} (size {size})"
        worst = max(worst, dev)
    return worst
