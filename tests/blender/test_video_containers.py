"""``bump-render --video`` writes the container its suffix names (issue 23, item 6: an .avi
held MP4 data): each file is identified by its own header and read back by Blender's FFmpeg;
an unknown suffix is refused (status 2) before anything is rendered."""

from __future__ import annotations

from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
SQUARE = ROOT / "tests" / "fixtures" / "render" / "moving_square.ufo"
TINY = ("--engine", "workbench", "--resolution", "64x48")


def container(path: Path) -> str:
    """The container a file holds, from its first bytes (ISO BMFF brand, EBML DocType,
    RIFF form type)."""
    head = path.read_bytes()[:64]
    if head[4:8] == b"ftyp":
        return "quicktime" if head[8:12] == b"qt  " else "mp4"
    if head[:4] == b"\x1a\x45\xdf\xa3":
        return "webm" if b"webm" in head else "matroska"
    if head[:4] == b"RIFF" and head[8:12] == b"AVI ":
        return "avi"
    return f"unknown {head[:12]!r}"


def frames_of(video: Path) -> tuple[int, tuple[int, int]]:
    clip = bpy.data.movieclips.load(str(video))
    try:
        return clip.frame_duration, tuple(clip.size)
    finally:
        bpy.data.movieclips.remove(clip)


def test_an_avi_is_an_avi(bump_render, tmp_path):
    video = tmp_path / "square.avi"
    bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", tmp_path / "out", *TINY, "--video", video,
                "--quiet")
    assert container(video) == "avi"
    assert frames_of(video) == (3, (64, 48))


@pytest.mark.parametrize(("suffix", "want"), [(".mp4", "mp4"), (".mov", "quicktime"),
                                              (".mkv", "matroska"), (".webm", "webm"),
                                              (".MP4", "mp4")])
def test_each_suffix_its_container(extension, tmp_path, suffix, want):
    video_mod = extension.module("cli.video")
    frames = []
    for k in range(3):  # three frames of a plain image, saved by Blender
        image = bpy.data.images.new(f"f{k}", 64, 48)
        image.pixels = [k / 3, 0.5, 0.2, 1.0] * (64 * 48)
        image.filepath_raw = str(tmp_path / f"frame_{k + 1:04d}.png")
        image.file_format = "PNG"
        image.save()
        frames.append(Path(image.filepath_raw))
    video = tmp_path / f"clip{suffix}"
    video_mod.encode_video(bpy, frames, video, 24.0, 64, 48)
    assert container(video) == want
    assert frames_of(video) == (3, (64, 48))


def test_an_unknown_suffix_is_refused_before_rendering(bump_render, tmp_path):
    out = tmp_path / "out"
    proc = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, *TINY, "--video",
                       tmp_path / "square.gif", check=False)
    assert proc.returncode == 2
    assert "the suffix must name the container, one of .mp4, .mov, .mkv, .avi, .webm" in \
        proc.stderr
    assert not out.exists()
