"""A piece's vertices and faces as flattened-frame text (``bump -p``) in whole-array passes.

The text of the statement-at-a-time writer (``frame_writer._geometry_text_slowly``, the
reference the tests hold this to), built as rows of little-endian uint64 words: each row holds
every character its statement (a vertex) or its part of one (a face corner) could need, with a
mask of the bytes kept, and one compaction per block of rows keeps those (see
:mod:`format_g` for the numbers). Rows are done :data:`BLOCK` at a time so that the temporaries
stay in the cache.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .format_g import (
    FIELD_WORDS,
    compact,
    digit_count,
    digit_words,
    mask_words,
    number_fields,
    word,
)

BLOCK = 8192  # rows per pass
MAX_NAMES = 10**9  # V0 … V999999999: the names have at most nine digits
_U = np.uint64

# a vertex row: 'v V' and nine digit slots (bytes 3-11), three number fields, ';\n'
_V_HEAD, _V_TAIL = _U(word(b"v V")), _U(word(b";\n"))
_V_WORDS = 2 + 3 * FIELD_WORDS + 1
_V_NAME_MASKS = mask_words([[0, 1, 2, *range(12 - k, 12)] for k in range(1, 10)], 2)
_V_TAIL_MASK = _U(0xFFFF)

# a corner row: the face's word, ' ', '(' (each kept or not), 'V' and nine digit slots (bytes
# 4-12), ' ' or ')', then the words of the face's tail (its last corner only)
_FACE_START, _CONTOUR_START, _INSIDE = 0, 1, 2
_PREFIX_BYTES = {_FACE_START: [0, 1, 2, 3], _CONTOUR_START: [1, 2, 3], _INSIDE: [3]}
_CORNER_MASKS = mask_words([[*_PREFIX_BYTES[kind], *range(13 - k, 13), 13]
                            for kind in (_FACE_START, _CONTOUR_START, _INSIDE)
                            for k in range(1, 10)], 2)
_LOW3 = _U(0xFFFFFF)


class Names:
    """The names ``V<serial>`` … of a piece's used vertices: the digits of each as a first
    digit and a word of the other eight (zero-padded to nine), and their counts less one."""

    def __init__(self, serial: int, n: int) -> None:
        numbers = np.arange(serial, serial + n)
        self.first, self.rest = digit_words(numbers)
        self.count = digit_count(numbers) - 1


def vertex_lines(xyz: np.ndarray, names: Names, num: Callable[[float], str]) -> bytes:
    """``v V<name> x y z;`` for each row of ``xyz`` (finite), the numbers as ``num``."""
    return b"".join(compact(*vertex_rows(xyz, names, num, slice(start, start + BLOCK)))
                    for start in range(0, len(xyz), BLOCK))


def vertex_rows(xyz: np.ndarray, names: Names, num: Callable[[float], str],
                rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
    """The rows of words and masks of :func:`vertex_lines` for ``xyz[rows]``."""
    head0 = _V_HEAD | (names.first[rows] << _U(24)) | (names.rest[rows] << _U(32))
    block = xyz[rows]
    n = len(block)
    chars = np.empty((n, _V_WORDS), dtype=_U)
    keep = np.empty((n, _V_WORDS), dtype=_U)
    chars[:, 0] = head0
    chars[:, 1] = names.rest[rows] >> _U(32)
    keep[:, :2] = np.take(_V_NAME_MASKS, names.count[rows], axis=0)
    number_chars, number_keep = number_fields(block, num)
    chars[:, 2:-1] = number_chars.reshape(n, -1)
    keep[:, 2:-1] = number_keep.reshape(n, -1)
    chars[:, -1] = _V_TAIL
    keep[:, -1] = _V_TAIL_MASK
    return chars, keep


def _tail_table(tails: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """The tails as rows of words and their masks, and after them an empty one."""
    width = max(1, -(-max(map(len, tails)) // 8))
    chars = np.frombuffer(b"".join(t.ljust(8 * width, b"\0") for t in tails)
                          + bytes(8 * width), dtype=_U).reshape(-1, width)
    return chars, mask_words([list(range(len(t))) for t in (*tails, b"")], width)


def face_lines(word_char: str, contour_start: np.ndarray, face_start: np.ndarray,
               corners: np.ndarray, names: Names, tails: Sequence[bytes],
               tail_of_face: np.ndarray) -> bytes:
    """``<word> (V.. V..) (V..)<tail>`` for each face: its contours (``contour_start``, in
    ``face_start``) of the names of the vertices ``corners[k]`` at its corners k, then its tail
    (``tails[tail_of_face[f]]``, e.g. ``b" red;\\n"``). Every face has a contour and every
    contour a corner."""
    rows = _FaceRows(word_char, contour_start, face_start, names, tails, tail_of_face)
    return b"".join(compact(*rows.block(corners, slice(start, start + BLOCK)))
                    for start in range(0, len(corners), BLOCK))


def face_rows(word_char: str, contour_start: np.ndarray, face_start: np.ndarray,
              corners: np.ndarray, names: Names, tails: Sequence[bytes],
              tail_of_face: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows of words and masks of :func:`face_lines`, all at once."""
    rows = _FaceRows(word_char, contour_start, face_start, names, tails, tail_of_face)
    return rows.block(corners, slice(None))


class _FaceRows:
    """What every block of corner rows of :func:`face_lines` shares."""

    def __init__(self, word_char: str, cs: np.ndarray, fs: np.ndarray, names: Names,
                 tails: Sequence[bytes], tail_of_face: np.ndarray) -> None:
        n = int(cs[-1])
        self.layout = np.full(n, _INSIDE * 9, dtype=np.int64)
        self.layout[cs[:-1]] = _CONTOUR_START * 9
        self.layout[cs[fs[:-1]]] = _FACE_START * 9
        self.separator = np.full(n, _U(ord(" ") << 40))
        self.separator[cs[1:] - 1] = _U(ord(")") << 40)
        self.tail_chars, self.tail_masks = _tail_table(tails)
        self.tail_of = np.full(n, len(tails), dtype=np.int64)
        self.tail_of[cs[fs[1:]] - 1] = tail_of_face
        head = _U(ord(word_char) | ord(" ") << 8 | ord("(") << 16 | ord("V") << 24)
        self.name0 = head | (names.first << _U(32)) | ((names.rest & _LOW3) << _U(40))
        self.name1 = names.rest >> _U(24)
        self.count = names.count

    def block(self, corners: np.ndarray, rows: slice) -> tuple[np.ndarray, np.ndarray]:
        block = corners[rows]
        chars = np.empty((len(block), 2 + self.tail_chars.shape[1]), dtype=_U)
        keep = np.empty_like(chars)
        chars[:, 0] = np.take(self.name0, block)
        chars[:, 1] = np.take(self.name1, block) | self.separator[rows]
        keep[:, :2] = np.take(_CORNER_MASKS, self.layout[rows] + np.take(self.count, block),
                              axis=0)
        chars[:, 2:] = np.take(self.tail_chars, self.tail_of[rows], axis=0)
        keep[:, 2:] = np.take(self.tail_masks, self.tail_of[rows], axis=0)
        return chars, keep
