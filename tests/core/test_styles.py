"""Tests for the motion styles (report §4.2.5, semantics §8 and §11) and their exact Bézier form."""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bump_blender.core.engine.styles import (
    STYLES,
    basis_matrix,
    bezier_eval,
    bezier_keys,
    evaluate,
    evaluate_many,
    weights,
)

SPLINES = ("cspline", "bspline")

finite = st.floats(-1000.0, 1000.0, allow_nan=False, allow_infinity=False)
unit = st.floats(0.0, 1.0)
styles = st.sampled_from(STYLES)


@st.composite
def components(draw, min_n: int = 1, max_n: int = 8, max_k: int = 3, repeats: bool = False):
    """(times, values): non-decreasing times (strictly increasing unless ``repeats``), (n, k)."""
    n = draw(st.integers(min_n, max_n))
    gap = st.floats(0.05, 10.0)
    if repeats:
        gap = st.one_of(st.just(0.0), gap)
    start = draw(st.floats(-100.0, 100.0))
    gaps = draw(st.lists(gap, min_size=n - 1, max_size=n - 1))
    times = start + np.concatenate([[0.0], np.cumsum(gaps)])
    k = draw(st.integers(1, max_k))
    rows = draw(st.lists(st.lists(finite, min_size=k, max_size=k), min_size=n, max_size=n))
    return times, np.array(rows, dtype=float)


def scale(values: np.ndarray) -> float:
    """A tolerance yardstick: rounding errors grow with the size of the values."""
    return 1.0 + float(np.max(np.abs(values)))


def window(values: np.ndarray, i: int) -> np.ndarray:
    """v[i-2 … i+1] with the report's end rule (zero outside the list), shape (4, k)."""
    n = len(values)
    return np.array(
        [values[j] if 0 <= j < n else np.zeros(values.shape[1]) for j in range(i - 2, i + 2)]
    )


def matrix_form(style: str, times: np.ndarray, values: np.ndarray, t: float) -> np.ndarray:
    """The value written as [1, u, u², u³] @ M @ window, with the interval found independently."""
    i = bisect_right(times.tolist(), t)
    u = (t - times[i - 1]) / (times[i] - times[i - 1]) if i < len(times) else 0.0
    return np.array([1.0, u, u * u, u**3]) @ basis_matrix(style) @ window(values, i)


def before(t: float) -> float:
    """The largest float below t: the limit from the left, as far as floats can take it."""
    return math.nextafter(t, -math.inf)


# --- basis functions ---------------------------------------------------------------------------


def test_styles_are_the_reports_four() -> None:
    assert STYLES == ("step", "linear", "cspline", "bspline")


@given(styles, unit)
def test_weights_sum_to_one(style: str, u: float) -> None:
    assert sum(weights(style, u)) == pytest.approx(1.0, abs=1e-12)


@given(styles, unit)
def test_weights_equal_matrix_form(style: str, u: float) -> None:
    expected = np.array([1.0, u, u * u, u**3]) @ basis_matrix(style)
    assert np.allclose(weights(style, u), expected, rtol=0, atol=1e-12)


@given(unit)
def test_step_and_linear_weights(u: float) -> None:
    assert weights("step", u) == (0.0, 1.0, 0.0, 0.0)
    assert weights("linear", u) == (0.0, 1.0 - u, u, 0.0)


def test_spline_weights_at_the_ends() -> None:
    # Catmull–Rom interpolates: (0,1,0,0) at u=0 and (0,0,1,0) at u=1.
    assert weights("cspline", 0.0) == (0.0, 1.0, 0.0, 0.0)
    assert weights("cspline", 1.0) == (0.0, 0.0, 1.0, 0.0)
    # The B-spline averages: (1,4,1,0)/6 and (0,1,4,1)/6.
    assert np.allclose(weights("bspline", 0.0), np.array([1, 4, 1, 0]) / 6, atol=1e-15)
    assert np.allclose(weights("bspline", 1.0), np.array([0, 1, 4, 1]) / 6, atol=1e-15)


def test_basis_matrix_is_a_copy() -> None:
    m = basis_matrix("bspline")
    m[:] = 0.0
    assert basis_matrix("bspline")[0, 1] == pytest.approx(4 / 6)


def test_unknown_style() -> None:
    with pytest.raises(ValueError, match="unknown motion style"):
        weights("hermite", 0.5)
    with pytest.raises(ValueError, match="unknown motion style"):
        evaluate("Linear", [0.0], [[1.0]], 0.0)


# --- evaluate: properties ----------------------------------------------------------------------


@given(components())
def test_cspline_passes_through_every_key(comp) -> None:
    times, values = comp
    for j, t in enumerate(times):
        assert np.array_equal(evaluate("cspline", times, values, t), values[j])


@given(components(min_n=2), st.data())
def test_step_is_the_left_value_and_jumps_at_each_key(comp, data) -> None:
    times, values = comp
    for j in range(1, len(times)):
        assert np.array_equal(evaluate("step", times, values, times[j]), values[j])
        assert np.array_equal(evaluate("step", times, values, before(times[j])), values[j - 1])
        t = data.draw(st.floats(times[j - 1], times[j], exclude_max=True))
        assert np.array_equal(evaluate("step", times, values, t), values[j - 1])


@given(components(min_n=2), st.data())
def test_linear_equals_numpy_interp(comp, data) -> None:
    times, values = comp
    t = data.draw(st.floats(times[0], times[-1]))
    got = evaluate("linear", times, values, t)
    expected = [np.interp(t, times, values[:, c]) for c in range(values.shape[1])]
    assert np.allclose(got, expected, rtol=0, atol=1e-9 * scale(values))


@given(styles, components(), st.data())
def test_equals_matrix_form(style: str, comp, data) -> None:
    times, values = comp
    t = data.draw(st.floats(times[0], times[-1] + 10.0))
    got = evaluate(style, times, values, t)
    assert np.allclose(got, matrix_form(style, times, values, t), rtol=0, atol=1e-9 * scale(values))


@given(st.sampled_from(("linear", *SPLINES)), components(min_n=2))
def test_continuous_at_knots(style: str, comp) -> None:
    # Every knot after the first, the last one included (where the hold takes over).
    times, values = comp
    for j in range(1, len(times)):
        left = evaluate(style, times, values, before(times[j]))
        at = evaluate(style, times, values, times[j])
        assert np.allclose(left, at, rtol=0, atol=1e-9 * scale(values))


def _cubic_in_u(style: str, times: np.ndarray, values: np.ndarray, i: int) -> np.ndarray:
    """Recover the cubic p(u) of interval i from evaluate alone (polyfit, highest power first)."""
    us = np.array([0.0, 0.25, 0.5, 0.75, 0.9])
    h = times[i] - times[i - 1]
    ys = np.array([evaluate(style, times, values, times[i - 1] + u * h) for u in us])
    return np.polyfit(us, ys, 3)  # shape (4, k)


@given(st.sampled_from(SPLINES), components(min_n=3))
def test_smooth_in_u_at_interior_knots(style: str, comp) -> None:
    # u runs 0…1 over every interval whatever its length (the report assumes equal spacing), so
    # smoothness holds per unit of u: cspline is C1 in u, bspline C2 in u.
    times, values = comp
    tol = 1e-7 * scale(values)
    for j in range(1, len(times) - 1):  # the knot between interval j and interval j + 1
        left = _cubic_in_u(style, times, values, j)
        right = _cubic_in_u(style, times, values, j + 1)
        for order in (1, 2) if style == "bspline" else (1,):
            d_left = [np.polyval(np.polyder(left[:, c], order), 1.0) for c in range(left.shape[1])]
            d_right = [
                np.polyval(np.polyder(right[:, c], order), 0.0) for c in range(left.shape[1])
            ]
            assert np.allclose(d_left, d_right, rtol=0, atol=tol), order


@given(styles, components(), st.floats(0.001, 1000.0))
def test_inactive_before_the_first_key(style: str, comp, dt: float) -> None:
    times, values = comp
    assert evaluate(style, times, values, times[0] - dt) is None
    assert evaluate(style, times, values, before(times[0])) is None
    assert evaluate(style, times, values, -math.inf) is None
    assert evaluate(style, times, values, times[0]) is not None


@given(styles, components(), st.floats(0.0, 1e6))
def test_holds_after_the_last_key(style: str, comp, dt: float) -> None:
    times, values = comp
    last = evaluate(style, times, values, times[-1])
    assert np.array_equal(evaluate(style, times, values, times[-1] + dt), last)
    assert np.array_equal(evaluate(style, times, values, math.inf), last)


@given(components(min_n=2))
def test_bspline_hold_value_is_the_left_limit(comp) -> None:
    times, values = comp
    n = len(times)
    hold = evaluate("bspline", times, values, times[-1])
    assert np.allclose(
        hold, (values[n - 2] + 4.0 * values[n - 1]) / 6.0, rtol=0, atol=1e-12 * scale(values)
    )
    # The limit u → 1 of the last real interval, i = n - 1.
    limit = np.array(weights("bspline", 1.0)) @ window(values, n - 1)
    assert np.allclose(hold, limit, rtol=0, atol=1e-12 * scale(values))


@given(styles, st.floats(-100.0, 100.0), st.lists(finite, min_size=1, max_size=4), st.floats(0, 50))
def test_single_key(style: str, t0: float, v0: list[float], dt: float) -> None:
    v = np.array(v0)
    got = evaluate(style, [t0], [v0], t0 + dt)
    assert np.allclose(
        got, 4.0 * v / 6.0 if style == "bspline" else v, rtol=0, atol=1e-12 * scale(v)
    )
    assert evaluate(style, [t0], [v0], before(t0)) is None


@given(styles, components(min_n=2, repeats=True))
def test_equal_times_later_key_wins(style: str, comp) -> None:
    times, values = comp
    with np.errstate(divide="raise", invalid="raise"):  # no zero-length interval is ever divided by
        for j in range(len(times)):
            got = evaluate(style, times, values, times[j])
            last = max(k for k in range(len(times)) if times[k] == times[j])
            assert np.allclose(
                got, matrix_form(style, times, values, times[j]), atol=1e-9 * scale(values)
            )
            if style in ("step", "linear", "cspline"):
                assert np.array_equal(got, values[last])


def test_equal_times_jump() -> None:
    # (0 0) (1 10) (1 20) (2 30): linear heads for 10, then jumps to 20 at t = 1.
    times, values = [0.0, 1.0, 1.0, 2.0], [[0.0], [10.0], [20.0], [30.0]]
    assert evaluate("linear", times, values, 0.5)[0] == 5.0
    assert evaluate("linear", times, values, 1.0)[0] == 20.0
    assert evaluate("linear", times, values, 1.5)[0] == 25.0
    assert evaluate("step", times, values, 1.0)[0] == 20.0


def test_bad_keys() -> None:
    with pytest.raises(ValueError, match="must not decrease: key 2"):
        evaluate("linear", [0.0, 2.0, 1.0], [[0.0], [1.0], [2.0]], 0.5)
    with pytest.raises(ValueError, match="at least one key"):
        evaluate("linear", [], np.zeros((0, 1)), 0.5)
    with pytest.raises(ValueError, match="shape"):
        evaluate("linear", [0.0, 1.0], [0.0, 1.0], 0.5)
    with pytest.raises(ValueError, match="shape"):
        evaluate("linear", [0.0, 1.0], [[0.0]], 0.5)
    with pytest.raises(ValueError, match="finite"):
        evaluate("linear", [0.0, math.nan], [[0.0], [1.0]], 0.5)
    with pytest.raises(ValueError, match="NaN"):
        evaluate("linear", [0.0, 1.0], [[0.0], [1.0]], math.nan)
    with pytest.raises(ValueError, match="NaN"):
        evaluate_many("linear", [0.0, 1.0], [[0.0], [1.0]], np.array([0.0, math.nan]))
    with pytest.raises(ValueError, match="must not decrease"):
        bezier_keys("cspline", [1.0, 0.0], [0.0, 1.0])


# --- evaluate: worked by hand ------------------------------------------------------------------


def test_linear_by_hand() -> None:
    # -ry (0 -90) (1 90) at t = 0.25: u = 0.25, 0.75·(-90) + 0.25·90 = -45.
    assert evaluate("linear", [0, 1], [[-90], [90]], 0.25)[0] == -45.0
    # The report's example ((0 1) (1 2) (2 4) (3 8)): t = 2.5 lies between 2 and 3, values 4 and 8.
    assert evaluate("linear", [0, 1, 2, 3], [[1], [2], [4], [8]], 2.5)[0] == 6.0


def test_cspline_by_hand() -> None:
    # The report's (cspline -tx (0 3) (5 3) (10 -3) (15 -3)).
    times, values = [0, 5, 10, 15], [[3], [3], [-3], [-3]]
    # t = 7.5 is interval [5, 10), i = 2, u = 0.5 (u² = 0.25, u³ = 0.125):
    #   f0 = (-0.125 + 0.5 - 0.5)/2 = -0.0625    f1 = (0.375 - 1.25 + 2)/2 = 0.5625
    #   f2 = (-0.375 + 1 + 0.5)/2 = 0.5625       f3 = (0.125 - 0.25)/2 = -0.0625
    #   -0.0625·3 + 0.5625·3 + 0.5625·(-3) + (-0.0625)·(-3) = 0 (the curve's midpoint).
    assert evaluate("cspline", times, values, 7.5)[0] == pytest.approx(0.0, abs=1e-15)
    # t = 6 is u = 0.2 (u² = 0.04, u³ = 0.008): f = (-0.064, 0.912, 0.168, -0.016), so
    #   3·(-0.064 + 0.912) - 3·(0.168 - 0.016) = 2.544 - 0.456 = 2.088.
    assert evaluate("cspline", times, values, 6.0)[0] == pytest.approx(2.088, abs=1e-12)
    # t = 2.5 is interval [0, 5), i = 1, u = 0.5; v[-1] is the zero of the end rule:
    #   -0.0625·0 + 0.5625·3 + 0.5625·3 + (-0.0625)·(-3) = 3.5625 (the end rule overshoots).
    assert evaluate("cspline", times, values, 2.5)[0] == pytest.approx(3.5625, abs=1e-12)
    assert evaluate("cspline", times, values, 20.0)[0] == -3.0


def test_bspline_by_hand() -> None:
    # Keys (0 6) (2 12): one interval, window v[-1..2] = (0, 6, 12, 0).
    times, values = [0, 2], [[6], [12]]
    # t = 0, u = 0: (0 + 4·6 + 12)/6 = 6.
    assert evaluate("bspline", times, values, 0.0)[0] == pytest.approx(6.0, abs=1e-12)
    # t = 1, u = 0.5: f = (0.125, 2.875, 2.875, 0.125)/6, so 2.875·(6 + 12)/6 = 8.625.
    assert evaluate("bspline", times, values, 1.0)[0] == pytest.approx(8.625, abs=1e-12)
    # t ≥ 2 holds: (6 + 4·12)/6 = 9, not the key value 12 (a B-spline does not interpolate).
    assert evaluate("bspline", times, values, 2.0)[0] == pytest.approx(9.0, abs=1e-12)
    assert evaluate("bspline", times, values, 5.0)[0] == pytest.approx(9.0, abs=1e-12)


def test_many_parameters() -> None:
    # Up to sixteen parameters per key (a 4×4 matrix) interpolate component by component.
    a, b = np.arange(16.0), np.arange(16.0) * -2.0
    assert np.allclose(evaluate("linear", [0, 4], [a, b], 1.0), 0.75 * a + 0.25 * b)


# --- evaluate_many ------------------------------------------------------------------------------


@given(styles, components(repeats=True), st.lists(st.floats(-200.0, 300.0), max_size=30))
def test_evaluate_many_equals_evaluate(style: str, comp, extra: list[float]) -> None:
    times, values = comp
    ts = np.array([*extra, *times, times[0] - 1.0, times[-1] + 1.0, math.inf, -math.inf])
    with np.errstate(divide="raise", invalid="raise"):
        mask, vals = evaluate_many(style, times, values, ts)
    assert mask.shape == (len(ts),) and vals.shape == (len(ts), values.shape[1])
    for t, active, row in zip(ts, mask, vals, strict=True):
        one = evaluate(style, times, values, t)
        if one is None:
            assert not active and np.isnan(row).all()
        else:
            assert active and np.array_equal(row, one)  # bit for bit


# --- Bézier form -------------------------------------------------------------------------------


@settings(deadline=None)
@given(styles, components(max_k=1), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40))
def test_bezier_equals_evaluate(style: str, comp, fractions: list[float]) -> None:
    times, values = comp
    keys = bezier_keys(style, times, values[:, 0])
    span = times[-1] - times[0]
    ts = [*times, *(times[0] + f * (span + 5.0) for f in fractions)]
    for t in ts:
        assert bezier_eval(keys, t) == pytest.approx(
            evaluate(style, times, values, t)[0], rel=0, abs=1e-9 * scale(values)
        )


@given(components(max_k=1, repeats=True))
def test_bezier_step_with_equal_times(comp) -> None:
    # CONSTANT keys show a jump on a single key, so step stays exact even with repeated times.
    times, values = comp
    keys = bezier_keys("step", times, values[:, 0])
    assert len(keys.co) == len(set(times.tolist()))
    for t in [*times, *(before(t) for t in times if t > times[0])]:
        assert bezier_eval(keys, t) == evaluate("step", times, values, t)[0]


@given(styles, components(min_n=2, max_k=1))
def test_bezier_key_layout(style: str, comp) -> None:
    times, values = comp
    keys = bezier_keys(style, times, values[:, 0])
    h = np.diff(times)
    assert np.array_equal(keys.co[:, 0], times)
    assert np.allclose(keys.handle_right[:-1, 0] - times[:-1], h / 3, rtol=1e-12, atol=1e-12)
    assert np.allclose(times[1:] - keys.handle_left[1:, 0], h / 3, rtol=1e-12, atol=1e-12)
    # Flat outer handles, one third of the adjacent segment out.
    assert keys.handle_left[0, 1] == keys.co[0, 1] and keys.handle_right[-1, 1] == keys.co[-1, 1]
    assert keys.handle_left[0, 0] == pytest.approx(times[0] - h[0] / 3)
    assert keys.handle_right[-1, 0] == pytest.approx(times[-1] + h[-1] / 3)
    expected = {"step": "CONSTANT", "linear": "LINEAR"}.get(style, "BEZIER")
    assert keys.interpolation == (expected,) * len(times)
    for a in (keys.co, keys.handle_left, keys.handle_right):
        assert a.shape == (len(times), 2) and not a.flags.writeable


def test_bezier_bspline_by_hand() -> None:
    # Keys (0 6) (2 12) (4 0): control values, not the curve's values. Window of the interval
    # starting at knot j is v[j-1..j+2]; key value (v[j-1] + 4v[j] + v[j+1])/6.
    keys = bezier_keys("bspline", [0, 2, 4], [6, 12, 0])
    assert np.allclose(keys.co, [[0, 6], [2, 9], [4, 2]])  # (0+24+12)/6, (6+48+0)/6, (12+0+0)/6
    # Right handle of key 0: (2·6 + 12)/3 = 8, at x = 2/3; left handle of key 1: (6 + 2·12)/3 = 10.
    assert np.allclose(keys.handle_right[0], [2 / 3, 8])
    assert np.allclose(keys.handle_left[1], [2 - 2 / 3, 10])
    assert np.allclose(keys.handle_left[0], [-2 / 3, 6]) and np.allclose(
        keys.handle_right[2], [4 + 2 / 3, 2]
    )


def test_bezier_single_key_and_repeats() -> None:
    keys = bezier_keys("bspline", [3.0], [6.0])
    assert np.allclose(keys.co, [[3, 4]])
    assert np.allclose(keys.handle_left, [[3 - 1 / 3, 4]]) and np.allclose(
        keys.handle_right, [[3 + 1 / 3, 4]]
    )
    keys = bezier_keys("cspline", [0, 1, 1, 2], [0, 10, 20, 30])
    assert np.allclose(keys.co, [[0, 0], [1, 20], [2, 30]])  # the later of the equal keys


def test_bezier_eval_outside_and_shape_check() -> None:
    keys = bezier_keys("linear", [0, 1], [5, 7])
    assert bezier_eval(keys, -1.0) == 5.0 and bezier_eval(keys, 9.0) == 7.0
    assert bezier_eval(keys, 0.5) == 6.0
    with pytest.raises(ValueError, match="one-dimensional"):
        bezier_keys("linear", [0, 1], [[5], [7]])
