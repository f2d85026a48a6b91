"""Stated bounds on hostile sizes, so a bad file stops with a message, not by eating memory.

Every limit can be raised: on the command line (``bump --limit NAME=VALUE``), in Blender's
import options, or by passing a :class:`Limits` to the parser and engine.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace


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
    exec_timeout: float = 30.0  # seconds one mexecute command may run

    def with_overrides(self, pairs: list[str]) -> Limits:
        """Parse ``name=value`` strings (the command line's --limit)."""
        known = {f.name: f.type for f in fields(self)}
        changes = {}
        for pair in pairs:
            name, _, value = pair.partition("=")
            name = name.strip().replace("-", "_")
            if name not in known or not value:
                raise ValueError(f"unknown limit {pair!r}; known: {', '.join(known)}")
            changes[name] = float(value) if name == "exec_timeout" else int(value)
        return replace(self, **changes)


DEFAULT_LIMITS = Limits()
