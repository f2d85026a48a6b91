"""The bump motion engine: what a motion appends to a transformation list at a time.

Semantics (report §2.5, §3, §4.2; semantics §8–14):
- An application (``mapply`` entry, or the one a ``move`` stands for) acts from its start on;
  before, it appends nothing.
- Its window [s, s+d] maps linearly onto the mdef's [s', s'+d']; local time is clamped to s'+d'.
- With R repetitions, completed = min(⌊(T−s)/d⌋, R−1); each completed repetition appends the
  motion's list at its end time, then the current repetition's list follows.
- A transformation component appends one transformation once its first key time has come
  (:func:`styles.evaluate`); a nested motion expands in place; ``appear``/``disappear`` set the
  visibility while s ≤ t < s+d in their own timeframe, read in order, the last acting winning,
  and only in the current repetition.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import LimitError, UfoError
from ..ufo import model as m
from ..ufo.model import Transform
from ..ufo.transform_flags import DIRECTED, problem
from . import styles
from .scope import Scope

# Repetition boundaries are found with floor((T - s) / d); a time a rounding error short of a
# boundary (0.3 / 0.1 = 2.9999999999999996) belongs to the repetition that starts there.
_EPS = 1e-9


@dataclass(eq=False)
class Track:
    """One transformation component, compiled: its keys as arrays."""

    op: str
    style: str
    times: np.ndarray
    values: np.ndarray  # (n, k)
    node: m.TransformComponent
    _curve: Callable[[float], tuple[float, ...] | None] | None = None

    def at(self, t: float) -> Transform | None:
        if self._curve is None:
            if self.values.shape[1] == 0:  # a mirror: no numbers, it acts from its first key
                first = float(self.times[0])
                self._curve = lambda u: () if u >= first else None
            else:
                self._curve = styles.compile_curve(self.style, self.times, self.values)
        v = self._curve(t)
        if v is None:
            return None
        wrong = (problem(self.op, v) if self.op in DIRECTED or not math.isfinite(sum(v))
                 else None)
        if wrong:  # e.g. a direction that passes through 0 0 0 between two keys
            raise self.node.error(f"{wrong} at local time {t:g}")
        return Transform(self.op, v)


@dataclass(eq=False)
class Use:
    """A use of a motion: nested in an mdef, in an mapply, or the one a move stands for."""

    motion: Motion
    start: float
    duration: float
    repetitions: int
    node: m.Node


@dataclass(eq=False)
class Visibility:
    """appear (``hidden`` False) or disappear (True) over [start, start + duration·R)."""

    hidden: bool
    start: float
    duration: float
    repetitions: int
    node: m.MotionRef

    def acts(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration * self.repetitions


@dataclass(eq=False)
class Motion:
    """A compiled mdef (or the motion of a move)."""

    name: str
    start: float
    duration: float
    components: list[Track | Use | Visibility] = field(default_factory=list)
    node: m.Node | None = None
    depth: int = 1  # how deep its nested motions go (itself counts one)
    _end_list: list[Transform] | None = None

    @property
    def end(self) -> float:
        return self.start + self.duration

    def expand(self, tau: float, out: list[Transform], limit: int) -> bool | None:
        """Append the motion's transformations at local time ``tau``; return the visibility
        its pseudo-motions set (None: they say nothing)."""
        visible: bool | None = None
        for c in self.components:
            if isinstance(c, Track):
                t = c.at(tau)
                if t is not None:
                    out.append(t)
            elif isinstance(c, Visibility):
                if c.acts(tau):
                    visible = not c.hidden
            else:
                v = apply_use(c, tau, out, limit)
                if v is not None:
                    visible = v
            if len(out) > limit:
                raise LimitError(f"a motion's transformation list passed {limit} entries "
                                 "(max_transforms)")
        return visible

    def end_list(self, limit: int) -> list[Transform]:
        """The list at the motion's end time (what a completed repetition leaves behind)."""
        if self._end_list is None:
            out: list[Transform] = []
            self.expand(self.end, out, limit)
            self._end_list = out
        return self._end_list


def apply_use(use: Use, t: float, out: list[Transform], limit: int) -> bool | None:
    """Append what ``use`` contributes at time ``t`` of the timeframe it is written in."""
    if t < use.start:
        return None
    motion = use.motion
    if use.duration > 0:
        q = (t - use.start) / use.duration  # inf for a tiny window: then every one is done
        done = min(math.floor(q + _EPS), use.repetitions - 1) if q < use.repetitions \
            else use.repetitions - 1
        frac = max(t - use.start - done * use.duration, 0.0) / use.duration
        tau = motion.end if frac >= 1.0 else min(motion.start + frac * motion.duration,
                                                 motion.end)
    else:  # a zero-length window: the motion is at once complete
        done, tau = use.repetitions - 1, motion.end
    if done:
        end = motion.end_list(limit)
        if len(end) * done + len(out) > limit:
            raise LimitError(f"{done} repetitions of '{motion.name}' make a transformation list "
                             f"of over {limit} entries (max_transforms)",
                             *use.node.source.where(use.node.offset))
        for _ in range(done):
            out.extend(end)
    return motion.expand(tau, out, limit)


class MotionTable:
    """Compiles mdefs (and moves) once, resolving nested motion names lexically."""

    def __init__(self, max_depth: int) -> None:
        self.max_depth = max_depth
        self._compiled: dict[int, Motion] = {}
        self._active: list[m.MotionDef] = []

    def motion(self, node: m.MotionDef, scope: Scope) -> Motion:
        key = id(node)
        if key in self._compiled:
            return self._compiled[key]
        if node in self._active:
            chain = " -> ".join(x.name for x in (*self._active[self._active.index(node):], node))
            raise node.error(f"motion '{node.name}' uses itself: {chain}")
        if len(self._active) >= self.max_depth:
            raise LimitError(f"motions nested more than {self.max_depth} deep "
                             "(max_motion_depth)", *node.source.where(node.offset))
        self._active.append(node)
        try:
            mo = Motion(node.name, node.start, node.duration, node=node)
            mo.components = [self.component(c, scope) for c in node.components]
        finally:
            self._active.pop()
        self._check_depth(mo)
        self._compiled[key] = mo
        return mo

    def _check_depth(self, mo: Motion) -> None:
        # mdefs compiled one by one (innermost first) never stack up in _active: count here
        mo.depth = 1 + max((c.motion.depth for c in mo.components if isinstance(c, Use)),
                           default=0)
        if mo.depth > self.max_depth:
            assert mo.node is not None  # a compiled mdef or move keeps its node
            raise LimitError(f"motions nested more than {self.max_depth} deep "
                             "(max_motion_depth)", *mo.node.source.where(mo.node.offset))

    def component(self, c: m.Component, scope: Scope) -> Track | Use | Visibility:
        if isinstance(c, m.TransformComponent):
            times = np.frombuffer(c.times, dtype=float).copy()
            values = np.frombuffer(c.values, dtype=float).reshape(len(times), c.width).copy()
            return Track(c.op, c.style, times, values, c)
        return self.use(c, scope)

    def use(self, ref: m.MotionRef, scope: Scope) -> Use | Visibility:
        reps = ref.repetitions or 1
        if not math.isfinite(ref.start + ref.duration * reps):
            raise ref.error(f"the window ends past the largest time ({ref.start:g} + "
                            f"{reps} × {ref.duration:g})")
        if ref.is_pseudo:
            return Visibility(ref.name == "disappear", ref.start, ref.duration, reps, ref)
        target = scope.lookup("motions", ref.name)
        if target is None:
            raise ref.error(f"unknown motion '{ref.name}'")
        motion = self.motion(target, _scope_of(scope, target))
        if ref.duration > 0 and not math.isfinite(motion.duration / ref.duration):
            # the window maps onto the mdef's with a factor that overflows (5e-324)
            raise ref.error(f"a window of {ref.duration:g} is too short for motion "
                            f"'{ref.name}' of duration {motion.duration:g}")
        return Use(motion, ref.start, ref.duration, reps, ref)

    def move(self, mv: m.Move, scope: Scope) -> Use:
        """A move is an mdef over global time applied once over its own window (report §4.1.2).

        Its window may be left out (the tutorial's ``(move obj (disappear 0 5))``): it is then
        the span of its components' times.
        """
        start, duration = mv.start, mv.duration
        if start is None:
            start, end = _extent(mv.components)
            duration = end - start
        assert duration is not None  # the grammar gives a window both numbers or neither
        mo = Motion(f"move {mv.target}", start, duration, node=mv)
        # a move counts toward the depth but is never in a chain that is printed (a move is
        # not nested: it sits below every mdef of the stack); hence not in _active's type
        self._active.append(mv)  # type: ignore[arg-type]
        try:
            mo.components = [self.component(c, scope) for c in mv.components]
        finally:
            self._active.pop()
        self._check_depth(mo)
        return Use(mo, start, duration, 1, mv)


def _extent(components: list[m.Component]) -> tuple[float, float]:
    lo, hi = math.inf, -math.inf
    for c in components:
        if isinstance(c, m.TransformComponent):
            lo, hi = min(lo, c.times[0]), max(hi, c.times[-1])
        else:
            lo = min(lo, c.start)
            hi = max(hi, c.start + c.duration * (c.repetitions or 1))
    if lo == math.inf:
        return 0.0, 0.0
    return lo, hi


def _scope_of(scope: Scope, node: m.MotionDef) -> Scope:
    """The scope in which an mdef was written (its nested names resolve from there)."""
    s: Scope | None = scope
    while s is not None and s.motions.get(node.name) is not node:
        s = s.parent
    return s if s is not None else scope


def evaluate_uses(
    uses: list[Use | Visibility], t: float, limit: int
) -> tuple[list[Transform], bool]:
    """The transformations several applications append at global time ``t``, in order, and
    the visibility they leave (visible unless a pseudo-motion acting last says otherwise)."""
    out: list[Transform] = []
    visible = True
    for u in uses:
        if isinstance(u, Visibility):  # (mapply obj (disappear 5 5)): global time
            v = (not u.hidden) if u.acts(t) else None
        else:
            v = apply_use(u, t, out, limit)
        if v is not None:
            visible = v
    return out, visible


__all__ = ["Motion", "MotionTable", "Track", "UfoError", "Use", "Visibility", "evaluate_uses"]
