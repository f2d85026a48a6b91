"""The bulk tokenizer's words as numbers, read eight bytes at a time: names as keys and number
words as the doubles :func:`float` makes of them (see :func:`numbers`).

Both read a word's bytes through :class:`Windows`: every 8-byte window of the run as one
big-endian integer (its first byte the most significant), so a word of up to 8 bytes is one
integer with no Python loop and no per-column pass; the arithmetic then works on all the
words' integers at once ("SWAR": each byte of an integer its own lane)."""

from __future__ import annotations

import numpy as np

_PAD = 16  # zero bytes before and after the run: windows that start before it or run past it

# _LOW[n]: the n low bytes of an integer (n = 0 … 8); _HIGH[n]: its n high bytes
_LOW = np.array([(1 << (8 * n)) - 1 for n in range(9)], dtype=np.uint64)
_HIGH = np.array([((1 << (8 * n)) - 1) << (8 * (8 - n)) for n in range(9)], dtype=np.uint64)


def _lanes(byte: int) -> np.uint64:
    """The byte in each of the 8 lanes of an integer."""
    return np.uint64(byte * 0x0101010101010101)


class Windows:
    """Every 8-byte window of a run's bytes ``b`` as a big-endian integer, without a copy per
    window: ``at(k)`` is the window of ``b[k:k + 8]`` (zeros past either end)."""

    __slots__ = ("_view",)

    def __init__(self, b: np.ndarray) -> None:
        padded = np.zeros(len(b) + 2 * _PAD, dtype=np.uint8)
        padded[_PAD : _PAD + len(b)] = b
        # (a view of the padded bytes one byte apart: numpy reads the unaligned windows itself)
        self._view = np.ndarray((len(b) + _PAD,), dtype=">u8", buffer=padded, strides=(1,))

    def at(self, offsets: np.ndarray) -> np.ndarray:
        """The windows starting at ``offsets`` (which may be down to -16), as native integers."""
        out: np.ndarray = self._view[offsets + _PAD].astype(np.uint64)
        return out


def name_keys(win: Windows, starts: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
    """Each word of at most 8 bytes as one number, its bytes in order and zeros after (a name
    holds no zero byte, so two names have the same number only if they are the same); None if
    a word is longer (or there is none).

    Big-endian, so the numbers sort as the names do: resolution looks a face's names up in the
    sorted vertex keys, and names written near each other (p500, p501) are then near each other
    there too, which keeps those look-ups in the cache (read in the machine's order they were
    ten times slower)."""
    lens = ends - starts
    if not len(lens) or lens.max() > 8:
        return None
    keys = win.at(starts)
    keys &= _HIGH[lens]
    return keys


# --- numbers --------------------------------------------------------------------------------------
# (the arithmetic works in place: a fresh array per step costs more than the step, in page faults)
_P10 = 10.0 ** np.arange(23)  # exact doubles
_ONES = _lanes(1)
_HIGH_BITS = _lanes(0x80)
_SEVEN_BITS = _lanes(0x7F)
_ZEROS = _lanes(0x30)
_FAST_LEN = 15  # longer words (or any with more than 15 digits) are read by float()
_U = np.uint64
_BLOCK = 1 << 14  # words per block: 128 KiB per array of them (a few dozen fit in L2)


class _Lanes:
    """Eight bytes of number words, right-aligned (zeros before the word), made in place into
    the digits' values (0 at every other byte); with each one's number of digits and of points,
    and where its point is: p + 1 for a point p lanes from the right."""

    __slots__ = ("digits", "point_at", "points", "value")

    def __init__(self, x: np.ndarray) -> None:
        # a lane's high bit: its byte >= '0' ((b | 0x80) - 0x30 borrows from no other lane),
        # and <= '9' (0xb9 - b, for ASCII b); '.' is the lane that is 0 after ^ 0x2e
        digit = x | _HIGH_BITS
        digit -= _ZEROS
        tmp = np.subtract(_lanes(0xB9), x)
        digit &= tmp
        digit &= _HIGH_BITS
        np.bitwise_xor(x, _lanes(0x2E), out=tmp)
        point = tmp & _SEVEN_BITS
        point += _SEVEN_BITS
        point |= tmp
        np.invert(point, out=point)
        point &= _HIGH_BITS
        digit >>= _U(7)  # (0 or 1 in each lane)
        point >>= _U(7)
        np.multiply(digit, _U(0xFF), out=tmp)  # 0xff at each digit
        x &= tmp
        tmp &= _ZEROS
        x -= tmp
        self.value = x
        # lane sums (each lane <= 8: none overflows) and, for one point, the top lane of
        # point * 0x0102…08: p + 1
        np.multiply(point, _U(0x0102030405060708), out=tmp)
        tmp >>= _U(56)
        self.point_at = tmp
        self.digits = _lane_sum(digit)
        self.points = _lane_sum(point)


def _lane_sum(x: np.ndarray) -> np.ndarray:
    """The sum of an integer's 8 lanes, if no sum passes 255 (in place)."""
    x *= _ONES
    x >>= _U(56)
    return x


def _eight_digits(v: np.ndarray) -> np.ndarray:
    """The number 8 lanes of digit values spell (the first the most significant), in place."""
    tmp = v >> _U(8)
    for width, mask, scale in ((8, 0x00FF00FF00FF00FF, 10), (16, 0x0000FFFF0000FFFF, 100),
                               (32, 0x00000000FFFFFFFF, 10000)):
        if width > 8:
            np.right_shift(v, _U(width), out=tmp)
        tmp &= _U(mask)
        tmp *= _U(scale)
        v &= _U(mask)
        v += tmp
    return v


def _drop_points(x: np.ndarray, lane: np.ndarray) -> None:
    """Take lane ``lane`` (0 … 7 from the right; 8: none) out of each integer, moving the lanes
    above it down one (in place)."""
    below = _LOW[lane]
    above = x >> _U(8)
    x &= below
    np.invert(below, out=below)
    above &= below
    x |= above


def numbers(win: Windows, raw: bytes, starts: np.ndarray, ends: np.ndarray,
            leads: np.ndarray) -> np.ndarray | None:
    """The numbers ``raw[starts[k]:ends[k]]`` (whose first bytes are ``leads``) as :func:`float`
    reads them, or None if one is not a number or is out of range.

    A word of at most 15 bytes (an optional sign, digits, at most one point, no exponent) is
    read here: its digits make an integer M < 10**15 < 2**53 and its decimals k <= 14, and
    M / 10**k (two exact doubles, one correctly rounded division) is the correctly rounded value
    of the decimal, which float() gives too (Clinger's fast path). Any other word is read by
    float() itself.

    The words go through the arithmetic _BLOCK at a time: its many passes then work on arrays
    that stay in the cache (the whole of a piece's numbers does not)."""
    out = np.empty(len(starts), dtype=np.float64)
    plain = np.empty(len(starts), dtype=bool)
    for k in range(0, len(starts), _BLOCK):
        part = slice(k, k + _BLOCK)
        out[part], plain[part] = _plain_numbers(win, starts[part], ends[part], leads[part])
    return _by_float(raw, starts, ends, out, plain)


def _plain_numbers(win: Windows, starts: np.ndarray, ends: np.ndarray,
                   leads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The values of the words that :func:`numbers` reads itself, and which words those are
    (the plain ones; the others' values are to be replaced)."""
    lens = ends - starts
    lo = _Lanes(win.at(ends - 8) & _LOW[np.minimum(lens, 8)])
    digits, points = lo.digits, lo.points
    none = _U(8)
    if lens.max() > 8:  # the 8 bytes before: the same, and the point taken out of both
        hi = _Lanes(win.at(ends - 16) & _LOW[np.clip(lens - 8, 0, 8)])
        digits = digits + hi.digits
        points = points + hi.points
        one = points == 1
        in_lo = one & (lo.points == 1)
        carry = np.where(in_lo, hi.value << _U(56), _U(0))
        _drop_points(lo.value, np.where(in_lo, lo.point_at - _U(1), none))
        lo.value |= carry
        in_hi = one & (hi.points == 1)
        _drop_points(hi.value, np.where(in_hi, hi.point_at - _U(1), np.where(in_lo, _U(0), none)))
        decimals = np.where(in_lo, lo.point_at - _U(1), np.where(in_hi, hi.point_at + _U(7), _U(0)))
        mantissa = _eight_digits(hi.value)
        mantissa *= _U(10**8)
        mantissa += _eight_digits(lo.value)
    else:
        one = points == 1
        decimals = np.where(one, lo.point_at - _U(1), _U(0))
        _drop_points(lo.value, np.where(one, decimals, none))
        mantissa = _eight_digits(lo.value)
    signs = (leads == ord("-")) | (leads == ord("+"))
    plain = (digits + points + signs == lens.astype(np.uint64)) & (points <= 1) & (digits > 0)
    plain &= lens <= _FAST_LEN
    out = mantissa.astype(np.float64)
    out /= _P10[decimals.astype(np.intp)]
    np.negative(out, out=out, where=leads == ord("-"))
    return out, plain


def _by_float(raw: bytes, starts: np.ndarray, ends: np.ndarray, out: np.ndarray,
              plain: np.ndarray) -> np.ndarray | None:
    """``out`` with each word that is not ``plain`` read by float(); None if one is no number
    or any is out of range."""
    for k in np.flatnonzero(~plain).tolist():
        word = raw[starts[k] : ends[k]]
        if word.translate(None, b"+-.0123456789eE"):  # float() would take 1_0 and inf
            return None
        try:
            out[k] = float(word)
        except ValueError:
            return None
    if not np.isfinite(out).all():
        return None
    return out


# --- names as numbers ------------------------------------------------------------------------
def name_numbers(keys: np.ndarray, prefix: int) -> np.ndarray:
    """The number each name key (see :func:`name_keys`) spells after its first ``prefix``
    bytes, if those are decimal digits (up to 8 of them); for any other name some number or
    other: a guess at where a name is among names numbered in order (p0, p1, …), which the
    caller checks against the names themselves. (_BLOCK keys at a time: see :func:`numbers`.)"""
    out = np.empty(len(keys), dtype=np.uint64)
    for k in range(0, len(keys), _BLOCK):
        out[k : k + _BLOCK] = _block_numbers(keys[k : k + _BLOCK], prefix)
    return out.view(np.int64)


def _block_numbers(keys: np.ndarray, prefix: int) -> np.ndarray:
    t = keys & _SEVEN_BITS  # a lane's high bit: its byte is not zero
    t += _SEVEN_BITS
    t |= keys
    t &= _HIGH_BITS
    t >>= _U(7)
    lens = _lane_sum(t)  # the name's length (no name holds a zero byte)
    shift = np.subtract(_U(8), lens)
    shift <<= _U(3)
    right = keys >> shift  # (lens >= 1: shifts <= 56)
    right -= _ZEROS  # (digit lanes borrow nothing: those above them become nonsense)
    lens -= _U(prefix)
    np.minimum(lens, _U(8), out=lens)  # (a name shorter than the prefix: 8, any number)
    right &= _LOW[lens.astype(np.intp)]
    return _eight_digits(right)
