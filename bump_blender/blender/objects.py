"""Objects from the plan: one Blender object per :class:`~..core.plan.object_plan.ObjectPlan`,
parented as the plan says, with its channels at T0, its mesh, its inherited colour's slot, its
visibility and where in the file it comes from (``ug_source``/``ug_line``/``ug_label``).

The root object of each file is named after it and carries the axis conversion (UG is Y-up,
-Z forward: +90° about X) and ``scale``; everything below it is in UG coordinates.
"""

from __future__ import annotations

from collections.abc import Callable

import bpy
from bpy_extras.io_utils import axis_conversion
from mathutils import Matrix

from ..core.plan.approximations import approximations
from ..core.plan.import_plan import FilePlan, MeshPlan
from ..core.plan.object_plan import ObjectPlan
from ..core.plan.options import ImportOptions
from ..core.plan.slots import TwoSided
from ..core.ufo import model as m
from .instancers import Instancers, points_mesh
from .materials import MaterialCache

EMPTY_SIZE = 0.25  # display size of the empties that carry a transformation
APPROXIMATIONS_PROP = "bump_approximations"  # on the root: file:line of what Blender
# shows only approximately (core/plan/approximations.py), reported by the operator


def axis_matrix(options: ImportOptions) -> Matrix:
    """The root's matrix: the file's axes → Blender's (its forward axis to +Y, its up axis to
    +Z: for UNIGRAFIX's -Z and Y, +90° about X), scaled."""
    rot = axis_conversion(from_forward=options.forward_axis, from_up=options.up_axis)
    return rot.to_4x4() @ Matrix.Scale(options.scale, 4)


def build_objects(fp: FilePlan, options: ImportOptions, mesh_of: dict[int, bpy.types.Mesh],
                  materials: MaterialCache, collection: bpy.types.Collection,
                  step: Callable[[], None]) -> dict[ObjectPlan, bpy.types.Object]:
    """Every planned object of one file, linked into ``collection``; ``mesh_of``: the mesh
    datablock of each mesh plan, by ``id``; ``step`` is called once per object (progress)."""
    objects: dict[ObjectPlan, bpy.types.Object] = {}
    source = str(fp.path)
    instancers = Instancers(collection, fp.name)
    for plan in fp.root.walk():
        info = fp.objects[plan]
        data = mesh_of[id(info.mesh)] if info.mesh is not None else None
        if plan.instances is not None and info.mesh is not None:
            obj = bpy.data.objects.new(plan.name, points_mesh(plan.name, plan.instances))
            instancers.attach(obj, data, info.mesh.inherited_slot,
                              materials.get(plan.inherited))
            data = None  # its material slots are the prototype's
        else:
            obj = bpy.data.objects.new(plan.name, data)
        collection.objects.link(obj)
        objects[plan] = obj
        if plan.parent is None:
            obj.matrix_basis = axis_matrix(options)
        else:
            obj.parent = objects[plan.parent]
            set_channels(obj, plan, options.time_initial)
        if obj.data is None:
            obj.empty_display_size = EMPTY_SIZE
        elif data is not None and info.mesh is not None:
            _link_inherited(obj, info.mesh, plan.inherited, materials)
        if not info.visible:
            obj.hide_viewport = obj.hide_render = True
        tag(obj, plan.node, source, plan.label)
        step()
    _tag_root(objects[fp.root], fp, options)
    return objects


def _link_inherited(obj: bpy.types.Object, mesh: MeshPlan, inherited: m.Color | None,
                    materials: MaterialCache) -> None:
    """The object's own materials in the slots that show its inherited colour: the inherited
    slot, and each two-sided slot with an inherited side (its other side's colour kept)."""
    if mesh.inherited_slot is not None:
        _link(obj, mesh.inherited_slot, materials.get(inherited))
    for k in mesh.object_slots:
        two = mesh.slots[k]
        assert isinstance(two, TwoSided)
        front = inherited if two.front is None else two.front
        back = inherited if two.back is None else two.back
        _link(obj, k, materials.get(TwoSided(front, back)))


def _link(obj: bpy.types.Object, k: int, material: bpy.types.Material) -> None:
    slot = obj.material_slots[k]
    slot.link = "OBJECT"
    slot.material = material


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
