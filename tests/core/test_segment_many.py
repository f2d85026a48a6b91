"""The vectorised Bézier segments (used for F-curve keys) equal the one-at-a-time ones."""

from __future__ import annotations

import numpy as np
import pytest

from bump_blender.core import styles


@pytest.mark.parametrize("style", ["step", "linear", "cspline", "bspline"])
@pytest.mark.parametrize("seed", range(5))
def test_segment_bezier_many_equals_segment_bezier(style, seed):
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
        _, q1, q2, _ = styles.segment_bezier(style, ts, vals, x0[k], x1[k])
        assert p1[k] == pytest.approx(q1, abs=1e-12, rel=1e-12)
        assert p2[k] == pytest.approx(q2, abs=1e-12, rel=1e-12)


def test_segment_bezier_many_rejects_a_start_before_the_first_key():
    with pytest.raises(ValueError, match="before the first key"):
        styles.segment_bezier_many("linear", np.array([1.0, 2.0]), np.array([0.0, 1.0]),
                                   np.array([0.5]), np.array([1.5]))
