"""Blender frames and bump time (one function each way, used for every key), and how many
frames an import or a run has."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, cast

from ..engine.motion import Track, Use
from ..errors import LimitError, OptionError
from .object_plan import CHANNEL_OPS  # what Blender's channels carry; -rv is an axis-angle channel

if TYPE_CHECKING:
    from ..engine.compiled_scene import CompiledScene
    from ..engine.motion import Visibility

FLT_MAX = 3.4028234663852886e38  # the largest float32: Blender's times, fps and scales
MAX_DENOMINATOR = 1000  # simple fractions recovered from single precision: 1/3, 2/7, 1/24 …


@dataclass(frozen=True)
class FrameMap:
    """Frame ``frame_start + k`` shows T = ``time_initial + k·time_increment``; in between,
    fractional frames (sub-frames) show the times in between."""

    time_initial: float = 0.0
    time_increment: float = 1.0
    frame_start: int = 1

    def __post_init__(self) -> None:
        if not self.time_increment > 0:
            raise OptionError("time_increment must be positive")

    def frame(self, T: float) -> float:
        return self.frame_start + (T - self.time_initial) / self.time_increment

    def time(self, frame: float) -> float:
        return self.time_initial + (frame - self.frame_start) * self.time_increment


def _single(x: float) -> float:
    """``x`` rounded to single precision (what a Blender FloatProperty stores)."""
    return cast(float, struct.unpack("<f", struct.pack("<f", x))[0])


def _shortest_single_decimal(x: float) -> str:
    """The shortest decimal that rounds to the same single-precision number as ``x``."""
    target = _single(x)
    for digits in range(1, 10):
        text = f"{x:.{digits}g}"
        if _single(float(text)) == target:
            return text
    return repr(target)


def intended_double(value: float) -> float:
    """The double a user meant by a value that went through single precision (semantics §22).

    Blender's FloatProperty is 32-bit, so a Time Increment of 0.05 arrives as 0.0500000007 and
    T = 0 … 1 would span 20 frames, not 21. The value typed is recovered: the shortest decimal
    that rounds to the same single (0.05, 0.04, 29.97) when it has at most 6 significant
    digits, else the simplest fraction p/q (q ≤ MAX_DENOMINATOR) that does (``1/3`` typed as an
    expression), else that shortest decimal. Exact doubles from scripts and the command line
    never pass through here. A value not below FLT_MAX in size (or not finite) is returned as
    it is, for ImportOptions.check to refuse by name."""
    if not math.isfinite(value) or abs(value) >= FLT_MAX:
        return value
    decimal = _shortest_single_decimal(value)
    if len(decimal.lstrip("-0.").replace(".", "").split("e")[0]) <= 6:
        return float(decimal)
    fraction = Fraction(value).limit_denominator(MAX_DENOMINATOR)
    if _single(float(fraction)) == _single(value):
        return float(fraction)
    return float(decimal)


AUTO_MIN_FRAMES = 24  # an automatic time increment gives the motions at least this many frames
_AUTO_MANTISSAS = (1.0, 0.5, 0.4, 0.25, 0.2)


def auto_increment(span: float, min_frames: int = AUTO_MIN_FRAMES) -> float:
    """The time increment chosen when the user leaves it to the importer: 1 when T steps of 1
    already give ``span`` (the motions' extent past the initial time) at least ``min_frames``
    frames, else the largest of 0.5, 0.4, 0.25, 0.2, 0.1, 0.05, 0.04, 0.025, 0.02, 0.01 … that
    does, so every frame still shows a round time (T = 0 … 1 → 0.04, 26 frames)."""
    if not math.isfinite(span) or span <= 0:
        return 1.0
    for exponent in range(0, 16):
        for mantissa in _AUTO_MANTISSAS:
            step: float = mantissa / 10**exponent
            if math.floor(span / step + 1e-9) + 1 >= min_frames:
                return step
    return 1e-15


def frame_count(anim: CompiledScene, time_initial: float, time_increment: float,
                requested: int = 0, time_end: float | None = None) -> int:
    """The frames of an import or a run (semantics §22): ``requested`` if it is positive;
    else, with a ``time_end``, ⌊(time_end − time_initial)/increment + 1e-9⌋ + 1; else, for a
    scene that moves, the same up to the end of the last motion (0 for a scene that does not
    move).

    Raises a :class:`LimitError` past ``max_frames``, and past ``max_samples`` when the frames
    times what is sampled once per frame (the camera's motions and each matrix motion, which
    have no F-curve form) would be too many."""
    limits = anim.limits
    where: tuple[str, int | None, int | None]  # for the error
    if not (math.isfinite(time_initial) and math.isfinite(time_increment)
            and time_increment > 0):
        raise OptionError("time_initial and time_increment must be finite numbers, the "
                         "increment positive")
    if requested > 0:
        count, where = requested, (anim.scene.source.filename, None, None)
        why = f"{requested} frames were asked for"
    elif time_end is not None:
        count = _frames_to(time_end, time_initial, time_increment)
        where = (anim.scene.source.filename, None, None)
        why = (f"Time End {time_end:g} gives {count} frames from T={time_initial:g} at "
               f"{time_increment:g} a frame")
    else:
        extent = anim.time_extent()
        if extent is None:
            return 0
        hi = extent[1]
        count = _frames_to(hi, time_initial, time_increment)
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


def _frames_to(end: float, time_initial: float, time_increment: float) -> int:
    """The frames from ``time_initial`` to ``end`` (at least one)."""
    return max(1, math.floor((end - time_initial) / time_increment + 1e-9) + 1)


def sampled_per_frame(anim: CompiledScene) -> int:
    """How many things are sampled once per frame: the camera, if it moves, and each matrix
    motion track of each moving instance (repetitions and array copies counted)."""
    total = 1 if anim.camera_uses else 0
    for inst, uses in anim.uses.items():
        copies = cast(int, inst.count) if inst.is_array else 1
        total += copies * sum(_matrix_tracks(u) for u in uses)
    return total


def _matrix_tracks(use: Use | Visibility) -> int:
    if not isinstance(use, Use):
        return 0
    inner = 0
    for c in use.motion.components:
        if isinstance(c, Track):
            inner += c.op not in CHANNEL_OPS and c.op != "-rv"
        else:
            inner += _matrix_tracks(c)
    return inner * use.repetitions


def _last_motion(anim: CompiledScene) -> tuple[str, int | None, int | None]:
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
