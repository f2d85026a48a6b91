"""Where Blender cannot show exactly what the engine computes: one ``file:line: what`` for each
statement the import can only approximate (issue 20, README "Known limits").

The import keeps them on the root (``bump_approximations``) and the operator reports them as a
warning; the differential test (tests/blender/test_fidelity.py) names them as its expected
differences. Nothing else differs.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..engine.compiled_scene import CompiledScene
from ..engine.motion import Track, Use, Visibility
from ..ufo import model as m
from .object_plan import ObjectPlan

__all__ = ["CAMERA", "JUMP", "MATRIX", "approximations"]

MATRIX = "a matrix motion is sampled once per frame in Blender: exact on frames, not between"
CAMERA = "a camera motion is sampled once per frame in Blender: exact on frames, not between"
JUMP = ("a jump at a repeated key time cannot be drawn by one Blender key: Blender heads for "
        "the later value over the segment before")


def _where(node: m.Node | None) -> str | None:
    if node is None:
        return None
    filename, line, _col = node.source.where(node.offset)
    return f"{filename}:{line}"


def _tracks(entries: Iterable[Use | Visibility | Track]) -> Iterable[Track]:
    for e in entries:
        if isinstance(e, Track):
            yield e
        elif isinstance(e, Use):
            yield from _tracks(e.motion.components)


def _jumps(track: Track) -> bool:
    return track.style != "step" and bool(np.any(np.diff(track.times) == 0))


def _motion_notes(anim: CompiledScene, root: ObjectPlan) -> Iterable[tuple[m.Node | None, str]]:
    for obj in root.walk():
        seg = obj.segment
        if seg is None or not seg.animated:
            continue
        for slot in seg.slots:
            if slot.track is None:
                continue
            if obj.matrix_part is not None:
                yield slot.track.node, MATRIX
            if _jumps(slot.track):
                yield slot.track.node, JUMP
    for entries in anim.camera_uses.values():
        for e in entries:
            if isinstance(e, Use):
                yield e.node, CAMERA


def approximations(anim: CompiledScene, root: ObjectPlan) -> list[str]:
    """``file:line: what`` for every statement Blender shows only approximately, each once, in
    the order found."""
    notes = list(_motion_notes(anim, root))
    out: dict[str, None] = {}
    for node, what in notes:
        where = _where(node)
        out.setdefault(f"{where}: {what}" if where else what, None)
    return list(out)
