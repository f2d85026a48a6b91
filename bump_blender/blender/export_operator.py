"""Object ▸ Animation ▸ Prepare UNIGRAFIX for Export: the step before File ▸ Export ▸ glTF,
USD, Alembic or FBX, on the open scene (:func:`.export_prep.prepare_for_export`, what
``bump-convert`` does before it exports). One undo step undoes it."""

from __future__ import annotations

import bpy


def _imported_roots(scene) -> list:
    """The root objects of the scene's UNIGRAFIX imports."""
    return [obj for obj in scene.objects if "ug_source" in obj and obj.parent is None]


class OBJECT_OT_bump_prepare_export(bpy.types.Operator):
    """Make the scene's UNIGRAFIX imports export faithfully with Blender's glTF, USD, Alembic
    and FBX exporters: meval/mexecute geometry baked over the frame range, appear/disappear
    keyed as zero scale (no exporter carries animated visibility)"""

    bl_idname = "object.bump_prepare_export"
    bl_label = "Prepare UNIGRAFIX for Export"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender wants a set)

    @classmethod
    def poll(cls, context):
        if context.scene is None or not _imported_roots(context.scene):
            cls.poll_message_set("The scene holds no imported UNIGRAFIX scene")
            return False
        return True

    def execute(self, context):
        from ..core.errors import UfoError
        from .export_prep import PrepareError, prepare_for_export

        try:
            done = prepare_for_export(context.scene)
        except (PrepareError, UfoError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not done:
            self.report({"INFO"}, "Nothing to prepare: the scene exports as it is")
            return {"FINISHED"}
        self.report({"INFO"}, f"Prepared for export: {len(done)} objects baked or rekeyed")
        return {"FINISHED"}


def menu_func(self, context):
    self.layout.operator(OBJECT_OT_bump_prepare_export.bl_idname)


_registered = False


def register() -> None:
    global _registered
    if _registered:
        return
    bpy.utils.register_class(OBJECT_OT_bump_prepare_export)
    bpy.types.VIEW3D_MT_object_animation.append(menu_func)
    _registered = True


def unregister() -> None:
    global _registered
    if not _registered:
        return
    bpy.types.VIEW3D_MT_object_animation.remove(menu_func)
    bpy.utils.unregister_class(OBJECT_OT_bump_prepare_export)
    _registered = False
