"""File ▸ Export ▸ Farm-ready .blend: the operator, run as a job with a progress bar in the
status bar that Esc cancels (from a script it waits for the export instead)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

__all__ = ["EXPORT_SCENE_OT_bump_farm_blend", "register", "unregister"]


class EXPORT_SCENE_OT_bump_farm_blend(bpy.types.Operator, ExportHelper):
    """Save a copy any render farm renders with stock Blender: geometry baked, no code left"""

    bl_idname = "export_scene.bump_farm_blend"
    bl_label = "Export Farm-ready .blend"
    bl_options = {"REGISTER"}  # noqa: RUF012 (Blender wants a set)

    filename_ext = ".blend"
    filter_glob: StringProperty(default="*.blend", options={"HIDDEN"})
    frames_output: StringProperty(
        name="Frames", default="//frames/frame_####", subtype="FILE_PATH",
        description="Where the farm writes the frames (Blender's # pattern; // is the "
                    ".blend's folder)")
    as_job: BoolProperty(
        name="As a Job", default=False, options={"HIDDEN", "SKIP_SAVE"},
        description="Run in the background with a progress bar (set when the menu invokes it)")

    def invoke(self, context, event):
        self.as_job = True  # from the menu: a job with a progress bar that Esc cancels
        return super().invoke(context, event)

    @classmethod
    def poll(cls, context):
        if context.scene is None:
            cls.poll_message_set("No scene")
            return False
        return True

    def execute(self, context):
        from . import farm_export

        try:
            job = farm_export.ExportJob(bpy, self.filepath, self.frames_output)
        except farm_export.ExportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if not self.as_job or bpy.app.background or context.window is None:
            return self._finished(job)  # a script (or no UI): wait for it here
        self._job = job
        wm = context.window_manager
        self._timer = wm.event_timer_add(JOB_TIMER, window=context.window)
        wm.modal_handler_add(self)
        _RUNNING.append(job)
        _redraw_status(context)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC":
            job.cancel()
            self._stop(context)
            self.report({"WARNING"}, "Farm-ready export cancelled: nothing written")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if not job.poll():
            _redraw_status(context)
            return {"RUNNING_MODAL"}
        self._stop(context)
        return self._finished(job)

    def cancel(self, context):
        """Blender ends the operator (a file loaded, the window closed): stop the child."""
        if getattr(self, "_job", None) is not None:
            self._job.cancel()
            self._stop(context)

    def _stop(self, context) -> None:
        context.window_manager.event_timer_remove(self._timer)
        if self._job in _RUNNING:
            _RUNNING.remove(self._job)
        _redraw_status(context)

    def _finished(self, job) -> set[str]:
        from . import farm_export

        try:
            summary = job.wait()
        except farm_export.ExportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, summary)
        return {"FINISHED"}


JOB_TIMER = 0.1  # s: how often the running export's progress is looked at
_RUNNING: list = []  # the farm exports under way (their progress in the status bar)


def _draw_status(self, context):
    """The status bar's progress bar of a running farm export (Esc cancels it)."""
    for job in _RUNNING:
        self.layout.progress(factor=job.progress, type="BAR",
                             text=f"Farm-ready .blend {job.progress:.0%} (Esc to cancel)")


def _redraw_status(context) -> None:
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", ()):
        if area.type == "STATUSBAR":
            area.tag_redraw()


def menu_func_export(self, context):
    self.layout.operator(EXPORT_SCENE_OT_bump_farm_blend.bl_idname,
                         text="Farm-ready .blend (UNIGRAFIX bump)")


def register() -> None:
    """The operator, its File ▸ Export entry and the status bar's progress (operators.register)."""
    bpy.utils.register_class(EXPORT_SCENE_OT_bump_farm_blend)
    bpy.types.TOPBAR_MT_file_export.append(menu_func_export)
    bpy.types.STATUSBAR_HT_header.append(_draw_status)


def unregister() -> None:
    bpy.types.TOPBAR_MT_file_export.remove(menu_func_export)
    bpy.types.STATUSBAR_HT_header.remove(_draw_status)
    while _RUNNING:  # no child outlives the extension
        _RUNNING.pop().cancel()
    if getattr(EXPORT_SCENE_OT_bump_farm_blend, "is_registered", True):
        bpy.utils.unregister_class(EXPORT_SCENE_OT_bump_farm_blend)
