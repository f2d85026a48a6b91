"""The child of File ▸ Export ▸ Farm-ready .blend (:mod:`..blender.farm_export`): in a fresh
Blender (or bpy) process, open the session's saved copy, bake every live import over the frame
range, strip what could run code, set the frames' output and save the farm-ready file. Its last
line on standard output says what it could not bake (or OK)."""

from __future__ import annotations

import functools
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    """In the child: open the session's copy, bake, strip, set the output, save."""
    if argv is None:
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    copy, target, frames_output, start, end, trusted = argv[:6]
    import bpy

    from .. import register
    from ..blender import bake
    from ..blender.farm_export import PROGRESS, RESULT, live_roots
    from ..core.errors import UfoError
    from .farm_blend import make_farm_ready

    register()  # its load_post handler takes the copy's trust marker
    bpy.ops.wm.open_mainfile(filepath=copy, load_ui=False, use_scripts=trusted == "trust")
    _show_scene(bpy, argv[6] if len(argv) > 6 else None)
    first, last = int(start), int(end)
    roots = live_roots(bpy)
    said = _Said(len(roots))
    try:
        for k, root in enumerate(roots):
            bake.bake(root, first, last, progress=functools.partial(said, k))
    except UfoError as e:
        print(f"bump: {e}", file=sys.stderr)
        return 2
    scene = bpy.context.scene
    left = make_farm_ready(bpy, scene, Path(target).parent, "frame_####", first,
                           last - first + 1)
    scene.render.filepath = frames_output
    Path(target).parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=target, check_existing=False, compress=True)
    print(f"{PROGRESS}1/1", flush=True)
    print(RESULT + (", ".join(left) or "OK"), flush=True)
    return 0


def _show_scene(bpy, name: str | None) -> None:
    """Make the session's scene the current one (the copy holds no window to say which)."""
    scene = bpy.data.scenes.get(name) if name else None
    window = getattr(bpy.context, "window", None)
    if scene is not None and window is not None:
        window.scene = scene


class _Said:
    """The progress lines of the bake (``BUMP_FARM_PROGRESS done/total``), one a per cent;
    the bake is the first 95 % of the job, the save the rest."""

    def __init__(self, roots: int) -> None:
        self.roots, self.last = max(roots, 1), -1

    def __call__(self, k: int, done: int, total: int) -> None:
        from ..blender.farm_export import PROGRESS

        share = 0.95 * (k + done / max(total, 1)) / self.roots
        if int(share * 100) != self.last:
            self.last = int(share * 100)
            print(f"{PROGRESS}{share:.4f}/1", flush=True)
