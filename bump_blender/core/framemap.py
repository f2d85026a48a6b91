"""Blender frames and bump time (one function each way, used for every key), and how many
frames an import or a run has."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import LimitError
from .motion import Track, Use
from .rig import CHANNEL_OPS  # what Blender's channels carry; -rv is an axis-angle channel


@dataclass(frozen=True)
class FrameMap:
    """Frame ``frame_start + k`` shows T = ``time_initial + k·time_increment``; in between,
    fractional frames (sub-frames) show the times in between."""

    time_initial: float = 0.0
    time_increment: float = 1.0
    frame_start: int = 1

    def __post_init__(self) -> None:
        if not self.time_increment > 0:
            raise ValueError("time_increment must be positive")

    def frame(self, T: float) -> float:
        return self.frame_start + (T - self.time_initial) / self.time_increment

    def time(self, frame: float) -> float:
        return self.time_initial + (frame - self.frame_start) * self.time_increment


def frame_count(anim, time_initial: float, time_increment: float, requested: int = 0) -> int:
    """The frames of an import or a run (DECISIONS 22, semantics §22): ``requested`` if it is
    positive; else, for a scene that moves, ⌊extent/increment + 1e-9⌋ + 1, the extent running
    from ``time_initial`` to the end of the last motion (0 for a scene that does not move).

    Raises a :class:`LimitError` past ``max_frames``, and past ``max_samples`` when the frames
    times what is sampled once per frame (the camera's motions and each matrix motion, which
    have no F-curve form) would be too many."""
    limits = anim.limits
    if not (math.isfinite(time_initial) and math.isfinite(time_increment)
            and time_increment > 0):
        raise ValueError("time_initial and time_increment must be finite numbers, the "
                         "increment positive")
    if requested > 0:
        count, where = requested, (anim.scene.source.filename, None, None)
        why = f"{requested} frames were asked for"
    else:
        extent = anim.time_extent()
        if extent is None:
            return 0
        hi = extent[1]
        count = max(1, math.floor((hi - time_initial) / time_increment + 1e-9) + 1)
        where = _last_motion(anim)
        why = (f"the motions run to T={hi:g}: {count} frames from T={time_initial:g} at "
               f"{time_increment:g} a frame")
    if count > limits.max_frames:
        raise LimitError(f"{why}, over the limit of {limits.max_frames} frames (max_frames)",
                         *where)
    per_frame = sampled_per_frame(anim)
    if count * per_frame > limits.max_samples:
        raise LimitError(f"{why}, and {per_frame} motions are sampled every frame (camera and "
                         f"matrix motions): {count * per_frame} samples, over the limit of "
                         f"{limits.max_samples} (max_samples)", *where)
    return count


def sampled_per_frame(anim) -> int:
    """How many things are sampled once per frame: the camera, if it moves, and each matrix
    motion track of each moving instance (repetitions and array copies counted)."""
    total = 1 if anim.camera_uses else 0
    for inst, uses in anim.uses.items():
        copies = inst.count if inst.is_array else 1
        total += copies * sum(_matrix_tracks(u) for u in uses)
    return total


def _matrix_tracks(use) -> int:
    if not isinstance(use, Use):
        return 0
    inner = 0
    for c in use.motion.components:
        if isinstance(c, Track):
            inner += c.op not in CHANNEL_OPS and c.op != "-rv"
        else:
            inner += _matrix_tracks(c)
    return inner * use.repetitions


def _last_motion(anim) -> tuple[str, int | None, int | None]:
    """Where the motion that ends last was written (for a message about the frame count)."""
    best, node = -math.inf, None
    for uses in (*anim.uses.values(), *anim.camera_uses.values()):
        for u in uses:
            end = u.start + u.duration * u.repetitions
            if end > best:
                best, node = end, u.node
    if node is None:
        return (anim.scene.source.filename, None, None)
    return node.source.where(node.offset)
