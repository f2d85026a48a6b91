"""Blender's own exporters, chosen by format, with the settings that keep a bump scene's
animation: what ``bump-convert`` calls after :func:`.export_prep.prepare_for_export`.

Every format samples the scene on every frame of its range (glTF: forced sampling of the
scene's animation; FBX: baked with no simplification; USD and Alembic: one time sample per
frame), so what is read back at a frame is what Blender evaluated there. The options are
filtered by what the running Blender's operator has (4.5 and 5.2 differ: USD's and Alembic's
``visible_objects_only`` are gone in 5.x).
"""

from __future__ import annotations

import contextlib
import importlib
from collections.abc import Callable, Iterator
from typing import Any

import bpy

__all__ = ["ADDONS", "export"]

# format → the bundled add-on that holds its exporter (USD and Alembic are built in)
ADDONS = {"gltf": "io_scene_gltf2", "fbx": "io_scene_fbx"}


def _gltf(path: str, scene: bpy.types.Scene) -> dict[str, Any]:
    return {"filepath": path,
            "export_format": "GLB" if path.lower().endswith(".glb") else "GLTF_SEPARATE",
            "export_animations": True, "export_animation_mode": "SCENE",
            "export_force_sampling": True, "export_frame_range": True,
            "export_optimize_animation_size": False, "export_anim_scene_split_object": False,
            "export_optimize_animation_keep_anim_object": True, "export_morph": True,
            "export_morph_animation": True, "export_morph_normal": False,
            "export_cameras": True, "export_lights": True, "export_yup": True,
            "use_visible": True, "export_extras": False}


def _fbx(path: str, scene: bpy.types.Scene) -> dict[str, Any]:
    return {"filepath": path, "bake_anim": True, "bake_anim_use_all_bones": False,
            "bake_anim_use_nla_strips": False, "bake_anim_use_all_actions": False,
            "bake_anim_force_startend_keying": True, "bake_anim_step": 1.0,
            "bake_anim_simplify_factor": 0.0, "use_visible": True,
            "object_types": {"MESH", "EMPTY", "CAMERA", "LIGHT"}, "add_leaf_bones": False}


def _usd(path: str, scene: bpy.types.Scene) -> dict[str, Any]:
    return {"filepath": path, "export_animation": True, "export_shapekeys": False,
            "visible_objects_only": True, "export_materials": True,
            "generate_preview_surface": True, "export_textures": False,
            "export_textures_mode": "KEEP",
            "export_custom_properties": False, "export_lights": True, "export_cameras": True}


def _alembic(path: str, scene: bpy.types.Scene) -> dict[str, Any]:
    return {"filepath": path, "start": scene.frame_start, "end": scene.frame_end,
            "visible_objects_only": True, "export_custom_properties": False,
            "face_sets": True, "evaluation_mode": "RENDER"}


# format → (the operator's path under bpy.ops, its options for a path)
_EXPORTERS: dict[str, tuple[str, Callable[[str, bpy.types.Scene], dict[str, Any]]]] = {
    "gltf": ("export_scene.gltf", _gltf),
    "fbx": ("export_scene.fbx", _fbx),
    "usd": ("wm.usd_export", _usd),
    "abc": ("wm.alembic_export", _alembic),
}


def operator(path: str) -> Any:
    """``bpy.ops.<path>`` (e.g. ``export_scene.gltf``)."""
    group, name = path.split(".")
    return getattr(getattr(bpy.ops, group), name)


@contextlib.contextmanager
def addon_enabled(fmt: str) -> Iterator[None]:
    """The bundled add-on the format's exporter or importer is in, enabled while inside (USD
    and Alembic are built in). One this enabled is disabled again on the way out: an add-on
    left enabled keeps its Python handlers registered, and bpy as a module (4.5) then never
    exits."""
    if fmt not in ADDONS:
        yield
        return
    addon_utils = importlib.import_module("addon_utils")  # Blender's own, once bpy is there
    was_enabled = addon_utils.check(ADDONS[fmt])[1]
    if not was_enabled:
        addon_utils.enable(ADDONS[fmt], default_set=True)
    try:
        yield
    finally:
        if not was_enabled:
            addon_utils.disable(ADDONS[fmt], default_set=True)


def supported(op: Any, options: dict[str, Any]) -> dict[str, Any]:
    """The ``options`` this Blender's operator ``op`` has (the rest are left out)."""
    known = {p.identifier for p in op.get_rna_type().properties}
    return {k: v for k, v in options.items() if k in known}


@contextlib.contextmanager
def _lamps_by_strength(scene: bpy.types.Scene, fmt: str) -> Iterator[None]:
    """glTF: the scene's engine set to EEVEE while exporting, where Blender calls it
    ``BLENDER_EEVEE`` (5.x). Blender 5's lights all have a Cycles node tree, and its glTF
    exporter takes a lamp's intensity from that tree's Emission node (1.0, a factor) unless the
    engine is EEVEE, instead of from the lamp's strength: every sun would be written at 1."""
    engines = bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items.keys()
    if fmt != "gltf" or "BLENDER_EEVEE" not in engines or scene.render.engine == "BLENDER_EEVEE":
        yield
        return
    engine = scene.render.engine
    scene.render.engine = "BLENDER_EEVEE"
    try:
        yield
    finally:
        scene.render.engine = engine


def export(fmt: str, path: str, scene: bpy.types.Scene) -> None:
    """Write ``scene`` to ``path`` with Blender's exporter for ``fmt`` (gltf, fbx, usd, abc).
    Raises RuntimeError when the exporter reports a failure."""
    name, options = _EXPORTERS[fmt]
    with addon_enabled(fmt), _lamps_by_strength(scene, fmt):
        op = operator(name)
        result = op(**supported(op, options(path, scene)))
    if result != {"FINISHED"}:
        raise RuntimeError(f"Blender's {name} exporter did not finish ({', '.join(result)})")
