"""What Blender shows against what the engine computes, for any scene (issue 20).

:mod:`contract` compares face positions for the fixed cases; this compares everything a frame
holds, however Blender holds it: every visible face as the depsgraph evaluates it, world space,
instances included (``depsgraph.object_instances``: an object, a collection instance or a
Geometry Nodes instance are all alike here), taken back through the root's inverse into UG
coordinates, with the RGBA of the material its polygon shows; every wire segment as an edge
(loose, or a face's edge it runs along); the Suns' directions, strengths and colours; and the
camera's eye and line of sight. Nothing depends on object names or counts.

:func:`differences` returns what disagrees at one time, as sentences (an empty list: Blender
shows the engine's frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RGBA_TOLERANCE = 1e-5
DIRECTION_TOLERANCE = 1e-5


@dataclass(eq=False)
class Face:
    points: np.ndarray  # (k, 3) UG coordinates
    rgba: tuple[float, ...]

    @property
    def centroid(self) -> np.ndarray:
        return self.points.mean(axis=0)


@dataclass(eq=False)  # compared by identity (its direction is an array)
class Sun:
    direction: np.ndarray  # unit vector toward the light, UG coordinates
    strength: float
    rgb: tuple[float, ...]


def _material_rgba(mat) -> tuple[float, ...]:
    if mat is None:
        return (-1.0, -1.0, -1.0, -1.0)  # no material: matches no colour
    if "ug_rgba" in mat:
        return tuple(float(v) for v in mat["ug_rgba"])
    return tuple(float(v) for v in mat.diffuse_color)


def _owned(bpy, root) -> set[int]:
    return {o.as_pointer() for o in (root, *root.children_recursive)}


def _shown(inst) -> bool:
    owner = (inst.parent if inst.is_instance and inst.parent is not None else inst.object)
    orig = owner.original
    return not (orig.hide_render or orig.hide_viewport)


def _instances(bpy, root):
    """(evaluated object, UG matrix) of every visible instance of an object of ``root``."""
    dg = bpy.context.evaluated_depsgraph_get()
    inv = np.array(root.evaluated_get(dg).matrix_world.inverted())
    mine = _owned(bpy, root)
    for inst in dg.object_instances:
        owner = inst.parent if inst.is_instance and inst.parent is not None else inst.object
        if owner.original.as_pointer() not in mine or not _shown(inst):
            continue
        yield inst.object, inv @ np.array(inst.matrix_world)


def _mesh_faces(obj, mtx: np.ndarray) -> list[Face]:
    me = obj.data
    n = len(me.polygons)
    if not n:
        return []
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    world = co.reshape(-1, 3) @ mtx[:3, :3].T + mtx[:3, 3]
    loops = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", loops)
    starts, totals, slots = (np.empty(n, dtype=np.int64) for _ in range(3))
    me.polygons.foreach_get("loop_start", starts)
    me.polygons.foreach_get("loop_total", totals)
    me.polygons.foreach_get("material_index", slots)
    mats = [s.material for s in obj.material_slots] or list(me.materials)
    rgbas = [_material_rgba(m) for m in mats] or [_material_rgba(None)]
    return [Face(world[loops[s: s + t]], rgbas[min(k, len(rgbas) - 1)])
            for s, t, k in zip(starts.tolist(), totals.tolist(), slots.tolist(), strict=True)]


def blender_faces(bpy, root) -> list[Face]:
    """Every polygon Blender shows below ``root`` now (depsgraph-evaluated, world space)."""
    out: list[Face] = []
    for obj, mtx in _instances(bpy, root):
        if obj.type == "MESH":
            out.extend(_mesh_faces(obj, mtx))
    return out


def _mesh_edges(obj, mtx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(every edge, the loose edges): (k, 2, 3) arrays of end points in UG coordinates."""
    me = obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    world = co.reshape(-1, 3) @ mtx[:3, :3].T + mtx[:3, 3]
    ends = np.empty(len(me.edges) * 2, dtype=np.int64)
    me.edges.foreach_get("vertices", ends)
    in_faces = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("edge_index", in_faces)
    loose = np.ones(len(me.edges), dtype=bool)
    loose[in_faces] = False
    edges = world[ends.reshape(-1, 2)]
    return edges, edges[loose]


def blender_edges(bpy, root) -> tuple[np.ndarray, np.ndarray]:
    """Every edge and every loose edge (a wire's) Blender shows below ``root`` now."""
    every, loose = [np.zeros((0, 2, 3))], [np.zeros((0, 2, 3))]
    for obj, mtx in _instances(bpy, root):
        if obj.type == "MESH":
            a, b = _mesh_edges(obj, mtx)
            every.append(a)
            loose.append(b)
    return np.concatenate(every), np.concatenate(loose)


def engine_wires(frame) -> np.ndarray:
    """Every segment of every visible wire of a core frame, (k, 2, 3)."""
    segs = [np.stack([c[:-1], c[1:]], axis=1) for _col, contours, _p in frame.faces(wires=True)
            for c in contours if len(c) > 1]
    return np.concatenate(segs) if segs else np.zeros((0, 2, 3))


def _segment_distance(segs: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """The distance of each of ``segs`` to ``seg``, either way round."""
    same = np.abs(segs - seg).max(axis=(1, 2))
    back = np.abs(segs - seg[::-1]).max(axis=(1, 2))
    return np.minimum(same, back)


def match_wires(core: np.ndarray, every: np.ndarray, loose: np.ndarray,
                tolerance: float) -> list[str]:
    """Each engine wire segment is an edge Blender shows (loose, or a face's edge it runs
    along), and each loose edge is an engine wire segment."""
    problems = []
    for seg in core:
        if not len(every) or _segment_distance(every, seg).min() > tolerance:
            problems.append(f"engine wire segment {np.round(seg, 4).tolist()} not shown")
    for edge in loose:
        if not len(core) or _segment_distance(core, edge).min() > tolerance:
            problems.append(f"Blender shows a loose edge the engine does not: "
                            f"{np.round(edge, 4).tolist()}")
    return problems


def blender_suns(bpy, root) -> list[Sun]:
    out = []
    for obj, mtx in _instances(bpy, root):
        if obj.type == "LIGHT" and obj.data.type == "SUN":
            d = mtx[:3, :3] @ np.array([0.0, 0.0, 1.0])
            out.append(Sun(d / np.linalg.norm(d), float(obj.data.energy),
                           tuple(float(v) for v in obj.data.color)))
    return out


def engine_faces(frame, rgba) -> list[Face]:
    """Every visible face of a core frame (its outline; the generated scenes have no holes)
    with its colour's RGBA (``rgba``: core.engine.colors.rgba of the installed package)."""
    return [Face(contours[0], tuple(float(v) for v in rgba(color)))
            for color, contours, _piece in frame.faces()]


def engine_suns(frame, rgba) -> list[Sun]:
    out = []
    for pl in frame.lights:
        d = pl.direction()
        if d is None or not np.linalg.norm(d):
            continue
        rgb = tuple(float(v) for v in rgba(pl.color)[:3]) if pl.color is not None else (
            1.0, 1.0, 1.0)
        out.append(Sun(np.array(d) / np.linalg.norm(d), pl.intensity, rgb))
    return out


def _cyclic_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest max-vertex distance between two polygons over rotations and reversal."""
    if len(a) != len(b):
        return np.inf
    best = np.inf
    for seq in (b, b[::-1]):
        for k in range(len(seq)):
            best = min(best, float(np.abs(a - np.roll(seq, k, axis=0)).max()))
    return best


def _same_rgba(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return len(a) == len(b) and all(abs(x - y) <= RGBA_TOLERANCE for x, y in zip(a, b,
                                                                              strict=True))


def _partner(face: Face, shown: list[Face], centroids: np.ndarray, tolerance: float
             ) -> float:
    """The distance from ``face`` to the nearest face of ``shown`` of the same colour."""
    if not shown:
        return np.inf
    near = np.abs(centroids - face.centroid).max(axis=1)
    best = np.inf
    for j in np.flatnonzero(near <= tolerance).tolist():  # a centroid further: so is a vertex
        if _same_rgba(shown[j].rgba, face.rgba):
            best = min(best, _cyclic_distance(face.points, shown[j].points))
    return best


def _unmatched(faces: list[Face], others: list[Face], tolerance: float) -> list[Face]:
    cents = np.array([f.centroid for f in others]) if others else np.zeros((0, 3))
    return [f for f in faces if _partner(f, others, cents, tolerance) > tolerance]


def match_faces(core: list[Face], shown: list[Face], tolerance: float) -> list[str]:
    """Every engine face has a Blender face of the same colour within ``tolerance``, and every
    Blender face an engine face: the same faces, however many polygons Blender holds for them
    (a face and its reverse may be one two-sided polygon; copies at one place, one or many)."""
    problems = [f"engine face {np.round(f.points, 4).tolist()} rgba "
                f"{np.round(f.rgba, 3).tolist()} not shown" for f in
                _unmatched(core, shown, tolerance)]
    problems += [f"Blender shows a face the engine does not: {np.round(f.points, 4).tolist()} "
                 f"rgba {np.round(f.rgba, 3).tolist()}" for f in
                 _unmatched(shown, core, tolerance)]
    return problems


def match_suns(core: list[Sun], shown: list[Sun]) -> list[str]:
    problems: list[str] = []
    free = list(shown)
    for sun in core:
        hit = next((s for s in free if np.abs(s.direction - sun.direction).max()
                    <= DIRECTION_TOLERANCE and abs(s.strength - sun.strength) <= 1e-5
                    and _same_rgba(s.rgb, sun.rgb)), None)
        if hit is None:
            problems.append(f"engine Sun from {np.round(sun.direction, 4).tolist()} "
                            f"strength {sun.strength} not shown")
        else:
            free.remove(hit)
    problems.extend(f"Blender shows a Sun the engine does not, from "
                    f"{np.round(s.direction, 4).tolist()}" for s in free)
    return problems


def camera_problems(bpy, root, cam_state, tolerance: float) -> list[str]:
    """The scene camera's eye and line of sight against the engine's ``-ep``/``-vc``."""
    if cam_state is None or cam_state.eye is None or cam_state.center is None:
        return []
    eye, center = np.array(cam_state.eye, float), np.array(cam_state.center, float)
    if not np.linalg.norm(center - eye):
        return []
    cam = bpy.context.scene.camera
    if cam is None:
        return ["the engine has a camera, Blender's scene none"]
    dg = bpy.context.evaluated_depsgraph_get()
    inv = np.array(root.evaluated_get(dg).matrix_world.inverted())
    mtx = inv @ np.array(cam.evaluated_get(dg).matrix_world)
    sight = -mtx[:3, 2] / np.linalg.norm(mtx[:3, 2])
    want = (center - eye) / np.linalg.norm(center - eye)
    out = []
    if np.abs(mtx[:3, 3] - eye).max() > tolerance:
        out.append(f"camera at {np.round(mtx[:3, 3], 5).tolist()}, engine eye {eye.tolist()}")
    if np.abs(sight - want).max() > DIRECTION_TOLERANCE:
        out.append(f"camera looks along {np.round(sight, 5).tolist()}, engine "
                   f"{np.round(want, 5).tolist()}")
    return out


def scene_size(frames) -> float:
    """The largest extent of the engine's faces over ``frames`` (1 for an empty scene)."""
    pts = [p for fr in frames for _c, contours, _ in fr.faces() for p in contours[0]]
    if not pts:
        return 1.0
    return float(max(np.ptp(np.array(pts), axis=0).max(), 1e-9))


def differences(bpy, root, frame, rgba, size: float, camera: bool = True,
                suns: bool = True) -> list[str]:
    """Everything Blender shows now that the engine's ``frame`` does not, and back."""
    tol = 1e-5 * size
    out = match_faces(engine_faces(frame, rgba), blender_faces(bpy, root), tol)
    out += match_wires(engine_wires(frame), *blender_edges(bpy, root), tol)
    if suns:
        out += match_suns(engine_suns(frame, rgba), blender_suns(bpy, root))
    if camera:
        out += camera_problems(bpy, root, frame.camera, max(tol, 1e-5))
    return out
