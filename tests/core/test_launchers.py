"""mexecute finds the project's own filters (ugtrunc, ugstar, mkrobot) with a plain PATH and
no console scripts: through a folder of launchers that start them with the running Python and
this copy of the package (what happens inside Blender, whose Python is not on PATH)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bump_blender.core.engine import launchers

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
PLAIN_PATH = "/usr/bin:/bin"


def plain_env() -> dict[str, str]:
    """No venv bin folder, no console scripts: what a Blender started from a desktop has."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    env["PATH"] = PLAIN_PATH
    return env


def test_the_filters_are_not_on_the_plain_path():
    found = subprocess.run(["/bin/sh", "-c", "command -v ugtrunc ugstar mkrobot"],
                           env=plain_env(), capture_output=True, text=True)
    assert found.stdout == "", "a filter on the plain PATH would hide what this file tests"


def test_launchers_come_first_and_run_with_this_python():
    env = launchers.command_env({"PATH": PLAIN_PATH})
    first, rest = env["PATH"].split(os.pathsep, 1)
    assert rest == PLAIN_PATH
    assert sorted(p.name for p in Path(first).iterdir()) == sorted(launchers.FILTERS)
    for name in launchers.FILTERS:
        text = (Path(first) / name).read_text()
        assert text.startswith("#!/bin/sh\nexec ") and sys.executable in text
        assert f"{launchers.PACKAGE_DIR.name}.filters.{name} import main" in text


def test_a_pipeline_through_a_launcher(tmp_path):
    cube = ROOT / "bump_blender" / "core" / "ufo" / "shapes" / "cube.ug"
    env = launchers.command_env({"PATH": PLAIN_PATH})
    out = subprocess.run(["/bin/sh", "-c", f"ugtrunc -t 0.25 {cube} | ugstar -h 1 | head -1"],
                         env=env, capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("{ ugstar"), out.stdout


def test_launcher_paths_with_spaces_and_quotes(tmp_path):
    """A Blender unpacked under a folder with a space and a quote still starts its filters."""
    odd = tmp_path / "my blender's"
    odd.mkdir()
    (odd / "python3").symlink_to(sys.executable)
    code = launchers.bootstrap_code("filters.ugtrunc", str(odd), "pkg", [])
    text = launchers.launcher_text(str(odd / "python3"), code)
    script = tmp_path / "ugtrunc"
    script.write_text(text)
    script.chmod(0o755)
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert "No module named 'pkg'" in out.stderr, out.stderr  # that python ran our code


@pytest.mark.parametrize(("example", "args"), [
    ("truncate.ufo", ["0", "25", "3"]),
    ("octastar.ufo", ["0", "60", "2"]),
    ("robot.ufo", ["0", "4.5", "2"]),
])
def test_bump_runs_mexecute_examples_with_a_plain_path(tmp_path, example, args):
    """`bump` by its interpreter's full path, PATH=/usr/bin:/bin, cwd elsewhere."""
    prefix = tmp_path / "frame"
    out = subprocess.run(
        [sys.executable, "-m", "bump_blender.cli.bump", str(EXAMPLES / example), *args,
         "-p", str(prefix), "--allow-exec", "--no-progress"],
        env=plain_env(), capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    frames = sorted(tmp_path.glob("frame.*"))
    assert len(frames) == int(args[2])
    assert all(" f " in f.read_text() or "\nf " in f.read_text() for f in frames)
