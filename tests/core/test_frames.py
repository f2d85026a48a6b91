"""bump-render's frame files without Blender (bump_blender/cli/frames.py): whole-file checks and
the run manifest a re-run resumes by. tests/blender/test_render_output.py runs the real thing.
"""

from __future__ import annotations

import json
import struct
import zlib

from bump_blender.cli.frames import MANIFEST_NAME, Manifest, is_whole, scene_digest, unwritable


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png(width: int = 2, height: int = 2) -> bytes:
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    raw = b"".join(b"\0" + b"\x80" * width for _ in range(height))
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", ihdr) + _chunk(b"IDAT", zlib.compress(raw))
            + _chunk(b"IEND", b""))


def test_png_whole_cut_or_empty(tmp_path):
    path = tmp_path / "f.png"
    data = png()
    path.write_bytes(data)
    assert is_whole(path, "png")
    for broken in (data[:-1], data[:-12], b"", data[:8], b"GIF89a" + data[6:]):
        path.write_bytes(broken)
        assert not is_whole(path, "png"), broken
    assert not is_whole(tmp_path / "missing.png", "png")


def test_garbage_is_not_a_whole_exr(tmp_path):
    path = tmp_path / "f.exr"
    for junk in (b"", b"\x76\x2f\x31\x01", b"\x76\x2f\x31\x01\x02\0\0\0" + b"x" * 40):
        path.write_bytes(junk)
        assert not is_whole(path, "exr")


def test_manifest_keeps_only_listed_whole_frames_of_the_same_settings(tmp_path):
    settings = {"scene": scene_digest(["v a 0 0 0;"]), "initial": 0.0, "number": 3}
    m = Manifest.resume(tmp_path, settings)
    assert m.frames == set()
    m.save()
    for f in (1, 2):
        (tmp_path / f"frame_{f:04d}.png").write_bytes(png())
        m.add(f)
    (tmp_path / "frame_0003.png").write_bytes(png())  # there, but never listed
    again = Manifest.resume(tmp_path, settings)
    assert again.frames == {1, 2}
    assert [again.keeps(f, tmp_path / f"frame_{f:04d}.png", "png") for f in (1, 2, 3)] == [
        True, True, False]
    other = Manifest.resume(tmp_path, {**settings, "initial": 0.5})
    assert other.frames == set()
    (tmp_path / MANIFEST_NAME).write_text("{damaged")
    assert Manifest.resume(tmp_path, settings).frames == set()
    assert json.loads(json.dumps(settings)) == settings  # what is compared survives JSON
    assert not list(tmp_path.glob(".*.part"))


def test_scene_digest_sees_every_text():
    assert scene_digest(["a", "b"]) != scene_digest(["ab"]) != scene_digest(["a", "c"])


def test_unwritable(tmp_path):
    assert unwritable(tmp_path / "new" / "folder") is None
    assert (tmp_path / "new" / "folder").is_dir()
    afile = tmp_path / "file"
    afile.write_text("x")
    assert "not a folder" in unwritable(afile)
    assert "cannot write into" in unwritable(afile / "below")
