"""The transformation flags of the UNIGRAFIX language, as the text has them: how many numbers
each takes, which mirror, which take a direction, and what makes their numbers wrong. The parser
checks these before any matrix exists; the engine's ``transforms`` builds the matrices."""

from __future__ import annotations

import math
from collections.abc import Sequence

# How many numbers each flag takes (a tuple where several counts are accepted).
ARITY: dict[str, tuple[int, ...]] = {
    "-sx": (1,), "-sy": (1,), "-sz": (1,), "-sa": (1,), "-sv": (4,),
    "-tx": (1,), "-ty": (1,), "-tz": (1,), "-ta": (3,), "-tv": (4,),
    "-rx": (1,), "-ry": (1,), "-rz": (1,), "-ra": (1, 3), "-rv": (4,),
    "-mx": (0,), "-my": (0,), "-mz": (0,), "-ma": (0,), "-mv": (3,),
    "-M3": (9,), "-M4": (16,),
}  # fmt: skip

MIRRORS = frozenset(("-mx", "-my", "-mz", "-ma", "-mv"))


DIRECTED = frozenset(("-tv", "-sv", "-rv", "-mv"))  # flags whose first three numbers are a
# direction, which must not be zero


def problem(op: str, args: Sequence[float]) -> str | None:
    """What is wrong with a transformation's numbers (None: nothing), for a located error
    before any matrix is made: a zero direction, or numbers that are not finite."""
    if not all(math.isfinite(a) for a in args):
        return f"{op} has a number that is not finite ({', '.join(map(str, args))})"
    if op in DIRECTED and args[0] == args[1] == args[2] == 0.0:
        return f"{op} needs a non-zero direction, got 0 0 0"
    if op in DIRECTED and not math.isfinite(math.hypot(*args[:3])):
        return f"{op} has a direction too long to be made a unit vector"
    return None
