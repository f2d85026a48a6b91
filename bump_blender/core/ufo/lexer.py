"""The lexer of the extended UFO language, plugged into lark's LALR parser.

Why hand-written: UFO is context-sensitive in three ways a regular lexer cannot see.
1. A keyword is a keyword only where a statement starts: real files name colours ``f`` and
   faces ``end`` (the 1994 Soda Hall model's ``csb5.macro.ug``; semantics §1).
2. ``( … )`` at a statement start is an escape; its text is raw (meval holds UFO text with
   ``$…$`` fields, mexecute a shell line), except for the three LISP-like bump statements.
3. Comments ``{ … }`` nest and may stand between any two tokens.

And for speed: the bulk of a big file is plain ``v`` and ``f`` statements. A run of them is
found (:mod:`.bulk_runs`; a long one in pieces) and read with a few whole-run numpy passes
(:mod:`.bulk`), and handed to the parser as one BULK token, so a 10 MB mesh costs no parse-tree
node (and no Python loop) per token.
Runs of other plain statements (colours, lights, cameras, instances, arrays, defs, motions) are
read one regex match each (:mod:`.fast_statements`) and handed over as finished statements in a
BULK token.
"""

from __future__ import annotations

import re
from collections.abc import Generator, Iterator, Sequence
from dataclasses import dataclass, field
from typing import cast

from lark import Token
from lark.common import LexerConf
from lark.lexer import Lexer

from ..errors import LimitError, UfoError
from ..limits import DEFAULT_LIMITS, Limits
from .bulk_runs import RunFinder
from .fast_statements import KeyBudget, StatementReader
from .model import FaceChunk, Source, Statement, VertexChunk
from .patterns import NAME, NUMBER

_NUMBER_RE = re.compile(NUMBER + r"\Z")
_TOKEN_RE = re.compile(
    rf"(?P<FLAG>-[A-Za-z][A-Za-z0-9]*)"
    rf"|(?P<NUMBER>[+\-.0-9][0-9A-Za-z_.+\-]*)"
    rf"|(?P<NAME>{NAME})"
    rf"|(?P<PUNCT>[;()])"
)
_SPACE_RE = re.compile(r"\s+")
_NAME_RE = re.compile(NAME)
_LINE_MARKER_RE = re.compile(r'#[ \t]*(\d+)(?:[ \t]+"([^"\n]*)")?[^\n]*')
_BRACES_RE = re.compile(r"[{}]")
_FILENAME_RE = re.compile(r"[^\s;{}]+")

STATEMENT_KEYWORDS = frozenset(
    ("v", "f", "w", "c", "c_rgb", "l", "i", "a", "def", "end", "include", "execute", "cam")
)
BUMP_KEYWORDS = frozenset(("move", "mdef", "mapply"))
TEXT_KEYWORDS = frozenset(("meval", "mexecute"))

# --- the bulk path (bulk_runs.py finds the runs, bulk.py reads them) ----------------------------
_BULK_MIN_STATEMENTS = 16  # below this the ordinary path is as fast and simpler
_BULK_TOKENIZER = True  # numpy's reading of a run (bulk.py); False: the regexes' (tests compare)


# --- the statement fast path (fast_statements.py) -------------------------------------------------
# A run of plain statements (colours, lights, cameras, instances, arrays, defs, motions) is read
# one regex match per statement and handed over as finished statements in one BULK token: lark's
# parser and tree builder cost far more per statement. What it refuses, the ordinary path reads.
_STATEMENT_FAST_PATH = True  # (the tests compare the two paths)
_FAST_STARTS = frozenset("clia(de")


@dataclass
class _NoKeysYet:
    keys: int = 0


@dataclass
class LexInput:
    """What the parser hands the lexer: the source, and a place for the bulk chunks it reads."""

    source: Source
    max_nesting: int = 64  # defs in defs (Limits.max_nesting): counted here, as they open
    limits: Limits = DEFAULT_LIMITS  # (what the statement fast path must not go past)
    budget: KeyBudget = field(default_factory=_NoKeysYet)  # the parse's motion keys so far
    bulk: dict[int, Sequence[VertexChunk | FaceChunk | Statement]] = field(default_factory=dict)
    text_starts: dict[int, int] = field(default_factory=dict)  # meval/mexecute: '(' -> text


class UfoLexer(Lexer):
    """A custom lexer for lark; it is handed our :class:`LexInput` and yields Tokens."""

    def __init__(self, lexer_conf: LexerConf) -> None:
        # lark names the grammar's literal strings itself ("v" -> V, ";" -> SEMICOLON): find them
        self.literal = {t.pattern.value: t.name for t in lexer_conf.terminals}

    # lark's custom-lexer interface 0 calls lex with the input alone; the base class declares
    # the signature of lark's own lexers (state, parser state)
    def lex(self, inp: LexInput) -> Iterator[Token]:  # type: ignore[override]
        return _Scanner(inp, self.literal).tokens()


def _token(kind: str, value: str, offset: int) -> Token:
    return Token(kind, value, start_pos=offset)


class _Scanner:
    def __init__(self, inp: LexInput, literal: dict[str, str]) -> None:
        self.inp = inp
        self.src = inp.source
        self.text = inp.source.text
        self.literal = literal
        self.no_bulk_before = 0
        self.no_fast_before = 0
        self.open_defs = 0  # defs opened and not yet ended
        self.runs = RunFinder(self.text)
        self.reader = StatementReader(inp.source, inp.limits, inp.budget)

    def error(self, message: str, offset: int) -> UfoError:
        return self.src.error(message, offset)

    def skip(self, pos: int) -> int:
        """Skip white space and (nested) comments."""
        text, n = self.text, len(self.text)
        while pos < n:
            m = _SPACE_RE.match(text, pos)
            if m:
                pos = m.end()
                continue
            ch = text[pos]
            if ch == "{":
                pos = self.comment_end(pos)
            elif ch == "}":
                raise self.error("'}' closes no comment", pos)
            else:
                break
        return pos

    def comment_end(self, start: int) -> int:
        depth = 0
        for m in _BRACES_RE.finditer(self.text, start):
            depth += 1 if m.group() == "{" else -1
            if depth == 0:
                return m.end()
        raise self.error("comment '{' is never closed", start)

    def tokens(self) -> Iterator[Token]:
        text, lit = self.text, self.literal
        n = len(text)
        pos = 0
        at_start = True  # a statement may start here
        depth = 0  # parenthesis depth inside a move/mdef/mapply
        want_filename = False
        while True:
            pos = self.skip(pos)
            if pos >= n:
                return
            ch = text[pos]
            if want_filename:
                want_filename = False
                pos = yield from self.filename(pos)
                continue
            if at_start and depth == 0:
                if ch == ";":  # an empty statement: the report ends mapplys with one
                    pos += 1
                    continue
                if ch in "vfw" and pos >= self.no_bulk_before:
                    end = self.bulk(pos)
                    if end:
                        yield _token("BULK", "", pos)
                        pos = end
                        continue
                if ch in _FAST_STARTS and _STATEMENT_FAST_PATH and pos >= self.no_fast_before:
                    end = self.statements(pos)
                    if end:
                        yield _token("BULK", "", pos)
                        pos = end
                        continue
                if ch == "(":
                    kind, end, value = self.escape(pos)
                    if kind in BUMP_KEYWORDS:
                        yield _token(lit["("], "(", pos)
                        yield _token(lit[kind], kind, end - len(kind))
                        depth, at_start = 1, False
                    else:
                        yield _token(kind, value, pos)
                    pos = end
                    continue
                if ch == "#":
                    m = _LINE_MARKER_RE.match(text, pos)
                    if m:
                        nl = text.find("\n", m.end())
                        after = n if nl < 0 else nl + 1
                        self.src.add_marker(after, m.group(2) or self.src.where(pos)[0],
                                            int(m.group(1)))
                        pos = m.end()
                        continue
                m = _NAME_RE.match(text, pos)
                if m and m.group() in STATEMENT_KEYWORDS:
                    word = m.group()
                    if word == "def":
                        self.open_defs += 1
                        if self.open_defs > self.inp.max_nesting:
                            raise LimitError(f"defs nested more than {self.inp.max_nesting} "
                                             "deep (max_nesting)", *self.src.where(pos))
                    elif word == "end" and self.open_defs:
                        self.open_defs -= 1
                    yield _token(lit[word], word, pos)
                    at_start = False
                    want_filename = word in ("include", "execute")
                    pos = m.end()
                    continue
                if m:
                    raise self.error(f"unknown statement '{m.group()}'", pos)
                if ch not in ";()":
                    raise self.error(f"expected a statement, found {_show(text, pos)}", pos)
            m = _TOKEN_RE.match(text, pos)
            if not m:
                if ch == "$":
                    raise self.error("'$…$' fields are only evaluated inside meval or mexecute",
                                     pos)
                raise self.error(f"unexpected character {ch!r}", pos)
            kind, value = cast(str, m.lastgroup), m.group()  # every alternative is named
            if kind == "NUMBER" and not _NUMBER_RE.match(value):
                raise self.error(f"bad number '{value}'", pos)
            if kind == "PUNCT":
                if value == ";":
                    at_start = depth == 0
                elif value == "(" and depth:
                    depth += 1
                elif value == ")" and depth:
                    depth -= 1
                    at_start = depth == 0
                kind = lit[value]
            yield _token(kind, value, pos)
            pos = m.end()

    def filename(self, pos: int) -> Generator[Token, None, int]:
        text = self.text
        if text[pos] == '"':
            end = text.find('"', pos + 1)
            if end < 0 or "\n" in text[pos:end]:
                raise self.error("file name '\"' is never closed", pos)
            yield _token("FILENAME", text[pos + 1 : end], pos)
            return end + 1
        m = _FILENAME_RE.match(text, pos)
        if not m:
            raise self.error("expected a file name", pos)
        yield _token("FILENAME", m.group(), pos)
        return m.end()

    # --- escapes --------------------------------------------------------------------------------
    def escape(self, start: int) -> tuple[str, int, str]:
        """Classify the escape at ``start`` ('('): a bump keyword, MEVAL/MEXECUTE or ESCAPE.

        Returns (kind, end, value): for bump keywords ``end`` is just after the keyword; for the
        others it is after the closing parenthesis and ``value`` the raw text.
        """
        pos = self.skip(start + 1)
        m = _NAME_RE.match(self.text, pos)
        word = m.group() if m else ""
        if word in BUMP_KEYWORDS:
            assert m is not None  # word is not ""
            return word, m.end(), word
        if word in TEXT_KEYWORDS:
            assert m is not None
            body_start = m.end()
            close = self.matching_paren(start, body_start, dollars=True)
            self.inp.text_starts[start] = body_start
            return word.upper(), close + 1, _blank_comments(self.text[body_start:close])
        close = self.matching_paren(start, start + 1, dollars=False)
        return "ESCAPE", close + 1, self.text[start : close + 1]

    def matching_paren(self, open_at: int, pos: int, *, dollars: bool) -> int:
        """Offset of the ')' closing the '(' at ``open_at``; comments and, in meval and mexecute
        text, ``$…$`` fields (whose parentheses belong to the expression) are skipped."""
        text, n = self.text, len(self.text)
        depth = 1
        while pos < n:
            ch = text[pos]
            if ch == "{":
                pos = self.comment_end(pos)
                continue
            if ch == "$" and dollars:
                close = text.find("$", pos + 1)
                if close >= 0:
                    pos = close + 1
                    continue
            elif ch == "(":
                depth += 1
            elif ch == ")":
                depth -= 1
                if depth == 0:
                    return pos
            pos += 1
        raise self.error("'(' is never closed", open_at)

    # --- the bulk path ----------------------------------------------------------------------------
    def bulk(self, pos: int) -> int:
        """Read a run of plain v/f statements at ``pos``; return its end, or 0 to fall back."""
        end, got = self.runs.read(pos, _BULK_MIN_STATEMENTS, _BULK_TOKENIZER)
        if got is None:  # something unusual: let the ordinary path find it
            self.no_bulk_before = max(end, pos + 1)
            return 0
        chunks: list[VertexChunk | FaceChunk] = []
        if got.names:
            assert got.coords is not None  # a run with vertices has their coordinates
            chunks.append(VertexChunk(self.src, pos, got.names, got.coords, None, (pos, end),
                                      got.keys))
        for kind, (fnames, contours, colors) in got.faces.items():
            chunks.append(FaceChunk(self.src, pos, kind, fnames, contours, colors, None,
                                    (pos, end), got.word_keys.get(kind),
                                    got.color_sets.get(kind)))
        self.inp.bulk[pos] = chunks
        return end

    def statements(self, pos: int) -> int:
        """Read a run of plain statements at ``pos`` (:mod:`.fast_statements`); return its
        end, or 0."""
        end, out = self.reader.read(pos, self.open_defs)
        if not out:
            self.no_fast_before = end + 1
            return 0
        self.inp.bulk[pos] = out
        return end


def _blank_comments(text: str) -> str:
    """Replace comments by spaces (newlines kept), so offsets and lines stay where they were."""
    if "{" not in text:
        return text
    out = []
    depth = 0
    for ch in text:
        if ch == "{":
            depth += 1
        if depth:
            out.append("\n" if ch == "\n" else " ")
        else:
            out.append(ch)
        if ch == "}" and depth:
            depth -= 1
    return "".join(out)


def _show(text: str, pos: int) -> str:
    return repr(text[pos : pos + 12].split("\n")[0])
