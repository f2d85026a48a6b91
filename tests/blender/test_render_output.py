"""bump-render loses no frame silently: a frame it cannot write whole stops the run (status 1,
naming it) and leaves nothing of it; an output that is a file or cannot be written into is a
one-line error (status 2); a re-run keeps a frame only if the run manifest matches and the file
is whole, so another initial time, a truncated or an empty file renders it again.

The full disk is a real one: a 256 KiB tmpfs mounted for the test (we run as root; without
``mount`` the test is skipped), nearly filled before the render.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fixtures"))

import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)
from simulators import Simulators  # noqa: E402
from test_render import (  # noqa: E402
    SQUARE,
    TIMEOUT,
    TINY,
    clean_env,
    frame_files,
    part_files,
    stamps,
)

WORKBENCH = ("--engine", "workbench", *TINY)


def saved(proc) -> list[int]:
    from test_render import saved_frames

    return saved_frames(proc.stdout)


@pytest.fixture
def frames_module(extension):
    return extension.module("cli.frames")


@pytest.fixture
def tmpfs(tmp_path):
    """Mount a tmpfs (``mount DIR OPTIONS``) for the test; unmounted after it."""
    mounted: list[Path] = []

    def mount(name: str, options: str) -> Path:
        where = tmp_path / name
        where.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],
                              capture_output=True, text=True, timeout=30)
        if proc.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", str(where)], capture_output=True, timeout=30)


def one_line_error(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("bump-render")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def test_output_that_is_a_file(tmp_path, bump_render):
    out = tmp_path / "out.png"
    out.write_bytes(b"not a folder")
    line = one_line_error(bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *WORKBENCH,
                                      check=False))
    assert "exists and is not a folder" in line, line
    assert out.read_bytes() == b"not a folder"


def test_output_in_a_read_only_folder(tmp_path, tmpfs, bump_render):
    ro = tmpfs("ro", "ro,size=64k")
    for out in (ro, ro / "frames"):
        line = one_line_error(bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *WORKBENCH,
                                          check=False))
        assert "Read-only file system" in line, line


def test_full_disk_stops_and_keeps_no_partial_frame(tmp_path, tmpfs, frames_module,
                                                    bump_render):
    disk = tmpfs("disk", "size=256k")
    out = disk / "out"
    filler = disk / "filler"
    filler.write_bytes(b"\0" * (256 - 16) * 1024)  # 16 KiB left: room for two or three frames
    proc = bump_render(tmp_path, SQUARE, 0, 0.5, 6, "-o", out, *WORKBENCH, check=False)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    done = frame_files(out)
    assert len(done) < 6
    failed = len(done) + 1
    assert f"bump-render: frame {failed}: " in proc.stderr, proc.stderr
    assert part_files(out) == []  # nothing of the frame that did not fit
    assert all(frames_module.is_whole(out / n, "png") for n in done)
    before = stamps(out, done)

    filler.unlink()  # room again: the re-run renders only what is missing
    rerun = bump_render(tmp_path, SQUARE, 0, 0.5, 6, "-o", out, *WORKBENCH)
    assert saved(rerun) == list(range(failed, 7))
    assert frame_files(out) == [f"frame_{f:04d}.png" for f in range(1, 7)]
    assert stamps(out, done) == before
    assert all(frames_module.is_whole(out / n, "png") for n in frame_files(out))


def test_rerun_with_other_settings_renders_again(tmp_path, bump_render):
    out = tmp_path / "out"
    bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, *WORKBENCH)
    manifest = json.loads((out / "bump-render.json").read_text())
    assert manifest["frames"] == [1, 2, 3]
    assert manifest["settings"]["initial"] == 0 and manifest["settings"]["number"] == 3
    again = bump_render(tmp_path, SQUARE, 0.5, 1, 3, "-o", out, *WORKBENCH)
    assert saved(again) == [1, 2, 3]  # another initial time: none of the old frames is kept
    same = bump_render(tmp_path, SQUARE, 0.5, 1, 3, "-o", out, *WORKBENCH)
    assert saved(same) == []
    other = bump_render(tmp_path, SQUARE, 0.5, 1, 3, "-o", out, "--engine", "workbench",
                        "--resolution", "32x24", "--samples", "2")
    assert saved(other) == [1, 2, 3]  # another resolution


def test_truncated_empty_or_unlisted_frames_render_again(tmp_path, frames_module,
                                                        bump_render):
    out = tmp_path / "out"
    bump_render(tmp_path, SQUARE, 0, 1, 4, "-o", out, *WORKBENCH)
    f2 = out / "frame_0002.png"
    f2.write_bytes(f2.read_bytes()[:-12])  # cut before the IEND chunk
    (out / "frame_0003.png").write_bytes(b"")
    assert not frames_module.is_whole(f2, "png")
    again = bump_render(tmp_path, SQUARE, 0, 1, 4, "-o", out, *WORKBENCH)
    assert saved(again) == [2, 3]
    (out / "bump-render.json").unlink()  # frames of a run without a manifest are not trusted
    again = bump_render(tmp_path, SQUARE, 0, 1, 4, "-o", out, *WORKBENCH)
    assert saved(again) == [1, 2, 3, 4]


def test_exr_frames_are_checked_whole(tmp_path, frames_module, bump_render):
    out = tmp_path / "out"
    bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *WORKBENCH, "--format", "exr")
    exr = out / "frame_0001.exr"
    assert frames_module.is_whole(exr, "exr")
    data = exr.read_bytes()
    exr.write_bytes(data[:-1])
    assert not frames_module.is_whole(exr, "exr")
    exr.write_bytes(data + b"\0")
    assert not frames_module.is_whole(exr, "exr")
    again = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *WORKBENCH, "--format", "exr")
    assert saved(again) == [1]
    assert frames_module.is_whole(exr, "exr")
    assert os.path.getsize(exr) == len(data)


@pytest.mark.parametrize("resume", ["resend", "skip"])
def test_record_resume_after_a_kill_during_the_acknowledgement(tmp_path, resume, bump_render,
                                                             extension):
    """Frame 2 is recorded but its answer never comes; bump-render is killed while it waits.
    The re-run says what it does with frame 2: sends it again (default: the one frame that can
    be on the tape twice) or, with [record] resume = "skip" in bumprc.toml, does not."""
    sims = Simulators(tmp_path)
    try:
        recorder = sims.start("--plan", "ack,silent")
        out = tmp_path / "out"
        record = ("--record", recorder.tty, "--record-send", "REC {frame}\\n", "--record-ack",
                  "OK\\n")
        args = run_installed.command(extension.repo_dir, run="cli.render", args=(
            str(SQUARE), "0", "1", "3", "-o", str(out), *WORKBENCH, *record,
            "--record-timeout", "300"))
        with open(tmp_path / "killed.log", "w") as err:
            proc = subprocess.Popen(args, cwd=tmp_path, env=clean_env(tmp_path),
                                    stdout=subprocess.DEVNULL, stderr=err)
        try:
            recorder.wait_for_entries(2, timeout=TIMEOUT)  # frame 2 sent and recorded
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(30)
        if resume == "skip":
            cfg = tmp_path / "config" / "bump" / "bumprc.toml"
            cfg.parent.mkdir(parents=True)
            cfg.write_text('[record]\nresume = "skip"\n')
        rerun = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, *WORKBENCH, *record,
                            "--record-timeout", "60")
        assert "frame 2: its record command was sent but never confirmed" in rerun.stderr
        twice = ["REC 1\n", "REC 2\n", "REC 2\n", "REC 3\n"]
        once = ["REC 1\n", "REC 2\n", "REC 3\n"]
        assert recorder.recorded() == (twice if resume == "resend" else once)
        assert ("sending it again" if resume == "resend" else "not sent again") in rerun.stderr
        assert saved(rerun) == [3]  # frames 1 and 2 were whole and listed
    finally:
        sims.stop()
