"""What bump-render says (issue 23, item 6): a kept frame's progress line differs from a
rendered one's, every run ends with a summary (rendered, kept, time), and --quiet is quiet:
no EGL probe lines, no ``color_management | Using OCIO=…`` line when $OCIO is set (as in any
child of a bpy process), while a real error still shows."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
SQUARE = ROOT / "tests" / "fixtures" / "render" / "moving_square.ufo"
TINY = ("--engine", "workbench", "--resolution", "32x24")
SUMMARY = re.compile(r"bump-render: rendered (\d+), kept from the last run (\d+), of (\d+) "
                     r"frames, in \d+\.\d s")


def ours(stderr: str) -> list[str]:
    """bump-render's own lines (without --quiet Blender's EGL probe speaks too)."""
    return [ln for ln in stderr.splitlines() if ln.startswith("bump-render:")]


def test_kept_frames_say_so_and_every_run_ends_with_a_summary(bump_render, tmp_path):
    out = tmp_path / "out"
    first = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *TINY)
    lines = ours(first.stderr)
    assert re.fullmatch(r"bump-render: frame 1 \(1/2\) frame_0001\.png rendered, \d+ s left",
                        lines[-3]), lines
    assert SUMMARY.fullmatch(lines[-1]).groups() == ("2", "0", "2")
    (out / "frame_0002.png").unlink()  # the re-run keeps frame 1 and renders frame 2 again
    again = bump_render(tmp_path, SQUARE, 0, 1, 2, "-o", out, *TINY)
    lines = ours(again.stderr)
    assert lines[-3] == "bump-render: frame 1 (1/2) frame_0001.png kept from the last run"
    assert lines[-2].startswith("bump-render: frame 2 (2/2) frame_0002.png rendered")
    assert SUMMARY.fullmatch(lines[-1]).groups() == ("1", "1", "2")


def blenders_ocio() -> str:
    """Blender's own OCIO config, as a bpy process puts it in its children's $OCIO."""
    for folder in ("LOCAL", "SYSTEM"):
        path = Path(bpy.utils.resource_path(folder)) / "datafiles" / "colormanagement"
        if (path / "config.ocio").exists():
            return str(path / "config.ocio")
    pytest.skip("no config.ocio in this Blender")


def as_installed(extension, tmp_path: Path, *args) -> subprocess.CompletedProcess[str]:
    """bump-render as a pip install runs it: the installed files as the top-level package,
    bpy imported first by bump-render itself (not by a harness), $OCIO set."""
    installed = extension.repo_dir / "bump_blender"
    path = [str(extension.repo_dir), *map(str, sorted(installed.glob("wheels/*.whl")))]
    env = run_installed.child_env(tmp_path / "config", OCIO=blenders_ocio(),
                                  PYTHONPATH=os.pathsep.join(path))
    return subprocess.run([sys.executable, "-P", "-m", "bump_blender.cli.render", *map(str, args)],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)


def test_quiet_is_quiet(extension, tmp_path):
    proc = as_installed(extension, tmp_path, SQUARE, 0, 1, 2, "-o", tmp_path / "out", *TINY,
                        "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert (proc.stdout, proc.stderr) == ("", "")
    assert sorted(p.name for p in (tmp_path / "out").glob("frame_*.png")) == [
        "frame_0001.png", "frame_0002.png"]
    loud = as_installed(extension, tmp_path, SQUARE, 0, 1, 2, "-o", tmp_path / "loud", *TINY)
    assert "Saved:" in loud.stdout and SUMMARY.search(loud.stderr)  # the quiet run hid them


def test_quiet_keeps_a_real_error(installed_run, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "frame_0001.png").mkdir()  # Blender cannot write the frame over a folder
    env = run_installed.child_env(tmp_path / "config")
    proc = installed_run("cli.render", SQUARE, 0, 1, 1, "-o", out, *TINY, "--quiet",
                         env=env, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "frame 1" in proc.stderr and "EGL" not in proc.stderr
    assert os.path.isdir(out / "frame_0001.png")
