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
:func:`float` reads them (:func:`.bulk_words.numbers`).

The bytes pass through numpy twice or so: once to class each byte (one ``bytes.translate``) and
once to find where tokens start and end. Everything after works on the tokens (a word, or one
of ``;``, ``(``, ``)``), in order: a statement is the tokens up to its ``;``, and a face's
parentheses are the two punctuation tokens before it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import numpy as np

from .bulk_text import contours, names, optional
from .bulk_words import Windows, name_keys, numbers

# byte classes
_BLANK, _WORD, _SEMI, _OPEN, _CLOSE, _OTHER = 0, 1, 2, 3, 4, 5
_CLASSES = bytearray([_OTHER]) * 256
for _c in b"\t\n\x0b\x0c\r ":  # (0x1c-0x1f split words too: left to the ordinary path)
    _CLASSES[_c] = _BLANK
for _c in b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_:#.-+":
    _CLASSES[_c] = _WORD
_CLASSES[ord(";")], _CLASSES[ord("(")], _CLASSES[ord(")")] = _SEMI, _OPEN, _CLOSE
_CLASS_TABLE = bytes(_CLASSES)
# a word's first byte leads a number (patterns._NUM) if it is one of + , - . / 0 … 9 (43 … 57;
# ',' and '/' are no word bytes), else a name (patterns.NAME); ( ) ; are 40, 41, 59
_NUM_LEAD_FROM, _NUM_LEAD_SPAN = 43, 14


# a run's faces (or wires): their names, contour texts and colours
FaceLists: TypeAlias = tuple[list[str | None], Sequence[str], list[str | None]]


class Run:
    """What :func:`read_run` found: the vertices and the faces and wires of a run, in order."""

    __slots__ = ("color_sets", "coords", "faces", "keys", "names", "word_keys")

    def __init__(self, names: Sequence[str], coords: np.ndarray | None,
                 faces: dict[str, FaceLists], keys: np.ndarray | None = None,
                 word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] | None = None,
                 color_sets: dict[str, set[str | None]] | None = None) -> None:
        self.names = names
        self.coords = coords
        # kind -> (names, contours, colours), each with one entry per statement
        self.faces = faces
        # the names as numbers (see name_keys), or None; word_keys: kind -> (the contours'
        # words as numbers, the number of words of each face), or None
        self.keys: np.ndarray | None = keys
        self.word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] = word_keys or {}
        # kind -> the distinct colours of its faces (None among them if one has none), if known
        self.color_sets: dict[str, set[str | None]] = color_sets or {}


class _Tokens:
    """A run's tokens in order: token k is ``raw[start[k]:end[k]]``, of class ``cls[k]`` (a word,
    or one byte of punctuation or of anything else), led by the byte ``lead[k]``."""

    __slots__ = ("b", "byte_cls", "cls", "end", "lead", "raw", "semi", "start", "win")
    raw: bytes
    b: np.ndarray  # the bytes
    byte_cls: np.ndarray  # each byte's class
    start: np.ndarray
    end: np.ndarray
    cls: np.ndarray
    lead: np.ndarray
    semi: np.ndarray  # the tokens that are ';'
    win: Windows

    @staticmethod
    def of(text: str) -> _Tokens | None:
        """The tokens of an ASCII text (None for any other)."""
        if not text.isascii():
            return None
        tok = _Tokens()
        tok.raw = raw = text.encode("ascii")
        tok.b = b = np.frombuffer(raw, dtype=np.uint8)
        tok.byte_cls = cls = np.frombuffer(raw.translate(_CLASS_TABLE), dtype=np.uint8)
        n = len(b)
        change = np.empty(n + 1, dtype=bool)  # [k]: byte k starts a token or blank (k = n: end)
        change[0] = change[n] = True
        np.not_equal(cls[1:], cls[:-1], out=change[1:n])
        change[1:n] |= cls[1:] >= _SEMI  # (no two punctuation bytes make one token)
        filled = cls != _BLANK
        tok.start = np.flatnonzero(change[:n] & filled)
        tok.end = np.flatnonzero(change[1:] & filled)
        tok.end += 1
        tok.lead = b[tok.start]
        # (the leads' classes: one translate of the leads costs less than a gather)
        tok.cls = np.frombuffer(tok.lead.tobytes().translate(_CLASS_TABLE), dtype=np.uint8)
        tok.semi = np.flatnonzero(tok.cls == _SEMI)
        tok.win = Windows(b)
        return tok

    def head(self, k: int) -> _Tokens:
        """The first k tokens."""
        tok = _Tokens()
        tok.raw, tok.b, tok.byte_cls, tok.win = self.raw, self.b, self.byte_cls, self.win
        tok.start, tok.end, tok.cls, tok.lead = (self.start[:k], self.end[:k], self.cls[:k],
                                                 self.lead[:k])
        tok.semi = self.semi[: np.searchsorted(self.semi, k)]
        return tok

    def run_length(self) -> int:
        """How many tokens the run at the start takes: up to the ';' after which the first
        statement starts that does not start as a v (``v`` and a blank) or a face or wire
        (``f`` or ``w`` and a blank or '(') does, as RUN_END_RE reads the text (a statement
        this calls a run end, the regex may not: white space beyond ASCII blanks); all the
        tokens if none does."""
        semi = self.semi
        at = semi[:-1] + 1  # the first token of each statement after the first
        lead = self.lead[at]
        # the byte after each first byte (the last byte, a ';', stands for it at the end: that
        # first token is the last ';', no word)
        after = self.byte_cls[np.minimum(self.start[at] + 1, len(self.byte_cls) - 1)]
        face = (lead == ord("f")) | (lead == ord("w"))
        word = self.cls[at] == _WORD
        fits = word & (after == _BLANK) & ((lead == ord("v")) | face)
        fits |= word & (after == _OPEN) & face
        bad = np.flatnonzero(~fits)
        return int(semi[bad[0]]) + 1 if len(bad) else len(self.cls)


def read_run(run: str) -> Run | None:
    """Read a run (it ends with the ';' of its last statement), or None to fall back."""
    tok = _Tokens.of(run)
    return None if tok is None else _read(tok)


def read_piece(piece: str) -> tuple[int, Run | None] | None:
    """Read the run at the start of ``piece`` (which ends with a ';'): how many characters it
    takes (see :meth:`_Tokens.run_length`) and what :func:`read_run` reads there; None for a
    piece beyond ASCII (let the run-end regex tell where its run ends)."""
    tok = _Tokens.of(piece)
    if tok is None:
        return None
    k = tok.run_length()
    if k < len(tok.cls):
        tok = tok.head(k)
    return int(tok.end[k - 1]), _read(tok)


def _read(tok: _Tokens) -> Run | None:
    if not len(tok.cls) or (tok.cls == _OTHER).any():
        return None
    st = _Statements.of(tok)
    if st is None or not st.words_fit(tok):
        return None
    vertices = _vertices(tok, st.first[st.is_v])
    if vertices is None:
        return None
    faces: dict[str, FaceLists] = {}
    word_keys: dict[str, tuple[np.ndarray, np.ndarray] | None] = {}
    color_sets: dict[str, set[str | None]] = {}
    for letter in "fw":
        mine = st.kw[st.faces] == ord(letter)
        if mine.any():
            color_sets[letter] = set()
            faces[letter], word_keys[letter] = st.face_lists(tok, mine, color_sets[letter])
    vnames, coords, keys = vertices
    return Run(vnames, coords, faces, keys, word_keys, color_sets)


class _Statements:
    """The statements of a run: each one's first token and ';', keyword, and for the faces
    (and wires) their parentheses."""

    __slots__ = ("after", "before", "close", "faces", "first", "is_v", "kw", "open", "semi")
    first: np.ndarray  # each statement's first token (its keyword) and its ';'
    semi: np.ndarray
    kw: np.ndarray  # each one's keyword letter
    is_v: np.ndarray
    faces: np.ndarray  # the face and wire statements, and their tokens '(' and ')'
    open: np.ndarray
    close: np.ndarray
    before: np.ndarray  # tokens before the '(' (keyword [+ name]) and after the ')' ([colour])
    after: np.ndarray

    @staticmethod
    def of(tok: _Tokens) -> _Statements | None:
        """The statements, or None unless each is a v or a face (wire) statement in form."""
        cls, semi = tok.cls, tok.semi
        if not len(semi) or semi[-1] != len(cls) - 1:
            return None
        first = np.empty_like(semi)
        first[0] = 0
        first[1:] = semi[:-1] + 1
        if (first == semi).any():  # an empty statement
            return None
        if (cls[first] != _WORD).any() or ((tok.end[first] - tok.start[first]) != 1).any():
            return None  # every keyword is one letter
        return _Statements._shaped(tok, first, semi)

    @staticmethod
    def _shaped(tok: _Tokens, first: np.ndarray, semi: np.ndarray) -> _Statements | None:
        kw = tok.lead[first]
        is_v = kw == ord("v")
        is_face = (kw == ord("f")) | (kw == ord("w"))
        if not (is_v | is_face).all() or ((semi - first)[is_v] != 5).any():
            return None
        faces = np.flatnonzero(is_face)
        at, end = first[faces], semi[faces]
        if (end - at < 3).any():  # (keyword ( name ) ; at least)
            return None
        # a face's '(' follows its keyword or a name, its ')' comes before its ';' or a colour;
        # with no other parenthesis in the run, every other token but the ';' is a word
        cls = tok.cls
        opens = at + 1 + (cls[at + 1] != _OPEN)
        closes = end - 1 - (cls[end - 1] != _CLOSE)
        if (cls[opens] != _OPEN).any() or (cls[closes] != _CLOSE).any():
            return None
        if np.count_nonzero(cls == _OPEN) != len(faces) or (np.count_nonzero(cls == _CLOSE)
                                                             != len(faces)):
            return None
        if (closes - opens < 2).any():  # a contour holds a name at least
            return None
        st = _Statements()
        st.first, st.semi, st.kw, st.is_v, st.faces = first, semi, kw, is_v, faces
        st.open, st.close = opens, closes
        st.before = opens - at  # keyword [+ name]
        st.after = end - closes - 1  # [colour]
        return st

    def words_fit(self, tok: _Tokens) -> bool:
        """Whether a number stands where one must (a v's last three words) and a name at every
        other word (keywords are letters): count the words led as numbers are."""
        led = (tok.lead - np.uint8(_NUM_LEAD_FROM)) <= _NUM_LEAD_SPAN
        at = self.first[self.is_v]
        if np.count_nonzero(led) != 3 * len(at):
            return False
        if not (led[at + 2].all() and led[at + 3].all() and led[at + 4].all()):
            return False
        if tok.raw.find(b"+") < 0:
            return True
        # a '+' stands in a number only (no name holds one)
        plus = np.flatnonzero(tok.b == ord("+"))
        in_word = np.searchsorted(tok.start, plus, side="right") - 1
        return bool(led[in_word].all())

    def face_lists(self, tok: _Tokens, mine: np.ndarray, color_set: set[str | None]
                   ) -> tuple[FaceLists, tuple[np.ndarray, np.ndarray] | None]:
        """The names, contours and colours of the faces (or wires) ``mine``, and the keys of
        their contours' words with each face's count of them; the distinct colours are added
        to ``color_set``."""
        sel = self.faces[mine]
        o, c = self.open[mine], self.close[mine]
        start, end = tok.start, tok.end
        texts = contours(tok.b, start[o], start[c])
        fnames = optional(tok.b, start, end, self.first[sel] + 1, self.before[mine] == 2)
        colors = optional(tok.b, start, end, self.semi[sel] - 1, self.after[mine] == 1,
                          color_set)
        inside = c - o - 1
        inner = _ranges(o + 1, inside)
        wk = name_keys(tok.win, start[inner], end[inner])
        return (fnames, texts, colors), (None if wk is None else (wk, inside))


def _vertices(tok: _Tokens, at: np.ndarray) -> tuple[Sequence[str], np.ndarray | None,
                                                     np.ndarray | None] | None:
    """The names, coordinates and name keys of the v statements whose first tokens are ``at``
    (None if a number is not one)."""
    if not len(at):
        return [], None, None
    nums = (at[:, None] + np.arange(2, 5)).ravel()
    coords = numbers(tok.win, tok.raw, tok.start[nums], tok.end[nums], tok.lead[nums])
    if coords is None:
        return None
    vs, ve = tok.start[at + 1], tok.end[at + 1]
    return names(tok.b, vs, ve), coords.reshape(-1, 3), name_keys(tok.win, vs, ve)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``starts[k], starts[k] + 1, … starts[k] + counts[k] - 1`` for each k, one after another."""
    if len(counts) and (counts == counts[0]).all():  # (all triangles, say)
        out: np.ndarray = (starts[:, None] + np.arange(counts[0])).ravel()
        return out
    offs = np.cumsum(counts) - counts
    out = np.repeat(starts - offs, counts)
    out += np.arange(len(out))
    return out
