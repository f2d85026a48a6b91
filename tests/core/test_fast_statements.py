"""The lexer's statement fast path (core/ufo/fast_statements.py: colours, lights, cameras,
instances, arrays, defs, mdef/move/mapply read one regex match each) gives exactly the model
and the located errors of the grammar (lark over ufo.lark and the parser's builder), over
generated statements of every kind, near-misses among them."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz import FAST, SMALL, TIMEOUT_S, deadline, mutants

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.errors import UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo import lexer
from bump_blender.core.ufo.parser import parse_text

try:
    from test_corpus import dump
except ImportError:  # pragma: no cover - another import mode
    from tests.core.test_corpus import dump

CUBE = "def cube;\nv a 0 0 0;\nv b 1 0 0;\nv c 0 1 0;\nf (a b c);\nend;\n"
SEED = CUBE + (
    "c red 1;\nc 0.5 240 1;\nc_rgb grey 0.5 0.5 0.5;\nc glass 1 0 1 0.25;\n"
    "l sun 0.8 1 1 1;\nl 0.2;\nl lamp 1 0 2 0 5 red;\n"
    "cam -ep 0 14 17 -vc 0 0 0.5 -ud 0 1 0 -va 45;\ncam eye -og;\n"
    "i o1 (cube red -tx 1 -ry 30);\ni o2 (cube -sa 2);\na row (cube -tx 1) 5 -ty 2;\n"
    "a (cube) 0;\ndef empty; end;\ndef inner;\n  i (cube -tz 1);\n  c blue 1 240 1;\n"
    "  def deeper; i (cube); end;\nend;\ni (inner);\n"
    "(mdef spin 0 1 (linear -ry (0 -90) (1 90)))\n"
    "(mdef two 0 2 (spin 0 1 3) (cspline -ta (0 0 0 0) (1 1 2 3) (2 0 0 0)) (disappear 1 1))\n"
    "(mapply o1 (spin 0 1));\n(mapply row (two 0 2) (appear 0 1))\n"
    "(move o2 0 4 (linear -tx (0 0) (4 3)))\n(move o2 (disappear 0 1))\n"
    "(move -ep 0 1 (step -tx (0 1)))\n(move o1 0 2 (bspline -mx (0) (1) (2)))\n"
)
TIGHT = Limits(max_array_count=50, max_copies=5_000, max_faces=50_000, max_nesting=4,
               max_motion_depth=8, max_repetitions=20, max_keys=12, max_text_bytes=1 << 20)


def outcome(text: str, fast: bool, limits: Limits = SMALL) -> tuple[str, object]:
    """What parsing and compiling ``text`` gives, with the fast path on or off."""
    saved = lexer._STATEMENT_FAST_PATH
    lexer._STATEMENT_FAST_PATH = fast
    try:
        with deadline(TIMEOUT_S):
            scene = parse_text(text, "fast.ufo", search_path=[], limits=limits)
            CompiledScene(scene, limits=limits)
            return "ok", dump(scene.block, positions=True)
    except UfoError as e:
        return "error", str(e)
    finally:
        lexer._STATEMENT_FAST_PATH = saved


def agree(text: str, limits: Limits = SMALL) -> tuple[str, object]:
    fast = outcome(text, True, limits)
    assert fast == outcome(text, False, limits)
    return fast


def test_the_seed_takes_the_fast_path_and_agrees(monkeypatch):
    calls: list[int] = []
    real = lexer._Scanner.statements

    def counted(self, pos):
        end = real(self, pos)
        calls.append(end and end - pos)
        return end

    monkeypatch.setattr(lexer._Scanner, "statements", counted)
    got = agree(SEED)
    assert got[0] == "ok"
    assert max(calls) > len(SEED) // 2  # most of it in one run


@pytest.mark.parametrize("statement", [
    "c;", "c red;", "c red 1 2 3 4 5;", "c red 1e999;", "c red 1 x;", "c 1 red;", "cx 1;",
    "c_rgb 1 2 3;", "c_rgb g 1 2;", "c_rgb g 1 2 3 4;", "c{x} red 1;", "c red 1.2.3;",
    "l;", "l 1 2;", "l sun 1 2 3 4 5 6;", "l 1 red blue;", "l 1e999;", "l sun 1 2 3 4 nocolour;",
    "cam -qq 1;", "cam -ep 1 2;", "cam -va 30 40;", "cam -og 1;", "cam -ep 1 2 1e999;", "camx;",
    "a (cube) 2.5;", "a (cube) -1;", "a (cube) 51;", "a (cube) 3 -qq;", "a (cube);",
    "a (cube -tv 0 0 0 1) 2;", "a n1 n2 (cube) 2;", "i (cube -ra 1 2);", "i (nothing);",
    "def;", "def d", "def d; c x 1;", "end;", "def d; end", "def d; end; end;",
    "def a1; def a2; def a3; def a4; end; end; end; end;",
    "def b1; def b2; def b3; def b4; def b5; end; end; end; end; end;",
    "(mdef m 0 -1)", "(mdef m 0)", "(mdef m)", "(mdef -tx 0 1)", "(mdef m 0 1 (linear -tx))",
    "(mdef m 0 1 (linear -tx (0 1) (1 2 3)))", "(mdef m 0 1 (linear -qq (0 1)))",
    "(mdef m 0 1 (wobbly -tx (0 1)))", "(mdef m 0 1 (linear -tx (1 0) (0 1)))",
    "(mdef m 0 1 (linear -ta (0 1)))", "(mdef m 0 1 (spin 0 -1))", "(mdef m 0 1 (spin 0 1 0))",
    "(mdef m 0 1 (spin 0 1 2.5))", "(mdef m 0 1 (spin 0 1 21))", "(mdef m 0 1 (spin 0))",
    "(mdef m 0 1 (linear -tx (0 1e999)))", "(mdef m 0 1 {c} (linear -tx (0 1)))",
    "(mapply o1)", "(mapply o1 0 1 (spin 0 1))", "(mapply o1 (linear -tx (0 1)))",
    "(mapply nobody (spin 0 1))", "(mapply -ep (spin 0 1))", "(mapply -qq (spin 0 1))",
    "(move o1 0 (spin 0 1))", "(move o1 0 -2 (spin 0 1))", "(move o1)", "(move o1 0 1 2)",
    "(move o1 0 1 (linear -tx (0 1)) (linear -ty (0 1) (1 2) (3 4) (5 6) (7 8) (9 9)))",
    "(move o1 0 1 (linear -tx (0 1) (1 2) (2 3) (3 4) (4 5) (5 6) (6 7)))", "(movex o1)",
    "( move o1 0 1 )", "(mdef\tm\n0 1\n  (linear -tx ( 0 1 ) (1  2)))", "(mapply o1 (spin 0 1)) x",
])
def test_near_misses_agree(statement):
    text = SEED + statement + "\ni (cube -tz 5);\nc last 1;\n"
    agree(text)
    agree(text, TIGHT)


WORDS = ["c", "c_rgb", "l", "cam", "i", "a", "def", "end", "d1", "cube", "red", "sun", "o1",
         "spin", "linear", "cspline", "mdef", "move", "mapply", "appear", "-tx", "-ra", "-mx",
         "-ep", "-va", "-og", "-qq", "0", "1", "-2.5", ".5", "1e3", "2", "3", "(", ")", ";",
         "{c}", "1e999", "x-"]


@st.composite
def statement_texts(draw) -> str:
    """Statements of every kind, each built from a sampled form and sampled words, among them
    words that make it wrong."""
    name = st.sampled_from(["o1", "sun", "red", "n_2", "x:y", "#h", "cube"])
    num = st.sampled_from(["0", "1", "0.5", "-2", "3e1", "90", "+4", ".25", "7", "20"])
    flag = st.sampled_from(["-tx", "-ry", "-sa", "-ta", "-mx", "-ra", "-M3"])
    cflag = st.sampled_from(["-ep", "-vc", "-va", "-og", "-fs"])
    gap = st.sampled_from([" ", "  ", "\n", "\t"])

    def nums(lo: int, hi: int) -> str:
        return " ".join(draw(st.lists(num, min_size=lo, max_size=hi)))

    def tforms(flags: st.SearchStrategy[str]) -> str:
        return " ".join(f"{draw(flags)} {nums(0, 3)}"
                        for _ in range(draw(st.integers(0, 3))))

    def keys() -> str:
        return " ".join(f"({nums(1, 3)})" for _ in range(draw(st.integers(0, 4))))

    def component() -> str:
        if draw(st.booleans()):
            style = draw(st.sampled_from(["linear", "step", "cspline", "bspline", "wavy"]))
            return f"({style} {draw(flag)} {keys()})"
        return f"({draw(st.sampled_from(['spin', 'appear', 'disappear', 'gone']))} {nums(1, 4)})"

    forms = [
        lambda: f"c {draw(name)} {nums(0, 5)};", lambda: f"c_rgb {draw(name)} {nums(2, 4)};",
        lambda: f"l {draw(name)} {nums(0, 6)}{' red' if draw(st.booleans()) else ''};",
        lambda: f"cam {tforms(cflag)};", lambda: f"i {draw(name)} (cube {tforms(flag)});",
        lambda: f"a (cube {tforms(flag)}) {draw(num)} {tforms(flag)};",
        lambda: f"def {draw(name)};", lambda: "end;",
        lambda: f"(mdef {draw(name)} {nums(1, 3)} {component()} {component()})",
        lambda: f"(move {draw(name)} {nums(0, 2)} {component()})",
        lambda: f"(mapply {draw(name)} {component()} {component()})",
        lambda: draw(st.sampled_from(WORDS)),
    ]
    out = [forms[draw(st.integers(0, len(forms) - 1))]() for _ in range(draw(st.integers(1, 12)))]
    return CUBE + "i o1 (cube);\n(mdef spin 0 1 (linear -ry (0 0) (1 9)))\n" + "".join(
        s + draw(gap) for s in out)


@FAST
@given(text=statement_texts())
def test_generated_statements_agree(text):
    agree(text)
    agree(text, TIGHT)


@FAST
@given(text=mutants([SEED]))
def test_mutants_of_the_seed_agree(text):
    agree(text)


@FAST
@given(st.lists(st.sampled_from([*WORDS, " ", "\n"]), max_size=40))
def test_soups_agree(words):
    agree(CUBE + "".join(w if w.isspace() else w + " " for w in words))


def test_defs_in_defs_are_not_read_again_per_level(monkeypatch):
    """A run that stops inside defs it opened (a statement it does not read, at the end) is
    not read again from each def inside: every colour is read at most twice, whatever the
    depth (it was once per level)."""
    from bump_blender.core.ufo import fast_statements

    reads = []
    real = fast_statements.StatementReader.color
    monkeypatch.setattr(fast_statements.StatementReader, "color",
                        lambda self, pos: reads.append(pos) or real(self, pos))
    monkeypatch.setitem(fast_statements._READERS, "c", fast_statements.StatementReader.color)
    depth, n = 20, 50
    text = ("".join(f"def d{k};\n" for k in range(depth)) + "c red 1;\n" * n
            + "{ not read here } c blue 1;\n" + "end;\n" * depth)
    assert agree(text, Limits())[0] == "ok"
    reads.clear()
    outcome(text, True, Limits())
    assert n <= len(reads) <= 2 * n + 2
