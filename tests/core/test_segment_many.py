"""The Bézier segments written as F-curve keys (styles.segment_bezier_many) are the curve:
with P0 and P3 the curve's values at the ends, the cubic Bézier equals :func:`styles.evaluate`
everywhere inside each segment, for every style, across repeated keys and the hold."""

from __future__ import annotations

import numpy as np
import pytest

from bump_blender.core.engine import styles


def _bezier(p0, p1, p2, p3, u):
    w = 1.0 - u
    return w**3 * p0 + 3 * w * w * u * p1 + 3 * w * u * u * p2 + u**3 * p3


@pytest.mark.parametrize("style", ["step", "linear", "cspline", "bspline"])
@pytest.mark.parametrize("seed", range(5))
def test_segments_equal_the_curve_inside(style, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 8))
    ts = np.cumsum(rng.uniform(0.1, 2.0, n))
    if n > 2:
        ts[2] = ts[1]  # a repeated key time
    vals = rng.normal(size=n) * 10
    # pieces of key intervals and of the hold after the last key
    cuts = np.unique(np.concatenate([ts, rng.uniform(ts[0], ts[-1] + 2.0, 6)]))
    x0, x1 = cuts[:-1], cuts[1:]
    p1, p2 = styles.segment_bezier_many(style, ts, vals, x0, x1)
    for k in range(len(x0)):
        p0 = styles.evaluate(style, ts, vals[:, None], x0[k])[0]
        for u in (0.0, 0.1, 0.37, 0.5, 0.9):
            x = x0[k] + u * (x1[k] - x0[k])
            want = styles.evaluate(style, ts, vals[:, None], x)[0]
            if style == "step":  # constant keys: only the start value matters
                assert p0 == pytest.approx(want, abs=1e-9)
                continue
            end = _segment_end(style, ts, vals, x0[k], x1[k])
            got = _bezier(p0, p1[k], p2[k], end, u)
            assert got == pytest.approx(want, abs=1e-9, rel=1e-9), (k, u)


def _segment_end(style, ts, vals, x0, x1):
    """The value the segment's own interval reaches at x1 (its left limit, where a repeated key
    jumps), from the report's four-weight formula with missing neighbours zero."""
    i = int(np.searchsorted(ts, x0, side="right"))
    if i >= len(ts):  # the hold after the last key
        return styles.evaluate(style, ts, vals[:, None], x0)[0]
    u = (x1 - ts[i - 1]) / (ts[i] - ts[i - 1])
    vp = np.concatenate([[0.0, 0.0], vals, [0.0, 0.0]])
    return float(np.dot(styles.weights(style, u), vp[i : i + 4]))


def test_segment_bezier_many_rejects_a_start_before_the_first_key():
    with pytest.raises(ValueError, match="before the first key"):
        styles.segment_bezier_many("linear", np.array([1.0, 2.0]), np.array([0.0, 1.0]),
                                   np.array([0.5]), np.array([1.5]))
