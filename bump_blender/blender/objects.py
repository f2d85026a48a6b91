"""Objects from the plan: one Blender object per :class:`~..core.plan.object_plan.ObjectPlan`,
parented as the plan says, with its channels at T0, its mesh, its inherited colour's slot, its
visibility and where in the file it comes from (``ug_source``/``ug_line``/``ug_label``).

The root object of each file is named after it and carries the axis conversion (UG is Y-up:
+90° about X for ``up_axis='Y'``) and ``scale``; everything below it is in UG coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import bpy
from mathutils import Matrix

from ..core.plan.approximations import approximations
from ..core.plan.import_plan import FilePlan
from ..core.plan.object_plan import ObjectPlan
from ..core.plan.options import ImportOptions
from ..core.ufo import model as m
from .materials import MaterialCache

EMPTY_SIZE = 0.25  # display size of the empties that carry a transformation
APPROXIMATIONS_PROP = "bump_approximations"  # on the root: file:line of what Blender
# shows only approximately (core/plan/approximations.py), reported by the operator


def axis_matrix(options: ImportOptions) -> Matrix:
    """The root's matrix: UG coordinates → Blender's (Z-up) world, scaled."""
    rot = Matrix.Rotation(math.pi / 2.0, 4, "X") if options.up_axis == "Y" else Matrix()
    return rot @ Matrix.Scale(options.scale, 4)


def build_objects(fp: FilePlan, options: ImportOptions, mesh_of: dict[int, bpy.types.Mesh],
                  materials: MaterialCache, collection: bpy.types.Collection,
                  step: Callable[[], None]) -> dict[ObjectPlan, bpy.types.Object]:
    """Every planned object of one file, linked into ``collection``; ``mesh_of``: the mesh
    datablock of each mesh plan, by ``id``; ``step`` is called once per object (progress)."""
    objects: dict[ObjectPlan, bpy.types.Object] = {}
    source = str(fp.path)
    for plan in fp.root.walk():
        info = fp.objects[plan]
        data = mesh_of[id(info.mesh)] if info.mesh is not None else None
        obj = bpy.data.objects.new(plan.name, data)
        collection.objects.link(obj)
        objects[plan] = obj
        if plan.parent is None:
            obj.matrix_basis = axis_matrix(options)
        else:
            obj.parent = objects[plan.parent]
            set_channels(obj, plan, options.time_initial)
        if data is None:
            obj.empty_display_size = EMPTY_SIZE
        elif info.mesh is not None and info.mesh.inherited_slot is not None:
            slot = obj.material_slots[info.mesh.inherited_slot]
            slot.link = "OBJECT"
            slot.material = materials.get(plan.inherited)
        if not info.visible:
            obj.hide_viewport = obj.hide_render = True
        tag(obj, plan.node, source, plan.label)
        step()
    _tag_root(objects[fp.root], fp, options)
    return objects


def _tag_root(root: bpy.types.Object, fp: FilePlan, options: ImportOptions) -> None:
    root["ug_source"] = str(fp.path)
    root["ug_time_initial"] = options.time_initial
    root["ug_time_increment"] = options.time_increment
    root["ug_frame_start"] = options.frame_start
    if fp.skipped_faces:
        root["ug_skipped_faces"] = fp.skipped_faces
    if fp.skipped_exec:
        root["bump_skipped_exec"] = fp.skipped_exec
    notes = approximations(fp.anim, fp.root)
    if notes:
        root[APPROXIMATIONS_PROP] = notes


def set_channels(obj: bpy.types.Object, plan: ObjectPlan, t0: float) -> None:
    """The object's location, rotation (in the plan's rotation mode) and scale at T0."""
    loc, rot, scale = plan.channels_at(t0)
    mode = plan.segment.rotation_mode if plan.segment is not None else "XYZ"
    if plan.matrix_part is not None:
        mode = "QUATERNION"
    obj.rotation_mode = mode
    obj.location = loc
    obj.scale = scale
    if mode == "QUATERNION":
        obj.rotation_quaternion = rot
    elif mode == "AXIS_ANGLE":
        obj.rotation_axis_angle = rot
    else:
        obj.rotation_euler = rot


def tag(idb: bpy.types.ID, node: m.Node | None, fallback: str, label: str) -> None:
    """Where ``idb`` comes from: the file and line of ``node`` (else ``fallback``, line 0)."""
    if node is not None:
        filename, line, _col = node.source.where(node.offset)
    else:
        filename, line = fallback, 0
    idb["ug_source"] = filename
    idb["ug_line"] = line
    if label:
        idb["ug_label"] = label
