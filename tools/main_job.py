#!/usr/bin/env python3
"""The main job: from nothing, render the report's 1987 demonstration scene as an MP4.

    python3 tools/main_job.py                      # Workbench, 640x480, 101 frames
    python3 tools/main_job.py --engine eevee       # prettier, much slower (software GL here)
    python3 tools/main_job.py --resume             # keep frames already rendered

1. Sets up ``.venv-bpy45`` (CPython 3.11 + the ``bpy`` 4.5 module from PyPI) with
   ``tools/bpy_env.py 45`` — exactly ``requirements/bpy45.txt``, every package at its locked
   version and hash; nothing to do when the venv already holds it — and builds the extension
   zip (``tools/build_extension.py``, checked by that bpy's own builder).
2. Installs the zip into a fresh user folder under ``build/main_job/``, as a user would, and
   with its bump-render (``tools/run_installed.py``) renders Appendix A's first scene,
   ``examples/platonic.ufo`` (the box that produces the Platonic solids), at T = 0, 1 … 100,
   into ``out/platonic/`` and encodes ``out/platonic.mp4`` (H.264, 30 frames a second, through
   Blender's own FFmpeg).
3. Copies the frame at T = 55 (the five solids in a row, the open box beside them) to
   ``out/platonic-poster.png``.

Workbench is the default engine: it renders headless and fast everywhere (about half a
second a frame here); Eevee looks better but runs through software OpenGL without a GPU
(half a minute a frame). Frames are rendered again unless ``--resume``, so a changed scene
never leaves stale frames in the video. Standard library only: a fresh machine needs just
``python3`` (and pip). Exit status: 0 on success, that of the failing step otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV = ROOT / ".venv-bpy45"
SCENE = ROOT / "examples" / "platonic.ufo"
OUT = ROOT / "out"
T0, DT, FRAMES = 0, 1, 101  # T = 0 … 100, as in the report ("100 frames")
POSTER_T = 55


def say(msg: str) -> None:
    print(f"[main_job] {msg}", flush=True)


def run(cmd: list[str | Path], quiet_stdout: bool = False,
        env: dict[str, str] | None = None) -> int:
    say("$ " + " ".join(str(c) for c in cmd))
    return subprocess.call([str(c) for c in cmd], cwd=ROOT, env=env,
                           stdout=subprocess.DEVNULL if quiet_stdout else None)


def installed_render(python: Path) -> tuple[list[str | Path], dict[str, str]] | None:
    """bump-render of the extension installed from a freshly built zip: the command's start
    and its environment (a user folder of its own); None if the zip cannot be built."""
    work = ROOT / "build" / "main_job"
    work.mkdir(parents=True, exist_ok=True)
    zip_path = work / "bump_blender.zip"
    if run([python, ROOT / "tools" / "build_extension.py", "--output", zip_path],
           quiet_stdout=True) != 0:
        return None
    user = Path(tempfile.mkdtemp(prefix="user_", dir=work))
    (user / "repo").mkdir()
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    cmd: list[str | Path] = [python, "-P", ROOT / "tools" / "run_installed.py", "--repo",
                             user / "repo", "--zip", zip_path, "--run", "cli.render", "--"]
    return cmd, env


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--engine", choices=("workbench", "eevee", "cycles"), default="workbench")
    ap.add_argument("--resolution", default="640x480", help="WxH (default 640x480)")
    ap.add_argument("--resume", action="store_true", help="keep frames already rendered")
    args = ap.parse_args(argv)
    start = time.monotonic()

    code = run([sys.executable, ROOT / "tools" / "bpy_env.py", "45"])
    python = VENV / "bin" / "python"
    if code != 0 or not python.exists():
        say(f"could not set up {VENV.name} (needs python3.11 and pip; see tools/bpy_env.py)")
        return code or 1
    found = installed_render(python)
    if found is None:
        say("could not build the extension zip")
        return 1
    render, env = found
    setup = time.monotonic() - start

    frames_dir = OUT / "platonic"
    video = OUT / "platonic.mp4"
    cmd: list[str | Path] = [*render, SCENE, str(T0), str(DT), str(FRAMES), "-o", frames_dir,
                             "--engine", args.engine, "--resolution", args.resolution,
                             "--video", video]
    if not args.resume:
        cmd.append("--overwrite")
    t_render = time.monotonic()
    code = run(cmd, quiet_stdout=True, env=env)  # Blender's own chatter; bump-render's progress and
    if code != 0:                         # errors are on stderr
        say(f"bump-render failed (exit status {code})")
        return code
    poster_frame = frames_dir / f"frame_{round((POSTER_T - T0) / DT) + 1:04d}.png"
    poster = OUT / "platonic-poster.png"
    shutil.copyfile(poster_frame, poster)
    took = time.monotonic() - start
    say(f"wrote {video.relative_to(ROOT)} ({video.stat().st_size / 1e6:.1f} MB, {FRAMES} "
        f"frames) and {poster.relative_to(ROOT)} (T={POSTER_T}); frames in "
        f"{frames_dir.relative_to(ROOT)}/")
    say(f"took {took:.0f} s (setup {setup:.0f} s, rendering and encoding "
        f"{time.monotonic() - t_render:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
