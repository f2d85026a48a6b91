"""File ▸ Import ▸ UNIGRAFIX: the operator, its menu entry and drag-and-drop FileHandler.

``import_scene.unigrafix`` imports one or several ``.ug``/``.ufo`` files through
:func:`.importer.import_files`. An error in a file shows as ``file:line:col: message`` in the
report area and leaves bpy.data as it was; the operator then returns CANCELLED (so no undo step
is pushed); on success one undo step undoes the whole import.
"""

from __future__ import annotations

import os
import traceback

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    StringProperty,
)
from bpy_extras.io_utils import ExportHelper, ImportHelper, poll_file_object_drop

__all__ = ["EXPORT_SCENE_OT_bump_farm_blend", "IMPORT_SCENE_OT_unigrafix", "IO_FH_unigrafix",
           "OBJECT_OT_bump_bake", "register", "unregister"]

EXTENSIONS = (".ug", ".ufo")
SINGLE_PRECISION_TIMES = ("time_initial", "time_increment", "fps")
NOT_OPTIONS = ("filepath", "filter_glob", "files", "directory")  # the file browser's


class IMPORT_SCENE_OT_unigrafix(bpy.types.Operator, ImportHelper):
    """Import UNIGRAFIX scenes and their bump motions (.ug, .ufo)"""

    bl_idname = "import_scene.unigrafix"
    bl_label = "Import UNIGRAFIX"
    bl_options = {"REGISTER", "UNDO", "PRESET"}  # noqa: RUF012 (Blender wants a set)

    filename_ext = ".ug"
    filter_glob: StringProperty(default="*.ug;*.ufo", options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement,
                              options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})

    time_initial: FloatProperty(
        name="Initial Time", default=0.0,
        description="Motion time T shown at the start frame")
    time_increment: FloatProperty(
        name="Time Increment", default=0.0, min=0.0, precision=4,
        description="Motion time added per frame (frame start + k shows T = initial + "
                    "k·increment). 0 is Auto: 1 if that gives the motions at least 24 frames, "
                    "else the largest of 0.5, 0.4, 0.25, 0.2, 0.1, 0.05, 0.04 … that does")
    frame_count: IntProperty(
        name="Frames", default=0, min=0,
        description="Number of frames; 0 takes it from the extent of the motions")
    frame_start: IntProperty(
        name="Start Frame", default=1,
        description="The frame that shows the initial time")
    fps: FloatProperty(
        name="Frame Rate", default=30.0, min=0.001, soft_max=120.0,
        description="Frames per second of the scene")
    up_axis: EnumProperty(
        name="Up Axis", default="Y",
        items=(("Y", "Y Up", "The file is Y-up (UNIGRAFIX scenes): rotate +90° about X"),
               ("Z", "Z Up", "The file is already Z-up (e.g. architecture data)")),
        description="Which axis of the file points up")
    scale: FloatProperty(
        name="Scale", default=1.0, soft_min=0.001, soft_max=1000.0,
        description="Scale of the file's root object")
    allow_exec: BoolProperty(
        name="Allow mexecute (runs shell commands)", default=False,
        description="Run the shell commands of mexecute statements. Only for files you trust")
    bake_geometry: BoolProperty(
        name="Bake meval/mexecute Geometry", default=False,
        description="Bake changing geometry over the frame range (shape keys, or one mesh per "
                    "frame), so the .blend plays and renders without this extension")
    set_frame_range: BoolProperty(
        name="Set Frame Range", default=True,
        description="Set the scene's frame range, current frame and frame rate to the "
                    "motions; off keeps the scene's own")
    set_camera: BoolProperty(
        name="Set Active Camera", default=True,
        description="Make the file's camera (or, if it has none, a new camera framing the "
                    "scene) the scene's camera; off keeps the scene's own")
    set_world: BoolProperty(
        name="Set World Color", default=True,
        description="Set the World colour from the file's ambient light; off keeps the "
                    "scene's own")

    def invoke(self, context, event):
        return self.invoke_popup(context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for panel_id, title, props in (
            ("UG_import_time", "Time", ("time_initial", "time_increment", "frame_count",
                                        "frame_start", "fps", "set_frame_range")),
            ("UG_import_scene", "Scene", ("set_camera", "set_world")),
            ("UG_import_transform", "Transform", ("up_axis", "scale")),
            ("UG_import_geometry", "Changing Geometry", ("allow_exec", "bake_geometry")),
        ):
            header, body = layout.panel(panel_id, default_closed=False)
            header.label(text=title)
            if body is not None:
                for prop in props:
                    body.prop(self, prop)

    def filepaths(self) -> list[str]:
        if self.files and self.directory:
            paths = [os.path.join(self.directory, f.name) for f in self.files if f.name]
            if paths:
                return paths
        return [self.filepath]

    def execute(self, context):
        from ..core.errors import OptionError, UfoError
        from ..core.plan.framemap import intended_double
        from . import importer
        from .objects import APPROXIMATIONS_PROP

        options = self.as_keywords(ignore=NOT_OPTIONS)  # the fields of ImportOptions
        for name in SINGLE_PRECISION_TIMES:  # FloatProperty is 32-bit (semantics §22)
            options[name] = intended_double(options[name])
        paths = self.filepaths()
        try:
            roots = importer.import_files(context, paths, options)
        except UfoError as e:
            self.report({"ERROR"}, str(e.located(paths[0], 1, 1)))
            return {"CANCELLED"}
        except (OptionError, OSError) as e:  # an option out of range: file:line:col all the same
            self.report({"ERROR"}, f"{paths[0]}:1:1: {e}")
            return {"CANCELLED"}
        except Exception as e:  # a bug: nothing was imported; say so and keep the traceback
            traceback.print_exc()
            self.report({"ERROR"}, f"UNIGRAFIX import failed ({type(e).__name__}: {e})")
            return {"CANCELLED"}
        skipped = [where for r in roots for where in r.get("bump_skipped_exec", ())]
        if skipped:
            self.report({"WARNING"}, "mexecute not run (Allow mexecute is off): "
                        + ", ".join(skipped))
        for note in (n for r in roots for n in r.get(APPROXIMATIONS_PROP, ())):
            self.report({"WARNING"}, note)
        self.report({"INFO"}, f"Imported {', '.join(r.name for r in roots)}")
        return {"FINISHED"}


def _bump_root(obj):
    """The imported root an object belongs to (the one holding the scene text), or None."""
    from .live import TEXT_PROP

    while obj is not None:
        if obj.get(TEXT_PROP):
            return obj
        obj = obj.parent
    return None


class OBJECT_OT_bump_bake(bpy.types.Operator):
    """Bake the meval/mexecute geometry of the active object's UNIGRAFIX import over the
    scene's frame range, so it plays and renders without this extension"""

    bl_idname = "object.bump_bake_geometry"
    bl_label = "Bake UNIGRAFIX Geometry"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender wants a set)

    use_scene_range: BoolProperty(
        name="Scene Frame Range", default=True,
        description="Bake the scene's frame range; off bakes Start to End below")
    frame_start: IntProperty(name="Start", default=1, description="First frame to bake")
    frame_end: IntProperty(name="End", default=250, description="Last frame to bake")

    @classmethod
    def poll(cls, context):
        if _bump_root(context.active_object) is None:
            cls.poll_message_set("The active object is not part of an imported UNIGRAFIX "
                                 "scene with meval/mexecute geometry")
            return False
        return True

    def invoke(self, context, event):
        if self.use_scene_range or self.frame_end < self.frame_start:
            self.frame_start, self.frame_end = context.scene.frame_start, context.scene.frame_end
        return context.window_manager.invoke_props_dialog(self)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "use_scene_range")
        col = layout.column(align=True)
        col.enabled = not self.use_scene_range
        col.prop(self, "frame_start")
        col.prop(self, "frame_end")

    def frame_range(self, scene) -> tuple[int, int]:
        if self.use_scene_range:
            return scene.frame_start, scene.frame_end
        return self.frame_start, self.frame_end

    def execute(self, context):
        from ..core.errors import UfoError
        from . import bake

        root = _bump_root(context.active_object)
        first, last = self.frame_range(context.scene)
        if last < first:
            self.report({"ERROR"}, f"End ({last}) is before Start ({first})")
            return {"CANCELLED"}
        try:
            done = bake.bake(root, first, last)
        except UfoError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not done:
            self.report({"INFO"}, f"{root.name}: nothing left to bake")
            return {"CANCELLED"}
        self.report({"INFO"}, "; ".join(f"{k}: {v}" for k, v in done.items()))
        return {"FINISHED"}


class EXPORT_SCENE_OT_bump_farm_blend(bpy.types.Operator, ExportHelper):
    """Save the scene as a .blend any render farm renders with stock Blender: meval/mexecute
    geometry baked over the frame range, nothing left that runs code, the output path set"""

    bl_idname = "export_scene.bump_farm_blend"
    bl_label = "Export Farm-ready .blend"
    bl_options = {"REGISTER"}  # noqa: RUF012 (Blender wants a set)

    filename_ext = ".blend"
    filter_glob: StringProperty(default="*.blend", options={"HIDDEN"})
    frames_output: StringProperty(
        name="Frames", default="//frames/frame_####", subtype="FILE_PATH",
        description="Where the farm writes the frames (Blender's # pattern; // is the "
                    ".blend's folder)")

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            cls.poll_message_set("No scene")
            return False
        return True

    def execute(self, context):
        from . import farm_export

        try:
            summary = farm_export.export(bpy, self.filepath, self.frames_output)
        except farm_export.ExportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, summary)
        return {"FINISHED"}


def menu_func_export(self, context):
    self.layout.operator(EXPORT_SCENE_OT_bump_farm_blend.bl_idname,
                         text="Farm-ready .blend (UNIGRAFIX bump)")


def menu_func_bake(self, context):
    self.layout.operator(OBJECT_OT_bump_bake.bl_idname)


class IO_FH_unigrafix(bpy.types.FileHandler):
    bl_idname = "IO_FH_unigrafix"
    bl_label = "UNIGRAFIX"
    bl_import_operator = "import_scene.unigrafix"
    bl_file_extensions = ";".join(EXTENSIONS)

    @classmethod
    def poll_drop(cls, context):
        return poll_file_object_drop(context)


def menu_func_import(self, context):
    self.layout.operator(IMPORT_SCENE_OT_unigrafix.bl_idname, text="UNIGRAFIX (.ug, .ufo)")


_CLASSES = (IMPORT_SCENE_OT_unigrafix, IO_FH_unigrafix, OBJECT_OT_bump_bake,
            EXPORT_SCENE_OT_bump_farm_blend)
_registered = False


def register() -> None:
    """Register the operator, the FileHandler and the File ▸ Import entry (once)."""
    global _registered
    if _registered:
        return
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_import.append(menu_func_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_func_export)
    bpy.types.VIEW3D_MT_object_animation.append(menu_func_bake)
    _registered = True


def unregister() -> None:
    """Undo register() (safe to call when nothing is registered)."""
    global _registered
    if not _registered:
        return
    bpy.types.TOPBAR_MT_file_import.remove(menu_func_import)
    bpy.types.TOPBAR_MT_file_export.remove(menu_func_export)
    bpy.types.VIEW3D_MT_object_animation.remove(menu_func_bake)
    for cls in reversed(_CLASSES):
        if getattr(cls, "is_registered", True):
            bpy.utils.unregister_class(cls)
    _registered = False
