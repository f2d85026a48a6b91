#!/usr/bin/env python3
"""Make ``docs/convert.png``: the report's platonic scene at T = 45 as the extension imports it
(left) and as Blender's own glTF importer reads back ``bump-convert``'s .glb of it (right),
both rendered with Workbench through the scene's camera (the one in the .glb on the right),
with the same view transform. The right one has no World: glTF has none (the ambient light
is lost), so its background is Blender's empty one.

    .venv/bin/python tools/convert_picture.py [--t 45] [--out docs/convert.png]

It writes the .glb with ``bump-convert`` (``.venv/bin/bump-convert``, which runs Blender as
``bump`` finds it), then renders both halves in one bpy child (``.venv-bpy45``) with this
checkout's package on its path.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "examples" / "platonic.ufo"
SIZE = (480, 360)

CHILD = r"""
import os
import sys
import tempfile
import bpy
import addon_utils
import numpy as np
from bump_blender import register
from bump_blender.blender import importer

scene_path, glb, frame, out, width, height = sys.argv[-6:]
frame, width, height = int(frame), int(width), int(height)

def render(path):
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "MATERIAL"
    scene.frame_set(frame)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], dtype=np.float32).reshape(height, width, 4)
    bpy.data.images.remove(img)
    return px

register()
bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
importer.import_ug(scene_path, time_initial=0, time_increment=1, frame_count=101)
work = tempfile.mkdtemp()
left = render(os.path.join(work, "left.png"))
view = bpy.context.scene.view_settings.view_transform  # a setting of the scene, not the file
bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
bpy.context.scene.render.fps = 30
addon_utils.enable("io_scene_gltf2", default_set=True)
bpy.ops.import_scene.gltf(filepath=glb)
bpy.context.scene.camera = next(o for o in bpy.data.objects if o.type == "CAMERA")
bpy.context.scene.view_settings.view_transform = view
right = render(os.path.join(work, "right.png"))
gap = np.ones((height, 8, 4), dtype=np.float32)
both = np.concatenate([left, gap, right], axis=1)
img = bpy.data.images.new("convert", both.shape[1], both.shape[0], alpha=True)
img.pixels.foreach_set(both.ravel())
img.filepath_raw = out
img.file_format = "PNG"
img.save()
print("wrote", out)
"""


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t", type=int, default=45, help="the time shown (default 45)")
    p.add_argument("--out", default=str(ROOT / "docs" / "convert.png"))
    args = p.parse_args()
    sys.path.insert(0, str(ROOT))
    from bump_blender.core.engine.launchers import dependency_paths

    with tempfile.TemporaryDirectory() as tmp:
        glb = Path(tmp) / "platonic.glb"
        code = subprocess.call([str(ROOT / ".venv" / "bin" / "bump-convert"), str(SCENE),
                                str(glb), "0", "1", "101"])
        if code:
            return code
        boot = (f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
                f"sys.path.extend({dependency_paths()!r}); exec({CHILD!r})")
        py = ROOT / ".venv-bpy45" / "bin" / "python"
        return subprocess.call([str(py), "-c", boot, str(SCENE), str(glb), str(args.t + 1),
                                str(Path(args.out).resolve()), *map(str, SIZE)])


if __name__ == "__main__":
    sys.exit(main())
