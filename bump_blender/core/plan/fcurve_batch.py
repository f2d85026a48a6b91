"""All the F-curve keys of a file's animated slots in one numpy pass (the import's fast path).

:func:`file_keys` gives exactly what :func:`.fcurves.slot_keys` gives for each slot, the same
curves in the same order with every number bit for bit (tests/core/test_fcurve_batch.py), but
as arrays over all the curves of the file: each step is one numpy call (or one per style) over
every key, where the per-slot path spent its time in numpy's per-call overhead on a dozen keys
at a time. :mod:`.fcurves` stays the reference and says what the keys are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..engine import styles_packed as packed
from ..engine.motion import Track
from ..engine.styles import STYLES
from .fcurves import _INTERP, ChannelKeys, _channels, kinks
from .framemap import FrameMap
from .object_plan import Slot

__all__ = ["INTERPOLATIONS", "Curve", "FileKeys", "file_keys"]

INTERPOLATIONS = ("CONSTANT", "LINEAR", "BEZIER")
"""The names of :attr:`FileKeys.interpolation`'s codes."""
_CODE = {name: k for k, name in enumerate(INTERPOLATIONS)}
_REACH = 1.0 / 3.0  # the frames a flat handle reaches out


class Curve(NamedTuple):
    """One F-curve of a :class:`FileKeys`: the slot it carries and which of its channels."""

    slot: Slot
    source: int  # where the slot is in the list given to file_keys (a slot may be there twice)
    data_path: str
    array_index: int
    param: int  # the track's value column, -1 for a mirror's constant -1
    factor: float  # degrees to radians, or 1


@dataclass(frozen=True, eq=False)
class FileKeys:
    """The keys of many F-curves, concatenated: curve c's are rows ``start[c]:start[c+1]``."""

    curves: list[Curve]
    start: np.ndarray  # (C + 1,) int
    co: np.ndarray  # (N, 2) frame, value
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: np.ndarray  # (N,) codes into INTERPOLATIONS
    free: np.ndarray  # (N,) bool: FREE handles at a kink, else ALIGNED

    def channel_keys(self, c: int) -> ChannelKeys:
        """Curve c as :func:`.fcurves.slot_keys` gives it."""
        cv = self.curves[c]
        rows = slice(int(self.start[c]), int(self.start[c + 1]))
        tr = cv.slot.track
        assert tr is not None
        vals = tr.values[:, cv.param] if cv.param >= 0 else np.full(len(tr.times), -1.0)
        return ChannelKeys(cv.data_path, cv.array_index, self.co[rows], self.handle_left[rows],
                           self.handle_right[rows],
                           [INTERPOLATIONS[k] for k in self.interpolation[rows].tolist()],
                           cv.slot.label, np.column_stack([tr.times, vals * cv.factor]),
                           ["FREE" if f else "ALIGNED" for f in self.free[rows].tolist()])


class _Window(NamedTuple):
    """Where a slot's keys lie in its track's local time: from ``lo`` to ``top`` (the keys in
    between too), or at ``lo`` alone (``frame`` given) when its window is a single time."""

    slot: Slot
    source: int
    track: Track
    lo: float
    top: float
    a: float
    b: float
    frame: float | None  # the one key's frame, for a single time


def _window(slot: Slot, source: int, fmap: FrameMap) -> _Window | None:
    """As :func:`.fcurves.slot_keys` places the keys (None: the slot never acts)."""
    tr = slot.track
    assert tr is not None, "only animated slots have keys"
    t_on = slot.t_on()
    if not math.isfinite(t_on):
        return None
    tm = slot.timing
    lo = slot.local_at(t_on)
    top = min(tm.hi, float(tr.times[-1]))
    if tm.b > 0:
        single = fmap.frame((lo - tm.a) / tm.b) if top <= lo else None
    else:  # local time stands still
        single = fmap.frame(t_on)
    return _Window(slot, source, tr, lo, top, tm.a, tm.b, single)


def file_keys(slots: Sequence[Slot], fmap: FrameMap) -> FileKeys:
    """The F-curves of animated ``slots``: :func:`.fcurves.slot_keys` of each, in order."""
    wins = [w for w in (_window(s, k, fmap) for k, s in enumerate(slots)) if w is not None]
    x_slot, f_slot, first_slot, rows_slot = _slot_times(wins, fmap)
    curves, owner, identity = _curves(wins)
    pack = _pack(wins, curves, owner)
    n = rows_slot[owner]
    start = np.concatenate([[0], np.cumsum(n)]).astype(np.intp)
    comp = np.repeat(np.arange(len(curves)), n)
    src = np.repeat(first_slot[owner] - start[:-1], n) + np.arange(int(start[-1]))
    x = x_slot[src]
    found = packed.searchsorted_packed(pack, comp, x)
    co = np.column_stack([f_slot[src], packed.evaluate_packed(pack, comp, x, found)])
    left, right, free = _handles(pack, comp, x, found, co, start)
    interp = np.repeat(np.array([_CODE[_INTERP[STYLES[k]]] for k in pack.style.tolist()],
                                dtype=np.int8), n)
    interp[start[1:] - 1] = _CODE["CONSTANT"]  # the hold after the last key
    keys = FileKeys(curves, start, co, left, right, interp, free)
    return _with_identity(keys, identity)


def _slot_times(wins: list[_Window], fmap: FrameMap) -> tuple[np.ndarray, ...]:
    """Each slot's key times (local) and frames, concatenated: (x, frame, first row of each
    slot, rows of each slot)."""
    n_slot = len(wins)
    count = np.array([w.track.times.size for w in wins], dtype=np.intp)
    ts = np.concatenate([w.track.times for w in wins]) if wins else np.zeros(0)
    owner = np.repeat(np.arange(n_slot), count)
    lo = np.array([w.lo for w in wins], dtype=float)
    top = np.array([w.top for w in wins], dtype=float)
    window = np.array([w.frame is None for w in wins], dtype=bool)
    inner = window[owner] & (ts > lo[owner]) & (ts < top[owner])
    inner[1:] &= (ts[1:] != ts[:-1]) | (owner[1:] != owner[:-1])  # equal times: one key
    n_inner = np.bincount(owner[inner], minlength=n_slot)
    rows = np.where(window, n_inner + 2, 1).astype(np.intp)
    first = np.concatenate([[0], np.cumsum(rows)]).astype(np.intp)
    x = np.empty(int(first[-1]))
    x[first[:-1]] = lo
    x[first[1:][window] - 1] = top[window]
    inner_first = np.concatenate([[0], np.cumsum(n_inner)]).astype(np.intp)
    who = owner[inner]
    x[first[who] + 1 + np.arange(who.size) - inner_first[who]] = ts[inner]
    row_slot = np.repeat(np.arange(n_slot), rows)
    moving = window[row_slot]
    a = np.array([w.a for w in wins], dtype=float)[row_slot[moving]]
    b = np.array([w.b for w in wins], dtype=float)[row_slot[moving]]
    frames = np.empty_like(x)
    frames[moving] = fmap.frame_start + ((x[moving] - a) / b - fmap.time_initial) \
        / fmap.time_increment
    frames[first[:-1][~window]] = [w.frame for w in wins if w.frame is not None]
    return x, frames, first[:-1], rows


def _curves(wins: list[_Window]) -> tuple[list[Curve], np.ndarray, np.ndarray]:
    """Every curve of the slots in order, the slot of each, and the identity it holds before
    the slot acts (NaN: none, its curve needs no key for it)."""
    curves: list[Curve] = []
    owner: list[int] = []
    identity: list[float] = []
    for k, w in enumerate(wins):
        for path, index, param, factor, ident in _channels(w.slot.op, w.track.values.shape[1]):
            curves.append(Curve(w.slot, w.source, path, index, param, factor))
            owner.append(k)
            identity.append(math.nan if ident is None else ident)
    return curves, np.array(owner, dtype=np.intp), np.array(identity, dtype=float)


def _pack(wins: list[_Window], curves: list[Curve], owner: np.ndarray
          ) -> packed.PackedComponents:
    """Each curve's track as a one-number component: its channel's values times the factor (a
    mirror's a step of −1s)."""
    tracks = [wins[k].track for k in owner.tolist()]
    count = np.array([tr.times.size for tr in tracks], dtype=np.intp)
    columns = [tr.values[:, c.param] if c.param >= 0 else np.full(tr.times.size, -1.0)
               for tr, c in zip(tracks, curves, strict=True)]
    factor = np.repeat(np.array([c.factor for c in curves], dtype=float), count)
    style = [tr.style if c.param >= 0 else "step" for tr, c in zip(tracks, curves, strict=True)]
    knots = np.concatenate([tr.times for tr in tracks]) if tracks else np.zeros(0)
    values = np.concatenate(columns) * factor if tracks else np.zeros(0)
    return packed.pack_components(style, count, knots, values)


def _handles(pack: packed.PackedComponents, comp: np.ndarray, x: np.ndarray,
             found: np.ndarray, co: np.ndarray, start: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(handle_left, handle_right, FREE) of every key, as ``fcurves._track_keys`` makes them
    (``found``: how many track keys lie at or before each key's local time)."""
    n = np.diff(start)
    first, last = start[:-1], start[1:] - 1
    left, right = co.copy(), co.copy()
    one = first[n == 1]  # a single key: flat handles a third of a frame out
    left[one, 0] = co[one, 0] - _REACH
    right[one, 0] = co[one, 0] + _REACH
    seg = np.ones(co.shape[0], dtype=bool)
    seg[last] = False
    j = np.flatnonzero(seg)  # each segment's first key
    f = co[:, 0]
    third = (f[j + 1] - f[j]) / 3.0
    right[j, 0] = f[j] + third
    left[j + 1, 0] = f[j + 1] - third
    bez = j[pack.style[comp[j]] != STYLES.index("step")]
    p1, p2 = packed.segment_bezier_packed(pack, comp[bez], x[bez], x[bez + 1],
                                          n[comp[bez]] == 2, found[bez])
    right[bez, 1] = p1
    left[bez + 1, 1] = p2
    head, tail = first[n > 1], last[n > 1]  # outer handles continue the inner ones
    left[head] = 2.0 * co[head] - right[head]
    right[tail] = 2.0 * co[tail] - left[tail]
    free = kinks(co, left, right)
    free[one] = False
    return left, right, free


def _with_identity(keys: FileKeys, identity: np.ndarray) -> FileKeys:
    """The keys with one holding the identity a frame before each curve whose first key is not
    at it (nothing acts before the slot), as ``fcurves._after_identity`` adds it."""
    first = keys.start[:-1]
    pre = ~np.isnan(identity) & (keys.co[first, 1] != identity)
    left = keys.handle_left
    k = first[pre]  # the first real key's left handle reaches at most a third of a frame back
    arm = left[k] - keys.co[k]
    far = -arm[:, 0] > _REACH
    left[k[far]] = keys.co[k[far]] + arm[far] * (1.0 / 3.0) / -arm[far, 0][:, None]
    n = np.diff(keys.start) + pre
    start = np.concatenate([[0], np.cumsum(n)]).astype(np.intp)
    dest = np.arange(keys.co.shape[0]) + np.repeat(start[:-1] + pre - first, np.diff(keys.start))
    frame = keys.co[k, 0] - 1.0
    ident = identity[pre]
    out = []
    for base, added in ((keys.co, np.column_stack([frame, ident])),
                        (left, np.column_stack([frame - _REACH, ident])),
                        (keys.handle_right, np.column_stack([frame + _REACH, ident]))):
        arr = np.empty((int(start[-1]), 2))
        arr[dest] = base
        arr[start[:-1][pre]] = added
        out.append(arr)
    interp = np.full(int(start[-1]), _CODE["CONSTANT"], dtype=np.int8)
    interp[dest] = keys.interpolation
    free = np.zeros(int(start[-1]), dtype=bool)
    free[dest] = keys.free
    return FileKeys(keys.curves, start, out[0], out[1], out[2], interp, free)
