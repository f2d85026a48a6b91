"""Blender frames and bump time (one function each way, used for every key)."""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from fractions import Fraction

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
            raise ValueError("time_increment must be positive")

    def frame(self, T: float) -> float:
        return self.frame_start + (T - self.time_initial) / self.time_increment

    def time(self, frame: float) -> float:
        return self.time_initial + (frame - self.frame_start) * self.time_increment


def _single(x: float) -> float:
    """``x`` rounded to single precision (what a Blender FloatProperty stores)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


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
    never pass through here."""
    if not math.isfinite(value):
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
            step = mantissa / 10**exponent
            if math.floor(span / step + 1e-9) + 1 >= min_frames:
                return step
    return 1e-15
