"""Big arrays as Geometry Nodes instances (the plan's :mod:`..core.plan.array_instances`).

An instancer object's own mesh is a point per copy carrying the copy's full matrix in a
``FLOAT4X4`` point attribute (``ug_matrix``; the point sits at the copy's origin, for the
viewport's bounds). Its Geometry Nodes modifier puts the def's mesh on every point and gives
each instance that matrix (Instance on Points, then Set Instance Transform from the named
attribute), so mirrors and shears stay exact, as Blender's USD importer does with point
instancers. The def's mesh is shown through a *prototype* object in a hidden collection of
the file's (``<file> prototypes``), one per mesh and inherited colour: its object-linked last
material slot holds the colour that the copies inherit (semantics §5). One node group per
prototype (the Object Info node names it) serves every instancer of it.
"""

from __future__ import annotations

import bpy
import numpy as np

__all__ = ["MATRIX_ATTRIBUTE", "Instancers"]

MATRIX_ATTRIBUTE = "ug_matrix"
GROUP_NAME = "UG array instances"


def points_mesh(name: str, matrices: np.ndarray) -> bpy.types.Mesh:
    """A mesh of one point per matrix ((n, 4, 4), column vectors) with the matrix as a
    ``FLOAT4X4`` point attribute (Blender's matrices are stored column by column)."""
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(matrices))
    me.vertices.foreach_set("co", np.ascontiguousarray(matrices[:, :3, 3],
                                                       dtype=np.float32).ravel())
    attr = me.attributes.new(MATRIX_ATTRIBUTE, "FLOAT4X4", "POINT")
    columns = np.ascontiguousarray(matrices.transpose(0, 2, 1), dtype=np.float32)
    attr.data.foreach_set("value", columns.ravel())
    me.update()
    return me


def _node_group(prototype: bpy.types.Object) -> bpy.types.GeometryNodeTree:
    """Points in, ``prototype`` instanced on each with the point's matrix."""
    group = bpy.data.node_groups.new(f"{GROUP_NAME}: {prototype.name}", "GeometryNodeTree")
    face = group.interface
    face.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    face.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    nodes, links = group.nodes, group.links
    given, result = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    info = nodes.new("GeometryNodeObjectInfo")
    info.transform_space = "ORIGINAL"
    info.inputs["As Instance"].default_value = True
    info.inputs["Object"].default_value = prototype
    on_points = nodes.new("GeometryNodeInstanceOnPoints")
    matrix = nodes.new("GeometryNodeInputNamedAttribute")
    matrix.data_type = "FLOAT4X4"
    matrix.inputs["Name"].default_value = MATRIX_ATTRIBUTE
    placed = nodes.new("GeometryNodeSetInstanceTransform")
    links.new(given.outputs[0], on_points.inputs["Points"])
    links.new(info.outputs["Geometry"], on_points.inputs["Instance"])
    links.new(on_points.outputs["Instances"], placed.inputs["Instances"])
    links.new(matrix.outputs["Attribute"], placed.inputs["Transform"])
    links.new(placed.outputs["Instances"], result.inputs[0])
    for k, node in enumerate((given, info, matrix, on_points, placed, result)):  # for people
        node.location = (200.0 * k, 0.0)
    return group


class Instancers:
    """The prototypes and the node group of one file's import, made as instancers need them."""

    def __init__(self, collection: bpy.types.Collection, file_name: str) -> None:
        self.collection = collection
        self.file_name = file_name
        self.prototypes: dict[tuple[int, str], bpy.types.GeometryNodeTree] = {}
        self.hidden: bpy.types.Collection | None = None

    def attach(self, obj: bpy.types.Object, mesh: bpy.types.Mesh, inherited_slot: int | None,
               inherited: bpy.types.Material) -> None:
        """Make ``obj`` (a points mesh) instance ``mesh``, its faces without a colour of their
        own in ``inherited``."""
        modifier = obj.modifiers.new("UG instances", "NODES")
        modifier.node_group = self._group(mesh, inherited_slot, inherited)

    def _group(self, mesh: bpy.types.Mesh, inherited_slot: int | None,
               inherited: bpy.types.Material) -> bpy.types.GeometryNodeTree:
        """The node group instancing the prototype of ``mesh`` in ``inherited`` (made once)."""
        key = (mesh.as_pointer(), inherited.name if inherited_slot is not None else "")
        group = self.prototypes.get(key)
        if group is None:
            proto = bpy.data.objects.new(f"{mesh.name} prototype", mesh)
            self._hidden().objects.link(proto)
            if inherited_slot is not None:
                slot = proto.material_slots[inherited_slot]
                slot.link = "OBJECT"
                slot.material = inherited
            group = self.prototypes[key] = _node_group(proto)
        return group

    def _hidden(self) -> bpy.types.Collection:
        """The file's collection of prototypes: hidden, evaluated only as the modifiers'
        inputs."""
        if self.hidden is None:
            self.hidden = bpy.data.collections.new(f"{self.file_name} prototypes")
            self.hidden.hide_viewport = self.hidden.hide_render = True
            self.collection.children.link(self.hidden)
        return self.hidden
