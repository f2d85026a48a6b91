"""The bulk tokenizer (numpy, bulk.py) against the bulk regexes it replaced and against the
ordinary path: it accepts only runs the regexes accept (so an error's position is found by them
again), reads them to the same names, numbers (bit for bit) and contours, and the whole parse
gives what the ordinary path gives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz import BULK_SEED, FAST, mutants, outcome

from bump_blender.core.engine import scope
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo import bulk, bulk_runs, bulk_words, lexer
from bump_blender.core.ufo.parser import parse_text


def both(run: str):
    return bulk.read_run(run), bulk_runs.read_run_by_regex(run)


def same(a: bulk.Run, b: bulk.Run) -> bool:
    if a.names != b.names or (a.coords is None) != (b.coords is None):
        return False
    if a.coords is not None and a.coords.tobytes() != b.coords.tobytes():  # bit for bit, -0.0
        return False
    if a.faces.keys() != b.faces.keys():
        return False
    for kind, (names, contours, colors) in a.faces.items():
        names2, contours2, colors2 = b.faces[kind]
        if (names, colors) != (names2, colors2):
            return False
        if [c.split() for c in contours] != [c.split() for c in contours2]:
            return False
    return True


def check(run: str) -> None:
    ours, regex = both(run)
    if regex is None:
        assert ours is None, "the tokenizer took a run the regexes refuse"
    elif ours is not None:
        assert same(ours, regex)
        assert ours.color_sets == {kind: set(colors) for kind, (_, _, colors) in ours.faces.items()}


NUMBER_WORDS = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.floats(allow_nan=False, allow_infinity=False).map(lambda x: f"{x:.17g}"),
    st.integers(0, 20).flatmap(lambda p: st.decimals(allow_nan=False, allow_infinity=False,
                                                    places=p)).map(str),
    st.integers(-10**20, 10**20).map(str),
    st.text("0123456789.+-eE_x", min_size=1, max_size=12),
    st.sampled_from(["-0", "+0.", ".5", "5.", "-.5e-3", "1e400", "4.9e-325", "1_0", "inf",
                     "-nan", "0x10", "1.2.3", "1e", "-", ".", "+-1", "00012", "9007199254740993",
                     "123456789012345.6", "0.1234567890123456789"]),
)


@FAST
@given(st.lists(st.tuples(NUMBER_WORDS, NUMBER_WORDS, NUMBER_WORDS), min_size=1, max_size=40))
def test_numbers_read_as_float_reads_them(rows):
    run = "".join(f"v p{k} {x} {y} {z};\n" for k, (x, y, z) in enumerate(rows)).rstrip()
    check(run)
    ours = bulk.read_run(run)
    try:
        want = np.array([[float(w) for w in r] for r in rows])
    except ValueError:
        assert ours is None
        return
    if not np.isfinite(want).all() or any("_" in w for r in rows for w in r):
        assert ours is None
    else:
        assert ours is not None and ours.coords.tobytes() == want.tobytes()


WORDS = st.sampled_from(["v", "f", "w", "p1", "p2", "a.b", "x-1", "#c", ":k", "1", "-2.5", "+3",
                         "1e3", "(", ")", ";", " ", "\t", "\n", "red", "_u", "a+b", "\x1c",
                         "\xa0", ",", "e5", "-tx"])


@FAST
@given(st.lists(WORDS, max_size=60))
def test_soups_of_words(words):
    run = " ".join(words).strip()
    if run and not run.endswith(";"):
        run += ";"
    check(run)


@FAST
@given(text=mutants([BULK_SEED]))
def test_mutants_agree(text):
    end = text.rfind(";") + 1
    check(text[:end])
    saved = lexer._BULK_TOKENIZER, scope._KEYS
    try:
        lexer._BULK_TOKENIZER = False
        by_regex = outcome(text, bulk=True)
        lexer._BULK_TOKENIZER, scope._KEYS = True, False
        by_names = outcome(text, bulk=True)
    finally:
        lexer._BULK_TOKENIZER, scope._KEYS = saved
    assert outcome(text, bulk=True) == by_names == by_regex == outcome(text, bulk=False)


def test_keys_resolve_as_names_do():
    """Bulk contours looked up by their keys: the same indices as by name, with duplicate,
    unknown and borrowed vertices and names of 8 bytes and more."""
    verts = "".join(f"v {n} {k} 0 0;\n" for k, n in enumerate(
        ["a", "abcdefgh", "b1", "zz.9", "#q", "p" * 7] + [f"p{k}" for k in range(20)]))
    faces = "".join(f"f (p{k} abcdefgh a zz.9 #q {'p' * 7});\n" for k in range(20))
    text = verts + faces
    for variant in (text, text.replace("f (p3 ", "f (p99 "), text + "v a 1 1 1;\n" * 0 + verts,
                    text.replace("abcdefgh", "abcdefghi"), "v outer 1 2 3;\ndef d;\n" + text
                    .replace("f (p1 ", "f (outer ") + "end;\ni (d);\n"):
        saved = scope._KEYS
        try:
            scope._KEYS = False
            by_names = outcome(variant, bulk=True)
        finally:
            scope._KEYS = saved
        assert outcome(variant, bulk=True) == by_names == outcome(variant, bulk=False)


@pytest.mark.parametrize("run", [
    BULK_SEED[: BULK_SEED.rfind("c c 1;")].rstrip(),
    "v a 1 2 3;\nv b 4 5 6;\nf (a b) red;\nw n (a b);\nf m(a\tb)c;",
    "f (a b c);" * 20,
    "v a 1 2 3;" * 3,
])
def test_the_tokenizer_takes_plain_runs(run):
    ours, regex = both(run)
    assert ours is not None and regex is not None and same(ours, regex)


@pytest.mark.parametrize("run", [
    "v a 1 2 3;;v b 1 2 3;", "v a 1 2;", "v a 1 2 3 4;", "v 1 2 3 4;", "v a+b 1 2 3;",
    "f ();", "f (1 a);", "f (a (b));", "f a b (c);", "f (a) b c;", "x (a);", "vv a 1 2 3;",
    "v a 1 2 3", "v a 1e999 2 3;", "v a 1_0 2 3;", "v a inf 2 3;", "f (a\x1cb);", "f (a,b);",
    "f (a b;", "f a) (b;", "v a 1 2 3; c x 1;",
])
def test_the_tokenizer_refuses_the_unusual(run):
    assert bulk.read_run(run) is None


# --- the number reader ----------------------------------------------------------------------------
# every form of the accepted number syntax (patterns.NUMBER): signs, leading zeros, points first
# and last, up to 15 characters (the lanes) and beyond (float() reads those), exponents
DIGITS = st.text("0123456789", min_size=1, max_size=20)
PLAIN_NUMBERS = st.builds(
    lambda sign, whole, point, frac, exp: sign + whole + point + frac + exp,
    st.sampled_from(["", "-", "+"]), st.one_of(st.just(""), DIGITS), st.sampled_from(["", "."]),
    st.one_of(st.just(""), DIGITS),
    st.one_of(st.just(""), st.builds(lambda e, s, d: e + s + d, st.sampled_from("eE"),
                                     st.sampled_from(["", "-", "+"]), DIGITS)),
).filter(lambda w: any(c.isdigit() for c in w.split("e")[0].split("E")[0]))


def read_numbers(words: list[str]) -> np.ndarray | None:
    text = " ".join(words)
    b = np.frombuffer(text.encode("ascii"), dtype=np.uint8)
    ends = np.cumsum([len(w) + 1 for w in words]) - 1
    starts = ends - [len(w) for w in words]
    return bulk_words.numbers(bulk_words.Windows(b), text.encode("ascii"), starts, ends,
                              b[starts])


@FAST
@given(st.lists(PLAIN_NUMBERS, min_size=1, max_size=30))
def test_the_lanes_read_numbers_as_float_does(words):
    """Bit for bit float()'s value, or None where float() gives no finite number."""
    want = [float(w) for w in words]
    got = read_numbers(words)
    if not all(np.isfinite(want)):
        assert got is None
    else:
        assert got is not None and got.tobytes() == np.array(want).tobytes()


@FAST
@given(st.lists(st.one_of(PLAIN_NUMBERS, NUMBER_WORDS), min_size=1, max_size=40),
       st.integers(1, 9))
def test_numbers_read_in_small_blocks_as_in_one(words, block):
    """The arithmetic works a block of words at a time: blocks of a few words (some all short,
    some with a long word, some with a word float() reads) give what one block gives."""
    whole = read_numbers(words)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(bulk_words, "_BLOCK", block)
        parts = read_numbers(words)
    assert (whole is None) == (parts is None)
    assert whole is None or (parts is not None and whole.tobytes() == parts.tobytes())


@pytest.mark.parametrize("word", [
    "0", "-0", "+0", "-0.0", "0.", ".0", "00012", "-00.0100", "123456789012345",
    "1234567.89012345", "-.123456789012345", "+12345678901234.", "9007199254740993",
    "0.30000000000000004", "4.9e-324", "2.4703282292062328e-324", "1e-400",
    "1.7976931348623157e308",
    "99999999", "-9999999.", "12345678", "1.2345678", "123456789", ".00000001", "1234567.8",
])
def test_the_lanes_at_their_edges(word):
    got = read_numbers([word, "1", word])
    want = float(word)
    if not np.isfinite(want):
        assert got is None
    else:
        assert got is not None and got.tobytes() == np.array([want, 1.0, want]).tobytes()


@pytest.mark.parametrize("word", ["1e999", "-1e400", "1.2.3", "--1", "1-2", "+", ".", "1e",
                                  "1_0", "1x"])
def test_the_lanes_refuse_what_float_refuses_or_overflows(word):
    assert read_numbers(["1", word]) is None


# --- long runs, read in pieces --------------------------------------------------------------------
@pytest.fixture
def tiny_pieces(monkeypatch):
    """Runs longer than a few statements read in pieces of a few statements, growing."""
    monkeypatch.setattr(bulk_runs, "_RUN_PROBE", 40)
    monkeypatch.setattr(bulk_runs, "_PIECE_FIRST", 90)
    monkeypatch.setattr(bulk_runs, "_PIECE_MAX", 400)
    monkeypatch.setattr(lexer, "_BULK_MIN_STATEMENTS", 2)


def test_a_long_run_is_read_in_pieces(tiny_pieces, monkeypatch):
    pieces = []
    real = bulk.read_piece
    monkeypatch.setattr(bulk_runs, "read_piece", lambda p: pieces.append(p) or real(p))
    text = BULK_SEED * 3 + "i (x);\n" + BULK_SEED.replace("p", "q")
    text = text.replace("c c 1;\n", "") + "def x;\nend;\nc c 1;\n"
    assert outcome(text, bulk=True) == outcome(text, bulk=False)
    assert len(pieces) > 5 and max(map(len, pieces)) > 300


@FAST
@given(text=mutants([BULK_SEED, BULK_SEED * 2 + "i (d);\n" + BULK_SEED.replace("p", "q")]))
def test_pieces_agree_on_mutants(tiny_pieces, text):
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


@pytest.mark.parametrize("joint", [";\n", "; ", ";\x1c", ";\xa0", ";\n;", ";{c}", "; v", ";\nv(",
                                   ";\nf;", ";f(", ";w\t(", "; x ", ";\n\n\n  c"])
def test_pieces_end_where_the_regex_ends_runs(tiny_pieces, joint):
    body = "".join(f"v p{k} {k} 0 0;\n" for k in range(30))
    text = body.replace(";\n", joint, 1).replace("p1 1", "p1 2").replace(";\n", joint, 7)
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


@FAST
@given(st.text("p_9x0123456789", min_size=0, max_size=3), st.integers(0, 10**8 - 1))
def test_name_numbers_read_a_names_number(prefix, number):
    """A name of at most 8 bytes that is a prefix and a number (of at most 8 digits) reads as
    the number; any other key reads as some number (only a guess, checked by the caller)."""
    name = f"{prefix}{number}".encode()
    keys = np.array([int.from_bytes(name[:8].ljust(8, b"\0"), "big")], dtype=np.uint64)
    got = int(bulk_words.name_numbers(keys, len(prefix))[0])
    if len(name) <= 8:
        assert got == number


def resolved(text: str, numbered: bool = True):
    """Every scope's vertices and face and wire arrays after resolution (or the error)."""
    saved = scope._NUMBERED, lexer._BULK_MIN_STATEMENTS
    try:
        scope._NUMBERED, lexer._BULK_MIN_STATEMENTS = numbered, 2
        compiled = CompiledScene(parse_text(text, "fuzz.ufo", search_path=[]))
    except UfoError as e:
        return "error", str(e)
    finally:
        scope._NUMBERED, lexer._BULK_MIN_STATEMENTS = saved
    return "ok", [(sc.coords.tobytes(),
                   [(g.loops.tolist(), g.contour_start.tolist(), g.face_start.tolist())
                    for g in (sc.faces, sc.wires)]) for sc in compiled.scopes()]


NUMBERED_NAMES = st.tuples(st.sampled_from(["p", "", "v_", "ab"]), st.integers(0, 10**6),
                           st.integers(1, 30))
FACE_NAMES = st.sampled_from(["p0", "p1", "p5", "p10", "p007", "p", "q3", "12", "v_3", "abc",
                              "outer", "p99999999", "p1x", "p01"])


@FAST
@given(NUMBERED_NAMES, st.lists(st.integers(0, 40), max_size=20),
       st.lists(st.lists(st.one_of(FACE_NAMES, st.integers(-40, 40)), min_size=1, max_size=4),
                min_size=1, max_size=12), st.booleans())
def test_numbered_names_resolve_as_searched_ones(names, renamed, faces, in_def):
    """Vertices named a prefix and consecutive numbers (p0, p1, …; some renamed, so not)
    looked up by their numbers: the same indices, errors and borrowed vertices as by search."""
    prefix, first, count = names
    verts = [f"{prefix}{first + k}" for k in range(count)]
    for k in renamed:
        if k < count:
            verts[k] = [f"{prefix}0{first + k}", f"{prefix}{first + k + 1}",
                        f"q{first + k}"][k % 3]  # (the first and last keep the numbers)

    def word(w: str | int) -> str:  # a name, vertex -w's name or the number w's name
        return w if isinstance(w, str) else verts[-w % count] if w < 0 else f"{prefix}{first + w}"

    face_lines = "".join("f (" + " ".join(map(word, ws)) + ");\n" for ws in faces)
    text = "".join(f"v {n} {k} 0 0;\n" for k, n in enumerate(verts)) + face_lines
    if in_def:
        text = "v outer 1 2 3;\ndef d;\n" + text + "end;\ni (d);\n"
    assert resolved(text) == resolved(text, numbered=False)
    ours, ordinary = resolved(text), outcome(text, bulk=False)
    assert ours[0] == ordinary[0] and (ours[0] == "ok" or ours == ordinary)


def test_names_numbered_in_order_are_found_by_number():
    text = "".join(f"v p{k + 3} {k} 0 0;\n" for k in range(12)) + "f (p3 p14 p9);\nf (p5 p4 p3);\n"
    kind, scopes = resolved(text)
    assert kind == "ok" and scopes == resolved(text, numbered=False)[1]
    assert scopes[0][1][0][0] == [0, 11, 6, 2, 1, 0]
    lexer._BULK_MIN_STATEMENTS, saved = 2, lexer._BULK_MIN_STATEMENTS
    try:
        sc = scope.declare(parse_text(text, "n.ufo", search_path=[]).block, None)
        renamed = scope.declare(parse_text(text.replace("v p7 ", "v p70 "), "n.ufo",
                                           search_path=[]).block, None)
    finally:
        lexer._BULK_MIN_STATEMENTS = saved
    assert sc.numbered is not None and sc.numbered[1:] == (1, 3)  # (the look-up by number)
    assert renamed.numbered is None and renamed.sorted_keys is not None
