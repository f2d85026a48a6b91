"""``bump-record`` (bump_blender/cli/record.py) following a folder while frames arrive, against
the simulated recorder on a pty (tests/fixtures/recorder_sim.py, whose log is the tape).

Frames are written here by a thread, out of order and one of them torn for a while, as a farm
writes them; bump-record runs as a real subprocess and must send each frame once, in frame
order, only when its file is whole. No Blender: a frame file is a PNG signature and an IEND
chunk, which is all bump-render's whole-file check reads.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs POSIX ptys")

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))
from simulators import Simulators  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 64 + b"\x00\x00\x00\x00IEND\xaeB`\x82"
ACK = ("--record-send", "REC {frame}\\n", "--record-ack", "OK\\n", "--record-timeout", "5")


@pytest.fixture
def sim(tmp_path):
    sims = Simulators(tmp_path)
    yield sims.start
    sims.stop()


def bump_record(tmp_path: Path, *args) -> subprocess.Popen:
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path / "config"))
    env.pop("BUMP_CONFIG", None)
    return subprocess.Popen([sys.executable, "-m", "bump_blender.cli.record", *map(str, args)],
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)


def tape(recorder) -> list[str]:
    return recorder.recorded()


def test_follows_frames_as_they_arrive(tmp_path, sim):
    recorder = sim("--then", "ack")
    out = tmp_path / "out"
    out.mkdir()
    torn_window: list[list[str]] = []

    def farm() -> None:  # out of order, as tasks finish on a farm; frame 4 torn for a while
        for frame in (3, 1, 2, 6, 4, 5):
            path = out / f"frame_{frame:04d}.png"
            if frame == 4:
                path.write_bytes(PNG[:40])  # Blender writing straight to the name, cut short
                time.sleep(1.0)
                torn_window.append(tape(recorder))
            path.write_bytes(PNG)
            time.sleep(0.3)

    writer = threading.Thread(target=farm)
    proc = bump_record(tmp_path, out, "--frames", "1-6", "--record", recorder.tty, *ACK,
                       "--poll", "0.05", "--give-up", "30")
    writer.start()
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        writer.join(30)
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert tape(recorder) == [f"REC {f}\n" for f in range(1, 7)]  # each once, in order
    assert "REC 4\n" not in torn_window[0], "a torn frame was recorded"
    assert "bump-record: frame 6 (6/6) frame_0006.png recorded" in err
    assert err.strip().splitlines()[-1].startswith(
        "bump-record: recorded 6, already recorded (journal) 0, of 6 frames, in ")

    again = bump_record(tmp_path, out, "--frames", "1-6", "--record", recorder.tty, *ACK)
    _, err = again.communicate(timeout=60)
    assert again.returncode == 0, err
    assert len(recorder.entries()) == 6  # the journal has them all: nothing sent again
    # each frame says it was kept, and the run ends with its summary
    lines = err.strip().splitlines()
    assert lines[:-1] == [f"bump-record: frame {f} ({f}/6) frame_{f:04d}.png already recorded "
                          "(journal)" for f in range(1, 7)]
    assert lines[-1].startswith(
        "bump-record: recorded 0, already recorded (journal) 6, of 6 frames, in ")


def test_a_manifest_gives_the_frames_and_gates_them(tmp_path, sim):
    """In a bump-render folder only frames the manifest lists count (a whole file from an
    earlier run that bump-render is about to replace is not sent); without --frames the
    manifest's frames are recorded; a frame that never comes stops it with status 1."""
    recorder = sim("--then", "ack")
    out = tmp_path / "out"
    out.mkdir()
    for frame in (1, 2, 3):
        (out / f"frame_{frame:04d}.png").write_bytes(PNG)
    (out / "bump-render.json").write_text(json.dumps(
        {"settings": {"frame_start": 1, "number": 3, "format": "png"}, "frames": [1, 2]}))
    proc = bump_record(tmp_path, out, "--record", recorder.tty, *ACK, "--poll", "0.05",
                       "--give-up", "1")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert tape(recorder) == ["REC 1\n", "REC 2\n"]
    *_, failure, summary = err.strip().splitlines()
    assert failure == "bump-record: frame 3 (frame_0003.png) did not come within 1 s"
    assert summary.startswith("bump-record: recorded 2, already recorded (journal) 0, of 3 "
                              "frames, in ")


@pytest.mark.parametrize(("args", "message"), [
    (("out", "--frames", "1-3"), "no recorder"),
    (("out", "--frames", "3-1", "--record", "loop://"), "FIRST-LAST"),
    (("out", "--record", "loop://"), "no run manifest"),
    (("out", "--frames", "1-2", "--record", "loop://", "--poll", "0"), "--poll must be"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, args, message):
    (tmp_path / "out").mkdir()
    proc = bump_record(tmp_path, *args)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_port_that_cannot_open_is_status_1(tmp_path):
    (tmp_path / "out").mkdir()
    proc = bump_record(tmp_path, "out", "--frames", "1-2", "--record", str(tmp_path / "nope"))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "cannot open the recorder port" in err and "Traceback" not in err
