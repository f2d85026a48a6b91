"""bump-render's numbers, each checked before anything is read, made or sent: finite and in
range, so that a bad value is one line naming its option and exit status 2 (a resolution of
99999999999999999999x1 once failed after -o was made, 100000x100000 asked for 68 GB)."""

from __future__ import annotations

import argparse
import math

from ..core.limits import DEFAULT_LIMITS
from ..core.plan.framemap import FLT_MAX
from ..core.plan.options import BLENDER_FRAMES
from ..record.values import bad_record_options

MAX_SIDE = 65_536  # pixels on a side: Blender's own bound on resolution_x and resolution_y
MAX_SAMPLES = 1 << 24  # render samples: Cycles' own bound
MAX_WORKERS = 256  # local farm workers (each is a Blender)
MAX_TASK_RETRIES = 1_000


def resolution(text: object) -> tuple[int, int] | None:
    """(width, height) of ``WxH``, or None if it is not one (sides from 1 to MAX_SIDE)."""
    parts = str(text).lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() and len(p) <= 6 for p in parts):
        return None
    width, height = int(parts[0]), int(parts[1])
    return (width, height) if 1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE else None


def bad_render_numbers(args: argparse.Namespace) -> str | None:
    """The first bad number of bump-render's options, as one line (None: all good)."""
    size = resolution(args.resolution)
    if size is None:
        return (f"--resolution must be WxH, at least 1x1 and at most {MAX_SIDE} a side, not "
                f"{str(args.resolution)[:40]!r}")
    pixels = DEFAULT_LIMITS.max_pixels
    if size[0] * size[1] > pixels:
        return (f"--resolution {size[0]}x{size[1]} is over the limit of {pixels} pixels "
                "(max_pixels)")
    for problem in (_bad_times(args), _bad_counts(args)):
        if problem:
            return problem
    return bad_record_options(args)


def _bad_times(args: argparse.Namespace) -> str | None:
    if not (_finite(args.initial) and _finite(args.increment) and args.increment > 0):
        return ("initial must be a number and increment a positive number, each below "
                f"FLT_MAX in size, not {args.initial!r} and {args.increment!r}")
    if not (_finite(args.fps) and args.fps > 0):
        return f"--fps must be a positive number below FLT_MAX, not {args.fps!r}"
    return None


def _bad_counts(args: argparse.Namespace) -> str | None:
    low, high = BLENDER_FRAMES
    checks = (
        ("number", args.number, 0, DEFAULT_LIMITS.max_frames),
        ("--frame-start", args.frame_start, low, high),
        ("--samples", args.samples, 1, MAX_SAMPLES),
        ("--workers", getattr(args, "workers", None), 1, MAX_WORKERS),
        ("--task-frames", getattr(args, "task_frames", 1), 1, DEFAULT_LIMITS.max_frames),
        ("--task-retries", getattr(args, "task_retries", 0), 0, MAX_TASK_RETRIES),
    )
    for name, value, lowest, highest in checks:
        if value is not None and not (isinstance(value, int) and lowest <= value <= highest):
            shown = repr(value) if len(str(value)) <= 40 else "a huge number"
            return f"{name} must be {lowest} or more and at most {highest}, not {shown}"
    if args.frame_start + max(args.number - 1, 0) > high:
        return f"the last frame is past Blender's last frame ({high})"
    return None


def _finite(x: object) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and abs(x) < FLT_MAX
