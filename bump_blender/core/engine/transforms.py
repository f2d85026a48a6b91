"""UNIGRAFIX transformations as 4×4 matrices (pure functions).

Conventions (semantics §2): a list applies left to right, each flag in the frame of the parent,
``p' = Tn(…T1(p))``; internally matrices are column-vector, so the list's matrix is
``Tn @ … @ T1``. Angles are degrees, rotations right-handed (``-rz 90`` takes +x to +y).
``-M3``/``-M4`` take their numbers row by row in the row-vector convention of the period
(translation in the fourth row), so their column-vector matrix is the transpose. ``-m*``
mirrors and reverses face winding; a negative ``-s*`` only scales.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from ..errors import UfoError
from ..ufo.model import Transform
from ..ufo.transform_flags import MIRRORS

_AXES = {"x": 0, "y": 1, "z": 2}
_IDENTITY = np.eye(4)  # (copied: np.eye itself costs ten times a copy, once per instance)
_IDENTITY.flags.writeable = False


def _unit(v: Sequence[float], op: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(a))
    if n == 0.0 or not math.isfinite(n):  # checked where written: this is a safety net
        raise UfoError(f"{op} needs a non-zero, finite direction")
    unit: np.ndarray = a / n
    return unit


def rotation(axis: Sequence[float] | np.ndarray, degrees: float) -> np.ndarray:
    """Right-handed rotation about a unit axis through the origin (Rodrigues)."""
    x, y, z = axis
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    t = 1.0 - c
    m = _IDENTITY.copy()
    m[:3, :3] = (
        (t * x * x + c, t * x * y - s * z, t * x * z + s * y),
        (t * x * y + s * z, t * y * y + c, t * y * z - s * x),
        (t * x * z - s * y, t * y * z + s * x, t * z * z + c),
    )
    return m


def matrix(t: Transform) -> np.ndarray:
    """The column-vector 4×4 matrix of one transformation."""
    op, a = t.op, t.args
    m = _IDENTITY.copy()
    kind, axis = op[1], op[2:]
    if op == "-M4":
        return np.array(a, dtype=float).reshape(4, 4).T.copy()
    if op == "-M3":
        m[:3, :3] = np.array(a, dtype=float).reshape(3, 3).T
        return m
    if kind == "t":
        if axis in _AXES:
            m[_AXES[axis], 3] = a[0]
        elif axis == "a":
            m[:3, 3] = a
        else:  # -tv x y z amount: amount along the unit vector
            m[:3, 3] = _unit(a[:3], op) * a[3]
        return m
    if kind == "s":
        if axis in _AXES:
            m[_AXES[axis], _AXES[axis]] = a[0]
        elif axis == "a":
            m[0, 0] = m[1, 1] = m[2, 2] = a[0]
        else:  # -sv x y z amount: scale by amount along the unit vector only
            u = _unit(a[:3], op)
            m[:3, :3] += (a[3] - 1.0) * np.outer(u, u)
        return m
    if kind == "r":
        if axis in _AXES:
            e = [0.0, 0.0, 0.0]
            e[_AXES[axis]] = 1.0
            return rotation(e, a[0])
        if axis == "a":  # one angle for all three axes, or one each; x first
            ax, ay, az = (a[0], a[0], a[0]) if len(a) == 1 else a
            r: np.ndarray = (rotation((0, 0, 1), az) @ rotation((0, 1, 0), ay)
                             @ rotation((1, 0, 0), ax))
            return r
        return rotation(_unit(a[:3], op), a[3])
    if kind == "m":
        if axis in _AXES:
            m[_AXES[axis], _AXES[axis]] = -1.0
        elif axis == "a":
            m[0, 0] = m[1, 1] = m[2, 2] = -1.0
        else:  # -mv x y z: reflect in the plane through the origin with that normal
            u = _unit(a[:3], op)
            m[:3, :3] -= 2.0 * np.outer(u, u)
        return m
    raise ValueError(f"unknown transformation {op}")


def compose(transforms: Iterable[Transform]) -> tuple[np.ndarray, bool]:
    """The matrix of a list applied left to right, and whether it flips face winding."""
    m = _IDENTITY.copy()
    flip = False
    for t in transforms:
        m = _shared_matrix(t) @ m
        if t.op in MIRRORS:
            flip = not flip
    return m, flip


_SHARED_LIMIT = 4096  # matrices kept (all let go when full: many lists share a few flags)
_shared: dict[Transform, np.ndarray] = {}


def _shared_matrix(t: Transform) -> np.ndarray:
    """:func:`matrix` of ``t``, made once for all the lists that hold an equal transformation
    (``-ry 30`` in 10,000 instances); read-only, as it is shared."""
    got = _shared.get(t)
    if got is None:
        if len(_shared) >= _SHARED_LIMIT:
            _shared.clear()
        got = _shared[t] = matrix(t)
        got.flags.writeable = False
    return got


def apply(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform an (n, 3) array of points by a column-vector 4×4 matrix."""
    out: np.ndarray = points @ m[:3, :3].T + m[:3, 3]
    if m[3, 0] or m[3, 1] or m[3, 2] or m[3, 3] != 1.0:  # a perspective -M4: divide
        w = points @ m[3, :3] + m[3, 3]
        out = out / w[:, None]
    return out
