"""Every error class: its message, file, line and column, exactly (``str(e)`` is
``file:line:col: message``), hostile sizes stopped at stated limits, and the ``bump`` command's
behaviour on errors.

Line and column numbers are worked out by hand from the texts written here; a comment gives the
count where it is not obvious.
"""

from __future__ import annotations

import subprocess
import sys
import tracemalloc
from dataclasses import fields
from pathlib import Path

import pytest

from bump_blender.cli import bump
from bump_blender.core.engine.compiled_scene import CompiledScene, ExecNotAllowed
from bump_blender.core.errors import LimitError, UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo import model as m
from bump_blender.core.ufo.parser import parse_file, parse_text

REPO = Path(__file__).resolve().parents[2]

# def d0: one triangle (lines 1-4)
TRI = "def d0;\n  v a 0 0 0; v b 1 0 0; v c 0 1 0;\n  f (a b c);\nend;\n"
# a def d (lines 1-3)
D = "def d;\n  v a 0 0 0;\nend;\n"
# 20 vertices v0…v19, one per line (lines 1-20): long enough for the bulk path
VS = "".join(f"v v{k} {k} 0 0;\n" for k in range(20))


def run(text: str, T: float | None = 0.0, frame: int | None = None, *,
        limits: Limits | None = None, filename: str = "x.ufo", **kw) -> CompiledScene:
    kw_limits = {"limits": limits} if limits is not None else {}
    scene = parse_text(text, filename, **kw_limits)
    anim = CompiledScene(scene, **kw_limits, **kw)
    if T is not None:
        anim.frame(T, frame)
    return anim


def error(text: str, T: float | None = 0.0, frame: int | None = None, *,
          kind: type[UfoError] = UfoError, **kw) -> UfoError:
    with pytest.raises(UfoError) as info:
        run(text, T, frame, **kw)
    assert isinstance(info.value, kind), f"{type(info.value).__name__}: {info.value}"
    return info.value


def check(text: str, expected: str, **kw) -> UfoError:
    e = error(text, **kw)
    assert str(e) == expected
    assert e.filename is not None and e.line is not None and e.column is not None
    return e


# --- syntax -------------------------------------------------------------------------------------
def test_missing_semicolon():
    check("v a 0 0 0\nv b 1 0 0;", "x.ufo:2:1: unexpected name 'v'; expected ';'")


def test_missing_semicolon_in_a_bulk_sized_run():
    text = VS.replace("v v6 6 0 0;", "v v6 6 0 0")  # line 7 ends without ';'
    check(text, "x.ufo:8:1: unexpected name 'v'; expected ';'")


def test_stray_close_paren():
    check("v a 0 0 0; )\nv b 1 0 0;",
          "x.ufo:1:12: unexpected ')'; expected '(' or 'end' or a statement or end of file")


@pytest.mark.parametrize(("text", "expected"), [
    ("v a 0 0 0;\n  foo 1 2;", "x.ufo:2:3: unknown statement 'foo'"),
    ("def d;\n  vv a 0 0 0;\nend;", "x.ufo:2:3: unknown statement 'vv'"),
    ("V a 0 0 0;", "x.ufo:1:1: unknown statement 'V'"),  # keywords are lower case
])
def test_unknown_statement_word(text, expected):
    check(text, expected)


@pytest.mark.parametrize(("text", "expected"), [
    ("v a 0 0;", "x.ufo:1:8: unexpected ';'; expected a number"),
    ("v 1 0 0 0;", "x.ufo:1:3: unexpected number '1'; expected a name"),
    ("v a 0 0 0 0;", "x.ufo:1:11: unexpected number '0'; expected ';'"),
    ("v a b 0 0;", "x.ufo:1:5: unexpected name 'b'; expected a number"),
    ("c_rgb x 1 2;", "x.ufo:1:12: unexpected ';'; expected a number"),
    ("i (d -tx 1;", "x.ufo:1:11: unexpected ';'; expected ')' or a transformation flag"),
    ("end;", "x.ufo:1:1: 'end' without 'def'"),
    ("def d;\n  v a 0 0 0;\n", "x.ufo:3:1: unexpected end of file; expected '(' or 'end' or "
                               "a statement"),
    ("include;", "x.ufo:1:8: expected a file name"),
    ('include "abc;\n', "x.ufo:1:9: file name '\"' is never closed"),
    ("v a $T$ 0 0;", "x.ufo:1:5: '$…$' fields are only evaluated inside meval or mexecute"),
])
def test_other_syntax_errors(text, expected):
    check(text, expected)


# --- names ----------------------------------------------------------------------------------------
def test_unknown_vertex_in_a_bulk_run():
    faces = [f"f (v{k} v{k + 1} v{k + 2});\n" for k in range(17)]
    faces[7] = "f (v7 zz v9);\n"  # line 20 + 8 = 28
    text = VS + "".join(faces)
    scene = parse_text(text, "x.ufo")
    assert all(st.offsets is None for st in scene.block.statements)  # it is the bulk path
    check(text, "x.ufo:28:1: unknown vertex 'zz'")


def test_unknown_vertex_in_an_ordinary_face():
    # a face with a hole is never read by the bulk path
    check("v a 0 0 0; v b 1 0 0;\n  f (a b) (a zz);", "x.ufo:2:3: unknown vertex 'zz'")


@pytest.mark.parametrize(("text", "expected"), [
    ("v a 0 0 0;\nf (a a a) nocol;", "x.ufo:2:1: unknown colour 'nocol'"),
    (D + "i (d nocol);", "x.ufo:4:1: unknown colour 'nocol'"),
    ("l sun 1 0 0 1 nocol;", "x.ufo:1:1: unknown colour 'nocol'"),
])
def test_unknown_colour(text, expected):
    check(text, expected)


def test_unknown_colour_in_a_bulk_run():
    faces = [f"f (v{k} v{k + 1} v{k + 2}) c{k};\n" for k in range(17)]
    text = "".join(f"c_rgb c{k} 1 1 1;\n" for k in range(17) if k != 11) + VS + "".join(faces)
    # 16 colour lines, 20 vertex lines, then face k=11 on line 16 + 20 + 12 = 48
    check(text, "x.ufo:48:1: unknown colour 'c11'")


def test_unknown_def():
    check("v a 0 0 0;\ni x (nodef -tx 1);", "x.ufo:2:1: unknown def 'nodef'")


def test_unknown_motion():
    check(D + "i x (d);\n(mapply x (nomo 0 1))", "x.ufo:5:11: unknown motion 'nomo'")


def test_unknown_nested_motion():
    check(D + "i x (d);\n(mdef m 0 1\n  (linear -tx (0 0))\n  (nomo 0 1))\n(mapply x (m 0 1))",
          "x.ufo:7:3: unknown motion 'nomo'")


@pytest.mark.parametrize(("text", "expected"), [
    (D + "i x (d);\n(move y 0 1 (linear -tx (0 0) (1 1)))",
     "x.ufo:5:1: no instance or array named 'y' in the file"),
    (D + "i x (d);\n(mdef m 0 1 (linear -tx (0 0)))\n  (mapply y (m 0 1))",
     "x.ufo:6:3: no instance or array named 'y' in the file"),
    (D + "def e;\n  i (d);\n  (mapply x (m 0 1))\nend;\ni x (d);\n"
     "(mdef m 0 1 (linear -tx (0 0)))",
     "x.ufo:6:3: no instance or array named 'x' in def 'e'"),  # x is outside e
    (D + "i x (d);\n(move -zz 0 1 (linear -tx (0 0)))",
     "x.ufo:5:1: '-zz' is not a camera parameter that can move "
     "(-ep, -vc, -ud, -va, -fs, -fl, -cl)"),
])
def test_unknown_move_or_mapply_target(text, expected):
    check(text, expected)


def test_def_instances_itself_directly():
    check("def d;\n  v a 0 0 0;\n  i (d -tx 1);\nend;\ni (d);",
          "x.ufo:3:3: def 'd' instances itself: d -> d")


def test_def_instances_itself_indirectly():
    check("def a;\n  i (b);\nend;\ndef b;\n  i (a);\nend;\ni (a);",
          "x.ufo:5:3: def 'a' instances itself: a -> b -> a")


def test_def_instances_itself_through_three():
    check("def a;\n  i (b);\nend;\ndef b;\n  a (c) 3;\nend;\ndef c;\n  i (a);\nend;\n",
          "x.ufo:8:3: def 'a' instances itself: a -> b -> c -> a", T=None)


@pytest.mark.parametrize(("text", "expected"), [
    (D + "def d;\nend;", "x.ufo:4:1: def 'd' is defined twice (first at line 1)"),
    ("(mdef m 0 1 (linear -tx (0 0)))\n(mdef m 0 1 (linear -tx (0 0)))",
     "x.ufo:2:1: motion 'm' is defined twice"),
    ("(mdef appear 0 1 (linear -tx (0 0)))",
     "x.ufo:1:1: 'appear' is a pseudo-motion and cannot be redefined"),
    (D + "i x (d);\n(mdef m 0 1 (n 0 1))\n(mdef n 0 1 (m 0 1))\n(mapply x (m 0 1))",
     "x.ufo:5:1: motion 'm' uses itself: m -> n -> m"),
])
def test_defined_twice_and_motion_cycles(text, expected):
    check(text, expected)


def test_duplicate_vertex_ordinary():
    check("v a 0 0 0;\n  v a 1 0 0;", "x.ufo:2:3: vertex 'a' is defined twice (first at line 1)")


def test_duplicate_vertex_in_bulk_runs():
    second = VS.replace("v v0 ", "v w0 ").replace("v v1 ", "v w1 ")
    # second run: lines 21…40; its third line (v2) is the first repeated name
    check(VS + second, "x.ufo:23:1: vertex 'v2' is defined twice (first at line 3)")


def test_duplicate_vertex_across_a_line_marker():
    check('# 7 "other.ug"\nv a 0 0 0;\nv a 1 0 0;',
          "other.ug:8:1: vertex 'a' is defined twice (first at line 7)")


# --- includes -------------------------------------------------------------------------------------
def test_include_cycle(tmp_path):
    (tmp_path / "a.ufo").write_text("v a 0 0 0;\ninclude b;\n")
    (tmp_path / "b.ufo").write_text("v b 0 0 0;\n\n  include a.ufo;\n")
    with pytest.raises(UfoError) as info:
        parse_file(tmp_path / "a.ufo")
    assert str(info.value) == (f"{tmp_path / 'b.ufo'}:3:3: include cycle: "
                               "a.ufo -> b.ufo -> a.ufo")


def test_include_itself(tmp_path):
    (tmp_path / "a.ufo").write_text("{ me }\ninclude a;\n")
    with pytest.raises(UfoError) as info:
        parse_file(tmp_path / "a.ufo")
    assert str(info.value) == f"{tmp_path / 'a.ufo'}:2:1: include cycle: a.ufo -> a.ufo"


def test_include_not_found(tmp_path):
    (tmp_path / "a.ufo").write_text("v a 0 0 0;\n  include nope;\n")
    with pytest.raises(UfoError) as info:
        parse_file(tmp_path / "a.ufo", search_path=[])
    assert str(info.value) == (f"{tmp_path / 'a.ufo'}:2:11: include 'nope' not found (searched "
                               f"{tmp_path}, BUMP_PATH and the shape library)")


def test_error_inside_an_included_file_names_that_file(tmp_path):
    (tmp_path / "a.ufo").write_text("v a 0 0 0;\ninclude b;\n")
    (tmp_path / "b.ufo").write_text("v b 0 0 0;\nv c 0 0;\n")
    with pytest.raises(UfoError) as info:
        parse_file(tmp_path / "a.ufo")
    assert str(info.value) == f"{tmp_path / 'b.ufo'}:2:8: unexpected ';'; expected a number"


def test_includes_nested_too_deep(tmp_path):
    for k in range(12):
        (tmp_path / f"i{k}.ufo").write_text(f"v p{k} 0 0 0;\ninclude i{k + 1};\n")
    (tmp_path / "i12.ufo").write_text("v last 0 0 0;\n")
    with pytest.raises(LimitError) as info:
        parse_file(tmp_path / "i0.ufo", limits=Limits(max_nesting=8))
    assert "includes nested more than 8 deep (max_nesting)" in str(info.value)
    assert info.value.line == 2 and info.value.column == 1
    scene = parse_file(tmp_path / "i0.ufo", limits=Limits(max_nesting=16))
    assert sum(len(s.names) for s in scene.block.walk(m.VertexChunk)) == 13


# --- argument counts ------------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "expected"), [
    (D + "i (d -ty);", "x.ufo:4:6: -ty takes 1 number, got 0"),
    (D + "i (d -tx 1 -ty -tz 2);", "x.ufo:4:12: -ty takes 1 number, got 0"),
    (D + "i (d -M4 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);",
     "x.ufo:4:6: -M4 takes 16 numbers, got 15"),
    (D + "a (d) 3 -M3 1 2 3;", "x.ufo:4:9: -M3 takes 9 numbers, got 3"),
    (D + "i (d -qq 1);", "x.ufo:4:6: unknown transformation '-qq'"),
    ("c x 1 2 3 4 5;", "x.ufo:1:1: colour takes 1 to 4 numbers (intensity [hue [saturation "
                       "[translucency]]]), got 5"),
    ("l x 1 2;", "x.ufo:1:1: light takes 1 number (ambient), 4 (intensity x y z) or 5 "
                 "(… radius), got 2"),
    ("cam -qq 1;", "x.ufo:1:5: unknown camera option '-qq'"),
    ("cam -ep 1 2;", "x.ufo:1:5: -ep takes 3 numbers, got 2"),
    (D + "a (d) 2.5;", "x.ufo:4:7: array size must be a whole number ≥ 0, got 2.5"),
    (D + "a (d) -3;", "x.ufo:4:7: array size must be a whole number ≥ 0, got -3"),
    ("(mdef m 0 1 (linear -tx (0 1) (1 2 3)))", "x.ufo:1:31: -tx takes 1 value per key, got 2"),
    ("(mdef m 0 1 (linear -ta (0 1 2 3) (1 2 3)))",
     "x.ufo:1:35: -ta takes 3 values per key, got 2"),
    ("(mdef m 0 1 (wobbly -tx (0 0)))",
     "x.ufo:1:14: unknown motion style 'wobbly' (step, linear, cspline or bspline)"),
    (D + "i x (d);\n(move x 0 1 (linear -tx))",
     "x.ufo:5:13: (linear -tx) has no (time value) keys"),
    (D + "i x (d);\n(mapply x (linear -tx (0 0)))",
     "x.ufo:5:11: mapply takes (motion start duration [repetitions]), not a transformation "
     "component; use move or mdef for those"),
    (D + "i x (d);\n(mdef m 0 1 (linear -tx (0 0)))\n(mapply x (m 0 1 0))",
     "x.ufo:6:18: repetitions must be a whole number ≥ 1, got 0"),
])
def test_wrong_argument_counts(text, expected):
    check(text, expected)


def test_wrong_value_count_on_the_first_key():
    check("(mdef m 0 1 (linear -tx (0 1 2)))", "x.ufo:1:25: -tx takes 1 value per key, got 2")


# --- numbers --------------------------------------------------------------------------------------
@pytest.mark.parametrize(("text", "expected"), [
    ("v a 1.2.3 0 0;", "x.ufo:1:5: bad number '1.2.3'"),
    ("v a 1e999 0 0;", "x.ufo:1:5: number '1e999' is out of range"),
    ("v a 0 0 -1e999;", "x.ufo:1:9: number '-1e999' is out of range"),
    (D + "i (d -tx 3x);", "x.ufo:4:10: bad number '3x'"),
    (VS.replace("v v5 5 0 0;", "v v5 1.2.3 0 0;"), "x.ufo:6:6: bad number '1.2.3'"),
    (D + "i x (d);\n(move x 5 1 (linear -tx (0 0) (1e999 1)))",
     "x.ufo:5:32: number '1e999' is out of range"),
])
def test_bad_numbers(text, expected):
    check(text, expected)


def test_out_of_range_number_in_a_bulk_run():
    check(VS.replace("v v5 5 0 0;", "v v5 1e999 0 0;"), "x.ufo:6:6: number '1e999' is out of range")


# --- comments and parentheses ---------------------------------------------------------------------
@pytest.mark.parametrize(("text", "expected"), [
    ("{ never closed\nv a 0 0 0;", "x.ufo:1:1: comment '{' is never closed"),
    ("v a 0 0 0;\n{ outer { inner } still open\n", "x.ufo:2:1: comment '{' is never closed"),
    ("v a 0 0 0; }", "x.ufo:1:12: '}' closes no comment"),
    ("v a 0 { ok } 0 0;\n}", "x.ufo:2:1: '}' closes no comment"),
    (VS + "}\n", "x.ufo:21:1: '}' closes no comment"),
    (D + "i x (d);\n(move x 0 1 { open (linear -tx (0 0)))", "x.ufo:5:13: comment '{' is never "
                                                              "closed"),
])
def test_unbalanced_comments(text, expected):
    check(text, expected)


@pytest.mark.parametrize(("text", "expected"), [
    ("(escape never closed\nv a 0 0 0;", "x.ufo:1:1: '(' is never closed"),
    ("v a 0 0 0;\n  (outer (inner) still open", "x.ufo:2:3: '(' is never closed"),
    ("def d;\n  (meval v a 0 0 0;\nend;", "x.ufo:2:3: '(' is never closed"),
    # a bump statement is parsed token by token: the end of file comes where ')' was expected
    ("(move x 0 1 (linear -tx (0 0))", "x.ufo:1:31: unexpected end of file; expected '(' or ')'"),
    ("(mdef m 0 1 (linear -tx (0 0))\n", "x.ufo:2:1: unexpected end of file; expected '(' or "
                                         "')'"),
])
def test_unbalanced_parentheses(text, expected):
    check(text, expected)


# --- expressions, key times, durations ------------------------------------------------------------
METEVAL = "def d;\n  (meval v a $1/(T-2)$ 0 0;)\nend;\ni (d);"  # '/' is at line 2, column 16


def test_expression_error_position():
    e = error(METEVAL, T=2.0, frame=5)
    assert str(e).startswith("x.ufo:2:16: division by zero at T=2")
    run(METEVAL, T=1.0, frame=4)  # and other times are fine


def test_expression_error_names_the_frame():
    assert str(error(METEVAL, T=2.0, frame=5)) == "x.ufo:2:16: division by zero at T=2 (at frame 5)"
    assert str(error(METEVAL, T=2.0)) == "x.ufo:2:16: division by zero at T=2"


def test_expression_compile_errors():
    check("def d;\n  (meval v a $ $ 0 0;)\nend;", "x.ufo:2:14: empty '$…$' field")
    # a '$' that no field closes, and '$$', are literal '$'s (semantics §19), which the
    # evaluated UFO text cannot hold
    literal = "a literal '$' ('$$', or a '$' that no field closes), which UFO text cannot hold"
    check("def d;\n  (meval v a $T 0 0;)\nend;", f"x.ufo:2:14: {literal} (at T=0)")
    check("def d;\n  (meval v a $$ 0 0;)\nend;", f"x.ufo:2:14: {literal} (at T=0)")
    check("def d;\n  (meval v a $T +$ 0 0;)\nend;",
          "x.ufo:2:18: the expression ends where an operand was expected")


def test_error_in_evaluated_text_on_its_own_line():
    text = "def d;\n  (meval v a $T*100$ 0 0;\n   f (a zz);)\nend;\ni (d);"
    check(text, "x.ufo:3:4: unknown vertex 'zz' (at frame 3, T=0)", T=0.0, frame=3)


def test_error_in_evaluated_text_after_a_field():
    # "  (meval v a $T$ 0 0; f (a zz);)": the face's 'f' is at column 23 of the file; the text
    # rendered at T=0 ("v a 0 0 0; f …") has it two characters earlier
    text = "def d;\n  (meval v a $T$ 0 0; f (a zz);)\nend;\ni (d);"
    check(text, "x.ufo:2:23: unknown vertex 'zz' (at frame 3, T=0)", T=0.0, frame=3)


def test_mexecute_not_allowed():
    e = check("def g;\n  (mexecute echo v a 0 0 0;)\nend;\ni (g);",
              "x.ufo:2:3: mexecute runs a shell command; allow it with --allow-exec (or the "
              "'Allow mexecute' import option) (at frame 0, T=0)", T=0.0, frame=0)
    assert isinstance(e, ExecNotAllowed)


def test_decreasing_key_times():
    # "(mdef m 0 1 (linear -tx " is 24 characters, "(0 0) (2 1) " 12 more: (1 3) at column 37
    check("(mdef m 0 1 (linear -tx (0 0) (2 1) (1 3)))",
          "x.ufo:1:37: key times must not decrease (1 after 2)")
    run("(mdef m 0 1 (step -tx (0 0) (1 1) (1 3)))", T=None)  # equal times are allowed


@pytest.mark.parametrize(("text", "expected"), [
    ("(mdef m 0 -1 (linear -tx (0 0)))", "x.ufo:1:11: a duration cannot be negative"),
    (D + "i x (d);\n(mapply x (m 0 -1))\n(mdef m 0 1 (linear -tx (0 0)))",
     "x.ufo:5:16: a duration cannot be negative"),
    (D + "i x (d);\n(move x 0 -5 (linear -tx (0 0)))", "x.ufo:5:11: a duration cannot be negative"),
    (D + "i x (d);\n(mapply x (appear 0 -1))", "x.ufo:5:21: a duration cannot be negative"),
])
def test_negative_durations(text, expected):
    check(text, expected)


# --- hostile sizes --------------------------------------------------------------------------------
def _peak_mb(fn) -> float:
    tracemalloc.start()
    try:
        fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
    return peak


def test_huge_array_count():
    text = TRI + "a (d0) 1000000000;"
    box = {}

    def go():
        with pytest.raises(LimitError) as info:
            run(text)
        box["e"] = info.value

    assert _peak_mb(go) < 20
    assert str(box["e"]) == ("x.ufo:5:8: array of 1000000000 copies is over the limit of 100000 "
                             "(max_array_count)")


def test_array_count_limit_can_be_raised():
    text = TRI + "a (d0) 20 -tx 1;"
    e = error(text, kind=LimitError, limits=Limits(max_array_count=10))
    assert str(e) == "x.ufo:5:8: array of 20 copies is over the limit of 10 (max_array_count)"
    anim = run(text, T=None, limits=Limits(max_array_count=50))
    assert anim.frame(0).face_count() == 20


def _nested_arrays(levels: int, n: int = 10) -> str:
    # def d_k (k = 1…levels) holds 'a (d_{k-1}) n -tx 1;' on line 3k + 3, column 3
    return (TRI + "".join(f"def d{k};\n  a (d{k - 1}) {n} -tx 1;\nend;\n"
                          for k in range(1, levels + 1)) + f"a (d{levels}) {n};\n")


def test_nested_arrays_stop_at_max_copies_in_bounded_memory():
    text = _nested_arrays(9)  # 10**10 copies
    box = {}

    def go():
        with pytest.raises(LimitError) as info:
            run(text, limits=Limits(max_copies=10_000))
        box["e"] = info.value

    assert _peak_mb(go) < 30
    assert str(box["e"]) == ("x.ufo:6:3: the flattened frame has over 10000 instance and array "
                             "copies (max_copies) (at T=0)")


def test_max_copies_can_be_raised():
    text = _nested_arrays(3)  # 10 + 100 + 1000 copies of d3, d2, d1; 10**4 of d0: 11110 copies
    error(text, kind=LimitError, limits=Limits(max_copies=1_000))
    assert run(text, T=None, limits=Limits(max_copies=20_000)).frame(0).face_count() == 10_000


_MEMORY_PROBE = """
import resource, sys
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.errors import LimitError
from bump_blender.core.ufo.parser import parse_text
try:
    CompiledScene(parse_text(sys.stdin.read(), "x.ufo")).frame(0)
except LimitError as e:
    print(e)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024)
"""


def test_nested_arrays_with_default_limits_stay_under_200_mb():
    """In a fresh process (its peak RSS is the measure), with the default limits."""
    proc = subprocess.run([sys.executable, "-c", _MEMORY_PROBE], input=_nested_arrays(9),
                          capture_output=True, text=True, cwd=REPO, timeout=300, check=True)
    message, rss_mb = proc.stdout.strip().splitlines()
    assert message == ("x.ufo:6:3: the flattened frame has over 100000 instance and array copies "
                       "(max_copies) (at T=0)")
    assert int(rss_mb) < 200, f"peak RSS {rss_mb} MB"


def test_faces_stop_at_max_faces():
    # def m: 20 vertices and 17 triangles (bulk); an array of 1000 copies: 17,000 faces
    mesh = "def m;\n" + VS + "".join(f"f (v{k} v{k + 1} v{k + 2});\n" for k in range(17))
    text = mesh + "end;\na (m) 1000 -tx 1;\n"  # the array is on line 1 + 20 + 17 + 1 + 1 = 40
    e = error(text, kind=LimitError, limits=Limits(max_faces=10_000))
    assert str(e) == "x.ufo:40:1: the flattened frame has over 10000 faces (max_faces) (at T=0)"
    assert run(text, T=None, limits=Limits(max_faces=20_000)).frame(0).face_count() == 17_000


def _nested_defs(depth: int) -> str:
    # def n0 on line 1 … def n{depth-1} on line depth
    return ("".join(f"def n{k};\n" for k in range(depth)) + "v a 0 0 0;\n" + "end;\n" * depth
            + "i (n0);\n")


def test_deep_nesting_of_defs():
    box = {}

    def go():
        with pytest.raises(LimitError) as info:
            run(_nested_defs(2000))  # twice Python's recursion limit
        box["e"] = info.value

    assert _peak_mb(go) < 100
    assert str(box["e"]) == "x.ufo:65:1: defs nested more than 64 deep (max_nesting)"
    e = error(_nested_defs(10), kind=LimitError, limits=Limits(max_nesting=8))
    assert str(e) == "x.ufo:9:1: defs nested more than 8 deep (max_nesting)"
    run(_nested_defs(10), limits=Limits(max_nesting=16))


def test_deep_nesting_of_defs_has_a_position():
    # the 65th def (n64, line 65) is the one more than 64 deep
    check(_nested_defs(100), "x.ufo:65:1: defs nested more than 64 deep (max_nesting)")


def _instance_chain(n: int, reverse: bool = False) -> str:
    """d_k instances d_{k-1}; d0 is the triangle. Written in order, def d_k is on line 3k + 2
    and its 'i' on line 3k + 3."""
    defs = [f"def d{k};\n  i (d{k - 1} -tx 1);\nend;\n" for k in range(1, n)]
    if reverse:
        return f"i (d{n - 1});\n" + "".join(reversed(defs)) + TRI
    return TRI + "".join(defs) + f"i (d{n - 1});\n"


def test_deep_nesting_of_instances():
    # path: the top-level i (d99), then the i in d99, d98, …: the 65th is the one in d36
    e = error(_instance_chain(100), kind=LimitError)
    assert str(e) == ("x.ufo:111:3: instances nested more than 64 deep (max_nesting) "
                      "(at T=0)")
    run(_instance_chain(100), limits=Limits(max_nesting=128))


def test_long_instance_chain_declared_outermost_first():
    # i (d1499) on line 1, then def d_k on line 2 + 3(1499 - k), its i one line below; the
    # 65th instance on the path is the one in d1435, on line 3 + 3·64 = 195. Found while the
    # defs are checked for cycles, before any frame (and without a RecursionError).
    e = error(_instance_chain(1500, reverse=True), T=None, kind=LimitError)
    assert str(e) == "x.ufo:195:3: instances nested more than 64 deep (max_nesting)"


def _motion_chain(n: int, reverse: bool = False) -> str:
    """m_{n-1} nests m_{n-2} … nests m0 (a track), or with ``reverse`` m0 nests m1 … m_{n-1}.
    Line 5 is 'i x (d)'; motion k is on line 6 + k."""
    head = TRI.replace("d0", "d") + "i x (d);\n"
    track = "(linear -tx (0 0) (1 1))"
    if reverse:
        body = "".join(f"(mdef m{k} 0 1 (m{k + 1} 0 1))\n" for k in range(n - 1))
        body += f"(mdef m{n - 1} 0 1 {track})\n(mapply x (m0 0 1))"
    else:
        body = f"(mdef m0 0 1 {track})\n"
        body += "".join(f"(mdef m{k} 0 1 (m{k - 1} 0 1))\n" for k in range(1, n))
        body += f"(mapply x (m{n - 1} 0 1))"
    return head + body


def test_deep_nesting_of_motions():
    # m0 … m63 are 64 deep; m64 (line 70) is one too many
    e = error(_motion_chain(100, reverse=True), kind=LimitError)
    assert str(e) == "x.ufo:70:1: motions nested more than 64 deep (max_motion_depth)"
    run(_motion_chain(100, reverse=True), limits=Limits(max_motion_depth=128))


@pytest.mark.parametrize("n", [100, 1000])
def test_deep_nesting_of_motions_written_innermost_first(n):
    # m0 … m63 are 64 deep; m64 (line 70) is one too many, whatever the order they are written
    e = error(_motion_chain(n), T=0.5, kind=LimitError)
    assert str(e) == "x.ufo:70:1: motions nested more than 64 deep (max_motion_depth)"


def test_many_repetitions():
    text = TRI + "i x (d0);\n(mdef m 0 1 (linear -tx (0 0) (1 1)))\n(mapply x (m 0 1 2000000))"
    # "(mapply x " is 10 characters, "(m 0 1 " 7 more: the count is at column 18 of line 7
    e = error(text, kind=LimitError)
    assert str(e) == ("x.ufo:7:18: 2000000 repetitions is over the limit of 1000000 "
                      "(max_repetitions)")
    anim = run(text, T=None, limits=Limits(max_repetitions=3_000_000))
    (piece,) = anim.frame(3.5).pieces
    assert piece.matrix[0, 3] == pytest.approx(3.5)  # 3 completed repetitions + half of one


def test_repetitions_expand_to_a_bounded_list():
    text = TRI + "i x (d0);\n(mdef m 0 1 (linear -tx (0 0) (1 1)))\n(mapply x (m 0 1 1000000))"
    box = {}

    def go():
        with pytest.raises(LimitError) as info:
            run(text, T=500_000, frame=9)
        box["e"] = info.value

    assert _peak_mb(go) < 20
    assert str(box["e"]) == ("x.ufo:7:11: 500000 repetitions of 'm' make a transformation list "
                             "of over 100000 entries (max_transforms) (at frame 9, T=500000)")


def test_max_transforms_is_configurable():
    assert "max_transforms" in {f.name for f in fields(Limits)}
    text = TRI + "i x (d0);\n(mdef m 0 1 (linear -tx (0 0) (1 1)))\n(mapply x (m 0 1 100000))"
    e = error(text, T=2000.5, kind=LimitError, limits=Limits(max_transforms=1000))
    assert str(e) == ("x.ufo:7:11: 2000 repetitions of 'm' make a transformation list of over "
                      "1000 entries (max_transforms) (at T=2000.5)")
    anim = run(text, T=None, limits=Limits(max_transforms=5000))
    (piece,) = anim.frame(2000.5).pieces
    assert piece.matrix[0, 3] == pytest.approx(2000.5)


# --- the bump command -----------------------------------------------------------------------------
def test_bump_reports_file_line_col_and_exits_2(tmp_path, capsys):
    src = tmp_path / "bad.ufo"
    src.write_text("v a 0 0 0\nv b 1 0 0;\n")
    rc = bump.main([str(src), "0", "1", "3", "-p", str(tmp_path / "out" / "f")])
    out, err = capsys.readouterr()
    assert rc == 2
    assert err == f"{src}:2:1: unexpected name 'v'; expected ';'\n"
    assert "Traceback" not in out + err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_bump_limit_error_exits_2(tmp_path, capsys):
    src = tmp_path / "big.ufo"
    src.write_text(TRI + "a (d0) 20;\n")
    rc = bump.main([str(src), "0", "1", "1", "-p", str(tmp_path / "f"),
                    "--limit", "max_array_count=10"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err == f"{src}:5:8: array of 20 copies is over the limit of 10 (max_array_count)\n"
    assert bump.main([str(src), "0", "1", "1", "-p", str(tmp_path / "f"),
                      "--limit", "max_array_count=20"]) == 0


def test_bump_missing_file_exits_2(tmp_path, capsys):
    rc = bump.main([str(tmp_path / "nope.ufo"), "0", "1", "1", "-p", str(tmp_path / "f")])
    err = capsys.readouterr().err
    assert rc == 2 and "nope.ufo" in err and "Traceback" not in err


FAILS_AT_3 = ("def d;\n  (meval v a $1/(3-T)$ 0 0; v b 1 0 0; v c 0 1 0; f (a b c);)\nend;\n"
              "i (d);\n")  # '/' at line 2, column 16


def test_failed_bump_run_leaves_no_half_written_frame(tmp_path, capsys):
    src = tmp_path / "fails.ufo"
    src.write_text(FAILS_AT_3)
    out = tmp_path / "out"
    rc = bump.main([str(src), "0", "1", "6", "-p", str(out / "frame")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err == f"{src}:2:16: division by zero at T=3 (at frame 3)\n"
    assert sorted(p.name for p in out.iterdir()) == ["frame.0", "frame.1", "frame.2"]
    for k in range(3):
        scene = parse_file(out / f"frame.{k}")
        (faces,) = scene.block.walk(m.FaceChunk)
        assert len(faces.names) == 1
        verts = next(iter(scene.block.walk(m.VertexChunk)))
        assert verts.coords[0, 0] == pytest.approx(1 / (3 - k), rel=1e-8)


def test_failed_write_leaves_no_part_file(tmp_path, capsys, monkeypatch):
    src = tmp_path / "ok.ufo"
    src.write_text(TRI + "i (d0);\n")
    out = tmp_path / "out"
    real_write = Path.write_text
    calls = []

    def flaky(self, text, *a, **kw):
        calls.append(self.name)
        if len(calls) == 3:  # the third frame: half of it, then the disk is full
            real_write(self, text[: len(text) // 2], *a, **kw)
            raise OSError(28, "No space left on device")
        return real_write(self, text, *a, **kw)

    monkeypatch.setattr(Path, "write_text", flaky)
    rc = bump.main([str(src), "0", "1", "5", "-p", str(out / "frame")])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert rc == 1
    assert err == f"bump: cannot write {out / 'frame.2'}: No space left on device\n"
    assert calls == ["frame.0.part", "frame.1.part", "frame.2.part"]
    assert sorted(p.name for p in out.iterdir()) == ["frame.0", "frame.1"]
    for k in range(2):
        assert len(next(iter(parse_file(out / f"frame.{k}").block.walk(m.FaceChunk))).names) == 1


def test_bump_meval_error_via_subprocess(tmp_path):
    """The installed entry point: exit status 2, one line on stderr, no traceback."""
    src = tmp_path / "fails.ufo"
    src.write_text(FAILS_AT_3)
    proc = subprocess.run([sys.executable, "-m", "bump_blender.cli.bump", str(src), "2", "1", "3",
                           "-p", str(tmp_path / "f")], capture_output=True, text=True, cwd=REPO,
                          timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == f"{src}:2:16: division by zero at T=3 (at frame 1)\n"
    assert (tmp_path / "f.0").is_file() and not (tmp_path / "f.1").exists()
