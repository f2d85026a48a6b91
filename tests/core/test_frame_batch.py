"""bump-render's frames named in batches (bump_blender/cli/frames.FrameBatch), without Blender:
every frame under its own name is whole and listed in the manifest on disk at every step, a
batch named on the naming thread ends exactly as one named at once, failures name the frame.
tests/blender/test_render*.py run the real thing (kills, Ctrl-C, a full disk)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from test_frames import png

from bump_blender.cli import frames as frame_files
from bump_blender.cli.frames import MANIFEST_NAME, FrameBatch, FrameWriteError, Manifest, is_whole

SETTINGS = {"scene": "digest", "initial": 0.0, "number": 9}


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def listed(folder: Path) -> list[int]:
    return json.loads((folder / MANIFEST_NAME).read_text())["frames"]


def render(folder: Path, frame: int) -> tuple[Path, Path]:
    """A frame 'rendered' whole under its temporary name, as bump-render's is; (tmp, path)."""
    path = folder / f"frame_{frame:04d}.png"
    tmp = folder / f".frame_{frame:04d}.part.png"
    tmp.write_bytes(png(frame, 2))
    return tmp, path


def named_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("frame_*.png"))


@pytest.fixture
def checked(monkeypatch):
    """Check, at each rename of a frame to its name, that the manifest on disk lists it and
    its data is whole; the frames renamed, in order."""
    renamed: list[str] = []
    real = os.replace

    def replace(src, dst):
        dst = Path(dst)
        if dst.name.startswith("frame_"):
            frame = int(dst.stem.split("_")[1])
            assert frame in listed(dst.parent), (frame, listed(dst.parent))
            assert is_whole(src, "png")
            renamed.append(dst.name)
        real(src, dst)

    monkeypatch.setattr(frame_files.os, "replace", replace)
    return renamed


def new_manifest(folder: Path) -> Manifest:
    manifest = Manifest.resume(folder, SETTINGS)
    manifest.save()
    return manifest


@pytest.mark.parametrize("seconds", [0.0, 10.0])
def test_frames_get_names_only_once_listed(tmp_path, checked, seconds):
    clock = Clock()
    batch = FrameBatch(new_manifest(tmp_path), seconds, clock)
    with batch:
        for frame in range(1, 6):
            batch.add(frame, *render(tmp_path, frame))
            if seconds == 0:
                assert batch.named == set(range(1, frame + 1))
                assert named_files(tmp_path)[-1] == f"frame_{frame:04d}.png"
            clock.now += 4.0  # 10 s: a batch at the third frame (12 s), then at the end
    assert checked == [f"frame_{f:04d}.png" for f in range(1, 6)]
    assert listed(tmp_path) == [1, 2, 3, 4, 5] and batch.named == {1, 2, 3, 4, 5}
    assert not list(tmp_path.glob(".*part*"))


def test_a_batch_waits_for_its_time(tmp_path, checked):
    clock = Clock()
    batch = FrameBatch(new_manifest(tmp_path), 1.0, clock)
    with batch:
        for frame in (1, 2):
            batch.add(frame, *render(tmp_path, frame))
        batch.settle()  # whatever is in flight is named
        assert named_files(tmp_path) == [] and listed(tmp_path) == []
        clock.now = 1.0
        batch.add(3, *render(tmp_path, 3))
        batch.add(4, *render(tmp_path, 4))
        batch.settle()
        assert named_files(tmp_path) == [f"frame_{f:04d}.png" for f in (1, 2, 3)]
        assert listed(tmp_path) == [1, 2, 3]
    assert listed(tmp_path) == [1, 2, 3, 4]


def test_on_the_naming_thread_as_at_once(tmp_path):
    """Both ways end with the same files and the same manifest, byte for byte."""
    results = []
    for seconds in (0.0, 0.5):
        folder = tmp_path / str(seconds)
        folder.mkdir()
        clock = Clock()
        with FrameBatch(new_manifest(folder), seconds, clock) as batch:
            for frame in range(1, 8):
                batch.add(frame, *render(folder, frame))
                clock.now += 0.2
        results.append({p.name: p.read_bytes() for p in folder.iterdir()})
    assert results[0] == results[1]
    assert sorted(results[0]) == [MANIFEST_NAME] + [f"frame_{f:04d}.png" for f in range(1, 8)]


def test_an_earlier_file_goes_before_the_manifest_lists_its_frame(tmp_path, monkeypatch):
    stale = tmp_path / "frame_0001.png"
    stale.write_bytes(b"a frame of other settings")
    manifest = new_manifest(tmp_path)
    real_save = Manifest.save

    def save(self):
        assert not stale.exists() or 1 not in self.frames
        real_save(self)

    monkeypatch.setattr(Manifest, "save", save)
    with FrameBatch(manifest, 5.0, Clock()) as batch:
        batch.add(1, *render(tmp_path, 1))
    assert stale.read_bytes() == png(1, 2)


@pytest.mark.parametrize("seconds", [0.0, 6.0])
def test_a_frame_that_cannot_be_synced_stops_the_run_naming_it(tmp_path, monkeypatch, seconds):
    clock = Clock()
    real_sync = frame_files.fsync_file

    def fsync_file(path):
        if path.name == ".frame_0004.part.png":
            raise OSError(5, "Input/output error")
        real_sync(path)

    monkeypatch.setattr(frame_files, "fsync_file", fsync_file)
    batch = FrameBatch(new_manifest(tmp_path), seconds, clock)
    with pytest.raises(FrameWriteError) as failed:
        with batch:
            for frame in range(1, 9):
                batch.add(frame, *render(tmp_path, frame))
                clock.now += 4.0
                if seconds:
                    batch.settle()  # what the naming thread had is named
    assert str(failed.value) == "frame 4: writing frame_0004.png failed: Input/output error"
    # 6 s: batches 1-3 (at 8 s) and 4-5 (at 16 s), the second dropped whole
    assert listed(tmp_path) == [1, 2, 3]
    assert named_files(tmp_path) == [f"frame_{f:04d}.png" for f in (1, 2, 3)]
    assert not list(tmp_path.glob(".*part*"))


def test_a_manifest_that_cannot_be_written_names_the_first_frame(tmp_path, monkeypatch):
    manifest = new_manifest(tmp_path)

    def save(self):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Manifest, "save", save)
    with pytest.raises(FrameWriteError, match=r"^frame 1: writing frame_0001.png failed: No space"):
        with FrameBatch(manifest, 10.0, Clock()) as batch:
            batch.add(1, *render(tmp_path, 1))
            batch.add(2, *render(tmp_path, 2))
    assert manifest.frames == set()
    assert named_files(tmp_path) == [] and not list(tmp_path.glob(".*part*"))


def test_an_error_in_the_block_names_the_frames_before_it_and_wins(tmp_path, monkeypatch):
    with pytest.raises(KeyboardInterrupt):
        with FrameBatch(new_manifest(tmp_path), 10.0, Clock()) as batch:
            batch.add(1, *render(tmp_path, 1))
            raise KeyboardInterrupt
    assert listed(tmp_path) == [1] and named_files(tmp_path) == ["frame_0001.png"]

    monkeypatch.setattr(Manifest, "save", lambda self: (_ for _ in ()).throw(OSError(28, "full")))
    with pytest.raises(KeyboardInterrupt):  # naming fails too: the interrupt is what is said
        with FrameBatch(Manifest.resume(tmp_path, SETTINGS), 10.0, Clock()) as batch:
            batch.add(2, *render(tmp_path, 2))
            raise KeyboardInterrupt
    assert named_files(tmp_path) == ["frame_0001.png"]


def test_on_a_nearly_full_disk_each_frame_is_named_at_once(tmp_path, checked, monkeypatch):
    monkeypatch.setattr(frame_files, "BATCH_MIN_FREE", 1 << 62)  # more than any disk has
    with FrameBatch(new_manifest(tmp_path), 10.0, Clock()) as batch:
        for frame in (1, 2, 3):
            batch.add(frame, *render(tmp_path, frame))
            assert listed(tmp_path) == list(range(1, frame + 1))
            assert named_files(tmp_path)[-1] == f"frame_{frame:04d}.png"
    monkeypatch.setattr(frame_files, "BATCH_MIN_FREE", 0)
    monkeypatch.setattr(frame_files, "BATCH_FREE_FRAMES", 0)
    with FrameBatch(Manifest.resume(tmp_path, SETTINGS), 10.0, Clock()) as batch:
        batch.add(4, *render(tmp_path, 4))
        batch.settle()
        assert listed(tmp_path) == [1, 2, 3]  # room: 4 waits for its batch
