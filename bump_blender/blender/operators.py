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
from bpy_extras.io_utils import ImportHelper, poll_file_object_drop

from ..core.limits import Limits
from ..core.plan.options import (
    AXES,
    LABELS,
    MAX_SCALE,
    MAX_TIME,
    MIN_INCREMENT,
    MODE_OF_VALUE,
    ImportOptions,
)
from . import farm_export_operator

__all__ = ["IMPORT_SCENE_OT_unigrafix", "IO_FH_unigrafix",
           "OBJECT_OT_bump_bake", "register", "unregister"]

EXTENSIONS = (".ug", ".ufo")
SINGLE_PRECISION_TIMES = ("time_initial", "time_increment", "time_end", "fps")
NOT_OPTIONS = ("filepath", "filter_glob", "files", "directory")  # the file browser's
_D = ImportOptions()  # the one set of defaults (import_ug's too)
_FRAME = bpy.types.Scene.bl_rna.properties["frame_start"]
FRAME_MIN, FRAME_MAX = int(_FRAME.hard_min), int(_FRAME.hard_max)


def _other_axis(axis: str, keep: str) -> str:
    """``axis`` turned to the next of X, Y, Z when it lies along ``keep`` (as Blender's own
    importers' orientation helper does)."""
    if axis[-1] != keep[-1]:
        return axis
    return axis[:-1] + "XYZ"[("XYZ".index(axis[-1]) + 1) % 3]


def _select_mode(mode: str, choice: str):
    """An update callback: typing a value in the dialog selects the mode that uses it."""

    def update(self, _context) -> None:
        if getattr(self, mode) != choice:
            setattr(self, mode, choice)

    return update


def _forward_changed(self, _context) -> None:
    if self.up_axis[-1] == self.forward_axis[-1]:
        self.up_axis = _other_axis(self.up_axis, self.forward_axis)


def _up_changed(self, _context) -> None:
    if self.forward_axis[-1] == self.up_axis[-1]:
        self.forward_axis = _other_axis(self.forward_axis, self.up_axis)


def _frame_rate_items() -> list[tuple[str, str, str]]:
    """The Frame Rate menu: the scene's own, Blender's presets, Custom (semantics §24)."""
    from ..core.plan.options import CUSTOM_RATE, FRAME_RATES, SCENE_RATE

    named = {SCENE_RATE: ("Scene's", "Keep the scene's frame rate"),
             CUSTOM_RATE: ("Custom", "The frames per second given in FPS")}
    return [(key, *named.get(key, (f"{key} fps", f"{key} frames per second")))
            for key in FRAME_RATES]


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
        name=LABELS["time_initial"], default=_D.time_initial, min=-MAX_TIME, max=MAX_TIME,
        soft_min=-1000.0, soft_max=1000.0,
        description="Motion time T shown at the start frame")
    increment_mode: EnumProperty(
        name=LABELS["increment_mode"], default=_D.increment_mode,
        items=(("AUTO", "Auto", "A round step that gives the time range at least 24 frames: "
                "1, else the largest of 0.5, 0.4, 0.25, 0.2, 0.1, 0.05, 0.04 … that does"),
               ("FIXED", "Fixed", "The Time Increment below")),
        description="How much motion time each frame adds")
    time_increment: FloatProperty(
        name=LABELS["time_increment"], default=_D.time_increment, min=MIN_INCREMENT,
        max=MAX_TIME, soft_min=0.001, soft_max=100.0, precision=4,
        update=_select_mode("increment_mode", "FIXED"),
        description="Motion time added per frame: frame start + k shows T = initial + "
                    "k·increment")
    range_mode: EnumProperty(
        name=LABELS["range_mode"], default=_D.range_mode,
        items=(("MOTIONS", "From the Motions", "Up to the end of the last motion (T = 0 … 1 "
                "for a scene whose meval/mexecute text alone changes with T)"),
               ("TIME_END", "Time End", "Up to the Time End below"),
               ("FRAMES", "Frames", "The number of Frames below")),
        description="How far in motion time the import goes")
    time_end: FloatProperty(
        name=LABELS["time_end"], default=_D.time_end, min=-MAX_TIME, max=MAX_TIME,
        soft_min=-1000.0, soft_max=1000.0,
        description="The motion time T of the last frame (at most)")
    frame_count: IntProperty(
        name=LABELS["frame_count"], default=_D.frame_count, min=1, max=Limits().max_frames,
        soft_max=10_000, description="Number of frames")
    frame_start: IntProperty(
        name=LABELS["frame_start"], default=_D.frame_start, min=FRAME_MIN, max=FRAME_MAX,
        soft_max=10_000, description="The frame that shows the initial time")
    frame_rate: EnumProperty(
        name=LABELS["frame_rate"], default=_D.frame_rate, items=_frame_rate_items(),
        description="Frames per second of the scene. A UNIGRAFIX file holds none, so the "
                    "scene keeps its own unless you choose one")
    fps: FloatProperty(
        name=LABELS["fps"], default=_D.fps, min=0.001, soft_min=1.0, soft_max=120.0,
        description="Frames per second, with Frame Rate Custom")
    forward_axis: EnumProperty(
        name=LABELS["forward_axis"], default=_D.forward_axis,
        items=tuple((a, f"{a} Forward", f"The file's {a} axis becomes Blender's +Y")
                    for a in AXES),
        update=_forward_changed,
        description="Which axis of the file points forward (-Z for UNIGRAFIX scenes)")
    up_axis: EnumProperty(
        name=LABELS["up_axis"], default=_D.up_axis,
        items=tuple((a, f"{a} Up", f"The file's {a} axis becomes Blender's +Z") for a in AXES),
        update=_up_changed,
        description="Which axis of the file points up (Y for UNIGRAFIX scenes)")
    scale: FloatProperty(
        name=LABELS["scale"], default=_D.scale, min=1 / MAX_SCALE, max=MAX_SCALE,
        soft_min=0.001, soft_max=1000.0,
        description="Scale of the file's root object")
    merge_two_sided: BoolProperty(
        name=LABELS["merge_two_sided"], default=_D.merge_two_sided,
        description="Import a face written twice, once each way round, as one face (showing "
                    "both colours if they differ); off keeps both, which overlap")
    allow_exec: BoolProperty(
        name="Allow mexecute (runs shell commands)", default=_D.allow_exec,
        description="Run the shell commands of mexecute statements. Only for files you trust")
    bake_geometry: BoolProperty(
        name="Bake meval/mexecute Geometry", default=_D.bake_geometry,
        description="Bake changing geometry over the frame range (shape keys, or one mesh per "
                    "frame), so the .blend plays and renders without this extension")
    array_instances: IntProperty(
        name=LABELS["array_instances"], default=_D.array_instances, min=0, soft_max=100000,
        description="An array of at least this many copies whose copies keep their places "
                    "(no motion in its increment) imports as one object that instances its "
                    "def's mesh by Geometry Nodes, each copy's full matrix kept; 0 imports "
                    "every copy as an object of its own")
    set_frame_range: BoolProperty(
        name=LABELS["set_frame_range"], default=_D.set_frame_range,
        description="Set the scene's frame range, current frame and frame rate to the "
                    "motions; off keeps the scene's own")
    set_camera: BoolProperty(
        name=LABELS["set_camera"], default=_D.set_camera,
        description="Make the file's camera (or, if it has none, a new camera framing the "
                    "scene) the scene's camera; off keeps the scene's own")
    set_world: BoolProperty(
        name=LABELS["set_world"], default=_D.set_world,
        description="Set the World colour from the file's ambient light; off keeps the "
                    "scene's own")

    def invoke(self, context, event):
        return self.invoke_popup(context)

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for panel_id, title, draw_body in (
            ("UG_import_time", "Time", self._draw_time),
            ("UG_import_scene", "Scene", ("set_camera", "set_world")),
            ("UG_import_transform", "Transform", ("forward_axis", "up_axis", "scale",
                                                  "array_instances")),
            ("UG_import_geometry", "Geometry", ("merge_two_sided", "allow_exec",
                                                "bake_geometry")),
        ):
            header, body = layout.panel(panel_id, default_closed=False)
            header.label(text=title)
            if body is None:
                continue
            if callable(draw_body):
                draw_body(body)
                continue
            for prop in draw_body:
                body.prop(self, prop)

    def _draw_time(self, body) -> None:
        body.prop(self, "time_initial")
        body.row().prop(self, "increment_mode", expand=True)
        row = body.row()
        row.active = self.increment_mode == "FIXED"
        row.prop(self, "time_increment")
        body.prop(self, "range_mode")
        if self.range_mode == "TIME_END":
            body.prop(self, "time_end")
        elif self.range_mode == "FRAMES":
            body.prop(self, "frame_count")
        body.prop(self, "frame_start")
        body.prop(self, "frame_rate")
        row = body.row()
        row.enabled = self.frame_rate == "CUSTOM"
        row.prop(self, "fps")
        body.prop(self, "set_frame_range")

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
        for value, (mode, _choice) in MODE_OF_VALUE.items():  # a value given selects its mode
            if self.properties.is_property_set(value) and \
                    not self.properties.is_property_set(mode):
                del options[mode]
        for name in SINGLE_PRECISION_TIMES:  # FloatProperty is 32-bit (semantics §22)
            options[name] = intended_double(options[name])
        paths = self.filepaths()
        warnings: list[str] = []
        summaries: list[tuple[bool, str]] = []
        try:
            roots = importer.import_files(context, paths, options, warnings.append,
                                          on_summary=lambda *s: summaries.append(s))
        except OptionError as e:  # an option, not a place in the file
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        except UfoError as e:
            self.report({"ERROR"}, str(e.located(paths[0], 1, 1)))
            return {"CANCELLED"}
        except OSError as e:
            self.report({"ERROR"}, f"{paths[0]}: {e}")
            return {"CANCELLED"}
        except Exception as e:  # a bug: nothing was imported; say so and keep the traceback
            traceback.print_exc()
            self.report({"ERROR"}, f"UNIGRAFIX import failed ({type(e).__name__}: {e})")
            return {"CANCELLED"}
        level = "WARNING" if any(act for act, _text in summaries) else "INFO"
        self.report({level}, "Imported " + "; ".join(text for _act, text in summaries))
        for note in (n for r in roots for n in r.get(APPROXIMATIONS_PROP, ())):
            self.report({"WARNING"}, note)
        for message in warnings:  # last, so that the status bar shows a warning
            self.report({"WARNING"}, message)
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
    """Bake a UNIGRAFIX import's meval/mexecute geometry so it plays without the extension"""

    bl_idname = "object.bump_bake_geometry"
    bl_label = "Bake UNIGRAFIX Geometry"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender wants a set)

    use_scene_range: BoolProperty(
        name="Scene Frame Range", default=True,
        description="Bake the scene's frame range; off bakes Start to End below")
    frame_start: IntProperty(name="Start", default=1, min=FRAME_MIN, max=FRAME_MAX,
                             soft_max=10_000, description="First frame to bake")
    frame_end: IntProperty(name="End", default=250, min=FRAME_MIN, max=FRAME_MAX,
                           soft_max=10_000, description="Last frame to bake")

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


_CLASSES = (IMPORT_SCENE_OT_unigrafix, IO_FH_unigrafix, OBJECT_OT_bump_bake)
_registered = False


def register() -> None:
    """Register the operator, the FileHandler and the File ▸ Import entry (once)."""
    global _registered
    if _registered:
        return
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_import.append(menu_func_import)
    bpy.types.VIEW3D_MT_object_animation.append(menu_func_bake)
    farm_export_operator.register()
    _registered = True


def unregister() -> None:
    """Undo register() (safe to call when nothing is registered)."""
    global _registered
    if not _registered:
        return
    bpy.types.TOPBAR_MT_file_import.remove(menu_func_import)
    bpy.types.VIEW3D_MT_object_animation.remove(menu_func_bake)
    farm_export_operator.unregister()
    for cls in reversed(_CLASSES):
        if getattr(cls, "is_registered", True):
            bpy.utils.unregister_class(cls)
    _registered = False
