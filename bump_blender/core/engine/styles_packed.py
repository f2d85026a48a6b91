"""Many one-number motion components at once: the import's F-curve keys for a whole file in
one numpy pass, instead of numpy calls on a dozen keys at a time (whose time is numpy's per-call
overhead).

Each function here equals its one-component counterpart in :mod:`.styles` row by row, bit for
bit (tests/core/test_fcurve_batch.py): the same operations in the same order, on concatenated
arrays. Nothing here imports ``bpy``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from .styles import _MATRICES, STYLES, _basis, _check_style, inner_controls

__all__ = ["PackedComponents", "evaluate_packed", "pack_components", "searchsorted_packed",
           "segment_bezier_packed"]


@dataclass(frozen=True, eq=False)
class PackedComponents:
    """Many one-number components concatenated, for numpy passes over all of them at once.

    Component c is in style ``STYLES[style[c]]`` with the keys ``knots[start[c]:start[c+1]]``;
    ``padded`` holds each one's values with the end rule's two zeros on either side (its
    ``v[k]`` is ``padded[start[c] + 4·c + 2 + k]``). Made by :func:`pack_components`; the
    functions below equal their one-component counterparts row by row, bit for bit."""

    style: np.ndarray  # (C,) int
    knots: np.ndarray  # (K,)
    start: np.ndarray  # (C + 1,) int
    padded: np.ndarray  # (K + 4·C,)
    count: np.ndarray  # (C,) int: how many keys each component has


def pack_components(style: Sequence[str], count: np.ndarray, knots: np.ndarray,
                    values: np.ndarray) -> PackedComponents:
    """Components in styles ``style`` with ``count[c]`` keys each, their times and values
    (one number a key) concatenated in ``knots`` and ``values``."""
    codes = np.array([STYLES.index(_check_style(s)) for s in style], dtype=np.intp)
    count = np.asarray(count, dtype=np.intp)
    start = np.concatenate([[0], np.cumsum(count)]).astype(np.intp)
    comp = np.repeat(np.arange(count.size), count)
    padded = np.zeros(knots.size + 4 * count.size)
    padded[np.arange(knots.size) + 4 * comp + 2] = values
    return PackedComponents(codes, np.asarray(knots, dtype=float), start, padded, count)


def searchsorted_packed(pack: PackedComponents, comp: np.ndarray, x: np.ndarray) -> np.ndarray:
    """For each row, how many keys of component ``comp`` lie at or before ``x``
    (``np.searchsorted(knots, x, side="right")`` within the component), in one search: every
    time becomes its rank among all the times (equal times one rank, as they compare equal),
    and ``component · (ranks + 1) + rank`` orders the keys of all the components at once."""
    n_knots = pack.knots.size
    values, rank = np.unique(np.concatenate([pack.knots, x]), return_inverse=True)
    rank = rank.reshape(-1)
    width = values.size + 1
    knot_comp = np.repeat(np.arange(pack.style.size), pack.count)
    keys = knot_comp * width + rank[:n_knots]
    found = np.searchsorted(keys, comp * width + rank[n_knots:], side="right")
    return cast(np.ndarray, found - pack.start[comp])


def _basis_by_style(style: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, ...]:
    """``styles._basis`` of each row's own style (one call per style present)."""
    out = tuple(np.zeros(u.size) for _ in range(4))
    for code in np.unique(style).tolist():
        rows = style == code
        for column, f in zip(out, _basis(STYLES[code], u[rows]), strict=True):
            column[rows] = f
    return out


def evaluate_packed(pack: PackedComponents, comp: np.ndarray, x: np.ndarray,
                    found: np.ndarray | None = None) -> np.ndarray:
    """Component ``comp``'s value at ``x`` for each row, NaN where it is not active: row r is
    ``styles.evaluate_many(style, times, values[:, None], [x[r]])[1][0, 0]`` of its component, with
    the same operations in the same order. ``found``: :func:`searchsorted_packed` of the rows,
    if the caller has it."""
    if np.isnan(x).any():
        raise ValueError("times must not be NaN")
    n = pack.count[comp]
    base = pack.start[comp]
    i = searchsorted_packed(pack, comp, x) if found is None else found
    mask = i > 0
    i = np.maximum(i, 1)
    t = np.where(mask, x, pack.knots[base])
    inside = i < n
    lo = pack.knots[base + i - 1]
    span = pack.knots[base + np.minimum(i, n - 1)] - lo
    span = np.where(span > 0.0, span, 1.0)
    u = np.where(inside, (t - lo) / span, 0.0)
    f0, f1, f2, f3 = _basis_by_style(pack.style[comp], u)
    vp = pack.padded
    j = base + 4 * comp + i
    vals = cast(np.ndarray, f0 * vp[j] + f1 * vp[j + 1] + f2 * vp[j + 2] + f3 * vp[j + 3])
    vals[~mask] = np.nan
    return vals


def _coefficients(style: np.ndarray, rows: np.ndarray, alone: np.ndarray) -> np.ndarray:
    """``rows @ M.T`` for each row's style, as :func:`.styles.segment_bezier_many` computes
    it: numpy takes a matrix-vector path for a call of one row (``alone``), whose rounding
    differs from the matrix-matrix one of longer calls, so those rows go through it again,
    stacked (each a (1, 4) matrix, as there)."""
    coef = np.empty_like(rows)
    for code in np.unique(style).tolist():
        mt = _MATRICES[STYLES[code]].T
        many = (style == code) & ~alone
        one = (style == code) & alone
        coef[many] = rows[many] @ mt
        coef[one] = (rows[one][:, None, :] @ mt)[:, 0, :]
    return coef


def segment_bezier_packed(pack: PackedComponents, comp: np.ndarray, x0: np.ndarray,
                          x1: np.ndarray, alone: np.ndarray, found: np.ndarray | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`.styles.segment_bezier_many` of each row's component over [x0, x1], bit for bit; a row
    is ``alone`` where the one-component call would have had that row only. ``found``:
    :func:`searchsorted_packed` of the x0, if the caller has it."""
    n = pack.count[comp]
    i = searchsorted_packed(pack, comp, x0) if found is None else found
    if np.any(i == 0):
        raise ValueError("segment_bezier_many: x0 is before the first key")
    hold = i >= n
    ic = np.minimum(i, n - 1)
    before = pack.knots[pack.start[comp] + ic - 1]
    h = pack.knots[pack.start[comp] + ic] - before
    h = np.where(hold | (h <= 0.0), 1.0, h)
    u0 = (x0 - before) / h
    u1 = (x1 - before) / h
    rows = pack.padded[(pack.start[comp] + 4 * comp + ic)[:, None] + np.arange(4)]
    coef = _coefficients(pack.style[comp], rows, alone)
    p1, p2 = inner_controls(coef, u0, u1)
    if hold.any():  # after the last key the curve holds the last value
        last = evaluate_packed(pack, comp[hold], pack.knots[pack.start[comp[hold] + 1] - 1])
        p1[hold] = last
        p2[hold] = last
    return p1, p2
