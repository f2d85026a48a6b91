"""``record_panel.attach_to_blender`` (the ``render_write`` hook for scripts) with real bpy and
the installed extension: the handler it adds records each frame Blender writes, attaching twice
replaces it, after the first failure nothing more is recorded, and detach removes it.
(Moved here from tests/core when the hook moved out of the bpy-free record package.)"""

from __future__ import annotations

from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")


def test_attach_to_blender(extension, tmp_path: Path) -> None:
    panel = extension.module("blender.record_panel")
    record = extension.module("record")
    scene = bpy.context.scene
    scene.render.filepath = str(tmp_path / "frame_")
    errors: list = []
    recorder = record.Recorder("loop://", ack=b"'\n", timeout=0.2, wait=0)
    handlers = bpy.app.handlers.render_write
    before = len(handlers)
    try:
        panel.attach_to_blender(recorder, errors.append)
        detach = panel.attach_to_blender(recorder, errors.append)
        assert len(handlers) == before + 1  # attaching twice replaces
        hook = handlers[-1]
        for frame in (1, 2):
            scene.frame_current = frame
            Path(scene.render.frame_path(frame=frame)).write_bytes(b"frame")
            hook(scene, None)
        recorder.ack = b"NO"  # loop:// echoes "'\n": a wrong answer from now on
        for frame in (3, 4):
            scene.frame_current = frame
            hook(scene, None)
        assert [e.frame for e in errors] == [3]  # frame 4 was not attempted after the failure
        assert errors[0].reason == "wrong-answer"
        assert record.confirmed_frames(record.journal_for(tmp_path)) == {1, 2}
        detach()
        assert len(handlers) == before
        assert hook not in handlers
    finally:
        recorder.close()
