"""``bump-render --save-blend FILE.blend``: a .blend any farm renders with stock Blender.

The scene is imported as bump-render imports it, with its meval/mexecute geometry baked over
the frames (:func:`..blender.bake.bake`, through the importer's ``bake_geometry``: shape keys, or
one mesh per frame switched by visibility keys), so nothing in the file needs the extension:
motions are F-curves, changing geometry is baked meshes. Then everything that could run code
when the file is opened goes (semantics §21: no shell command runs from it): the scene's text
(the live handler's source) and the options that point at it, and every Text datablock. The
render settings are bump-render's (engine, resolution at 100 %, samples, file format) with
the output path (``-o``, as Blender's ``#`` pattern: the same names bump-render writes) and
the frame range, so ``blender -b FILE.blend -a`` on Flamenco or any other farm renders the
same frames as bump-render, extension or not. Blender writes a frame straight to its name, so
a frame a farm node was killed writing may be torn: bump-record and bump-render's manifest
only take whole files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["make_farm_ready", "save_farm_blend"]

def make_farm_ready(bpy, scene, output: Path, pattern: str, frame_start: int,
                    number: int) -> list[str]:
    """Strip what could run code and set the output and frame range; returns what was left
    live (objects whose geometry could not be baked: they keep the geometry they have)."""
    from ..blender import live, trust

    # what the importer keeps on a root for the live handler (and its session's approval of
    # mexecute), and on the objects whose geometry that handler rebuilds
    live_props = (live.TEXT_PROP, live.OPTIONS_PROP, live.DEF_PROP,
                  live.INHERIT_PROP, live.FLIP_PROP, trust.TOKEN_PROP)
    left = [obj.name for obj in bpy.data.objects if live.DEF_PROP in obj]
    for obj in bpy.data.objects:
        for prop in live_props:
            if prop in obj:
                del obj[prop]
    for text in list(bpy.data.texts):
        bpy.data.texts.remove(text)
    scene.frame_start = frame_start
    scene.frame_end = frame_start + max(number, 1) - 1
    scene.frame_current = frame_start
    scene.render.filepath = str(output.resolve() / pattern)
    scene.render.use_file_extension = True
    scene.render.use_overwrite = True
    scene.render.use_placeholder = False
    return left


def save_farm_blend(bpy, root, args: argparse.Namespace, output: Path, pattern: str) -> int:
    """Make the imported scene farm-ready and save it as ``args.save_blend``; status."""
    blend = Path(args.save_blend).resolve()
    scene = bpy.context.scene
    left = make_farm_ready(bpy, scene, output, pattern, args.frame_start, args.number)
    for name in left:
        print(f"bump-render: warning: {name}: its geometry could not be baked; the .blend "
              "shows it as it is", file=sys.stderr)
    try:
        blend.parent.mkdir(parents=True, exist_ok=True)
        result = bpy.ops.wm.save_as_mainfile(filepath=str(blend), check_existing=False,
                                             compress=True)
    except (OSError, RuntimeError) as e:
        print(f"bump-render: --save-blend {args.save_blend}: {e}", file=sys.stderr)
        return 1
    if result != {"FINISHED"}:
        print(f"bump-render: --save-blend {args.save_blend}: Blender did not save it",
              file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"bump-render: wrote {blend} (frames {scene.frame_start}–{scene.frame_end}, "
              f"{scene.render.engine}, {scene.render.resolution_x}x"
              f"{scene.render.resolution_y}); render it with: blender -b {blend} -a",
              file=sys.stderr)
    return 0
