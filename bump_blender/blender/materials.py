"""UNIGRAFIX colours → Blender materials (semantics §5).

Each UG colour is one material named exactly like the colour, its RGBA from
:func:`.core.engine.colors.rgba`: the
Principled BSDF's Base Color and Alpha, and the viewport colour
(``diffuse_color``, what Workbench and Solid mode show). A translucent colour (alpha < 1) renders
blended. Faces no colour reaches use one neutral default material.

A polygon that shows two UG faces, one on each side, with different colours
(:mod:`..core.plan.two_sided`) gets a material named ``front|back`` whose Mix Shader picks the
back colour's BSDF where the Geometry node says Backfacing (Cycles and EEVEE; Workbench and
Solid mode show the front colour).

A material carries the custom property ``ug_rgba`` (eight values for a two-sided one). An
existing material is reused only when it has that property with the same values (so
re-importing a file, or importing a second file with the same colours, shares materials);
otherwise a new one is made and Blender gives it a numbered name (``b.001``) rather than
touching a material we did not make.
"""

from __future__ import annotations

import bpy

from ..core.engine.colors import DEFAULT_RGBA, rgba
from ..core.plan.slots import SlotColor, TwoSided, slot_key

__all__ = ["DEFAULT_NAME", "PROPERTY", "MaterialCache"]

PROPERTY = "ug_rgba"
DEFAULT_NAME = "UG default"
_TOLERANCE = 1e-6


def _matches(mat: bpy.types.Material, values: tuple[float, ...]) -> bool:
    if mat.library is not None or PROPERTY not in mat:
        return False
    try:  # someone else's property of that name may hold anything
        have = [float(v) for v in mat[PROPERTY]]
    except (TypeError, ValueError):
        return False
    return len(have) == len(values) and all(abs(a - b) <= _TOLERANCE
                                            for a, b in zip(have, values, strict=True))


def _setup(mat: bpy.types.Material, values: tuple[float, ...]) -> None:
    """r, g, b, a (four values), or the front's and the back's (eight: two-sided)."""
    mat[PROPERTY] = list(values)
    front = values[:4]
    mat.diffuse_color = front
    if mat.node_tree is None:  # Blender 4.x; 5.x materials always have nodes
        mat.use_nodes = True
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is not None:
        _set_bsdf(bsdf, front)
        if len(values) == 8:
            _add_back(mat.node_tree, bsdf, values[4:])
    mat.roughness = 1.0
    if min(values[3::4]) < 1.0:
        mat.surface_render_method = "BLENDED"
        if hasattr(mat, "blend_method"):
            mat.blend_method = "BLEND"


def _set_bsdf(bsdf: bpy.types.ShaderNode, values: tuple[float, ...]) -> None:
    bsdf.inputs["Base Color"].default_value = values
    bsdf.inputs["Alpha"].default_value = values[3]
    bsdf.inputs["Roughness"].default_value = 1.0


def _add_back(tree: bpy.types.NodeTree, front: bpy.types.ShaderNode,
              values: tuple[float, ...]) -> None:
    """Surface = mix(front BSDF, back BSDF, Backfacing)."""
    output = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
    back = tree.nodes.new("ShaderNodeBsdfPrincipled")
    _set_bsdf(back, values)
    geometry = tree.nodes.new("ShaderNodeNewGeometry")
    mix = tree.nodes.new("ShaderNodeMixShader")
    tree.links.new(geometry.outputs["Backfacing"], mix.inputs["Fac"])
    tree.links.new(front.outputs["BSDF"], mix.inputs[1])
    tree.links.new(back.outputs["BSDF"], mix.inputs[2])
    tree.links.new(mix.outputs["Shader"], output.inputs["Surface"])
    back.location = front.location.x, front.location.y - 700
    geometry.location = front.location.x, front.location.y + 250
    mix.location = output.location.x - 200, output.location.y


def _identity(color: SlotColor) -> tuple[str, tuple[float, ...]]:
    """A slot's material name and ug_rgba values."""
    if isinstance(color, TwoSided):
        (fname, fvalues), (bname, bvalues) = _identity(color.front), _identity(color.back)
        return f"{fname}|{bname}", fvalues + bvalues
    name = DEFAULT_NAME if color is None else (color.name or "UG colour")
    return name, tuple(float(v) for v in (DEFAULT_RGBA if color is None else rgba(color)))


class MaterialCache:
    """The materials of one import: one per UG colour, made or reused on first request."""

    def __init__(self) -> None:
        self._by_color: dict[object, bpy.types.Material] = {}
        self._by_values: dict[tuple[str, tuple[float, ...]], bpy.types.Material] = {}

    def get(self, color: SlotColor) -> bpy.types.Material:
        """The material of a colour statement (the neutral default for None), or of a
        two-sided polygon's two."""
        key = slot_key(color)
        mat = self._by_color.get(key)
        if mat is None:
            mat = self._material(*_identity(color))
            self._by_color[key] = mat
        return mat

    def _material(self, name: str, values: tuple[float, ...]) -> bpy.types.Material:
        mat = self._by_values.get((name, values))
        if mat is not None:
            return mat
        existing = bpy.data.materials.get(name)
        if existing is not None and _matches(existing, values):
            mat = existing
        else:  # look for an earlier import's numbered copy (b.001) with these values
            mat = next((x for x in bpy.data.materials
                        if x.name.startswith(name + ".") and x.name[len(name) + 1:].isdigit()
                        and _matches(x, values)), None)
        if mat is None:
            mat = bpy.data.materials.new(name)
            _setup(mat, values)
        self._by_values[(name, values)] = mat
        return mat
