"""Motion styles: the report's four basis functions and the curves built from them.

A motion component is a list of keys ``(t(j), v[j])``, ``j = 0 … n-1``, each value holding 1 to 16
numbers. Report §4.2.5 and semantics §8 and §11 fix how its value at a time T is found:

* T before the first key: the component is not active and adds nothing (:func:`evaluate` gives
  ``None``, not an identity value).
* T in ``[t(i-1), t(i))``: ``u = (T - t(i-1)) / (t(i) - t(i-1))`` and
  ``value = f0(u)·v[i-2] + f1(u)·v[i-1] + f2(u)·v[i] + f3(u)·v[i+1]``, where ``v[k]`` is a zero
  vector for k outside ``0 … n-1`` (the report's end rule). A time on a key belongs to the interval
  that starts there.
* T at or after the last key: the value there, i.e. the interval that starts at the last key with
  ``u = 0`` (for ``bspline`` that is ``(v[n-2] + 4·v[n-1]) / 6``, the left limit).

The report uses ``u`` per interval whatever the key spacing ("bump implicitly assumes equal knot
spacing", §5.1), so with unequal spacing the curves are smooth in u, not in T.

:func:`bezier_keys` turns a component into exact Blender F-curve keys (see semantics §BL.1).
Nothing here imports ``bpy``.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np

STYLES = ("step", "linear", "cspline", "bspline")

Interpolation = Literal["CONSTANT", "LINEAR", "BEZIER"]

# Rows are the coefficients of 1, u, u², u³; columns are f0 … f3, so weights = [1,u,u²,u³] @ M.
_MATRICES: dict[str, np.ndarray] = {
    "step": np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]], dtype=float),
    "linear": np.array([[0, 1, 0, 0], [0, -1, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]], dtype=float),
    "cspline": np.array([[0, 2, 0, 0], [-1, 0, 1, 0], [2, -5, 4, -1], [-1, 3, -3, 1]], dtype=float)
    / 2.0,
    "bspline": np.array([[1, 4, 1, 0], [-3, 0, 3, 0], [3, -6, 3, 0], [-1, 3, -3, 1]], dtype=float)
    / 6.0,
}
for _m in _MATRICES.values():
    _m.setflags(write=False)

_INTERPOLATION: dict[str, Interpolation] = {
    "step": "CONSTANT",
    "linear": "LINEAR",
    "cspline": "BEZIER",
    "bspline": "BEZIER",
}


def _check_style(style: str) -> str:
    if style not in STYLES:
        raise ValueError(f"unknown motion style {style!r} (expected one of {', '.join(STYLES)})")
    return style


def _basis(style: str, u: float | np.ndarray) -> tuple[Any, Any, Any, Any]:  # like u
    """The four basis functions at u, written once for scalars and arrays alike.

    :func:`evaluate` and :func:`evaluate_many` both go through here with the same operations in
    the same order, which is what makes them agree bit for bit (u*u*u rather than ``**``, because
    numpy and Python need not compute powers the same way).
    """
    if style == "step":
        zero = u * 0.0
        return zero, zero + 1.0, zero, zero
    if style == "linear":
        zero = u * 0.0
        return zero, 1.0 - u, u, zero
    u2 = u * u
    u3 = u2 * u
    if style == "cspline":
        return (
            (-u3 + 2.0 * u2 - u) / 2.0,
            (3.0 * u3 - 5.0 * u2 + 2.0) / 2.0,
            (-3.0 * u3 + 4.0 * u2 + u) / 2.0,
            (u3 - u2) / 2.0,
        )
    w = 1.0 - u
    return (
        w * w * w / 6.0,
        (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
        (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0,
        u3 / 6.0,
    )


def weights(style: str, u: float) -> tuple[float, float, float, float]:
    """The basis functions ``(f0(u), f1(u), f2(u), f3(u))`` of a style, for u in [0, 1].

    step: ``(0, 1, 0, 0)`` (the left value); linear: ``(0, 1-u, u, 0)``; cspline: Catmull–Rom
    (cardinal, tension ½); bspline: uniform cubic B-spline. All four sum to 1 at every u.
    """
    f = _basis(_check_style(style), float(u))
    return (float(f[0]), float(f[1]), float(f[2]), float(f[3]))


def basis_matrix(style: str) -> np.ndarray:
    """The 4×4 matrix M with ``weights(style, u) == [1, u, u², u³] @ M`` (a fresh copy)."""
    return _MATRICES[_check_style(style)].copy()


def _check_keys(
    times: Sequence[float] | np.ndarray, values: object
) -> tuple[np.ndarray, np.ndarray]:
    """Times as a float array (non-decreasing, finite) and values as an (n, k) float array."""
    ts = np.asarray(times, dtype=float)
    vs = np.asarray(values, dtype=float)
    if ts.ndim != 1 or ts.size == 0:
        raise ValueError("a motion component needs at least one key")
    if vs.ndim != 2 or vs.shape[0] != ts.size or vs.shape[1] == 0:
        raise ValueError(f"values must have shape ({ts.size}, k), got {vs.shape}")
    if not np.all(np.isfinite(ts)):
        raise ValueError("key times must be finite numbers")
    bad = np.flatnonzero(ts[1:] < ts[:-1])
    if bad.size:
        j = int(bad[0]) + 1
        raise ValueError(
            f"key times must not decrease: key {j} (t={ts[j]:g}) follows t={ts[j - 1]:g}"
        )
    return ts, vs


def _padded(vs: np.ndarray) -> np.ndarray:
    """The values with two zero rows on each side, so v[k] is ``padded[k + 2]`` for k in -2 … n+1.

    This *is* the report's end rule: a value beyond either end of the list counts as zero.
    """
    zeros = np.zeros((2, *vs.shape[1:]))
    return np.concatenate([zeros, vs, zeros])


def evaluate(
    style: str,
    times: Sequence[float] | np.ndarray,
    values: np.ndarray | Sequence[Sequence[float]],
    t: float,
) -> np.ndarray | None:
    """The value, shape (k,), of a motion component with keys ``(times[j], values[j])`` at time t.

    ``values`` has shape (n, k). Returns ``None`` before the first key (the component adds nothing
    then). See the module docstring for the rules; keys with equal times are allowed (the
    zero-length interval between them is never selected, so the later key wins at that time).

    Raises ``ValueError`` for an unknown style, decreasing or non-finite times, a NaN ``t`` or
    badly shaped values.
    """
    style = _check_style(style)
    ts, vs = _check_keys(times, values)
    t = float(t)
    if math.isnan(t):
        raise ValueError("time must not be NaN")
    n = ts.size
    # i = how many keys lie at or before t, so t is in [t(i-1), t(i)); skipping equal times this
    # way is what keeps the zero-length intervals from ever being picked (and divided by).
    i = int(np.searchsorted(ts, t, side="right"))
    if i == 0:
        return None
    u = (t - ts[i - 1]) / (ts[i] - ts[i - 1]) if i < n else 0.0
    f0, f1, f2, f3 = _basis(style, u)
    vp = _padded(vs)
    value: np.ndarray = f0 * vp[i] + f1 * vp[i + 1] + f2 * vp[i + 2] + f3 * vp[i + 3]
    return value


def evaluate_many(
    style: str,
    times: Sequence[float] | np.ndarray,
    values: np.ndarray | Sequence[Sequence[float]],
    ts: np.ndarray | Sequence[float],
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`evaluate` at many times at once, for baking.

    Returns ``(mask, vals)``: ``mask`` (m,) is True where the component is active (t at or after
    the first key) and ``vals`` (m, k) holds the values there, NaN where it is not active. The
    results equal :func:`evaluate` exactly, not just closely.
    """
    style = _check_style(style)
    kt, vs = _check_keys(times, values)
    t = np.asarray(ts, dtype=float).reshape(-1)
    if np.isnan(t).any():
        raise ValueError("times must not be NaN")
    n = kt.size
    i = np.searchsorted(kt, t, side="right")
    mask = i > 0
    # Inactive rows are computed as if at the first key and blanked afterwards, which keeps
    # infinities and zero-length spans out of the arithmetic without a second code path.
    i = np.maximum(i, 1)
    t = np.where(mask, t, kt[0])
    inside = i < n
    lo = kt[i - 1]
    span = kt[np.minimum(i, n - 1)] - lo
    span = np.where(span > 0.0, span, 1.0)
    u = np.where(inside, (t - lo) / span, 0.0)
    f0, f1, f2, f3 = _basis(style, u)
    vp = _padded(vs)
    vals = (
        f0[:, None] * vp[i]
        + f1[:, None] * vp[i + 1]
        + f2[:, None] * vp[i + 2]
        + f3[:, None] * vp[i + 3]
    )
    vals[~mask] = np.nan
    return mask, vals


@dataclass(frozen=True, eq=False)
class BezierKeys:
    """F-curve keys in (time, value) space, ready for ``foreach_set``.

    ``co``, ``handle_left`` and ``handle_right`` are read-only (m, 2) float64 arrays of absolute
    points; ``interpolation[j]`` governs the segment that starts at key j (Blender reads the left
    key). Handles are meant to be FREE: an interior key's two handles come from two different
    segments and need not line up.
    """

    co: np.ndarray
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: tuple[Interpolation, ...]


def bezier_keys(
    style: str, times: Sequence[float] | np.ndarray, values_1d: Sequence[float] | np.ndarray
) -> BezierKeys:
    """Exact Blender F-curve keys for a one-number motion component.

    One key per distinct key time (of equal times the later key is kept, as in :func:`evaluate`).
    The key's value is the curve's value there, which for ``bspline`` is *not* the source's value:
    a B-spline does not pass through its control values. step gives CONSTANT keys, linear LINEAR
    keys, and cspline/bspline BEZIER keys: each segment is a cubic p(u) of ``u = (t - t0) / h``,
    written exactly as Bézier control values ``p(0), p(0) + p'(0)/3, p(1) - p'(1)/3, p(1)`` with
    handle x at exactly h/3 and 2h/3, so x is linear in u and Blender's solve for u is exact. The
    handles of step and linear keys are filled in the same way (Blender ignores them).

    The first key's left handle and the last key's right handle are flat, with x one third of the
    adjacent segment outward (1/3 for a single key), so constant extrapolation holds the end values
    and linear extrapolation does too. An affine map of time to frames keeps all of this exact.

    Limitation: a jump at a repeated key time cannot be drawn with one key, so the segment that ends
    there heads for the later key's value (its left handle keeps the arriving slope). Everything
    else is exact: cspline and bspline curves are continuous at distinct knots.
    """
    style = _check_style(style)
    v = np.asarray(values_1d, dtype=float)
    if v.ndim != 1:
        raise ValueError(f"values_1d must be one-dimensional, got shape {v.shape}")
    ts, vs = _check_keys(times, v[:, None])
    vp = _padded(vs)[:, 0]
    # Key j is the last of its run of equal times; the interval that starts there is i = j + 1,
    # whose window v[i-2 … i+1] is padded[j+1 … j+4].
    keep = np.flatnonzero(np.append(ts[1:] != ts[:-1], True))
    windows = vp[keep[:, None] + np.arange(1, 5)]
    coef = windows @ _MATRICES[style].T  # polynomial coefficients of p(u), one row per segment
    start_value = coef[:, 0]
    start_slope = coef[:, 1]  # dp/du at u = 0
    end_slope = coef[:, 1] + 2.0 * coef[:, 2] + 3.0 * coef[:, 3]  # dp/du at u = 1

    x = ts[keep]
    m = x.size
    h = np.diff(x) if m > 1 else np.ones(1)
    third = h / 3.0
    co = np.column_stack([x, start_value])
    left = co.copy()
    right = co.copy()
    # dp/du over a span of u = 1/3 is dy over dx = h/3: the handle offsets need no h in y.
    right[:-1, 0] += third
    right[:-1, 1] += start_slope[:-1] / 3.0
    left[1:, 0] -= third
    left[1:, 1] -= end_slope[:-1] / 3.0
    right[-1, 0] += third[-1]  # flat outer handles, hold the end values
    left[0, 0] -= third[0]
    for a in (co, left, right):
        a.setflags(write=False)
    return BezierKeys(co, left, right, (_INTERPOLATION[style],) * m)


def bezier_eval(keys: BezierKeys, t: float) -> float:
    """A reference F-curve evaluator (float64) for :class:`BezierKeys`, for tests.

    Like Blender with CONSTANT extrapolation it holds the end values outside the keys (so unlike
    :func:`evaluate` it gives the first value before the first key) and returns a key's own value
    at its time. A BEZIER segment is solved for the parameter u with x(u) = t by bisection, which
    assumes x is monotone (true when the handle x values lie in order within the segment).
    """
    xs = keys.co[:, 0]
    t = float(t)
    if t <= xs[0]:
        return float(keys.co[0, 1])
    if t >= xs[-1]:
        return float(keys.co[-1, 1])
    q = bisect_right(xs.tolist(), t) - 1
    x0, y0 = keys.co[q]
    x3, y3 = keys.co[q + 1]
    if t == x0 or keys.interpolation[q] == "CONSTANT":
        return float(y0)
    if keys.interpolation[q] == "LINEAR":
        return float(y0 + (y3 - y0) * (t - x0) / (x3 - x0))
    x1, y1 = keys.handle_right[q]
    x2, y2 = keys.handle_left[q + 1]

    def bez(a: float, b: float, c: float, d: float, s: float) -> float:
        r = 1.0 - s
        return r * r * r * a + 3.0 * r * r * s * b + 3.0 * r * s * s * c + s * s * s * d

    lo, hi = 0.0, 1.0
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:  # the bracket is two adjacent floats
            break
        if bez(x0, x1, x2, x3, mid) < t:
            lo = mid
        else:
            hi = mid
    return float(bez(y0, y1, y2, y3, 0.5 * (lo + hi)))


def compile_curve(
    style: str, times: Sequence[float] | np.ndarray, values: np.ndarray | Sequence[Sequence[float]]
) -> Callable[[float], tuple[float, ...] | None]:
    """A fast evaluator for one component: ``f(t) -> tuple | None``, equal to :func:`evaluate`.

    Checks and padding are done once here; a call is a bisection and four weights, which is what
    a run of thousands of frames needs (``evaluate`` validates its arguments on every call).
    """
    style = _check_style(style)
    ts, vs = _check_keys(times, values)
    knots = ts.tolist()
    rows = [tuple(r) for r in _padded(vs).tolist()]
    n, k = len(knots), vs.shape[1]
    basis = _basis

    def f(t: float) -> tuple[float, ...] | None:
        i = bisect_right(knots, t)
        if i == 0:
            return None
        u = (t - knots[i - 1]) / (knots[i] - knots[i - 1]) if i < n else 0.0
        f0, f1, f2, f3 = basis(style, u)
        a, b, c, d = rows[i], rows[i + 1], rows[i + 2], rows[i + 3]
        return tuple(f0 * a[j] + f1 * b[j] + f2 * c[j] + f3 * d[j] for j in range(k))

    return f


def inner_controls(coef: np.ndarray, u0: np.ndarray, u1: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """P1 and P2 of the cubic ``c0 + c1·u + c2·u² + c3·u³`` (``coef``'s rows) over [u0, u1]:
    the value at each end plus or minus a third of the slope times the span."""
    def p(u: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, ((coef[:, 3] * u + coef[:, 2]) * u + coef[:, 1]) * u + coef[:, 0])

    def dp(u: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, (3.0 * coef[:, 3] * u + 2.0 * coef[:, 2]) * u + coef[:, 1])

    du = u1 - u0
    return p(u0) + dp(u0) * du / 3.0, p(u1) - dp(u1) * du / 3.0


def segment_bezier_many(
    style: str, times: np.ndarray, values_1d: np.ndarray, x0: np.ndarray, x1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The inner Bézier control values (P1, P2) of the curve over each [x0, x1] (arrays), each a
    part of one key interval or of the hold after the last key, with handles meant at
    x0 + (x1−x0)/3 and x1 − (x1−x0)/3; P0 and P3 are the curve's values at x0 and x1. Exact:
    the curve there is one cubic in u, so in (x − x0)/(x1 − x0) too. The interval is the one
    that starts at or before x0 (a time on a key belongs to the interval that starts there)."""
    ts = np.asarray(times, dtype=float)
    vp = _padded(np.asarray(values_1d, dtype=float)[:, None])[:, 0]
    x0 = np.asarray(x0, dtype=float)
    x1 = np.asarray(x1, dtype=float)
    n = ts.size
    i = np.searchsorted(ts, x0, side="right")
    if np.any(i == 0):
        raise ValueError("segment_bezier_many: x0 is before the first key")
    hold = i >= n
    ic = np.minimum(i, n - 1)
    h = ts[ic] - ts[ic - 1]
    h = np.where(hold | (h <= 0.0), 1.0, h)
    u0 = (x0 - ts[ic - 1]) / h
    u1 = (x1 - ts[ic - 1]) / h
    rows = vp[ic[:, None] + np.arange(4)]  # (m, 4): v[i-1] .. v[i+2]
    coef = rows @ _MATRICES[_check_style(style)].T  # (m, 4): c0 .. c3 of p(u)
    p1, p2 = inner_controls(coef, u0, u1)
    if hold.any():  # after the last key the curve holds the last value
        last = evaluate_many(style, ts, vp[2:-2, None], ts[-1:])[1][0, 0]
        p1 = np.where(hold, last, p1)
        p2 = np.where(hold, last, p2)
    return p1, p2
