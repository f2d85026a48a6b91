"""Output Properties ▸ Frame Recorder: the record hook (:mod:`.record`) for F12 renders, and
:func:`attach_to_blender` for scripts.

The options live on the scene (``scene.bump_record``, a :class:`BUMP_PG_record`), so they are
saved in the .blend: enable, port (a device or any pyserial URL), baud, the bytes to send, the
acknowledgement to wait for (else a fixed wait), timeout and retries. When enabled, every
animation render (F12 ▸ Render Animation, ``bpy.ops.render.render(animation=True)``,
``blender -b file.blend -a``) opens the port at ``render_init`` (a port that cannot be opened
is reported and nothing is recorded), records each frame once its file is written
(``render_write``) and closes the port when the render completes or is cancelled.

The journal (``bump-record.journal`` beside the frames) makes a re-render resume exactly:
frames it lists as confirmed are not sent again. With Output ▸ Overwrite off, Blender skips the
frames whose files exist without calling ``render_write``; those that the journal does not list
(the render was stopped between writing a frame and recording it) are recorded, in frame
order, before the next rendered frame and, for trailing ones, when the render completes.
After the first failure (a vanished port, a timeout, a wrong answer) nothing more is recorded
in that render: the message names the frame and shows in the panel and on stderr.

Handlers cannot stop a render, so a failure does not stop the rendering itself; use
``bump-render --record`` (bump_blender/cli/render.py) to stop at once.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

import bpy
from bpy.app.handlers import persistent
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .. import record

__all__ = ["BUMP_OT_record_check", "BUMP_PG_record", "RENDER_PT_bump_record",
           "attach_to_blender", "recorder_for_scene", "register", "status", "unregister"]

PROP = "bump_record"  # bpy.types.Scene.bump_record

# one render at a time: the recorder open for it, and the last message per scene name
_active: dict[str, Any] = {"recorder": None, "scene": None}
_status: dict[str, str] = {}


class BUMP_PG_record(bpy.types.PropertyGroup):
    """The frame-recorder options of a scene (see bump_blender.record)."""

    enabled: BoolProperty(
        name="Record Frames", default=False,
        description="After each frame of an animation render is written, tell the recorder "
                    "on the serial port to record it (the 1987 bump's VAS-IV hook)")
    url: StringProperty(
        name="Port", default="",
        description="Serial device or pyserial URL: /dev/ttyUSB0, COM3, socket://host:port, "
                    "rfc2217://host:port, loop://")
    baud: IntProperty(name="Baud", default=record.DEFAULT_BAUD, min=1,
                      description="Serial speed (network URLs ignore it)")
    send: StringProperty(
        name="Send", default=record.format_bytes(record.DEFAULT_SEND),
        description="Record command, with escapes such as \\n, \\r, \\x1b; {frame} is replaced "
                    "by the frame number (default: the VAS-IV's single quote and newline)")
    ack: StringProperty(
        name="Acknowledgement", default="",
        description="Wait until the recorder answers these bytes (escapes as for Send); empty: "
                    "wait a fixed time instead")
    wait: FloatProperty(name="Wait", default=record.DEFAULT_WAIT, min=0.0, soft_max=60.0,
                        unit="TIME_ABSOLUTE",
                        description="Without an acknowledgement, seconds to give the recorder "
                                    "per frame (6 in 1987)")
    timeout: FloatProperty(name="Timeout", default=record.DEFAULT_TIMEOUT, min=0.001,
                           soft_max=600.0, unit="TIME_ABSOLUTE",
                           description="Seconds to wait for the acknowledgement, per attempt")
    retries: IntProperty(name="Retries", default=record.DEFAULT_RETRIES, min=0, soft_max=10,
                         description="Send the command again up to this many times after a "
                                     "timeout (a recorder that did record would record twice)")
    resume: EnumProperty(
        name="Resume", default=record.DEFAULT_RESUME,
        items=(("resend", "Send Again", "A frame whose command was sent but never confirmed "
                "(the render stopped during the acknowledgement) is sent again: it may be on "
                "the tape twice"),
               ("skip", "Skip", "Such a frame is taken as recorded: missing from the tape if "
                "the recorder did not record it")),
        description="What a resumed render does with the frame sent but never confirmed")


def recorder_for_scene(scene: bpy.types.Scene, do_not_open: bool = False) -> record.Recorder:
    """A Recorder for the scene's options (opened unless ``do_not_open``).

    Raises RecordError (reason "open") if the port cannot be opened and ValueError for an
    option that makes no sense (no port, a bad escape in Send or Acknowledgement).
    """
    s = getattr(scene, PROP)
    if not s.url.strip():
        raise ValueError("no recorder port is set")
    try:
        send = record.parse_bytes(s.send)
        ack = record.parse_bytes(s.ack) if s.ack else None
    except ValueError as exc:
        raise ValueError(f"bad bytes: {exc}") from exc
    return record.Recorder(s.url.strip(), baud=s.baud, send=send, ack=ack, wait=s.wait,
                           timeout=s.timeout, retries=s.retries, do_not_open=do_not_open,
                           resume=s.resume, report=lambda message: _say(scene, message, error=True))


def status(scene: bpy.types.Scene) -> str:
    """The last thing the recorder did for this scene, as shown in the panel ('' if none)."""
    return _status.get(scene.name, "")


def _say(scene: Any, message: str, error: bool = False) -> None:
    _status[scene.name] = message
    if error:
        print(f"bump: recording: {message}", file=sys.stderr)


def _frames(scene: Any, before: int | None = None) -> range:
    stop = scene.frame_end + 1 if before is None else min(before, scene.frame_end + 1)
    return range(scene.frame_start, stop, max(1, scene.frame_step))


def _record(recorder: record.Recorder, scene: Any, frame: int, path: str) -> bool:
    """Record one frame; False (and recording off for this render) after a failure."""
    try:
        if recorder.record(frame, path):
            _say(scene, f"frame {frame} recorded")
    except record.RecordError as exc:
        _say(scene, str(exc), error=True)
        return False
    return True


def _catch_up(recorder: record.Recorder, scene: Any, before: int | None = None) -> bool:
    """Record, in order, the frames before ``before`` whose files exist (Blender skipped
    them, Overwrite being off) but that the journal does not list."""
    for frame in _frames(scene, before):
        path = scene.render.frame_path(frame=frame)
        if frame in recorder.journal_of(path).confirmed or not os.path.exists(path):
            continue
        if not _record(recorder, scene, frame, path):
            return False
    return True


def _close() -> None:
    recorder, _active["recorder"], _active["scene"] = _active["recorder"], None, None
    if recorder is not None:
        recorder.close()


@persistent
def on_render_init(scene: Any, *_args: Any) -> None:
    _close()  # a render that ended without render_complete/render_cancel
    settings = getattr(scene, PROP, None)
    if settings is None or not settings.enabled:
        return
    try:
        recorder = recorder_for_scene(scene)
    except (record.RecordError, ValueError) as exc:
        _say(scene, f"not recording: {exc}", error=True)
        return
    _active["recorder"], _active["scene"] = recorder, scene.name
    _say(scene, f"recording on {recorder.url}")


@persistent
def on_render_write(scene: Any, *_args: Any) -> None:
    recorder = _active["recorder"]
    if recorder is None or recorder.error is not None or _active["scene"] != scene.name:
        return
    frame = scene.frame_current
    if _catch_up(recorder, scene, before=frame):
        _record(recorder, scene, frame, scene.render.frame_path(frame=frame))


@persistent
def on_render_complete(scene: Any, *_args: Any) -> None:
    recorder = _active["recorder"]
    if recorder is not None and recorder.error is None and _active["scene"] == scene.name:
        _catch_up(recorder, scene)
    _close()


@persistent
def on_render_cancel(scene: Any, *_args: Any) -> None:
    _close()


class BUMP_OT_record_check(bpy.types.Operator):
    """Open and close the recorder port, to find a wrong port before a long render"""

    bl_idname = "render.bump_record_check"
    bl_label = "Check Port"

    def execute(self, context: bpy.types.Context) -> set[str]:
        scene = context.scene
        try:
            recorder_for_scene(scene).close()
        except (record.RecordError, ValueError) as exc:
            _say(scene, str(exc))
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        _say(scene, f"{getattr(scene, PROP).url} opens")
        self.report({"INFO"}, status(scene))
        return {"FINISHED"}


class RENDER_PT_bump_record(bpy.types.Panel):
    """Output Properties ▸ Frame Recorder"""

    bl_label = "Frame Recorder"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "output"
    bl_options = {"DEFAULT_CLOSED"}  # noqa: RUF012 (Blender wants a set)

    def draw_header(self, context: bpy.types.Context) -> None:
        self.layout.prop(getattr(context.scene, PROP), "enabled", text="")

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = getattr(context.scene, PROP)
        layout.active = s.enabled
        row = layout.row(align=True)
        row.prop(s, "url")
        row.operator(BUMP_OT_record_check.bl_idname, text="", icon="PLUGIN")
        layout.prop(s, "baud")
        layout.prop(s, "send")
        layout.prop(s, "ack")
        sub = layout.column()
        sub.active = not s.ack
        sub.prop(s, "wait")
        sub = layout.column()
        sub.active = bool(s.ack)
        sub.prop(s, "timeout")
        sub.prop(s, "retries")
        layout.prop(s, "resume")
        message = status(context.scene)
        if message:
            layout.label(text=message, icon="INFO")


def attach_to_blender(recorder: record.Recorder,
                      on_error: Callable[[record.RecordError], None] | None = None
                      ) -> Callable[[], None]:
    """Record every frame Blender writes (F12 animation renders): a ``render_write`` handler.

    ``render_write`` runs right after each frame's file is written.  A handler cannot stop a
    render, so after the first RecordError the handler records nothing more (later frames on
    the tape after a gap would be worse than stopping): the error is kept in
    ``recorder.error`` and passed to ``on_error`` (default: print it).  Re-rendering resumes at
    the first unconfirmed frame through the journal.  Returns a function that detaches the
    handler.  Attaching again replaces the previous handler rather than adding a second one.
    """
    def report(error: record.RecordError) -> None:
        print(f"bump: recording stopped: {error}", file=sys.stderr)

    handle_error = on_error or report

    @persistent  # survive loading a .blend after the handler is attached
    def bump_record_render_write(scene: Any, *_args: Any) -> None:
        if recorder.error is not None:
            return
        frame = scene.frame_current
        try:
            recorder.record(frame, scene.render.frame_path(frame=frame))
        except record.RecordError as error:
            handle_error(error)

    handlers = bpy.app.handlers.render_write
    for handler in list(handlers):
        if getattr(handler, "__name__", "") == bump_record_render_write.__name__:
            handlers.remove(handler)
    handlers.append(bump_record_render_write)

    def detach() -> None:
        if bump_record_render_write in handlers:
            handlers.remove(bump_record_render_write)

    return detach


_CLASSES = (BUMP_PG_record, BUMP_OT_record_check, RENDER_PT_bump_record)
_registered = False


def register() -> None:
    """Register the options and the panel (once); the render handlers are in the package's
    one handler table (:mod:`.handlers`)."""
    global _registered
    if _registered:
        return
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.bump_record = PointerProperty(type=BUMP_PG_record)
    _registered = True


def unregister() -> None:
    """Undo register() (safe to call when nothing is registered)."""
    global _registered
    if not _registered:
        return
    _close()
    del bpy.types.Scene.bump_record
    for cls in reversed(_CLASSES):
        if getattr(cls, "is_registered", True):
            bpy.utils.unregister_class(cls)
    _registered = False
