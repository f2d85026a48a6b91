"""Run in a fresh bpy process (plain Blender: no extension): import a file with Blender's own
importer for its format, then write every visible polygon at every frame, in UG coordinates
(Y up: the inverse of the importer's turn), with its material's colour, to an ``.npz`` that
:mod:`readback` compares with the engine.

    python -P readback_child.py FILE FPS FIRST LAST OUT.npz

A polygon whose vertices all lie at one point (an object scaled to zero: how a converted
scene hides what disappears) is not shown; neither is an object hidden at that frame.
"""

from __future__ import annotations

import sys

import bpy
import numpy as np

IMPORTERS = {  # suffix → (bundled add-on or None, operator under bpy.ops)
    ".glb": ("io_scene_gltf2", "import_scene.gltf"),
    ".gltf": ("io_scene_gltf2", "import_scene.gltf"),
    ".fbx": ("io_scene_fbx", "import_scene.fbx"),
    ".abc": (None, "wm.alembic_import"),
    ".usd": (None, "wm.usd_import"),
    ".usda": (None, "wm.usd_import"),
    ".usdc": (None, "wm.usd_import"),
}
# the importers' options that would change what is read: Blender's FBX importer shifts the
# animation by one frame by default (Animation Offset 1); the file holds frame f at f/fps s
OPTIONS = {"import_scene.fbx": {"anim_offset": 0.0}}
# Blender world (Z up) → UG (Y up): the inverse of the +90° turn about X
TO_UG = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def import_file(path: str) -> None:
    suffix = path[path.rfind("."):].lower()
    addon, op = IMPORTERS[suffix]
    if addon:
        import addon_utils  # importable once bpy is

        addon_utils.enable(addon, default_set=True)
    group, name = op.split(".")
    result = getattr(getattr(bpy.ops, group), name)(filepath=path, **OPTIONS.get(op, {}))
    assert result == {"FINISHED"}, result


def material_rgba(material) -> tuple[float, ...]:
    """A material's colour as the importers set it: the Principled BSDF's Base Color and
    Alpha, else the viewport colour."""
    tree = getattr(material, "node_tree", None)
    bsdf = next((n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"), None) if tree else None
    if bsdf is not None:
        return (*bsdf.inputs["Base Color"].default_value[:3], bsdf.inputs["Alpha"].default_value)
    return tuple(material.diffuse_color) if material is not None else (0.8, 0.8, 0.8, 1.0)


def face_colors(ob, me) -> np.ndarray:
    """The RGBA of each polygon's material (n, 4)."""
    colors = np.array([material_rgba(slot.material) for slot in ob.material_slots]
                      or [material_rgba(None)])
    index = np.empty(len(me.polygons), dtype=np.int64)
    me.polygons.foreach_get("material_index", index)
    return colors[np.minimum(index, len(colors) - 1)]


def polygons_now() -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Every shown polygon (UG coordinates) and its colour."""
    dg = bpy.context.evaluated_depsgraph_get()
    out: list[np.ndarray] = []
    rgba: list[np.ndarray] = []
    for inst in dg.object_instances:
        ob = inst.object
        if ob.type != "MESH" or ob.original.hide_render or ob.original.hide_viewport:
            continue
        me = ob.data
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        mtx = np.array(inst.matrix_world)
        ug = (co.reshape(-1, 3) @ mtx[:3, :3].T + mtx[:3, 3]) @ TO_UG.T
        loops = np.empty(len(me.loops), dtype=np.int64)
        me.loops.foreach_get("vertex_index", loops)
        starts = np.empty(len(me.polygons), dtype=np.int64)
        totals = np.empty(len(me.polygons), dtype=np.int64)
        me.polygons.foreach_get("loop_start", starts)
        me.polygons.foreach_get("loop_total", totals)
        colors = face_colors(ob, me)
        for k, (s, t) in enumerate(zip(starts.tolist(), totals.tolist(), strict=True)):
            face = ug[loops[s : s + t]]
            if np.ptp(face, axis=0).max() > 0.0:
                out.append(face)
                rgba.append(colors[k])
    return out, rgba


# UG points whose place in the camera's view (x, y across the 640×480 frame, depth) the
# read-back records per frame: the camera's placement, orientation and field of view at once
VIEW_POINTS = np.array([[0, 0, 0], [3, 0, 0], [0, 3, 0], [0, 0, 3], [-5, 2, 4], [6, -3, -2]],
                       dtype=float)


def camera_view(scene) -> np.ndarray:
    """Where :data:`VIEW_POINTS` fall in the view of the scene's camera (else its first),
    rendered at 640×480; NaN without a camera."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    cam = scene.camera or next((o for o in scene.objects if o.type == "CAMERA"), None)
    if cam is None:
        return np.full((len(VIEW_POINTS), 3), np.nan)
    scene.render.resolution_x, scene.render.resolution_y = 640, 480
    scene.render.resolution_percentage = 100
    world = VIEW_POINTS @ TO_UG  # UG → Blender world (TO_UG is a rotation)
    return np.array([tuple(world_to_camera_view(scene, cam, Vector(p))) for p in world])


def suns(scene) -> np.ndarray:
    """Every sun lamp of the scene as (strength, direction the light travels in UG
    coordinates), sorted: (k, 4)."""
    dg = bpy.context.evaluated_depsgraph_get()
    out = []
    for ob in scene.objects:
        if ob.type == "LIGHT" and ob.data.type == "SUN":
            travel = -np.array(ob.evaluated_get(dg).matrix_world.to_3x3().col[2])
            out.append((ob.data.energy, *(TO_UG @ (travel / np.linalg.norm(travel)))))
    return np.array(sorted(out), dtype=float).reshape(-1, 4)


def main() -> int:
    path, fps, first, last, out = sys.argv[-5:]
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.fps = round(float(fps))  # the importers turn seconds into frames by it
    import_file(path)
    arrays: dict[str, np.ndarray] = {"suns": suns(scene)}
    for frame in range(int(first), int(last) + 1):
        scene.frame_set(frame)
        faces, rgba = polygons_now()
        arrays[f"co_{frame}"] = (np.concatenate(faces) if faces else np.zeros((0, 3)))
        arrays[f"rgba_{frame}"] = np.array(rgba).reshape(-1, 4)
        arrays[f"view_{frame}"] = camera_view(scene)
        arrays[f"n_{frame}"] = np.array([len(f) for f in faces], dtype=np.int64)
    np.savez(out, **arrays)
    return 0


if __name__ == "__main__":
    sys.exit(main())
