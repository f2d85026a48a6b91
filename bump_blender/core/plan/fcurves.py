"""Motion slots as F-curve keys in frames (pure; the Blender layer only writes the arrays).

A slot's value at global time t is the identity before it acts, then its track at local time
``min(a + b·t, hi)`` (:class:`.rig.Timing`). On an F-curve that is exactly:
- one CONSTANT key holding the identity a frame before the slot acts (nothing before it), left
  out where the track starts at the identity (constant extrapolation holds it then),
- the track's own keys from where it starts acting to where its window clamps it, each piece
  of a key interval written as an exact cubic Bézier (handles at ⅓ and ⅔, values from the
  interval's polynomial, :func:`styles.segment_bezier_many`), CONSTANT for step and LINEAR
  for linear,
- constant extrapolation after the last key (hold, semantics §8).
Time maps to frames by :class:`FrameMap`, an affine map, which keeps Bézier segments exact.

The curves stay editable: a key's handles are ALIGNED wherever the slopes on its two sides
agree (a spline's keys at uniform spacing, a straight run of linear keys, flat step keys) and
FREE only at a real kink (a spline's keys at uneven spacing, a bend of a linear polyline). The
handles that nothing evaluates — an end key's outer one (constant extrapolation) and those of
a CONSTANT segment — continue the handle on the other side, so switching a key to ALIGNED in
the Graph Editor never changes the curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from ..engine import styles
from .framemap import FrameMap
from .object_plan import Slot

__all__ = ["ChannelKeys", "FrameMap", "handle_types", "kinks", "slot_keys"]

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
    handle_type: list[str] = field(default_factory=list)  # per key, both sides: ALIGNED or FREE


def _channels(op: str, nparams: int) -> list[tuple[str, int, int, float, float | None]]:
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
    lo = slot.local_at(t_on)
    top = min(tm.hi, float(ts[-1]))
    xs = [lo] if top <= lo else [lo, *[float(x) for x in ts if lo < x < top], top]
    xs = sorted(set(xs))
    if tm.b > 0:
        frames = [fmap.frame((x - tm.a) / tm.b) for x in xs]
    else:  # local time stands still: the value is constant once it acts
        xs, frames = [lo], [fmap.frame(t_on)]
    x_a = np.asarray(xs, dtype=float)
    for data_path, index, param, factor, identity in _channels(slot.op, tr.values.shape[1]):
        vals = tr.values[:, param] if param >= 0 else np.full(len(ts), -1.0)
        style = tr.style if param >= 0 else "step"
        co, left, right, kinds = _track_keys(style, ts, vals * factor, x_a, frames)
        interp = [_INTERP[style]] * (len(xs) - 1) + ["CONSTANT"]
        if identity is not None and co[0, 1] != identity:  # nothing before the slot acts
            co, left, right = _after_identity(co, left, right, identity)
            interp, kinds = ["CONSTANT", *interp], ["ALIGNED", *kinds]
        src = np.column_stack([ts, vals * factor])
        out.append(ChannelKeys(data_path, index, co, left, right, interp, slot.label, src,
                               kinds))
    return out


def _flat(frame: float, value: float, reach: float) -> tuple[np.ndarray, ...]:
    """A key at (frame, value) with flat handles ``reach`` frames out: (co, left, right)."""
    return (np.array([frame, value]), np.array([frame - reach, value]),
            np.array([frame + reach, value]))


def _after_identity(co: np.ndarray, left: np.ndarray, right: np.ndarray,
                    identity: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The keys with one before them holding the identity a frame earlier (flat handles, a
    CONSTANT segment); the first key's left handle, which that segment never reads, keeps its
    direction but reaches at most a third of a frame back, so it stays clear of that key."""
    key = _flat(co[0, 0] - 1.0, identity, 1.0 / 3.0)
    out = [np.vstack([k, a]) for k, a in zip(key, (co, left, right), strict=True)]
    arm = out[1][1] - out[0][1]  # the first real key's left handle, from its key
    if -arm[0] > 1.0 / 3.0:
        out[1][1] = out[0][1] + arm * (1.0 / 3.0) / -arm[0]
    return out[0], out[1], out[2]


def _track_keys(style: str, ts: np.ndarray, vals: np.ndarray, x_a: np.ndarray,
                frames: list[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """The keys at local times ``x_a`` (at ``frames``) of one channel of a track with values
    ``vals``: (co, handle_left, handle_right, handle type of each key)."""
    values = styles.evaluate_many(style, ts, vals[:, None], x_a)[1][:, 0]
    co = np.column_stack([np.asarray(frames, dtype=float), values])
    if len(co) == 1:
        _, left, right = _flat(co[0, 0], co[0, 1], 1.0 / 3.0)
        return co, left[None, :], right[None, :], ["ALIGNED"]
    left, right = co.copy(), co.copy()
    f = co[:, 0]
    third = (f[1:] - f[:-1]) / 3.0
    right[:-1, 0] = f[:-1] + third
    left[1:, 0] = f[1:] - third
    if style != "step":  # each segment between two keys, as an exact cubic Bézier
        right[:-1, 1], left[1:, 1] = styles.segment_bezier_many(style, ts, vals, x_a[:-1],
                                                                x_a[1:])
    # (step: flat handles at each key's own value; CONSTANT segments never read them)
    # the end keys' outer handles: constant extrapolation never reads them, so they continue
    # the inner ones
    left[0] = 2.0 * co[0] - right[0]
    right[-1] = 2.0 * co[-1] - left[-1]
    return co, left, right, handle_types(co, left, right)


SLOPE_TOLERANCE = 1e-9
"""How closely (relative to the larger) a key's two slopes must agree for ALIGNED handles:
rounding of equal slopes, not a visible kink."""


def handle_types(co: np.ndarray, left: np.ndarray, right: np.ndarray) -> list[str]:
    """ALIGNED for each key whose two handles lie on one line through it (the slopes on its
    two sides agree), FREE for the others (a real kink)."""
    return ["FREE" if kink else "ALIGNED" for kink in kinks(co, left, right).tolist()]


def kinks(co: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """True for each key whose handles need to be FREE (see :func:`handle_types`), key by key,
    so one call serves any number of curves concatenated."""
    a = co - left
    b = right - co
    with np.errstate(divide="ignore", invalid="ignore"):
        s_left = np.where(a[:, 0] > 0, a[:, 1] / a[:, 0], np.nan)
        s_right = np.where(b[:, 0] > 0, b[:, 1] / b[:, 0], np.nan)
    bound = SLOPE_TOLERANCE * np.maximum(np.abs(s_left), np.abs(s_right)) + 1e-12
    return cast(np.ndarray, ~(np.abs(s_left - s_right) <= bound))
