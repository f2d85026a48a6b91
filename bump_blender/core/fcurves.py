"""Motion slots as F-curve keys in frames (pure; the Blender layer only writes the arrays).

A slot's value at global time t is the identity before it acts, then its track at local time
``min(a + b·t, hi)`` (:class:`.rig.Timing`). On an F-curve that is exactly:
- one CONSTANT key holding the identity a frame before the slot acts (nothing before it),
- the track's own keys from where it starts acting to where its window clamps it, each piece
  of a key interval written as an exact cubic Bézier (FREE handles at ⅓ and ⅔, values from the
  interval's polynomial, :func:`styles.segment_bezier_many`), CONSTANT for step and LINEAR
  for linear,
- constant extrapolation after the last key (hold, semantics §8).
Time maps to frames by :class:`FrameMap`, an affine map, which keeps Bézier segments exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import styles
from .framemap import FrameMap
from .rig import Slot

__all__ = ["ChannelKeys", "FrameMap", "slot_keys"]

_INTERP = {"step": "CONSTANT", "linear": "LINEAR", "cspline": "BEZIER", "bspline": "BEZIER"}


@dataclass
class ChannelKeys:
    """The keys of one F-curve."""

    data_path: str  # location, rotation_euler, rotation_axis_angle, scale
    index: int
    co: np.ndarray  # (n, 2) frame, value
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: list[str]
    group: str  # the statement and component, e.g. "move cube: linear -ry"
    source_keys: np.ndarray | None = None  # (time, value) pairs as written, for checks


def _channels(op: str, nparams: int) -> list[tuple[str, int, int, float, float]]:
    """(data_path, index, parameter, factor, identity) of each channel an op drives."""
    kind, axis = op[1], op[2:]
    ax = {"x": 0, "y": 1, "z": 2}
    if op == "-rv":
        rad = math.pi / 180.0
        return [("rotation_axis_angle", 0, 3, rad, 0.0),
                *(("rotation_axis_angle", i + 1, i, 1.0, None) for i in range(3))]
    if kind == "t":
        if axis == "a":
            return [("location", i, i, 1.0, 0.0) for i in range(3)]
        return [("location", ax[axis], 0, 1.0, 0.0)]
    if kind == "s":
        if axis == "a":
            return [("scale", i, 0, 1.0, 1.0) for i in range(3)]
        return [("scale", ax[axis], 0, 1.0, 1.0)]
    if kind == "r":
        rad = math.pi / 180.0
        if axis == "a":
            return [("rotation_euler", i, 0 if nparams == 1 else i, rad, 0.0) for i in range(3)]
        return [("rotation_euler", ax[axis], 0, rad, 0.0)]
    if kind == "m":  # a mirror whose only motion is when it starts to act
        idx = range(3) if axis == "a" else [ax[axis]]
        return [("scale", i, -1, 1.0, 1.0) for i in idx]
    raise ValueError(f"{op} has no channel form")


def slot_keys(slot: Slot, fmap: FrameMap) -> list[ChannelKeys]:
    """The F-curves that carry an animated slot exactly."""
    tr = slot.track
    assert tr is not None, "only animated slots have keys"
    t_on = slot.t_on()
    out: list[ChannelKeys] = []
    if not math.isfinite(t_on):
        return out  # it never acts: the object's channel stays at the identity
    tm = slot.timing
    ts = tr.times
    lo = tm.local(t_on)
    top = min(tm.hi, float(ts[-1]))
    xs = [lo] if top <= lo else [lo, *[float(x) for x in ts if lo < x < top], top]
    xs = sorted(set(xs))
    if tm.b > 0:
        frames = [fmap.frame((x - tm.a) / tm.b) for x in xs]
    else:  # local time stands still: the value is constant once it acts
        xs, frames = [lo], [fmap.frame(t_on)]
    f_on = frames[0]
    for data_path, index, param, factor, identity in _channels(slot.op, tr.values.shape[1]):
        vals = tr.values[:, param] if param >= 0 else np.full(len(ts), -1.0)
        style = tr.style if param >= 0 else "step"
        co: list[tuple[float, float]] = []
        interp: list[str] = []
        if identity is not None:  # nothing before the slot acts
            co.append((f_on - 1.0, identity))
            interp.append("CONSTANT")
        starts = len(co)
        x_a = np.asarray(xs, dtype=float)
        values = styles.evaluate_many(style, ts, vals[:, None], x_a)[1][:, 0] * factor
        co.extend(zip(frames, values.tolist(), strict=True))
        interp.extend([_INTERP[style]] * (len(xs) - 1) + ["CONSTANT"])
        co_a = np.array(co, dtype=float)
        left = co_a.copy()
        right = co_a.copy()
        if len(xs) > 1:  # each segment between two real keys, as an exact cubic Bézier
            p1, p2 = styles.segment_bezier_many(style, ts, vals, x_a[:-1], x_a[1:])
            f = co_a[starts:, 0]
            third = (f[1:] - f[:-1]) / 3.0
            right[starts:-1, 0] = f[:-1] + third
            right[starts:-1, 1] = p1 * factor
            left[starts + 1:, 0] = f[1:] - third
            left[starts + 1:, 1] = p2 * factor
        # flat outer handles a third of a frame out: constant extrapolation holds the ends
        left[0, 0] -= 1.0 / 3.0
        right[-1, 0] += 1.0 / 3.0
        if starts:  # around the jump from the identity: flat (the segment there is CONSTANT)
            right[0] = (co_a[0, 0] + 1.0 / 3.0, co_a[0, 1])
            left[1] = (co_a[1, 0] - 1.0 / 3.0, co_a[1, 1])
        src = np.column_stack([ts, vals * factor])
        out.append(ChannelKeys(data_path, index, co_a, left, right, interp,
                               slot.label, src))
    return out
