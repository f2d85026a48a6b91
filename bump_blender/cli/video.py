"""``bump-render --video``: the frames encoded with Blender's own FFmpeg, in the container the
file's suffix names (``.mp4``, ``.mov``, ``.mkv``, ``.avi``: H.264; ``.webm``: VP9); any other
suffix is refused before anything is rendered."""

from __future__ import annotations

from pathlib import Path

__all__ = ["CONTAINERS", "encode_video", "video_problem"]

# suffix -> Blender's (ffmpeg.format, ffmpeg.codec)
CONTAINERS = {".mp4": ("MPEG4", "H264"), ".mov": ("QUICKTIME", "H264"),
              ".mkv": ("MKV", "H264"), ".avi": ("AVI", "H264"), ".webm": ("WEBM", "WEBM")}


def video_problem(video: str) -> str | None:
    """What is wrong with ``--video FILE`` (None: nothing): a folder, or a suffix that names
    no container Blender writes."""
    path = Path(video)
    if path.is_dir():
        return f"--video {video}: is a folder"
    if path.suffix.lower() not in CONTAINERS:
        return (f"--video {video}: the suffix must name the container, one of "
                f"{', '.join(CONTAINERS)}")
    return None


def encode_video(bpy, paths: list[Path], video: Path, fps: float, width: int,
                 height: int) -> None:
    """Encode frames with Blender's own FFmpeg (a sequencer scene), in the container of
    ``video``'s suffix (:data:`CONTAINERS`)."""
    container, codec = CONTAINERS[video.suffix.lower()]
    video.parent.mkdir(parents=True, exist_ok=True)
    seq = bpy.data.scenes.new("bump video")
    seq.render.resolution_x, seq.render.resolution_y = width, height
    seq.render.resolution_percentage = 100
    seq.render.fps = max(1, round(fps))
    seq.render.fps_base = seq.render.fps / fps  # 29.97 stays 29.97 (30 / 1.001)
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
    r.ffmpeg.format = container
    r.ffmpeg.codec = codec
    r.ffmpeg.constant_rate_factor = "HIGH"
    r.filepath = str(video)
    r.use_file_extension = False
    with bpy.context.temp_override(scene=seq):
        bpy.ops.render.render(animation=True, scene=seq.name)
    bpy.data.scenes.remove(seq)
