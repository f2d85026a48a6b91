"""Mesh datablocks from the plan's mesh arrays (:mod:`..core.plan.mesh_arrays`), in bulk:
a new mesh written through ``foreach_set``, an existing one rewritten in place when only its
vertices moved, and ``mathutils``' tessellation for faces with holes."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import bmesh
import bpy
import numpy as np
from mathutils import Vector
from mathutils.geometry import tessellate_polygon

from ..core.plan.mesh_arrays import MeshArrays

__all__ = ["MeshState", "forget_written", "new_mesh", "tessellate", "write_mesh"]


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
        if a.ug_back_face is not None and (a.ug_back_face >= 0).any():
            attr = me.attributes.new("ug_back_face", "INT", "FACE")
            attr.data.foreach_set("value", a.ug_back_face.astype(np.int32))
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


# --- the live update: a mesh rewritten per frame ------------------------------------------------
# The attributes read to tell whether a mesh still holds what write_mesh left in it: the
# generic attribute API copies a buffer (~15 µs for 10,000 vertices) where the legacy
# vertices/loops/polygons properties go element by element (0.7 to 5.7 ms). With the corner
# vertices, the corner edges and the edges as they were, the face offsets are too (in a valid
# mesh no face repeats a vertex, so each corner's next vertex, the other end of its edge, fixes
# where every face ends); they are not an attribute, and reading them goes element by element
# (0.8 ms), so they are not read.
_STATE = ("position", ".edge_verts", ".corner_vert", ".corner_edge", "material_index",
          "sharp_face", "ug_face", "ug_back_face")
_BUFFERS = {"FLOAT_VECTOR": ("vector", np.float32, 3), "INT": ("value", np.int32, 1),
            "INT32_2D": ("value", np.int32, 2), "BOOLEAN": ("value", np.bool_, 1)}
# an attribute as read: its type, its domain and its values (None: a type not compared)
_Attribute = tuple[str, str, np.ndarray | None]


@dataclass(eq=False)
class MeshState:
    """What the live update compares: the counts, the material slots and the attributes that
    the import writes (each its type, domain and values; None for an attribute not there)."""

    counts: tuple[int, int, int, int]
    materials: tuple[int, ...]
    attributes: dict[str, _Attribute | None]

    @classmethod
    def of(cls, me: bpy.types.Mesh) -> MeshState:
        counts = (len(me.vertices), len(me.edges), len(me.polygons), len(me.loops))
        return cls(counts, _slots(me), {name: _read(me, name) for name in _STATE})

    def same_as(self, other: MeshState) -> bool:
        return (self.counts == other.counts and self.materials == other.materials
                and all(_same_attribute(a, other.attributes[name])
                        for name, a in self.attributes.items()))


def _slots(me: bpy.types.Mesh) -> tuple[int, ...]:
    return tuple(m.as_pointer() if m is not None else 0 for m in me.materials)


def _read(me: bpy.types.Mesh, name: str) -> _Attribute | None:
    attr = me.attributes.get(name)
    if attr is None:
        return None
    how = _BUFFERS.get(attr.data_type)
    if how is None:
        return attr.data_type, attr.domain, None
    prop, dtype, width = how
    values: np.ndarray = np.empty(len(attr.data) * width, dtype=dtype)
    attr.data.foreach_get(prop, values)
    return attr.data_type, attr.domain, values


def _same_attribute(a: _Attribute | None, b: _Attribute | None) -> bool:
    if a is None or b is None:
        return a is b
    if a[:2] != b[:2] or (a[2] is None) != (b[2] is None):
        return False
    return a[2] is None or b[2] is None or np.array_equal(a[2], b[2])


@dataclass(eq=False)
class _Left:
    """What write_mesh left in a mesh: the arrays whose topology it holds and its state."""

    arrays: MeshArrays
    state: MeshState

    def holds_topology_of(self, arrays: MeshArrays) -> bool:
        a, b = self.arrays, arrays
        return len(a.coords) == len(b.coords) and all(
            x is y or (x is not None and y is not None and np.array_equal(x, y)) for x, y in (
                (a.corner_verts, b.corner_verts), (a.face_starts, b.face_starts),
                (a.face_slots, b.face_slots), (a.ug_face, b.ug_face), (a.edges, b.edges),
                (a.ug_back_face, b.ug_back_face)))


# what write_mesh left in each mesh, by session_uid
_LEFT: dict[int, _Left] = {}


def forget_written() -> None:
    """Drop what write_mesh remembers (a file was loaded: its meshes are new)."""
    _LEFT.clear()


def write_mesh(me: bpy.types.Mesh, arrays: MeshArrays,
               materials: list[bpy.types.Material | None]) -> bool:
    """Make ``me`` show ``arrays`` with ``materials``: in place when it still holds exactly
    what the last write left and the topology is the same (only the coordinates and the slots'
    materials are written, and only if they changed; returns False), rebuilt otherwise
    (returns True): so an edit made to the mesh since (moved vertices, other faces, a changed
    slot) is replaced by the def's mesh. A mesh in Edit Mode is left alone (returns False)."""
    if me.is_editmode:
        return False
    left = _LEFT.get(me.session_uid)
    if (left is not None and left.holds_topology_of(arrays)
            and MeshState.of(me).same_as(left.state)):
        _write_in_place(me, left, arrays, materials)
        return False
    _rebuild(me, arrays, materials)
    _LEFT[me.session_uid] = _Left(arrays, MeshState.of(me))
    return True


def _write_in_place(me: bpy.types.Mesh, left: _Left, arrays: MeshArrays,
                    materials: list[bpy.types.Material | None]) -> None:
    co = np.ascontiguousarray(arrays.coords, np.float32).ravel()
    state = left.state
    position = state.attributes["position"]
    held = position[2] if position is not None else None
    if position is not None and held is not None and not np.array_equal(held, co):
        _set_attribute(me, "position", "vector", co)
        me.update()
        state.attributes["position"] = (position[0], position[1], co)
    if tuple(me.materials) != tuple(materials):
        set_slots(me, materials, arrays.face_slots)
        state.materials = _slots(me)
    left.arrays = arrays


def set_slots(me: bpy.types.Mesh, materials: list[bpy.types.Material | None],
              face_slots: np.ndarray) -> None:
    """Give ``me`` the material slots ``materials``, its faces keeping slots ``face_slots``.

    A slot is assigned in place where the count holds: clearing a mesh's materials drops its
    ``material_index`` attribute (every face would show the first slot), so after a clear the
    faces' slots are written again."""
    if len(me.materials) == len(materials):
        for k, mat in enumerate(materials):
            if me.materials[k] != mat:
                me.materials[k] = mat
        return
    me.materials.clear()
    for mat in materials:
        me.materials.append(mat)
    if len(materials) > 1 and len(me.polygons):
        mi = me.attributes.get("material_index") or me.attributes.new(
            "material_index", "INT", "FACE")
        mi.data.foreach_set("value", face_slots.astype(np.int32))


def _rebuild(me: bpy.types.Mesh, arrays: MeshArrays,
             materials: list[bpy.types.Material | None]) -> None:
    fresh = new_mesh("bump tmp", arrays, materials)
    try:
        # a mesh cannot be swapped under the objects that use it: copy the fresh one over, all
        # of its attributes (flat shading, ug_face, …) at once, through BMesh in C (which
        # clamps each face's material index to the slots the mesh has: set_slots writes them)
        bm = bmesh.new()
        try:
            bm.from_mesh(fresh)
            bm.to_mesh(me)
        finally:
            bm.free()
        set_slots(me, materials, arrays.face_slots)
        me.update()
    finally:
        bpy.data.meshes.remove(fresh)
