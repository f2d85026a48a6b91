"""Blender frames and bump time (one function each way, used for every key)."""

from __future__ import annotations

from dataclasses import dataclass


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
