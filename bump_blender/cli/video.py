"""``bump-render --video``: the frames encoded as an H.264 MP4 with Blender's own FFmpeg."""

from __future__ import annotations

from pathlib import Path

__all__ = ["encode_video"]


def encode_video(bpy, paths: list[Path], video: Path, fps: float, width: int,
                 height: int) -> None:
    """Encode frames as an H.264 MP4 with Blender's own FFmpeg (a sequencer scene)."""
    video.parent.mkdir(parents=True, exist_ok=True)
    seq = bpy.data.scenes.new("bump video")
    seq.render.resolution_x, seq.render.resolution_y = width, height
    seq.render.resolution_percentage = 100
    seq.render.fps = max(1, round(fps))
    ed = seq.sequence_editor_create()
    # an empty collection is falsy, so no `getattr(...) or ...` here (5.x has no .sequences)
    strips = ed.strips if hasattr(ed, "strips") else ed.sequences
    first = strips.new_image("frames", str(paths[0]), 1, 1)
    for p in paths[1:]:
        first.elements.append(p.name)
    seq.frame_start, seq.frame_end = 1, len(paths)
    r = seq.render
    if hasattr(r.image_settings, "media_type"):  # Blender 5.0+: FFMPEG is a video media type
        r.image_settings.media_type = "VIDEO"
    r.image_settings.file_format = "FFMPEG"
    r.ffmpeg.format = "MPEG4"
    r.ffmpeg.codec = "H264"
    r.ffmpeg.constant_rate_factor = "HIGH"
    r.filepath = str(video)
    r.use_file_extension = False
    with bpy.context.temp_override(scene=seq):
        bpy.ops.render.render(animation=True, scene=seq.name)
    bpy.data.scenes.remove(seq)
