"""UNIGRAFIX colours → Blender materials (semantics §5).

Each UG colour is one material named exactly like the colour, its RGBA from
:func:`.core.engine.colors.rgba`: the
Principled BSDF's Base Color and Alpha, and the viewport colour
(``diffuse_color``, what Workbench and Solid mode show). A translucent colour (alpha < 1) renders
blended. Faces no colour reaches use one neutral default material.

A material carries the custom property ``ug_rgba``. An existing material is reused only when it
has that property with the same values (so re-importing a file, or importing a second file with
the same colours, shares materials); otherwise a new one is made and Blender gives it a numbered
name (``b.001``) rather than touching a material we did not make.
"""

from __future__ import annotations

import bpy

from ..core.engine.colors import DEFAULT_RGBA, rgba
from ..core.ufo import model as m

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
    return len(have) == 4 and all(abs(a - b) <= _TOLERANCE for a, b in zip(have, values,
                                                                             strict=True))


def _setup(mat: bpy.types.Material, values: tuple[float, float, float, float]) -> None:
    mat[PROPERTY] = list(values)
    mat.diffuse_color = values
    if mat.node_tree is None:  # Blender 4.x; 5.x materials always have nodes
        mat.use_nodes = True
    bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = values
        bsdf.inputs["Alpha"].default_value = values[3]
        bsdf.inputs["Roughness"].default_value = 1.0
    mat.roughness = 1.0
    if values[3] < 1.0:
        mat.surface_render_method = "BLENDED"
        if hasattr(mat, "blend_method"):
            mat.blend_method = "BLEND"


class MaterialCache:
    """The materials of one import: one per UG colour, made or reused on first request."""

    def __init__(self) -> None:
        self._by_color: dict[int, bpy.types.Material] = {}
        self._by_values: dict[tuple[str, tuple[float, ...]], bpy.types.Material] = {}

    def get(self, color: m.Color | None) -> bpy.types.Material:
        """The material of a colour statement (the neutral default for None)."""
        key = id(color)
        mat = self._by_color.get(key)
        if mat is None:
            name = DEFAULT_NAME if color is None else (color.name or "UG colour")
            values = tuple(float(v) for v in (DEFAULT_RGBA if color is None else rgba(color)))
            mat = self._material(name, values)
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
            _setup(mat, values)  # type: ignore[arg-type]
        self._by_values[(name, values)] = mat
        return mat
