"""Many numbers as UFO text at once: :func:`frame_writer.num` (whole numbers as integers, the rest
``'%.9g'``) over a numpy array, byte for byte, without a Python string per number.

Each number gets a *field* of 24 bytes (three little-endian uint64 words) and a mask of the
bytes it keeps (0xff, or 0); the caller lays fields side by side with its other words and keeps
the masked bytes in one compaction (:func:`compact`). The field holds every
character any number could need, in order::

    0    1    2-10                    11   12-19              20  21  22-23
    ' '  '-'  d0 d1 … d8              '.'  d1 … d8            'e' ±   exponent
              or 0 . 0 0 0 d0 (…)

A fixed-point number keeps its integer digits from bytes 2-10, the point, and its fraction
digits from 12-19 (a whole number below 1e9 is one without a fraction: ``num`` and ``'%.9g'``
agree on it, but for 0); a number in the exponent form keeps d0, the point, the rest from 12-19
and the exponent; ``0.00ddd`` (bytes 2-10 then hold the prefix and d0) keeps the prefix, its
zeros, d0 and the rest from 12-19; 0 keeps the prefix's '0'. Which bytes are kept depends only on
a small *layout* (the form, the sign, the exponent and the number of digits), looked up in a
table of masks, as is all that depends on the exponent alone.

The digits of ``%.9g`` are found with one rounding: for decimal exponent ``e`` the nine
significant digits are ``rint(|x| · 10^(8-e))`` (or ``|x| / 10^(e-8)``), and ``10^k`` is exact for
``|k| <= 22``, so for -14 <= e <= 21 the exponent is exact and the scaled value is the exact one
rounded once (error < 1.2e-7 below 1e9); where that lies within :data:`TIE_BAND` of a half the
rounding could go either way, and that number (like those of other exponents, whole numbers
from 1e9 to 1e15, and anything not finite) is written by ``num`` itself: exact, just not
vectorised.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

FIELD_WORDS = 3  # a number's field: 24 bytes
TIE_BAND = 1e-6  # ≫ the scaled value's rounding error (≤ 1e9 · 2^-53 ≈ 1.1e-7)
_SIGN, _DIGITS, _POINT, _REST, _E, _END = 1, 2, 11, 12, 20, 24
_P10 = np.array([float(10**k) for k in range(23)])  # each exact
_P10_INT = np.array([10**k for k in range(1, 10)], dtype=np.int64)
_LOG10_2 = 0.30102999566398120
_POWER_MIN = -350
_POWERS = np.array([float(f"1e{k}") for k in range(_POWER_MIN, 351)])  # each the nearest double
_U = np.uint64


def word(text: bytes) -> int:
    """Up to eight bytes as a little-endian word (the first byte lowest)."""
    return int.from_bytes(text.ljust(8, b"\0"), "little")


def _digit_words() -> np.ndarray:
    """Entry i < 10**4: the four ASCII digits of i (zero-padded) as a little-endian word."""
    i = np.arange(10_000)
    cols = [(i // 10**p) % 10 + ord("0") for p in (3, 2, 1, 0)]
    words = np.zeros(len(i), dtype=_U)
    for k, c in enumerate(cols):
        words |= c.astype(_U) << _U(8 * k)
    return words


DIGITS4 = _digit_words()
_WORD1 = _U(ord(".") << 24)


def digit_words(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each ``0 <= u < 10**9``: its first (of nine, zero-padded) ASCII digit, and the other
    eight as a little-endian word."""
    top, low = np.divmod(u, 10**8)
    hi, lo = np.divmod(low, 10_000)
    words = np.take(DIGITS4, hi, mode="clip") | (np.take(DIGITS4, lo, mode="clip") << _U(32))
    return (top + ord("0")).astype(_U), words


def digit_count(u: np.ndarray) -> np.ndarray:
    """How many digits each ``0 <= u < 10**9`` has (1 for 0)."""
    return np.searchsorted(_P10_INT, u, side="right") + 1


# --- layouts: which bytes of a field a number keeps ----------------------------------------------
_E_LOW, _E_HIGH = -5, 9  # decimal exponents clipped to this: the two ends are the exponent form
_ZERO = _E_HIGH + 1  # the layout of 0 (and of the tiny numbers the fallback writes)
_ZERO_E = -308  # the exponent :func:`_significant` gives 0


def layout_index(e: int, nz: int, neg: bool) -> int:
    """The layout of a number of (clipped) decimal exponent ``e`` (or :data:`_ZERO`) with ``nz``
    significant digits after its first, negative or not."""
    return ((e - _E_LOW) * 9 + nz) * 2 + neg


def layout_columns(e: int, nz: int, neg: bool) -> list[int]:
    """The bytes of a field kept by the numbers of that layout, in order."""
    sign = [0] + [_SIGN] * neg
    rest = list(range(_REST, _REST + nz))  # d1 … d(nz)
    if e == _ZERO:
        return [0, _DIGITS]  # (the '0' of the prefix)
    if e in (_E_LOW, _E_HIGH):  # d.ddde±XX
        return sign + [_DIGITS] + ([_POINT, *rest] if nz else []) + list(range(_E, _END))
    if e < 0:  # 0.00ddd: '0', '.', -e - 1 zeros, d0, the rest
        return [*sign, _DIGITS, _DIGITS + 1, *range(_DIGITS + 2, _DIGITS + 1 - e), _DIGITS + 5,
                *rest]
    frac = [_POINT, *rest[e:]] if nz > e else []  # ddd.ddd (and whole numbers below 1e9)
    return sign + list(range(_DIGITS, _DIGITS + e + 1)) + frac


def mask_words(columns: list[list[int]], words: int) -> np.ndarray:
    """Row k: the bytes ``columns[k]`` of ``words`` words kept (each 0xff), as words."""
    table = np.zeros((len(columns), 8 * words), dtype=np.uint8)
    for k, cols in enumerate(columns):
        table[k, cols] = 0xFF
    return table.view(_U)


def compact(chars: np.ndarray, keep: np.ndarray) -> bytes:
    """The kept bytes of words of characters (none of them NUL) with their masks: the others
    made NUL and deleted (one C loop; faster than numpy's boolean indexing of short runs)."""
    kept: np.ndarray = chars & keep
    return kept.tobytes().translate(None, b"\0")


def _layouts() -> list[list[int]]:
    return [layout_columns(e, nz, neg) for e in range(_E_LOW, _ZERO + 1) for nz in range(9)
            for neg in (False, True)]


_MASKS = mask_words(_layouts(), FIELD_WORDS)
_PREFIX_MASKS = mask_words([list(range(k)) for k in range(8 * FIELD_WORDS + 1)], FIELD_WORDS)
_ZEROS = _U(0x3030303030303030)


def _by_exponent() -> dict[str, np.ndarray]:
    """What depends on a number's decimal exponent alone, for each from -350 to 350: its first
    word's prefix, where its first digit goes and which of the others that word takes, its
    exponent bytes, and the start of its layouts."""
    out: dict[str, list[int]] = {"prefix": [], "first_at": [], "rest_mask": [], "exponent": [],
                                 "layout": []}
    for e in range(_POWER_MIN, -_POWER_MIN + 1):
        small = -4 <= e < 0 or e == _ZERO_E
        out["prefix"].append(word(b" -0.000" if small else b" -"))
        out["first_at"].append(56 if small else 16)
        out["rest_mask"].append(0 if small else (2**40 - 1) << 24)
        out["exponent"].append(word(f"\0\0\0\0e{'-' if e < 0 else '+'}{min(abs(e), 99):02d}"
                                    .encode()))
        clipped = _ZERO if e == _ZERO_E else min(max(e, _E_LOW), _E_HIGH)
        out["layout"].append(layout_index(clipped, 0, False))
    return {k: np.array(v, dtype=_U if k != "layout" else np.int64) for k, v in out.items()}


_EXPONENT = _by_exponent()


# --- the numbers ----------------------------------------------------------------------------------
def _significant(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each finite ``a >= 0``: the nine significant digits of ``'%.9g' % a`` as an integer,
    its decimal exponent (after rounding), and whether those could be wrong (then left to the
    fallback). The exponent is exact where ``10**(e + 1)`` is (|e + 1| <= 22), and then
    ``a · 10^(8-e)`` is rounded once (the other operation is by 1): both hold for
    -14 <= e <= 21, and there ``1e8 <= y <= 1e9``."""
    binary = (a.view(np.int64) >> 52) - 1023
    e = np.floor(binary * _LOG10_2).astype(np.int64)  # the exponent or one below it
    e += a >= np.take(_POWERS, e + (1 - _POWER_MIN), mode="clip")
    s = 8 - e
    y = a * np.take(_P10, s, mode="clip") / np.take(_P10, -s, mode="clip")
    d = np.rint(y)
    doubt = ((e + 14).view(_U) > _U(35)) | (np.abs(y - d) > 0.5 - TIE_BAND)
    carry = d == 1e9  # 9.999999996 -> 1.00000000e+01
    d[carry] = 1e8
    e += carry
    doubt |= np.abs(d - 5.5e8) > 4.5e8  # (cannot be, but costs little: 1e8 <= d < 1e9)
    return d.astype(np.int64), e, doubt


def _fraction_digits(rest: np.ndarray) -> np.ndarray:
    """How many of the eight digits in each word (ASCII, the first lowest) count: all up to the
    last that is not 0."""
    bits = (rest ^ _ZEROS).astype(np.float64).view(np.int64) >> 52  # exact enough: bytes <= 9
    count: np.ndarray = (np.maximum(bits - 1022, 0) + 7) >> 3
    return count


def number_fields(x: np.ndarray,
                  fallback: Callable[[float], str]) -> tuple[np.ndarray, np.ndarray]:
    """``(chars, keep)``, each of shape ``(*x.shape, FIELD_WORDS)``: the field of each finite
    number (see above) and its mask, such that the kept bytes are ``' ' + fallback(x[i])``
    (that is, :func:`frame_writer.num`); the numbers the vectorised rounding cannot vouch for
    are written by ``fallback`` itself. A whole number below 1e9 is its ``'%.9g'`` (but 0, which
    has its own layout)."""
    a = np.abs(x)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        d, e, doubt = _significant(a)
    odd = doubt & (a != 0)
    big = (a >= 1e9) & (a < 1e15)
    if big.any():  # whole ones: num writes every digit
        odd |= big & (x == np.trunc(x))
    first, rest = digit_words(d)
    at = e - _POWER_MIN
    chars = np.empty((*x.shape, FIELD_WORDS), dtype=_U)
    chars[..., 0] = (np.take(_EXPONENT["prefix"], at, mode="clip")
                     | (first << np.take(_EXPONENT["first_at"], at, mode="clip"))
                     | ((rest << _U(24)) & np.take(_EXPONENT["rest_mask"], at, mode="clip")))
    chars[..., 1] = (rest >> _U(40)) | _WORD1 | (rest << _U(32))
    chars[..., 2] = (rest >> _U(32)) | np.take(_EXPONENT["exponent"], at, mode="clip")
    layout = (np.take(_EXPONENT["layout"], at, mode="clip") + 2 * _fraction_digits(rest)
              + (x < 0).view(np.uint8))
    keep = np.take(_MASKS, layout, axis=0)
    if odd.any():
        _write_slowly(x, chars, keep, odd, fallback)
    return chars, keep


def _write_slowly(x: np.ndarray, chars: np.ndarray, keep: np.ndarray, which: np.ndarray,
                  fallback: Callable[[float], str]) -> None:
    """The fields of ``x[which]`` from ``fallback``'s text, kept from the start."""
    field = 8 * FIELD_WORDS
    text = [(" " + fallback(v)).encode("ascii") for v in x[which].tolist()]
    chars[which] = np.frombuffer(b"".join(t.ljust(field, b"\0") for t in text),
                                 dtype=_U).reshape(-1, FIELD_WORDS)
    keep[which] = np.take(_PREFIX_MASKS, [len(t) for t in text], axis=0)
