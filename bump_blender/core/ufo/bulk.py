"""The bulk tokenizer: a run of plain ``v``/``f``/``w`` statements read with a few whole-run numpy
passes over its bytes, with no regex and no Python loop per statement or per token.

It accepts a run only if every statement in it has one of the forms

    v NAME NUMBER NUMBER NUMBER ;
    f [NAME] ( NAME NAME … ) [NAME] ;        (and the same with w)

with ASCII blanks between the words, which every one of the bulk regexes of :mod:`.patterns`
matches too (so :func:`.patterns.bulk_statement_offsets` finds the same statements when an error
needs a position). Anything else — another character, an empty statement, a word that is not a
name where a name stands, a number :func:`float` would refuse — returns None and the run goes to
the ordinary path, which reports what is wrong where it stands. Numbers are read exactly as
:func:`float` reads them (see :func:`_numbers`).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TypeAlias, cast, overload

import numpy as np

# byte classes
_BLANK, _WORD, _SEMI, _OPEN, _CLOSE, _OTHER = 0, 1, 2, 3, 4, 5
_CLASS = np.full(256, _OTHER, dtype=np.uint8)
_CLASS[[9, 10, 11, 12, 13, 32]] = _BLANK  # (0x1c-0x1f split words too: left to the ordinary path)
_WORD_CHARS = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_:#.-+"
_CLASS[list(_WORD_CHARS)] = _WORD
_CLASS[ord(";")] = _SEMI
_CLASS[ord("(")] = _OPEN
_CLASS[ord(")")] = _CLOSE
# what may lead a name (patterns.NAME) and a number (patterns._NUM)
_NAME_LEAD = np.zeros(256, dtype=bool)
_NAME_LEAD[list(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_:#")] = True
_NUM_LEAD = np.zeros(256, dtype=bool)
_NUM_LEAD[list(b"+-.0123456789")] = True


# a run's faces (or wires): their names, contour texts and colours
FaceLists: TypeAlias = tuple[list[str | None], Sequence[str], list[str | None]]


class Run:
    """What :func:`read_run` found: the vertices and the faces and wires of a run, in order."""

    __slots__ = ("coords", "faces", "keys", "names", "word_keys")

    def __init__(self, names: list[str], coords: np.ndarray | None, faces: dict[str, FaceLists],
                 keys: np.ndarray | None = None,
                 word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] | None = None) -> None:
        self.names = names
        self.coords = coords
        # kind -> (names, contours, colours), each with one entry per statement
        self.faces = faces
        # the names as numbers (see name_keys), or None; word_keys: kind -> (the contours'
        # words as numbers, the number of words of each face), or None
        self.keys: np.ndarray | None = keys
        self.word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] = word_keys or {}


def read_run(run: str) -> Run | None:
    """Read a run (it ends with the ';' of its last statement), or None to fall back."""
    if not run.isascii():
        return None
    raw = run.encode("ascii")
    b = np.frombuffer(raw, dtype=np.uint8)
    cls = _CLASS[b]
    if (cls == _OTHER).any():
        return None
    isw = np.empty(len(b) + 2, dtype=bool)
    isw[0] = isw[-1] = False
    np.equal(cls, _WORD, out=isw[1:-1])
    edges = np.flatnonzero(isw[1:] != isw[:-1])
    del isw
    starts, ends = edges[0::2], edges[1::2]  # word k is raw[starts[k]:ends[k]]
    semis = np.flatnonzero(cls == _SEMI)
    opens, closes = np.flatnonzero(cls == _OPEN), np.flatnonzero(cls == _CLOSE)
    del cls
    n_stmts = len(semis)
    if n_stmts == 0 or semis[-1] != len(b) - 1:
        return None
    # statement j is the words after the j-th ';' up to the next: a statement with none (two
    # ';' with no word between) is empty
    before_at = np.zeros(len(b) + 1, dtype=np.int32)  # [p]: how many words start before p
    before_at[starts + 1] = 1
    np.cumsum(before_at, out=before_at)
    first = np.zeros(n_stmts, dtype=np.int64)  # each statement's first word
    first[1:] = before_at[semis[:-1]]
    counts = np.diff(first, append=len(starts))
    if not counts.all():  # an empty statement
        return None
    kw_start = starts[first]
    if ((ends[first] - kw_start) != 1).any():  # every keyword is one letter
        return None
    kw = b[kw_start]
    n_open = np.bincount(np.searchsorted(semis, opens), minlength=n_stmts)
    n_close = np.bincount(np.searchsorted(semis, closes), minlength=n_stmts)
    is_v = kw == ord("v")
    is_face = (kw == ord("f")) | (kw == ord("w"))
    if not (is_v | is_face).all():
        return None
    if (counts[is_v] != 5).any() or n_open[is_v].any() or n_close[is_v].any():
        return None
    if (n_open[is_face] != 1).any() or (n_close[is_face] != 1).any():
        return None
    # the paren of each face statement (one each, in statement order)
    face_stmts = np.flatnonzero(is_face)
    op, cp = opens, closes
    if len(op) != len(face_stmts) or (op > cp).any():
        return None
    before = before_at[op] - first[face_stmts]  # keyword [+ name]
    after = first[face_stmts] + counts[face_stmts] - before_at[cp]  # [colour]
    inside = counts[face_stmts] - before - after
    if (before < 1).any() or (before > 2).any() or (after > 1).any() or (inside < 1).any():
        return None
    # every word but the keywords and the numbers is a name
    role = np.zeros(len(starts), dtype=np.uint8)  # 0 name, 1 keyword, 2 number
    role[first] = 1
    v_first = first[is_v]
    for k in (2, 3, 4):
        role[v_first + k] = 2
    lead = b[starts]
    names = role == 0
    if not _NAME_LEAD[lead[names]].all() or not _NUM_LEAD[lead[role == 2]].all():
        return None
    plus = np.flatnonzero(b == ord("+"))
    if len(plus) and (role[np.searchsorted(starts, plus, side="right") - 1] != 2).any():
        return None
    coords = None
    if len(v_first):
        num = role == 2
        ns, ne = starts[num], ends[num]
        coords = _numbers(b, raw, ns, ne)
        if coords is None:
            return None
        coords = coords.reshape(-1, 3)

        vnames = _words(b, starts[v_first + 1], ends[v_first + 1])
        keys = name_keys(b, starts[v_first + 1], ends[v_first + 1])
    else:
        vnames, keys = [], None
    faces: dict[str, FaceLists] = {}
    word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}
    for letter in "fw":
        mine = kw[face_stmts] == ord(letter)
        if not mine.any():
            continue
        sel = face_stmts[mine]
        o, c = op[mine], cp[mine]
        contours = Contours(b, o, c)  # (split into names later)
        fnames = _optional(b, starts, ends, first[sel] + 1, before[mine] == 2)
        colors = _optional(b, starts, ends, first[sel] + counts[sel] - 1, after[mine] == 1)
        faces[letter] = (fnames, contours, colors)
        # the contours' words: those after each '(' up to its ')'
        marks = np.zeros(len(starts) + 1, dtype=np.int8)
        marks[before_at[o]] = 1
        marks[before_at[c]] = -1
        inner = np.cumsum(marks[:-1], dtype=np.int8).view(bool)
        wk = name_keys(b, starts[inner], ends[inner])
        word_keys[letter] = None if wk is None else (wk, inside[mine])
    return Run(vnames, coords, faces, keys, word_keys)


def name_keys(b: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
    """Each word of at most 8 bytes as one number, its bytes in order and zeros after (a name
    holds no zero byte, so two names have the same number only if they are the same); None if
    a word is longer."""
    lens = ends - starts
    if not len(lens) or lens.max() > 8:
        return None
    key = _windows(b, 8)[starts].view(">u8").reshape(-1).astype(np.uint64)
    shift = (8 * (8 - lens)).astype(np.uint64)  # the bytes after the word: cleared
    out: np.ndarray = (key >> shift) << shift
    return out


def _windows(b: np.ndarray, width: int) -> np.ndarray:
    """Row k: the ``width`` bytes from ``b[k]`` on (zeros past the end), a view."""
    padded = np.zeros(len(b) + width, dtype=np.uint8)
    padded[: len(b)] = b
    return np.lib.stride_tricks.sliding_window_view(padded, width)[: len(b)]


class Contours(Sequence[str]):
    """The contour texts of a bulk run's faces (the text between each face's parentheses),
    made into strings only when first asked for: resolution reads the keys instead."""

    __slots__ = ("_args", "_n", "_texts")

    def __init__(self, b: np.ndarray, opens: np.ndarray, closes: np.ndarray) -> None:
        self._args: tuple[np.ndarray, np.ndarray, np.ndarray] | None = (b, opens, closes)
        self._n = len(opens)
        self._texts: list[str] | None = None

    def _list(self) -> list[str]:
        if self._texts is None:
            assert self._args is not None  # dropped only once the texts are made
            b, o, c = self._args
            texts = _pick(b, o + 1, c, ord(")")).decode("ascii").split(")")
            texts.pop()
            self._texts, self._args = texts, None
        return self._texts

    def __len__(self) -> int:
        return self._n

    @overload
    def __getitem__(self, k: int) -> str: ...
    @overload
    def __getitem__(self, k: slice) -> list[str]: ...
    def __getitem__(self, k: int | slice) -> str | list[str]:
        return self._list()[k]

    def __iter__(self) -> Iterator[str]:
        return iter(self._list())

    def __eq__(self, other: object) -> bool:
        return list(self) == list(cast("Iterable[object]", other))  # (a TypeError if not)

    # unhashable, as a list is: typeshed types list's __hash__ with the same ignore
    __hash__ = None  # type: ignore[assignment]


def _pick(b: np.ndarray, starts: np.ndarray, ends: np.ndarray, sep: int) -> bytes:
    """The ranges ``b[starts[k]:ends[k]]``, each followed by the byte ``sep``, one after the
    other (each range's next byte, ``b[ends[k]]``, must exist; it is replaced by ``sep``)."""
    lens = ends - starts + 1
    offs = np.cumsum(lens) - lens  # where each range starts in the result
    idx = np.repeat(starts - offs, lens)
    idx += np.arange(len(idx))
    out: np.ndarray = b[idx]
    out[offs + lens - 1] = sep
    return out.tobytes()


def _words(b: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> list[str]:
    """The words ``b[starts[k]:ends[k]]`` as strings, in order."""
    if not len(starts):
        return []
    return _pick(b, starts, ends, 32).decode("ascii").split()


def _optional(b: np.ndarray, starts: np.ndarray, ends: np.ndarray, word: np.ndarray,
              present: np.ndarray) -> list[str | None]:
    """Per statement, the word at index ``word`` where ``present``, else None."""
    n = len(present)
    if not present.any():
        return [None] * n
    found = _words(b, starts[word[present]], ends[word[present]])
    if present.all():
        return cast("list[str | None]", found)  # (not changed after)
    out: list[str | None] = [None] * n
    for k, w in zip(np.flatnonzero(present).tolist(), found, strict=True):
        out[k] = w
    return out


_P10 = 10.0 ** np.arange(23)  # exact doubles


def _numbers(b: np.ndarray, raw: bytes, starts: np.ndarray, ends: np.ndarray) -> np.ndarray | None:
    """The numbers ``raw[starts[k]:ends[k]]`` as :func:`float` reads them, or None if one is not a
    number or is out of range.

    A word of at most 15 digits with an optional sign and point and no exponent is read here
    with a few vectorised passes: its digits make an integer M < 2**53 and its decimals k <= 15,
    and M / 10**k (two exact doubles, one correctly rounded division) is the correctly rounded
    value float() gives too (Clinger's fast path). Any other word is read by float() itself."""
    lens = ends - starts
    width = min(int(lens.max()), 17)
    n = len(starts)
    mant = np.zeros(n, dtype=np.int64)
    decimals = np.zeros(n, dtype=np.int32)
    digits = np.zeros(n, dtype=np.int32)
    dots = np.zeros(n, dtype=np.int32)
    odd = lens > 17  # a character that is no digit or point (a sign after the first)
    chars = _windows(b, width)[starts]  # (n, width): each word's bytes
    for col in range(width):
        inword = lens > col
        ch = chars[:, col]
        value = ch - np.uint8(48)
        digit = inword & (value <= 9)
        dot = inword & (ch == 46)
        other = inword & ~digit & ~dot
        if col == 0:
            neg = ch == 45
            other &= ~(neg | (ch == 43))
        odd |= other
        mant *= 1 + 9 * digit.astype(np.int64)  # (10 at a digit, else 1)
        mant += value * digit
        decimals += digit & (dots > 0)
        digits += digit
        dots += dot
    odd |= (digits == 0) | (digits > 15) | (dots > 1)
    out = mant / _P10[decimals]
    np.negative(out, out=out, where=neg)
    for k in np.flatnonzero(odd).tolist():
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
