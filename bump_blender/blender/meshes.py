"""Mesh datablocks from the plan's mesh arrays (:mod:`..core.plan.mesh_arrays`), in bulk:
a new mesh written through ``foreach_set``, an existing one rewritten in place when only its
vertices moved, and ``mathutils``' tessellation for faces with holes."""

from __future__ import annotations

from collections.abc import Sequence

import bmesh
import bpy
import numpy as np
from mathutils import Vector
from mathutils.geometry import tessellate_polygon

from ..core.plan.mesh_arrays import MeshArrays

__all__ = ["new_mesh", "tessellate", "write_mesh"]


def tessellate(contours: list[np.ndarray]) -> Sequence[Sequence[int]]:
    """:data:`~..core.plan.mesh_arrays.Tessellate` by ``mathutils.geometry``."""
    return tessellate_polygon([[Vector(p) for p in c] for c in contours])


def new_mesh(name: str, arrays: MeshArrays, materials: list[bpy.types.Material | None]) -> (
        bpy.types.Mesh):
    """A new mesh datablock holding ``arrays``, flat-shaded, with ``materials`` as its slots.

    Written through the generic attributes (``position``, ``.corner_vert``, ``sharp_face``,
    ``material_index``): their ``foreach_set`` copies a buffer, where the legacy
    ``vertices``/``loops``/``polygons`` properties go element by element."""
    me = bpy.data.meshes.new(name)
    a = arrays
    if len(a.coords):
        me.vertices.add(len(a.coords))
        _set_attribute(me, "position", "vector",
                       np.ascontiguousarray(a.coords, dtype=np.float32).ravel())
    if len(a.edges):
        me.edges.add(len(a.edges))
        me.edges.foreach_set("vertices", np.ascontiguousarray(a.edges, dtype=np.int32).ravel())
    if a.polygon_count:
        n = a.polygon_count
        me.loops.add(len(a.corner_verts))
        _set_attribute(me, ".corner_vert", "value", a.corner_verts.astype(np.int32))
        me.polygons.add(n)
        me.polygons.foreach_set("loop_start", a.face_starts.astype(np.int32))
        sharp = me.attributes.new("sharp_face", "BOOLEAN", "FACE")
        sharp.data.foreach_set("value", np.ones(n, dtype=bool))
        if len(materials) > 1:
            mi = me.attributes.new("material_index", "INT", "FACE")
            mi.data.foreach_set("value", a.face_slots.astype(np.int32))
        attr = me.attributes.new("ug_face", "INT", "FACE")
        attr.data.foreach_set("value", a.ug_face.astype(np.int32))
    for mat in materials:
        me.materials.append(mat)
    me.update(calc_edges=True)
    return me


def _set_attribute(me: bpy.types.Mesh, name: str, prop: str, values: np.ndarray) -> None:
    """``foreach_set`` on a built-in attribute, falling back to the legacy property."""
    attr = me.attributes.get(name)
    if attr is not None:
        attr.data.foreach_set(prop, values)
    elif name == "position":
        me.vertices.foreach_set("co", values)
    else:
        me.loops.foreach_set("vertex_index", values)


# What write_mesh last put into each mesh (by session_uid): its counts, corners, face slots
# and float32 coordinates, so the next frame of a live def skips reading the topology back
# (two foreach_get of every corner and face: most of a frame's time) when it has not changed
# on our side, and skips writing when no coordinate moved.
_WRITTEN: dict[int, tuple[tuple[int, int, int], np.ndarray, np.ndarray, np.ndarray]] = {}


def write_mesh(me: bpy.types.Mesh, arrays: MeshArrays,
               materials: list[bpy.types.Material | None]) -> bool:
    """Put ``arrays`` into ``me``: in place when the topology is the same (returns False),
    rebuilt otherwise (returns True)."""
    counts = (len(me.vertices), len(me.polygons), len(me.loops))
    same = counts == (len(arrays.coords), arrays.polygon_count, len(arrays.corner_verts))
    last = _WRITTEN.get(me.session_uid)
    known = (same and last is not None and last[0] == counts
             and np.array_equal(last[1], arrays.corner_verts)
             and np.array_equal(last[2], arrays.face_slots))
    if same and not known and len(me.loops):
        loops = np.empty(len(me.loops), dtype=np.int32)
        me.loops.foreach_get("vertex_index", loops)
        same = bool(np.array_equal(loops, arrays.corner_verts))
    if same and not known and len(me.polygons):  # the faces' materials too
        slots = np.empty(len(me.polygons), dtype=np.int32)
        me.polygons.foreach_get("material_index", slots)
        same = bool(np.array_equal(slots, arrays.face_slots))
    if same:
        co = np.ascontiguousarray(arrays.coords, np.float32).ravel()
        if known and last is not None and np.array_equal(last[3], co):
            return False  # nothing moved
        me.vertices.foreach_set("co", co)
        me.update()
        _remember(me, counts, arrays, co)
        return False
    fresh = new_mesh("bump tmp", arrays, materials)
    try:
        # a mesh cannot be swapped under the objects that use it: copy the fresh one over, all
        # of its attributes (flat shading, ug_face, …) at once, through BMesh in C
        bm = bmesh.new()
        try:
            bm.from_mesh(fresh)
            bm.to_mesh(me)
        finally:
            bm.free()
        me.materials.clear()
        for mat in materials:
            me.materials.append(mat)
        me.update()
    finally:
        bpy.data.meshes.remove(fresh)
    _WRITTEN.pop(me.session_uid, None)  # (read back next time: bmesh may renumber)
    return True


def _remember(me: bpy.types.Mesh, counts, arrays: MeshArrays, co: np.ndarray) -> None:
    _WRITTEN[me.session_uid] = (counts, np.array(arrays.corner_verts), np.array(arrays.face_slots),
                                co.copy())
