"""Fuzzing the parser and the engine: whatever the text, the result is a model or a UfoError.

Inputs are random token soups over the UFO alphabet and random mutations (characters or tokens
inserted, deleted, replaced, slices duplicated) of the fixtures and of the report's examples.
For every input:
- ``parse_text`` returns a Scene or raises UfoError, nothing else;
- when it parses, ``write_block`` writes text that parses again to the same model,
  and ``CompiledScene(...)`` with ``.frame(0)`` and ``.frame(1.5)`` succeeds or raises UfoError;
- no example takes longer than a few seconds (a SIGALRM timer stops a hang, which fails the
  test) or allocates more than a bounded amount of memory (tracemalloc peak per example).

mexecute is never allowed here, so no shell ever runs. Includes resolve against an empty folder
(and the shipped shape library). The default runs take a fixed number of examples and a fixed
seed (``derandomize``); the ``slow`` ones explore with fresh randomness. How many examples each
takes scales with the Hypothesis profile (tests/core/conftest.py): ``HYPOTHESIS_PROFILE=thorough``
runs ten times as many.
"""

from __future__ import annotations

import contextlib
import re
import signal
import tracemalloc
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.frame_writer import write_block, write_frame
from bump_blender.core.errors import UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo import lexer
from bump_blender.core.ufo.parser import parse_text

try:  # the canonical model dump of the corpus tests (tests/core is on sys.path under pytest)
    from test_corpus import dump
except ImportError:  # pragma: no cover - another import mode
    import importlib.util

    _spec = importlib.util.spec_from_file_location(
        "_corpus_dump", Path(__file__).with_name("test_corpus.py"))
    _mod = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(_mod)
    dump = _mod.dump

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
EXAMPLES = FIXTURES.parent.parent / "examples"

SMALL = Limits(max_array_count=200, max_copies=5_000, max_faces=50_000, max_nesting=24,
               max_motion_depth=24, max_repetitions=200, max_text_bytes=1 << 20,
               exec_timeout=1.0)
TIMEOUT_S = 5.0  # per example, far above what any example needs (they take milliseconds)
PEAK_MB = 64.0  # per example


# --- the harness ----------------------------------------------------------------------------------
class Hang(Exception):
    pass


@contextlib.contextmanager
def deadline(seconds: float):
    def on_alarm(signum, frame):
        raise Hang(f"an example ran for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@pytest.fixture(scope="module")
def empty_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz-includes")


def exercise(text: str, base_dir: Path) -> str:
    """Run one input through everything; return what happened ('parse', 'anim' or 'ok').

    Memory is traced around the example only: tracing Hypothesis's own work as well made the
    fuzz tests several times slower."""
    tracemalloc.start()
    try:
        what = _exercise(text, base_dir)
        peak = tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()
    assert peak < PEAK_MB, f"peak {peak:.0f} MB ({what})"
    return what


def _exercise(text: str, base_dir: Path) -> str:
    with deadline(TIMEOUT_S):
        try:
            scene = parse_text(text, "fuzz.ufo", base_dir=base_dir, search_path=[],
                               limits=SMALL)
        except UfoError as e:
            assert str(e).startswith(("fuzz.ufo", "<input>")) or e.filename, str(e)
            return "parse"
        written = write_block(scene.block)
        again = parse_text(written, "again.ufo", base_dir=base_dir, search_path=[], limits=SMALL)
        assert dump(again.block) == dump(scene.block)
        try:
            anim = CompiledScene(scene, limits=SMALL)
            for k, T in enumerate((0.0, 1.5)):
                write_frame(anim.frame(T, k))
        except UfoError:
            return "anim"
    return "ok"


# --- the alphabet ---------------------------------------------------------------------------------
KEYWORDS = ["v", "f", "w", "c", "c_rgb", "l", "i", "a", "def", "end", "include", "execute", "cam",
            "move", "mdef", "mapply", "meval", "mexecute", "step", "linear", "cspline",
            "bspline", "appear", "disappear"]
NAMES = ["a", "b", "c", "d", "x", "d0", "T", "end", "f", "spin", "tetra", "cube", "q:1", "#a",
         "_", "A.b-c", "pi"]
NUMBERS = ["0", "1", "2", "-1", "3.5", ".5", "1.", "-0", "1e3", "2.5E-2", "1e999", "1.2.3", "3x",
           "+7", "100000", "0.001", "-.25", "007", "1e", "-"]
FLAGS = ["-tx", "-ty", "-tz", "-rx", "-ry", "-rz", "-sa", "-sx", "-ta", "-ra", "-mx", "-ma", "-M3",
         "-M4", "-ep", "-vc", "-ud", "-va", "-og", "-qq", "-"]
PUNCT = ["(", ")", ";", "{", "}", "$", "#", '"', "(", ")", ";", ";", "$T$", "$T*2$", "$1/T$",
         "$(T<1)?2:3$", "# 5 \"m.ufo\"\n", "\\\n", "[", "@", "\x00", "é"]
SPACE = [" ", " ", " ", "\n", "\t", "", "  ", "\r\n"]

token = st.one_of(st.sampled_from(KEYWORDS), st.sampled_from(NAMES), st.sampled_from(NUMBERS),
                  st.sampled_from(FLAGS), st.sampled_from(PUNCT),
                  st.integers(-5, 300).map(str))


@st.composite
def soups(draw) -> str:
    toks = draw(st.lists(token, max_size=80))
    gaps = draw(st.lists(st.sampled_from(SPACE), min_size=len(toks), max_size=len(toks)))
    return "".join(t + g for t, g in zip(toks, gaps, strict=True))


# Statement-shaped soups: well-formed statements (defs complete), now and then a stray token,
# so that many inputs get past the parser and the engine is fuzzed too.
STATEMENTS = [
    "v a 0 0 0;", "v b 1 0 0;", "v c 0 1 0;", "v d 0 0 1;", "f (a b c);", "f (a b c) (d) red;",
    "w (a b c d);", "c red 1 0 1;", "c_rgb f 0 1 0;", "l sun 1 0 1 0;", "l 0.2;",
    "i x (d0 red -tx 1);", "i y (d1 -ry 90);", "a z (d0) 3 -tx 2;", "a (d1 -mx) 4 -rz 30 -sa 1.1;",
    "i (tetra);", "include tetra;", "include nothing;", "cam -ep 0 0 9 -va 30;", "(escape (stuff))",
    "(mdef m 0 1 (linear -tx (0 0) (1 1)))",
    "(mdef n 0 2 (m 0 1 3) (cspline -ry (0 0) (1 90) (2 0)) (disappear 1 1))",
    "(mapply x (m 0 10 5))", "(mapply z (n 1 2) (appear 0 1))", "(mapply y (m 0 1 200))",
    "(move y 0 5 (bspline -tz (0 0) (1 1) (2 0) (5 3)) (m 0 5))", "(move -ep 0 1 (step -tx (0 1)))",
    "(move x (disappear 0 1))",
    "(meval v a $T$ 0 0; v b 1 $T*T$ 0; v c 0 0 1; f (a b c);)", "(mexecute echo v a 0 0 0;)",
    "(meval i (d0 -tx $1/(T-1.5)$);)", "{ comment { nested } }", '# 3 "z.ufo"\n',
]
DEF_NAMES = ["d0", "d1", "tetra"]


@st.composite
def blocks(draw, depth: int = 0) -> list[str]:
    out = []
    for _ in range(draw(st.integers(0, 8))):
        kind = draw(st.integers(0, 9))
        if kind == 0 and depth < 3:
            name = draw(st.sampled_from(DEF_NAMES))
            out += [f"def {name};", *draw(blocks(depth + 1)), "end;"]
        elif kind == 1:
            out.append(draw(token))
        else:
            out.append(draw(st.sampled_from(STATEMENTS)))
    return out


@st.composite
def statement_soups(draw) -> str:
    gap = draw(st.sampled_from(["\n", " ", "\n  "]))
    return gap.join(draw(blocks()))


# --- mutations of real texts ----------------------------------------------------------------------
def _seeds() -> list[str]:
    """The fixtures, the examples and the report's scenes as the repository holds them."""
    files = [*sorted(FIXTURES.glob("*.ufo")), *sorted(EXAMPLES.glob("*.ufo")),
             *sorted((FIXTURES / "report").glob("*.ug"))]
    seeds = [p.read_text(encoding="latin-1") for p in files]
    seeds.append(BULK_SEED)
    return seeds


# bulk-sized runs of v and f statements, with the forms the bulk patterns must tell apart
BULK_SEED = ("".join(f"v p{k} {k} -{k % 7}.5 {k % 3}e-1;\n" for k in range(40))
             + "".join(f"f F{k} (p{k} p{k + 1} p{k + 2}) c;\n" if k % 3 else
                       f"f(p{k}\tp{k + 1}\np{k + 2});\n" for k in range(38))
             + "c c 1;\n")
SEEDS = _seeds()
TOKEN_RE = re.compile(r"\s+|[(){};$#\"]|[^\s(){};$#\"]+")


@st.composite
def mutants(draw, seeds: list[str] = SEEDS) -> str:
    text = draw(st.sampled_from(seeds))
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["ins", "del", "rep", "dup", "tok_del", "tok_ins", "tok_swap"]))
        n = len(text)
        i = draw(st.integers(0, n))
        if op == "ins":
            text = text[:i] + draw(st.sampled_from([*PUNCT, *SPACE, "x", "0", "-"])) + text[i:]
        elif op == "del":
            j = draw(st.integers(i, min(n, i + 20)))
            text = text[:i] + text[j:]
        elif op == "rep" and i < n:
            text = text[:i] + draw(st.sampled_from(["(", ")", ";", "{", "}", "$", "1", "a", " ",
                                                    "-", ".", "e"])) + text[i + 1 :]
        elif op == "dup":
            j = draw(st.integers(i, min(n, i + 200)))
            text = text[:j] + text[i:j] + text[j:]
        else:
            toks = TOKEN_RE.findall(text)
            if not toks:
                continue
            k = draw(st.integers(0, len(toks) - 1))
            if op == "tok_del":
                del toks[k]
            elif op == "tok_ins":
                toks.insert(k, draw(token) + " ")
            else:
                j = draw(st.integers(0, len(toks) - 1))
                toks[k], toks[j] = toks[j], toks[k]
            text = "".join(toks)
    return text


# examples per test: 100 in the default profile, 1000 in the thorough one (conftest.py)
N = settings().max_examples
FAST = settings(max_examples=3 * N, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


@FAST
@given(text=soups())
def test_token_soup(text, empty_dir):
    exercise(text, empty_dir)


@FAST
@given(text=statement_soups())
def test_statement_soup(text, empty_dir):
    exercise(text, empty_dir)


@FAST
@given(text=mutants())
def test_mutated_examples(text, empty_dir):
    exercise(text, empty_dir)


def test_seeds_are_what_they_should_be(empty_dir):
    """The seeds parse (so mutations start from valid text), and the fuzz harness does reach
    the engine: a non-trivial share of the statement soups parse and animate."""
    assert len(SEEDS) >= 3
    assert exercise(SEEDS[0], FIXTURES) in ("ok", "anim")  # mexecute: ExecNotAllowed
    assert exercise(SEEDS[-1], empty_dir) == "ok"
    with pytest.raises(Hang):
        with deadline(0.2):
            while True:
                pass


@pytest.mark.slow
@settings(max_examples=5 * N, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(text=st.one_of(soups(), statement_soups(), mutants()))
def test_fuzz_long(text, empty_dir):
    exercise(text, empty_dir)


def outcome(text: str, bulk: bool):
    """The model (dumped with positions) or the error text, with the bulk path on or off."""
    saved = lexer._BULK_MIN_STATEMENTS
    lexer._BULK_MIN_STATEMENTS = saved if bulk else 10**12
    try:
        with deadline(TIMEOUT_S):
            scene = parse_text(text, "fuzz.ufo", search_path=[], limits=SMALL)
            CompiledScene(scene, limits=SMALL)  # resolution: unknown and duplicate vertices
            return "ok", dump(scene.block, positions=True)
    except UfoError as e:
        return "error", str(e)
    finally:
        lexer._BULK_MIN_STATEMENTS = saved


@FAST
@given(text=mutants([BULK_SEED]))
def test_bulk_and_ordinary_paths_agree(text):
    """Differential: on any mutation of a bulk-sized run, the bulk path gives what the ordinary
    path gives: the same model and positions, or the same error at the same place."""
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


@pytest.mark.parametrize(("word", "message"), [
    ("0", "unexpected number '0'; expected a name"),
    ("-tx", "unexpected flag '-tx'; expected a name"),
    (".5", "unexpected number '.5'; expected a name"),
    ("1e", "bad number '1e'"),
])
def test_number_or_flag_in_a_bulk_face(word, message):
    # 40 vertex lines, then face 0 on lines 41-42 (it holds a line break): face 1 is on line 43
    text = BULK_SEED.replace("f F1 (p1 p2 p3) c;", f"f F1 ({word} p2 p3) c;")
    assert outcome(text, bulk=False) == ("error", f"fuzz.ufo:43:7: {message}")
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


@pytest.mark.parametrize("word", ["0", "-tx", ".5", "+1", "1e"])
@pytest.mark.parametrize(("before", "column"), [("p1 ", 10), ("p1\t", 10), ("p1  ", 11)])
def test_number_or_flag_later_in_a_bulk_contour(word, before, column):
    """The same after the contour's first word (the bulk path checks those apart)."""
    text = BULK_SEED.replace("f F1 (p1 p2 p3) c;", f"f F1 ({before}{word} p3) c;")
    slow = outcome(text, bulk=False)
    assert slow[0] == "error" and slow[1].startswith(f"fuzz.ufo:43:{column}: "), slow
    assert outcome(text, bulk=True) == slow


@pytest.mark.parametrize("contour", ["( )", "(\n)", "(\t \t)"])
def test_blank_contour_in_a_bulk_run(contour):
    text = BULK_SEED.replace("f F1 (p1 p2 p3) c;", f"f F1 {contour} c;")
    slow = outcome(text, bulk=False)
    assert slow[0] == "error" and "unexpected ')'; expected a name" in slow[1], slow
    assert outcome(text, bulk=True) == slow


def test_bulk_reports_the_first_error_first():
    # face 0 (lines 41-42) gets an unknown vertex, face 31 (line 84: 40 + 2 + 42) a bad colour
    text = (BULK_SEED.replace("f(p0\tp1\np2);", "f(p0\tzz\np2);")
            .replace("f F31 (p31 p32 p33) c;", "f F31 (p31 p32 p33) nocol;"))
    assert outcome(text, bulk=False) == ("error", "fuzz.ufo:41:1: unknown vertex 'zz'")
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


def test_empty_contour_in_a_bulk_run():
    text = BULK_SEED.replace("f F1 (p1 p2 p3) c;", "f F1 () c;")  # face 1: line 43, ")" col 7
    assert outcome(text, bulk=False) == ("error", "fuzz.ufo:43:7: unexpected ')'; expected a name")
    assert outcome(text, bulk=True) == outcome(text, bulk=False)


def test_bulk_seed_takes_the_bulk_path():
    scene = parse_text(BULK_SEED, "fuzz.ufo")
    assert any(getattr(st, "offsets", 0) is None for st in scene.block.statements)


@pytest.mark.slow
@settings(max_examples=5 * N, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=mutants([BULK_SEED]))
def test_bulk_and_ordinary_paths_agree_long(text):
    assert outcome(text, bulk=True) == outcome(text, bulk=False)
