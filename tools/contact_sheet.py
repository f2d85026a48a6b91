#!/usr/bin/env python3
"""The examples' contact sheet, ``docs/examples.png``: every scene of ``examples/`` imported as
a user imports it (the operator's defaults, plus the settings the README's examples table
gives where the defaults do not show the command's frames: Allow mexecute, Time Increment,
Time End), rendered in Workbench at its first, middle and last frame; ``platonic.ufo`` in
Cycles too (its two-sided box without stripes).

    python3 tools/make_pictures.py --only contact
    python3 tools/contact_sheet.py             # the same

It builds the extension zip and runs :func:`child` in ``.venv-bpy45``'s Python (Blender 4.5 as
a module) with the zip installed into a user folder of its own, as a user has it; the renders
are read back with Blender and the sheet is drawn with numpy and ``make_pictures``' PNG writer
and 5x7 font.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
VENV_PYTHON = ROOT / ".venv-bpy45" / "bin" / "python"
CELL = (200, 150)  # width, height of one render
LABEL = 22  # pixels above each row for its label
GAP = 6
CYCLES_SAMPLES = 16
ROW = re.compile(r"^\| `(?P<file>[\w.]+\.ufo)` \|.* \| (?P<import>[^|]+) \|$")


def example_settings() -> list[tuple[str, dict[str, object]]]:
    """(file, import keywords) of each row of the README's examples table, in its order."""
    out = []
    for line in (ROOT / "README.md").read_text().splitlines():
        m = ROW.match(line)
        if m is None:
            continue
        cell = m["import"].strip()
        kw: dict[str, object] = {}
        if cell != "defaults":
            call = ast.parse(f"f({cell.strip('`')})", mode="eval").body
            assert isinstance(call, ast.Call)
            kw = {k.arg: ast.literal_eval(k.value) for k in call.keywords if k.arg}
        out.append((m["file"], kw))
    return out


WORDS = {"allow_exec": "allow mexecute", "time_increment": "increment", "time_end": "time end"}


def _label(name: str, kw: dict[str, object], engine: str) -> str:
    """``truncate  workbench  allow mexecute, time end 100`` (the dialog's words)."""
    said = [WORDS[k] if v is True else f"{WORDS.get(k, k)} {v}" for k, v in kw.items()]
    return f"{name.removesuffix('.ufo')}  {engine}  {', '.join(said) or 'defaults'}"


def _render_row(bpy, importer, name: str, kw: dict, engine: str, tmp: Path) -> list:
    """Import ``name`` into an empty scene and render its first, middle and last frame;
    [(T, pixels)]."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    root = importer.import_ug(str(ROOT / "examples" / name), **kw)
    scene = bpy.context.scene
    scene.render.engine = engine
    scene.render.resolution_x, scene.render.resolution_y = CELL
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    if engine == "CYCLES":
        scene.cycles.device = "CPU"
        scene.cycles.samples = CYCLES_SAMPLES
    first, last = scene.frame_start, scene.frame_end
    t0, dt = root["ug_time_initial"], root["ug_time_increment"]
    out = []
    for frame in (first, (first + last) // 2, last):
        scene.frame_set(frame)
        scene.render.filepath = str(tmp / f"{name}-{engine}-{frame}.png")
        bpy.ops.render.render(write_still=True)
        out.append((t0 + (frame - first) * dt, read_pixels(bpy, Path(scene.render.filepath))))
    return out


def read_pixels(bpy, path: Path):
    """A PNG's pixels as floats (height, width, channels; rows bottom-up), read by Blender."""
    import numpy as np

    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = img.size
        data = np.empty(w * h * img.channels, dtype=np.float32)
        img.pixels.foreach_get(data)
        return data.reshape(h, w, img.channels)
    finally:
        bpy.data.images.remove(img)


def child(pkg, target: Path) -> int:
    """In the bpy process, with the extension installed from its zip as ``pkg``: render every
    row and draw the sheet into ``target``."""
    import importlib

    import bpy

    importer = importlib.import_module(f"{pkg.__name__}.blender.importer")
    rows = [(name, kw, "BLENDER_WORKBENCH") for name, kw in example_settings()]
    rows.insert(1, ("platonic.ufo", {}, "CYCLES"))
    with tempfile.TemporaryDirectory(prefix="bump-contact-") as tmp:
        rendered = [(name, kw, engine, _render_row(bpy, importer, name, kw, engine, Path(tmp)))
                    for name, kw, engine in rows]
    _draw(target, rendered)
    return 0


def _draw(target: Path, rendered: list) -> None:
    import numpy as np
    from make_pictures import Canvas, write_png

    w, h = CELL
    width = 3 * w + 4 * GAP
    height = len(rendered) * (h + LABEL + GAP) + GAP
    cv = Canvas(width, height, scale=1)
    ink = (0.12, 0.12, 0.12)
    for r, (name, kw, engine, cells) in enumerate(rendered):
        top = GAP + r * (h + LABEL + GAP)
        kind = "cycles" if engine == "CYCLES" else "workbench"
        cv.text(GAP, top + 4, _label(name, kw, kind), ink, 2)
        for c, (T, px) in enumerate(cells):
            x = GAP + c * (w + GAP)
            y = top + LABEL
            cv.px[y:y + h, x:x + w] = np.clip(px[::-1, :, :3], 0.0, 1.0)  # rows bottom-up
            stamp = f"T={T:g}"
            cv.rect(x + w - 8 - 12 * len(stamp), y + h - 20, x + w, y + h, (0.95, 0.95, 0.95))
            cv.text(x + w - 4, y + h - 17, stamp, ink, 2, "right")
    write_png(target, cv.rgb_bytes())


def main(argv: list[str] | None = None) -> int:
    """Build the extension zip, install it into a user folder of its own and run
    :func:`child` there (as ``tools/main_job.py`` renders)."""
    target = ROOT / "docs" / "examples.png"
    if not VENV_PYTHON.exists():
        print("[contact_sheet] needs .venv-bpy45 (python3 tools/bpy_env.py 45)", file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory(prefix="bump-contact-user-") as tmp:
        zip_path, user = Path(tmp) / "bump_blender.zip", Path(tmp) / "user"
        (user / "repo").mkdir(parents=True)
        code = subprocess.call([str(VENV_PYTHON), str(ROOT / "tools" / "build_extension.py"),
                                "--output", str(zip_path)], cwd=ROOT, stdout=subprocess.DEVNULL)
        if code:
            return code
        script = (f"import sys; sys.path[:0] = [{str(ROOT / 'tools')!r}]\n"
                  f"import contact_sheet\ncontact_sheet.child(pkg, __import__('pathlib')"
                  f".Path({str(target)!r}))\n")
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
        return subprocess.call([str(VENV_PYTHON), "-P", str(ROOT / "tools" / "run_installed.py"),
                                "--repo", str(user / "repo"), "--zip", str(zip_path),
                                "--exec", script], cwd=ROOT, env=env,
                               stdout=subprocess.DEVNULL)


if __name__ == "__main__":
    sys.exit(main())
