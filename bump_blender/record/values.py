"""The recorder's numbers, checked before anything is sent: seconds finite and from 0 to
``MAX_SECONDS`` (a NaN or infinite wait once sent a frame's command and then failed, leaving
the frame in doubt), whole numbers within their bounds. One place for the Recorder, the
bumprc and the options of bump-record and bump-render."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from ..core.limits import MAX_SECONDS

__all__ = ["MAX_BAUD", "MAX_RETRIES", "MAX_SECONDS", "bad_count", "bad_record_options",
           "bad_seconds"]

MAX_BAUD = 10_000_000  # bits per second: far past any serial line
MAX_RETRIES = 1_000  # re-sends of one frame's command


def bad_seconds(value: object, *, zero: bool) -> str | None:
    """What is wrong with ``value`` as seconds (None: nothing); ``zero``: 0 is allowed."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"must be a number of seconds, not {value!r}"
    low = "from 0 to" if zero else "more than 0 and at most"
    if not math.isfinite(value) or value > MAX_SECONDS or value < 0 or (value == 0 and not zero):
        return f"must be {low} {MAX_SECONDS:g} seconds, not {_shown(value)}"
    return None


def bad_count(value: object, low: int, high: int) -> str | None:
    """What is wrong with ``value`` as a whole number from ``low`` to ``high`` (None: nothing)."""
    if isinstance(value, bool) or not isinstance(value, int):
        return f"must be a whole number, not {_shown(value)}"
    if not low <= value <= high:
        return f"must be from {low} to {high}, not {_shown(value)}"
    return None


# the --record-* options (bump-record, bump-render): (attribute, check); None is unset
RECORD_OPTIONS: tuple[tuple[str, Callable[[object], str | None]], ...] = (
    ("record_wait", lambda v: bad_seconds(v, zero=True)),
    ("record_timeout", lambda v: bad_seconds(v, zero=False)),
    ("record_baud", lambda v: bad_count(v, 1, MAX_BAUD)),
    ("record_retries", lambda v: bad_count(v, 0, MAX_RETRIES)),
)


def bad_record_options(args: argparse.Namespace) -> str | None:
    """The first bad --record-* number of ``args`` as one line naming the option (None: all
    good), checked before the port is opened, anything sent or a frame journalled."""
    for attr, check in RECORD_OPTIONS:
        value = getattr(args, attr, None)
        problem = None if value is None else check(value)
        if problem:
            return f"--{attr.replace('_', '-')} {problem}"
    return None


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
