"""When an object's visibility can change: the instances it follows and the global times at
which any of their ``appear``/``disappear`` windows (through every motion that nests them)
open or close; the F-curves key visibility there (blender/fcurves)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..engine.motion import Track, Use, Visibility
from ..ufo import model as m
from .object_plan import ObjectPlan, Timing

if TYPE_CHECKING:
    from ..engine.compiled_scene import CompiledScene


def visibility_chain(obj: ObjectPlan) -> tuple[m.Instance, ...]:
    """The instances whose visibility an object's geometry follows (hidden if any is)."""
    return obj.path


def visibility_times(anim: CompiledScene, instances: tuple[m.Instance, ...]) -> list[float]:
    """Every global time at which the visibility of any of ``instances`` may change."""
    times: set[float] = set()
    for inst in instances:
        entries = anim.uses.get(inst, [])
        _vis_times(entries, Timing(), times, 0)
    return sorted(t for t in times if math.isfinite(t))


def _vis_times(entries: Sequence[Use | Visibility], timing: Timing, out: set[float],
               depth: int) -> None:
    for e in entries:
        if isinstance(e, Visibility):
            for edge in (e.start, e.start + e.duration * e.repetitions):
                t = timing.after(edge)
                if t is not None:
                    out.add(t)
            if timing.t_on > -math.inf:
                out.add(timing.t_on)
            continue
        for j in range(e.repetitions):
            tj = timing.through(e, j)
            if tj is None:
                break
            out.add(tj.t_on)
            _vis_times([c for c in e.motion.components if not isinstance(c, Track)], tj, out,
                       depth + 1)
