"""bump-render behaves like Blender's own command line (issue 13): Ctrl-C stops between
frames with status 130 whatever the engine, a bad input is one line and status 2 before
anything is made, --quiet silences Blender too, -o takes Blender's # pattern, and skipped
mexecute commands are warned about. Runs from the installed extension, as test_render.py."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures" / "render"
SQUARE = FIXTURES / "moving_square.ufo"
SLOW_SQUARE = FIXTURES / "slow_square.ufo"  # each frame's mexecute sleeps 0.4 s
TINY = ("--resolution", "64x48", "--samples", "2")
TIMEOUT = 300


@pytest.mark.parametrize("engine", ["workbench", "cycles"])
def test_sigint_stops_between_frames_with_130(extension, tmp_path, engine):
    out = tmp_path / "out"
    n = 40
    cmd = run_installed.command(extension.repo_dir, run="cli.render", args=(
        str(SLOW_SQUARE), "0", "0.05", str(n), "-o", str(out), "--allow-exec",
        "--engine", engine, *TINY))
    log = tmp_path / "err.log"
    with open(log, "w") as err:
        proc = subprocess.Popen(cmd, cwd=tmp_path, env=run_installed.child_env(tmp_path),
                                stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + TIMEOUT
        while not (out / "frame_0002.png").exists():
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "no frame within the timeout"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        sent = time.monotonic()
        code = proc.wait(60)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    assert code == 130, log.read_text()
    assert "interrupted" in log.read_text()
    done = sorted(p.name for p in out.glob("frame_*.png"))
    assert 2 <= len(done) <= 4, done  # stopped within a frame or so, not at the end
    assert not [p.name for p in out.iterdir() if ".part" in p.name]
    assert took < 30, took


def test_quiet_silences_blender_and_progress(bump_render, tmp_path):
    out = tmp_path / "out"
    proc = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, "--engine", "workbench", *TINY,
                       "--quiet")
    # what is left on stdout is the test harness's own (tools/run_installed.py adding its
    # repository, before bump-render starts); Blender's lines are gone
    left = [ln for ln in proc.stdout.splitlines() if ln.strip()
            and not ln.startswith("Info: Added User Repository")
            and "color_management" not in ln]
    assert left == [], left[-10:]
    assert "frame 1 (" not in proc.stderr
    loud = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", tmp_path / "loud", "--engine",
                       "workbench", *TINY)
    assert "Saved:" in loud.stdout  # so the quiet run did silence something
    assert sorted(p.name for p in out.glob("frame_*.png")) == ["frame_0001.png",
                                                               "frame_0002.png"]


def test_output_with_a_hash_pattern(bump_render, tmp_path):
    out = tmp_path / "renders"
    bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out / "shot_###", "--engine", "workbench",
                *TINY, "--frame-start", "9")
    assert sorted(p.name for p in out.glob("shot_*.png")) == [
        "shot_009.png", "shot_010.png", "shot_011.png"]


def test_missing_input_is_one_line_and_makes_nothing(bump_render, tmp_path):
    out = tmp_path / "never"
    proc = bump_render(tmp_path, tmp_path / "nope.ufo", 0, 1, 2, "-o", out, check=False)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nope.ufo" in lines[0] and "Traceback" not in proc.stderr
    assert not out.exists()


def test_skipped_mexecute_is_warned(bump_render, tmp_path):
    out = tmp_path / "out"
    proc = bump_render(tmp_path, SLOW_SQUARE, 0, 1, 1, "-o", out, "--engine", "workbench",
                       *TINY)
    # the same warning as bump's and the import's (ExecPolicy), once
    assert proc.stderr.count("warning: mexecute not run, so it gives no geometry") == 1
    assert "slow_square.ufo:" in proc.stderr


@pytest.mark.parametrize("damage", ["[" * 100_000, '{"settings": [1]}', '{"frames": 5}'])
@pytest.mark.parametrize("overwrite", [False, True])
def test_a_damaged_manifest_is_rendered_again_not_a_dead_folder(bump_render, tmp_path, damage,
                                                               overwrite):
    """issue 24, finding 4: 100,000 '[' in bump-render.json was a RecursionError traceback,
    even with --overwrite, for good."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "bump-render.json").write_text(damage)
    proc = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, "--engine", "workbench", *TINY,
                       *(["--overwrite"] if overwrite else []))
    assert "Traceback" not in proc.stderr
    assert "is damaged" in proc.stderr and "its frames are rendered again" in proc.stderr
    assert sorted(p.name for p in out.glob("frame_*.png")) == ["frame_0001.png",
                                                               "frame_0002.png"]
    again = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, "--engine", "workbench", *TINY)
    assert "is damaged" not in again.stderr  # the manifest was written anew
