"""Headless rendering (issue 6): bump-render, the bump default render, the record hook with
real renders, and the Output Properties ▸ Frame Recorder panel for F12 renders.

bump-render runs as a subprocess (this process has imported bpy already): this venv's python
running ``cli.render`` of the installed extension (tools/run_installed.py), always with
a timeout; its frames are checked here with bpy (pixels, the MP4's frame count). The fixtures
are tests/fixtures/render/: a red square sliding left to right (x = -3 + 2T, T in [0, 3])
before a fixed camera, and a variant whose every frame sleeps 0.4 s in an mexecute command, so
that a render can be killed between two frames. The recorder is tests/fixtures/recorder_sim.py
on a pseudo-terminal, as in tests/core/test_record.py. Everything renders at 64x48 (Cycles
with 2 samples).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from images import pixels  # noqa: E402  (tests/blender, beside this file)

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
SQUARE = FIXTURES / "render" / "moving_square.ufo"
SLOW_SQUARE = FIXTURES / "render" / "slow_square.ufo"
sys.path.insert(0, str(FIXTURES))
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)
from simulators import Sim, Simulators  # noqa: E402

TINY = ("--resolution", "64x48", "--samples", "2")
TIMEOUT = 300  # seconds for one bump-render run (a loaded machine, Cycles' first frame)

pytestmark = pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs POSIX")


# --------------------------------------------------------------------------------------------
# helpers


def clean_env(tmp_path: Path, **extra: str) -> dict[str, str]:
    """The environment of a child bpy (see tools/run_installed.py's child_env)."""
    return run_installed.child_env(tmp_path / "config", **extra)


def frame_files(out: Path, ext: str = "png") -> list[str]:
    return sorted(p.name for p in out.glob(f"frame_*.{ext}"))


def part_files(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if ".part" in p.name)


def red_x(px: np.ndarray) -> float:
    """Mean x of the red square's pixels (the background is grey)."""
    red = px[..., 0] > px[..., 1] + 0.2
    assert red.sum() >= 20, "the square is not in the picture"
    return float(np.nonzero(red)[1].mean())


def check_moving(out: Path, names: list[str]) -> None:
    """Each frame differs from the one before, and the square moves to the right."""
    images = [pixels(bpy, out / n) for n in names]
    assert all(im.shape == (48, 64, 4) for im in images), [im.shape for im in images]
    for k in range(1, len(images)):
        assert np.abs(images[k] - images[k - 1]).max() > 0.1, f"{names[k]} = {names[k - 1]}"
    xs = [red_x(im) for im in images]
    assert xs == sorted(xs) and xs[-1] - xs[0] > 10, xs


def stamps(out: Path, names: list[str]) -> dict[str, tuple[int, int]]:
    """(inode, mtime) per file: a re-rendered frame is renamed over, so both change."""
    return {n: ((st := (out / n).stat()).st_ino, st.st_mtime_ns) for n in names}


def saved_frames(stdout: str) -> list[int]:
    """The frames Blender says it saved (``Saved: '…/.frame_0003.part.png'``)."""
    return [int(line.rsplit("frame_", 1)[1][:4]) for line in stdout.splitlines()
            if "Saved:" in line and "frame_" in line]


@pytest.fixture
def sim(tmp_path: Path) -> Iterator[Callable[..., Sim]]:
    """Start tests/fixtures/recorder_sim.py on a pty; stopped after the test."""
    sims = Simulators(tmp_path)
    yield sims.start
    sims.stop()


def journal_frames(out: Path) -> list[int]:
    """The confirmed frames of the journal beside the frames, in order, repeats included."""
    lines = (out / "bump-record.journal").read_text().splitlines()
    return [int(line.split("\t")[0]) for line in lines if line and not line.startswith("#")]


# --------------------------------------------------------------------------------------------
# bump-render


def test_workbench_frames_named_by_frame_skip_and_overwrite(tmp_path, bump_render):
    out = tmp_path / "out"
    first = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, "--engine", "workbench",
                        "--frame-start", 11, *TINY)
    names = ["frame_0011.png", "frame_0012.png", "frame_0013.png"]
    assert frame_files(out) == names
    assert part_files(out) == []
    assert saved_frames(first.stdout) == [11, 12, 13]
    assert "s left" in first.stderr  # progress with an estimate
    check_moving(out, names)
    before = stamps(out, names)

    again = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, "--engine", "workbench",
                        "--frame-start", 11, *TINY)
    assert saved_frames(again.stdout) == []  # everything was there: nothing rendered
    assert stamps(out, names) == before

    over = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, "--engine", "workbench",
                       "--frame-start", 11, "--overwrite", *TINY)
    assert saved_frames(over.stdout) == [11, 12, 13]
    after = stamps(out, names)
    assert all(after[n] != before[n] for n in names), (before, after)
    assert frame_files(out) == names and part_files(out) == []
    check_moving(out, names)


def test_cycles_frames_and_video(tmp_path, bump_render):
    out = tmp_path / "out"
    video = tmp_path / "movie" / "square.mp4"
    bump_render(tmp_path, SQUARE, 0, 0.75, 4, "-o", out, "--engine", "cycles", *TINY,
                "--video", video)
    names = [f"frame_{f:04d}.png" for f in (1, 2, 3, 4)]
    assert frame_files(out) == names and part_files(out) == []
    check_moving(out, names)
    assert video.stat().st_size > 0
    clip = bpy.data.movieclips.load(str(video))
    try:
        assert clip.frame_duration == 4
        assert tuple(clip.size) == (64, 48)
    finally:
        bpy.data.movieclips.remove(clip)


@pytest.mark.parametrize("how", ["in-process", "BUMP_BLENDER"])
def test_bump_without_p_or_r_renders(tmp_path, how, installed_run):
    """`bump infile 0 1 3` renders into $BUMP_FRAMES, with bumprc.toml's render settings."""
    cfg = tmp_path / "config" / "bump" / "bumprc.toml"
    cfg.parent.mkdir(parents=True)
    cfg.write_text('[render]\nengine = "workbench"\nresolution = "64x48"\n')
    frames = tmp_path / "frames"
    if how == "in-process":  # this venv has bpy: bump renders in its own process
        env = clean_env(tmp_path, BUMP_FRAMES=str(frames))
    else:  # the core venv has no bpy: bump runs $BUMP_BLENDER (this venv's python)
        python = str(ROOT / ".venv" / "bin" / "python")
        if not Path(python).exists():
            pytest.skip("no core venv (.venv) to run bump without bpy")
        env = clean_env(tmp_path, BUMP_FRAMES=str(frames), BUMP_BLENDER=sys.executable)
    if how == "in-process":
        proc = installed_run("cli.bump", SQUARE, "0", "1", "3", env=env, cwd=tmp_path,
                             timeout=TIMEOUT)
    else:
        proc = subprocess.run([python, "-m", "bump_blender.cli.bump", str(SQUARE), "0", "1",
                               "3"], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr
    if how == "BUMP_BLENDER":
        assert f"rendering with {sys.executable}" in proc.stderr
    names = ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert frame_files(frames) == names
    check_moving(frames, names)  # also: 64x48 from bumprc.toml


def test_rerun_after_kill_resumes(tmp_path, bump_render, extension):
    """SIGKILL after the first frame file appears; the rerun renders only the rest."""
    out = tmp_path / "out"
    n = 6
    args = run_installed.command(extension.repo_dir, run="cli.render", args=(
        str(SLOW_SQUARE), "0", "0.5", str(n), "-o", str(out), "--allow-exec", "--engine",
        "workbench", *TINY))
    log = tmp_path / "killed.log"  # a file, not a pipe nobody reads while we poll
    with open(log, "w") as err:
        proc = subprocess.Popen(args, cwd=tmp_path, env=clean_env(tmp_path),
                                stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + TIMEOUT
        while not (out / "frame_0001.png").exists():
            assert proc.poll() is None, f"bump-render ended early:\n{log.read_text()}"
            assert time.monotonic() < deadline, "no frame after the timeout"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    assert proc.returncode == -signal.SIGKILL
    done = frame_files(out)
    assert 1 <= len(done) < n, f"the kill came too late to test resuming: {done}"
    before = stamps(out, done)

    rerun = bump_render(tmp_path, SLOW_SQUARE, 0, 0.5, n, "-o", out, "--allow-exec",
                        "--engine", "workbench", *TINY)
    names = [f"frame_{f:04d}.png" for f in range(1, n + 1)]
    assert frame_files(out) == names
    assert part_files(out) == []
    assert saved_frames(rerun.stdout) == list(range(len(done) + 1, n + 1))
    assert stamps(out, done) == before  # the frames written before were not rendered again
    check_moving(out, names)


def test_record_with_a_real_render(tmp_path, sim, bump_render):
    """--record against the simulated recorder: each frame recorded and journalled once."""
    recorder = sim("--then", "ack")
    out = tmp_path / "out"
    args = (SQUARE, 0, 1, 3, "-o", out, "--engine", "workbench", *TINY, "--record",
            recorder.tty, "--record-send", "REC {frame}\\n", "--record-ack", "OK\\n",
            "--record-timeout", "20")
    bump_render(tmp_path, *args)
    assert frame_files(out) == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert journal_frames(out) == [1, 2, 3]
    assert [e["command"] for e in recorder.entries()] == ["REC 1\n", "REC 2\n", "REC 3\n"]
    assert all(e["recorded"] for e in recorder.entries())

    bump_render(tmp_path, *args)  # everything rendered and recorded: nothing is sent
    assert journal_frames(out) == [1, 2, 3]
    assert len(recorder.entries()) == 3


def test_record_fault_stops_the_render(tmp_path, sim, bump_render):
    recorder = sim("--plan", "ack,wrong")
    out = tmp_path / "out"
    proc = bump_render(tmp_path, SQUARE, 0, 1, 3, "-o", out, "--engine", "workbench", *TINY,
                       "--record", recorder.tty, "--record-ack", "OK\\n", check=False)
    assert proc.returncode == 1
    assert "frame 2" in proc.stderr and "ERR tape end" in proc.stderr, proc.stderr
    assert journal_frames(out) == [1]
    assert frame_files(out) == ["frame_0001.png", "frame_0002.png"]  # stopped before 3


# --------------------------------------------------------------------------------------------
# Output Properties ▸ Frame Recorder (the installed extension, F12 renders in this process)


def test_panel_registers_with_the_extension(extension):
    panel_module = extension.module("blender.record_panel")
    assert isinstance(bpy.context.scene.bump_record, panel_module.BUMP_PG_record)
    panel = bpy.types.RENDER_PT_bump_record
    assert panel.is_registered and panel.__module__ == panel_module.__name__
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_context) == (
        "PROPERTIES", "WINDOW", "output")
    s = bpy.context.scene.bump_record
    assert (s.enabled, s.url, s.baud, s.send, s.ack, s.wait, s.retries) == (
        False, "", 9600, "'\\n", "", 6.0, 0)
    assert s.timeout == pytest.approx(30.0)
    names = {h.__name__ for h in bpy.app.handlers.render_write}
    assert "on_render_write" in names


def f12_scene(extension, out: Path, frames: int = 3) -> bpy.types.Scene:
    extension.module("blender.importer").import_ug(str(SQUARE), time_initial=0.0,
                                           time_increment=1.0, frame_count=frames)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, frames
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(out) + os.sep + "frame_"
    return scene


def test_panel_records_an_f12_animation(extension, sim, tmp_path):
    recorder = sim("--then", "ack")
    out = tmp_path / "f12"
    scene = f12_scene(extension, out)
    s = scene.bump_record
    s.enabled, s.url, s.send, s.ack, s.timeout = True, recorder.tty, "REC {frame}\\n", \
        "OK\\n", 20.0
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert frame_files(out) == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    check_moving(out, frame_files(out))
    assert journal_frames(out) == [1, 2, 3]
    assert [e["command"] for e in recorder.entries()] == ["REC 1\n", "REC 2\n", "REC 3\n"]
    panel_module = extension.module("blender.record_panel")
    assert panel_module.status(scene) == "frame 3 recorded"
    assert panel_module._active["recorder"] is None  # the port is closed after the render

    # render again: every frame is in the journal, nothing is sent
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert journal_frames(out) == [1, 2, 3] and len(recorder.entries()) == 3

    # a render stopped after writing frames 2 and 3 but before recording them: with
    # Overwrite off Blender skips the three frames, and the hook records 2 and 3, in order
    journal = out / "bump-record.journal"
    journal.write_text("".join(line for line in journal.read_text().splitlines(True)
                               if not line.startswith(("2\t", "3\t"))))
    scene.render.use_overwrite = False
    stamp = stamps(out, frame_files(out))
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert stamps(out, frame_files(out)) == stamp  # nothing was rendered
    assert journal_frames(out) == [1, 2, 3]
    assert [e["command"] for e in recorder.entries()][3:] == ["REC 2\n", "REC 3\n"]

    # disabled: nothing is sent
    s.enabled = False
    scene.render.use_overwrite = True
    journal.unlink()
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert len(recorder.entries()) == 5 and not journal.exists()


def test_panel_loop_url_and_a_wrong_answer(extension, tmp_path):
    """loop:// echoes the command: it confirms when ack = send, and is a wrong answer else."""
    out = tmp_path / "loop"
    scene = f12_scene(extension, out)
    s = scene.bump_record
    s.enabled, s.url, s.send, s.ack, s.timeout = True, "loop://", "R\\n", "R\\n", 5.0
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert journal_frames(out) == [1, 2, 3]

    out2 = tmp_path / "loop2"
    scene.render.filepath = str(out2) + os.sep + "frame_"
    s.ack = "OK\\n"
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert len(frame_files(out2)) == 3  # the render itself goes on
    assert journal_frames(out2) == []
    message = extension.module("blender.record_panel").status(scene)
    assert "frame 1" in message and "answered" in message, message


def test_panel_bad_port_records_nothing(extension, tmp_path):
    out = tmp_path / "bad"
    scene = f12_scene(extension, out, frames=2)
    s = scene.bump_record
    s.enabled, s.url = True, str(tmp_path / "no-such-tty")
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    assert len(frame_files(out)) == 2
    assert not (out / "bump-record.journal").exists()
    message = extension.module("blender.record_panel").status(scene)
    assert message.startswith("not recording: cannot open the recorder port"), message
    with pytest.raises(RuntimeError, match="cannot open the recorder port"):
        bpy.ops.render.bump_record_check()  # an operator's ERROR report raises in scripts
    s.url = "loop://"
    assert bpy.ops.render.bump_record_check() == {"FINISHED"}
