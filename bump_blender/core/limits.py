"""Stated bounds on hostile sizes, so a bad file stops with a message, not by eating memory.

Every limit can be raised: on the command line (``bump --limit NAME=VALUE``), in Blender's
import options, or by passing a :class:`Limits` to the parser and engine.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any


@dataclass(frozen=True)
class Limits:
    max_array_count: int = 100_000  # copies in one array statement
    max_copies: int = 100_000  # instance and array copies in one flattened frame
    max_faces: int = 20_000_000  # faces and wires in one flattened frame
    max_nesting: int = 64  # defs nested in defs, instances in instances, includes in includes
    max_motion_depth: int = 64  # nested motion references
    max_repetitions: int = 1_000_000  # repetitions of one mapply
    max_transforms: int = 100_000  # entries in one instance's transformation list at a time
    max_text_bytes: int = 256 * 1024 * 1024  # one source file, or one generator's output
    max_includes: int = 1_000  # include statements read in one parse, at every level
    max_include_bytes: int = 256 * 1024 * 1024  # text of all the files one parse includes
    max_keys: int = 1_000_000  # (time value) keys of all the motions of one parse
    max_frames: int = 1_000_000  # frames of one import or one bump run
    max_samples: int = 1_000_000  # per-frame samples of camera and matrix motions, one import
    max_pixels: int = 8192 * 8192  # pixels of one rendered frame (bump-render --resolution)
    exec_timeout: float = 30.0  # seconds one mexecute command may run
    read_timeout: float = 30.0  # seconds a FIFO or device being read may keep bump waiting

    def with_overrides(self, pairs: list[str]) -> Limits:
        """Parse ``name=value`` strings (the command line's --limit)."""
        known = {f.name: f.type for f in fields(self)}
        changes: dict[str, Any] = {}  # each field's own type
        for pair in pairs:
            name, _, value = pair.partition("=")
            name = name.strip().replace("-", "_")
            if name not in known or not value:
                raise ValueError(f"unknown limit {pair!r}; known: {', '.join(known)}")
            changes[name] = limit_value(name, value.strip())
        return replace(self, **changes)


def limit_value(name: str, text: str) -> float | int:
    """A limit's value from its text (``--limit name=value``): seconds finite and from 0 to
    MAX_SECONDS (not 0), counts whole and not negative; ValueError naming the limit otherwise."""
    try:
        value: float | int = float(text) if name in FLOAT_LIMITS else int(text)
    except ValueError:
        kind = "a number of seconds" if name in FLOAT_LIMITS else "a whole number"
        raise ValueError(f"--limit {name}: the value must be {kind}, not {text[:40]!r}"
                         ) from None
    if name in FLOAT_LIMITS and not 0 < value <= MAX_SECONDS:
        raise ValueError(f"--limit {name}: the value must be seconds from 0 to "
                         f"{MAX_SECONDS:g} (not 0), not {text[:40]}")
    if value < 0:
        raise ValueError(f"--limit {name}: the value must not be negative, not {text[:40]}")
    return value


FLOAT_LIMITS = ("exec_timeout", "read_timeout")  # in seconds; the others are counts
MAX_SECONDS = 1e7  # the longest any wait may be (~4 months): a bigger one is a mistake
DEFAULT_LIMITS = Limits()
