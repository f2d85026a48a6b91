"""Where the lexer's bulk runs of plain ``v``/``f``/``w`` statements are, and reading them.

A run ends at the first ';' after which a statement starts that is not a plain v, f or w
(:data:`.patterns.RUN_END_RE`), or before a comment, a field or a quoted name (the stops). The
regex looks for that end only _RUN_PROBE characters ahead: on a long run it would cost as much as
reading the run. A longer run is read in pieces instead (the first _PIECE_FIRST characters, each
next one twice as long up to _PIECE_MAX, each ending at a ';'), and :func:`.bulk.read_piece`
finds where the run ends inside a piece from the tokens it reads anyway; the regex then checks
that one ';'. Where runs end changes nothing but speed: each run, or piece, is read by the bulk
tokenizer or, if it refuses it, by the ordinary path.

Also here: the bulk regexes' reading of a run (:func:`read_run_by_regex`), the reference the
tokenizer is tested against.
"""

from __future__ import annotations

import re

import numpy as np

from .bulk import FaceLists, Run, read_piece, read_run
from .patterns import BULK_F_RE, BULK_V_RE, BULK_W_RE, RUN_END_RE

_BULK_STOPS = ("{", "}", "$", '"')  # what a run never holds: comments, fields, quoted names
_RUN_PROBE = 1 << 15
_PIECE_FIRST = 1 << 17
_PIECE_MAX = 1 << 22
_PIECE_GAP = 64  # a run starting this close after a piece continues it (the piece grows)


class RunFinder:
    """The runs of one text, found as the scanner (which only moves forward) asks for them."""

    def __init__(self, text: str) -> None:
        self.text = text
        # the last run-end search: from run_from, the first run end is at run_stop (its ';')
        self.run_from = self.run_stop = self.run_end = -1
        self.piece_end, self.piece_size = -1, 0  # where the last piece of a long run ended
        self.clear_from = self.clear_to = -1  # no run ends in between (as far as seen)
        self.stop_at = [-2] * len(_BULK_STOPS)  # next offset of each stop character, -1: none

    def read(self, pos: int, min_statements: int, tokenizer: bool) -> tuple[int, Run | None]:
        """The end of the run (or piece) at ``pos`` and what was read there: None to leave it
        (up to that end) to the ordinary path. ``tokenizer`` False: the regexes read it."""
        stop = self.next_stop(pos)  # never inside a comment or anything unusual
        if self.piece_end >= 0 and 0 <= pos - self.piece_end <= _PIECE_GAP:  # a long run goes on
            self.piece_size = min(2 * self.piece_size, _PIECE_MAX)
            return self.piece(pos, stop, min_statements, tokenizer)
        end = self.run_end_near(pos, stop)
        if end < 0:  # a long run: read in pieces, each finding where the run ends
            self.piece_size = _PIECE_FIRST
            return self.piece(pos, stop, min_statements, tokenizer)
        if end <= pos or not has_statements(self.text, pos, end, min_statements):
            return end, None
        run = self.text[pos:end]
        return end, (read_run(run) if tokenizer else read_run_by_regex(run))

    def next_stop(self, pos: int) -> int:
        """The offset of the first stop character at or after ``pos`` (len(text) if none).

        Each one's next offset is kept until the scanner passes it, so the text is searched
        for each about once, however many runs are tried."""
        text, at = self.text, self.stop_at
        first = len(text)
        for j, ch in enumerate(_BULK_STOPS):
            k = at[j]
            if k < pos and k != -1:
                k = at[j] = text.find(ch, pos)
            if 0 <= k < first:
                first = k
        return first

    def run_end_near(self, pos: int, stop: int) -> int:
        """Where the run at ``pos`` ends (after its last ';'), if the run-end regex finds that
        within _RUN_PROBE characters or before ``stop``; else -1."""
        text = self.text
        if self.clear_from <= pos and stop < self.clear_to:  # no run end before stop
            return text.rfind(";", pos, stop) + 1
        if not self.run_from <= pos <= self.run_stop:
            probe = pos + _RUN_PROBE
            m = RUN_END_RE.search(text, pos, probe)
            if probe < len(text) and not (m and m.end() + 2 <= probe):
                # no run end (its look-ahead all seen) in the probe: none before the match
                # found (seen only in part), or else before the probe's last non-blank
                self.clear_from = pos
                self.clear_to = m.start() if m else pos + len(text[pos:probe].rstrip())
                return text.rfind(";", pos, stop) + 1 if stop < self.clear_to else -1
            self.keep(pos, m)
        return self.run_end_before(pos, stop)

    def keep(self, pos: int, m: re.Match[str] | None) -> None:
        """Keep the run end the regex found searching on from ``pos``, to the text's end."""
        self.run_from, self.run_stop = pos, m.start() if m else len(self.text)
        self.run_end = m.start() + 1 if m else self.text.rfind(";") + 1

    def run_end_before(self, pos: int, stop: int) -> int:
        """The kept run end, or the end of the last statement before ``stop``."""
        end = self.run_end
        if stop < end:
            end = self.text.rfind(";", pos, stop) + 1
        return end

    def piece(self, pos: int, stop: int, min_statements: int,
              tokenizer: bool) -> tuple[int, Run | None]:
        """Read the next piece of a long run (at most piece_size characters, ending at a ';'):
        where the run or the piece ends, and what :func:`.bulk.read_piece` read."""
        text = self.text
        end = text.rfind(";", pos, min(stop, pos + self.piece_size)) + 1
        got = read_piece(text[pos:end]) if end > pos and tokenizer else None
        self.piece_end = -1
        if got is None:  # (no ';', or beyond ASCII: the regex and the ordinary path tell)
            if end <= pos:
                return pos, None
            if not self.run_from <= pos <= self.run_stop:
                self.keep(pos, RUN_END_RE.search(text, pos))
            return self.run_end_before(pos, stop), None
        length, run = got
        if length < end - pos and not RUN_END_RE.match(text, pos + length - 1):
            # the piece's run ends where the regex does not (white space beyond ASCII blanks
            # after a ';'): let the ordinary path read up to the run end the regex finds
            m = RUN_END_RE.search(text, pos + length)
            return (m.start() + 1 if m else end), None
        if length == end - pos:
            self.piece_end = end
        if not has_statements(text, pos, pos + length, min_statements):
            return pos + length, None
        return pos + length, run


def has_statements(text: str, pos: int, end: int, n: int) -> bool:
    """Whether ``text[pos:end]`` holds at least n ';' (without counting them all)."""
    if n > 64:
        return text.count(";", pos, end) >= n
    k = pos
    for _ in range(n):
        k = text.find(";", k, end) + 1
        if not k:
            return False
    return True


def read_run_by_regex(run: str) -> Run | None:
    """The bulk regexes' reading of a run (the reference :func:`.bulk.read_run` is tested
    against; the lexer used it before the bulk tokenizer)."""
    run = ";" + run
    count = run.count(";") - 1
    vs = BULK_V_RE.findall(run)
    fs = BULK_F_RE.findall(run)
    ws = BULK_W_RE.findall(run) if "w" in run else []
    if len(vs) + len(fs) + len(ws) != count:
        return None
    names, coords = [], None
    if vs:
        words = " ".join(vs).split()  # name x y z, name x y z, ...
        names = words[0::4]
        del words[0::4]
        try:
            coords = np.array(words, dtype=float).reshape(-1, 3)
        except ValueError:  # a malformed number: the ordinary path names it
            return None
        if not np.isfinite(coords).all():  # or 1e999
            return None
    faces: dict[str, FaceLists] = {}
    for kind, found in (("f", fs), ("w", ws)):
        if found:
            fnames, contours, colors = zip(*found, strict=True)
            if not names_only(contours):
                return None
            faces[kind] = (none_for_empty(fnames), list(contours), none_for_empty(colors))
    return Run(names, coords, faces)


def names_only(contours: tuple[str, ...]) -> bool:
    """Whether no word after the first of a contour is led by a digit, '.', '+' or '-'."""
    text = " ".join(contours)
    if not text.isascii():  # white space beyond ASCII: the ordinary path judges it
        return False
    b = np.frombuffer(text.encode("ascii"), dtype=np.uint8)
    # ASCII white space is all <= 32 and a contour holds no other control character;
    # '+' ... '9' (43 ... 57) holds ',' and '/' too, which a contour never does
    lead = b[1:][b[:-1] <= 32]
    return not ((lead >= 43) & (lead <= 57)).any()


def none_for_empty(words: tuple[str, ...]) -> list[str | None]:
    """Optional names as captured ('' when absent) with None for the absent ones."""
    if not any(words):
        return [None] * len(words)
    return [w or None for w in words]
