"""The vectorised number formatter (bump_blender/core/engine/format_g.py) against the one it
replaces, ``frame_writer.num`` (``'%.9g'``, whole numbers as integers): byte for byte, on edge
cases, on hypothesis' floats and on a few million random values of several kinds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bump_blender.core.engine import format_g
from bump_blender.core.engine.frame_writer import num


def texts(values, fallback=num) -> bytes:
    """The formatter's text of the values, each after its ' ' (one compaction, as the writer)."""
    x = np.asarray(values, dtype=np.float64)
    chars, keep = format_g.number_fields(x, fallback)
    return format_g.compact(chars, keep)


def expected(values) -> bytes:
    return "".join(" " + num(v) for v in np.asarray(values, dtype=np.float64).tolist()).encode()


def first_difference(values) -> str:
    for v in np.asarray(values, dtype=np.float64).ravel().tolist():
        if texts([v]) != expected([v]):
            return f"{v!r}: {texts([v])!r} != {expected([v])!r}"
    return "none one at a time"  # pragma: no cover - only when the whole-array text differs


def check(values) -> None:
    assert texts(values) == expected(values), first_difference(values)


def edge_cases() -> list[float]:
    out = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308,
           1.7976931348623157e308, -1.7976931348623157e308, 0.1, 0.2, 0.3, 1 / 3, 2 / 3,
           123456789.5, 123456788.5, 1234567890.5, 0.5, 1.5, 2.5, -2.5, 1e-5, 1e-4, 9.99999999e-5,
           0.000099999999996, 0.00009999999995, 9.999999996, 9.9999999949, 9.999999995,
           99999999.95, 999999999.5, 999999999.4, 999999999.0, 1e9, 1e9 + 0.5, 1e15, 1e15 + 2,
           1e15 - 1, 1e15 - 0.5, 2.5e15, 4503599627370495.5, 1e22, 1e23, 1e30, 1e31, 1e-14,
           1e-15, 3.14159265358979, math.pi * 1e-7, math.e * 1e20]
    for k in range(-330, 310):  # every power of ten and the doubles beside it
        p = float(f"1e{k}")
        out += [p, math.nextafter(p, 0), math.nextafter(p, math.inf), -p]
        out += [float(f"{d}e{k}") for d in ("9.9999999949", "9.999999995", "1.0000000005",
                                            "1.00000000049", "5.5", "1.25")]
    for k in range(0, 16):  # whole numbers around each count of digits
        out += [10.0**k - 1, 10.0**k, -(10.0**k) + 1]
    return [v for v in out if math.isfinite(v)]


def test_edge_cases():
    check(edge_cases())


@pytest.mark.parametrize("name", ["uniform", "log-uniform", "bits", "two decimals", "whole",
                                  "rotated grid", "near ties"])
def test_random_values(name):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    n = 100_000 if name in ("bits", "near ties") else 400_000  # (most by the fallback)
    values = {
        "uniform": lambda: rng.uniform(-1000, 1000, n),
        "log-uniform": lambda: np.exp(rng.uniform(-40, 75, n)) * rng.choice([-1, 1], n),
        "bits": lambda: rng.integers(0, 2**64, n, dtype=np.uint64).view(np.float64),
        "two decimals": lambda: np.round(rng.uniform(-5, 5, n), 2),
        "whole": lambda: rng.integers(-10**16, 10**16, n).astype(np.float64)
        // 10.0 ** rng.integers(0, 16, n),
        "rotated grid": lambda: (rng.integers(0, 1000, n) * math.cos(0.576)
                                 - rng.integers(0, 1000, n) * math.sin(0.576)),
        "near ties": lambda: (np.floor(rng.uniform(1e8, 1e9, n)) + 0.5
                              + rng.uniform(-1e-5, 1e-5, n)) * 10.0 ** rng.integers(-12, 12, n),
    }[name]()
    check(values[np.isfinite(values)])


def test_shapes_and_the_fallback():
    calls = []

    def counting(x: float) -> str:
        calls.append(x)
        return num(x)

    grid = np.round(np.random.default_rng(5).uniform(-50, 50, (300, 3)), 3)
    chars, keep = format_g.number_fields(grid, counting)
    assert chars.shape == keep.shape == (300, 3, format_g.FIELD_WORDS)
    assert not calls  # nothing doubtful there: no number by the fallback
    rows = [format_g.compact(c, k) for c, k in zip(chars, keep, strict=True)]
    assert rows == [expected(r) for r in grid]
    ties = [123456789.5, 123456788.5, 0.5e-3 * 3, 2.5e15, 1234567890.0, 5e-324]
    assert texts(ties, counting) == expected(ties)
    assert calls[:2] == ties[:2] and {1234567890.0, 5e-324} <= set(calls)


@settings(max_examples=600, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=200))
def test_hypothesis_floats(values):
    check(values)


@settings(max_examples=500, deadline=None, derandomize=True, database=None)
@given(st.lists(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False), min_size=1,
                max_size=50),
       st.integers(min_value=-9, max_value=9))
def test_hypothesis_scaled_decimals(values, digits):
    check([round(v, digits) if digits >= 0 else v * 10.0**digits for v in values])


def test_digits_and_counts():
    u = np.array([0, 1, 9, 10, 99, 100, 12345678, 123456789, 999999999])
    first, rest = format_g.digit_words(u)
    text = [bytes([int(f)]) + int(r).to_bytes(8, "little") for f, r in zip(first, rest,
                                                                            strict=True)]
    assert text == [f"{v:09d}".encode() for v in u.tolist()]
    assert format_g.digit_count(u).tolist() == [len(str(v)) for v in u.tolist()]
