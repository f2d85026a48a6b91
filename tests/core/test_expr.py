"""The `$…$` expression evaluator (semantics §15; report §3.4, §4.2.6, Appendix A)."""

from __future__ import annotations

import ast
import itertools
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bump_blender.core.errors import LimitError, UfoError
from bump_blender.core.ufo import expr as expr_module
from bump_blender.core.ufo.expr import MAX_DEPTH, MAX_LENGTH, compile_expr, format_number

N = settings().max_examples  # 100 in the default Hypothesis profile (tests/core/conftest.py)


def ev(text: str, T: float = 0.0) -> float | int:
    return compile_expr(text)(T)


def err(text: str, T: float = 0.0, **where: object) -> UfoError:
    with pytest.raises(UfoError) as info:
        compile_expr(text, **where)(T)  # type: ignore[arg-type]
    return info.value


def same(got: object, want: object) -> bool:
    """Equal value and equal C type (int stays int, double stays float)."""
    return type(got) is type(want) and got == want


# --------------------------------------------------------------------------------------------
# every expression of the report, worked out by hand

UGTRUNC = "(T < 50) ? (T/50) : (2-(T/50))"  # §3.4.2
UGSTAR_LARGER = "(T <= 12.5) ? 0 : ((T >= 37.5) ? 2.5 : (2.5 * (T-12.5) / 25))"  # Appendix A
UGSTAR_SMALLER = "(T <= 62.5) ? 2.5 : ((T >= 87.5) ? 0 : (2.5 - (T - 62.5) / (25/2.5)))"

# The robot's mkrobot fields (Appendix A), as they stand between the '$'s, line continuations
# included.
ROBOT_H = "(T < 2) ? (65 + T * 15) : ((T < 5) ? 95 : \\\n      ((T < 6) ? (95 + (T-5) * 10) : 105))"
ROBOT_R_AS_PRINTED = (
    "((T<1) ? 0 : ( (T<4) ? (60*(T-1)) : ( (T<6) ? 180 : \\\n      (180 + 90 * (6 - T))))))"
)
ROBOT_R = "((T<1) ? 0 : ( (T<4) ? (60*(T-1)) : ( (T<6) ? 180 : \\\n      (180 + 90 * (6 - T)))))"
ROBOT_D = "(T < 1) ? (35 - 70 * T) : ( (T < 2) ? (35 * (T-2)) : 0)"
ROBOT_E = "(T < 1) ? 5 : ( (T < 2) ? (5 + 55 * (T-1)) : 60)"
ROBOT_T = "(T < 1) ? 0 : ( (T < 2) ? (90 * (T-1)) : 90)"
ROBOT_A = "(T < 4) ? 30 : ((T < 5) ? (5 + 25 * (5-T)) : \\\n      (T>7) ? (5 + 25 * (T-7)) : 5)"

REPORT_CASES = [
    # ugtrunc: a cube truncated from 0 to 50 and restored from 50 to 100
    (UGTRUNC, [(0, 0.0), (25, 0.5), (49, 0.98), (50, 1.0), (75, 0.5), (100, 0.0)]),
    # ugstar, growing 0 → 2.5 over 12.5…37.5, then shrinking back over 62.5…87.5
    (UGSTAR_LARGER, [(0, 0.0), (12.5, 0.0), (20, 0.75), (25, 1.25), (37.5, 2.5), (125, 2.5)]),
    (UGSTAR_SMALLER, [(0, 2.5), (62.5, 2.5), (75, 1.25), (80, 0.75), (87.5, 0.0), (125, 0.0)]),
    # the robot
    (ROBOT_H, [(0, 65.0), (1, 80.0), (2, 95.0), (4, 95.0), (5, 95.0), (5.5, 100.0), (6, 105.0),
               (10, 105.0)]),
    (ROBOT_R, [(0, 0.0), (1, 0.0), (2.5, 90.0), (4, 180.0), (5, 180.0), (6, 180.0), (7, 90.0),
               (8, 0.0)]),
    (ROBOT_D, [(0, 35.0), (0.25, 17.5), (0.5, 0.0), (1, -35.0), (1.5, -17.5), (2, 0.0),
               (3, 0.0)]),
    (ROBOT_E, [(0, 5.0), (1, 5.0), (1.5, 32.5), (2, 60.0), (9, 60.0)]),
    (ROBOT_T, [(0, 0.0), (1, 0.0), (1.5, 45.0), (2, 90.0), (3, 90.0)]),
    (ROBOT_A, [(0, 30.0), (4, 30.0), (4.5, 17.5), (5, 5.0), (6, 5.0), (7, 5.0), (7.5, 17.5),
               (8, 30.0)]),
    # the squid's tentacles
    ("360*T + 120", [(0, 120.0), (0.5, 300.0), (1, 480.0)]),
    ("360*T + 240", [(0, 240.0), (0.25, 330.0), (1, 600.0)]),
    ("360*T + 360", [(0, 360.0), (1, 720.0)]),
    # the quadrilateral of §3.4.1
    ("1-T", [(0, 1.0), (0.25, 0.75), (1, 0.0)]),
    ("T-1", [(0, -1.0), (0.25, -0.75), (1, 0.0)]),
    # the view angle of Appendix D: frame 0 at angle 5, frame 1 at 10
    ("T*5+5", [(0, 5.0), (1, 10.0), (2, 15.0)]),
    # ugtrunc -t $T/100$
    ("T/100", [(0, 0.0), (50, 0.5), (100, 1.0)]),
]  # fmt: skip


@pytest.mark.parametrize(("text", "cases"), REPORT_CASES)
def test_report_expressions(text: str, cases: list[tuple[float, float]]) -> None:
    e = compile_expr(text)
    assert e.uses_time
    assert e.text == text
    for T, want in cases:
        got = e(T)
        assert same(got, want), (text, T, got, want)
        assert e(float(T)) == want


def test_report_results_as_fields() -> None:
    assert format_number(compile_expr(UGTRUNC)(25)) == "0.5"
    assert format_number(compile_expr(UGTRUNC)(0)) == "0"
    assert format_number(compile_expr("360*T + 120")(1)) == "480"
    assert format_number(compile_expr(ROBOT_D)(1)) == "-35"
    assert format_number(compile_expr(ROBOT_D)(2)) == "0"
    assert format_number(compile_expr("-(T-2)")(2)) == "0"  # -0.0 prints 0
    assert format_number(compile_expr("T*5+5")(1)) == "10"


def test_robot_r_stray_paren_is_located() -> None:
    # In the report the field starts at line 804, column 9 ("    -r $((T<1)…"); the sixth ')' of
    # "(180 + 90 * (6 - T))))))" on line 805 closes nothing: it stands at column 30.
    e = err(ROBOT_R_AS_PRINTED, filename="robot.ug", line=804, column=9)
    assert e.message == "unmatched ')'"
    assert (e.filename, e.line, e.column) == ("robot.ug", 805, 30)
    assert str(e) == "robot.ug:805:30: unmatched ')'"
    assert ROBOT_R_AS_PRINTED.splitlines()[1][29] == ")"
    assert ROBOT_R_AS_PRINTED.splitlines()[1][30:] == ""


def test_line_continuations_are_white_space() -> None:
    assert ev("1 + \\\n 2") == 3
    assert ev("1 + \\\r\n 2") == 3
    e = err("1 + \\ 2")
    assert e.column == 5 and "backslash" in e.message


# --------------------------------------------------------------------------------------------
# C semantics


@pytest.mark.parametrize(
    ("text", "T", "want"),
    [
        ("7/2", 0, 3),
        ("-7/2", 0, -3),
        ("7/-2", 0, -3),
        ("-7/-2", 0, 3),
        ("-7%3", 0, -1),
        ("7%-3", 0, 1),
        ("7%3", 0, 1),
        ("-6%3", 0, 0),
        ("7.0/2", 0, 3.5),
        ("7/2.0", 0, 3.5),
        ("7./2", 0, 3.5),
        ("1/2*T", 7, 0.0),
        ("T*1/2", 7, 3.5),
        ("7.5%2", 0, 1.5),
        ("-7.5%2", 0, -1.5),
        ("T%2", 7.5, 1.5),
        ("T%2", -7.5, -1.5),
        ("T%-2", 7.5, 1.5),
        ("1 < 2", 0, 1),
        ("2.5 > 1", 0, 1),
        ("T == 3", 3, 1),
        ("T != 3", 3, 0),
        ("!0", 0, 1),
        ("!2.5", 0, 0),
        ("!T", 0, 1),
        ("!T", -0.0, 1),
        ("0 && 1/0", 0, 0),
        ("1 || 1/0", 0, 1),
        ("2 && 3", 0, 1),
        ("0.0 || 0.5", 0, 1),
        ("1 ? 2 : 3", 0, 2),
        ("1 ? 2 : 3.5", 0, 2.0),  # C brings both branches to double
        ("0 ? 2.5 : 3", 0, 3.0),
        ("T > 0 ? 1 : 1/0", 1, 1),
        ("(T < 50) * 3", 10, 3),
        ("(T < 50) * 3", 60, 0),
        ("pi", 0, math.pi),
        ("2*pi", 0, 2 * math.pi),
        ("12", 0, 12),
        ("1.5", 0, 1.5),
        (".5", 0, 0.5),
        ("1e-3", 0, 1e-3),
        ("2.5E+2", 0, 250.0),
        ("1E3", 0, 1000.0),
        ("0", 0, 0),
        ("0.5e1", 0, 5.0),
        ("007.5", 0, 7.5),
        ("9223372036854775807", 0, 9223372036854775807),
        ("-9223372036854775807 - 1", 0, -(2**63)),
        ("1e308 * 1", 0, 1e308),
        ("1 - 2 - 3", 0, -4),
        ("T - - 1", 2, 3.0),
        ("T--1", 2, 3.0),
        ("+T", 2, 2.0),
        ("+3", 0, 3),
    ],
)
def test_c_semantics(text: str, T: float, want: float | int) -> None:
    got = ev(text, T)
    assert same(got, want), (text, got, want)


@pytest.mark.parametrize(
    ("text", "T", "want"),
    [
        ("sin(pi/2)", 0, 1.0),
        ("cos(0)", 0, 1.0),
        ("tan(0)", 0, 0.0),
        ("asin(1)", 0, math.pi / 2),
        ("acos(1)", 0, 0.0),
        ("atan(1)", 0, math.pi / 4),
        ("atan2(1, 0)", 0, math.pi / 2),
        ("atan2(0, -1)", 0, math.pi),
        ("sqrt(16)", 0, 4.0),
        ("abs(-3)", 0, 3),
        ("abs(-2.5)", 0, 2.5),
        ("abs(T)", -4, 4.0),
        ("floor(-2.5)", 0, -3.0),
        ("floor(7)", 0, 7.0),
        ("ceil(2.1)", 0, 3.0),
        ("min(2, 3)", 0, 2),
        ("max(2, 3)", 0, 3),
        ("min(2, 3.5)", 0, 2.0),
        ("max(T, 1)", 0.5, 1.0),
        ("pow(2, 10)", 0, 1024.0),
        ("pow(T, 0.5)", 9, 3.0),
        ("exp(0)", 0, 1.0),
        ("log(1)", 0, 0.0),
        ("log(exp(2))", 0, 2.0),
        ("sin(T*pi/180)", 30, math.sin(30 * math.pi / 180)),
        ("max(min(T, 1), 0)", 7, 1.0),
        ("2*sin(0)+1", 0, 1.0),
    ],
)
def test_functions(text: str, T: float, want: float | int) -> None:
    got = ev(text, T)
    assert same(got, want), (text, got, want)


# --------------------------------------------------------------------------------------------
# precedence and grouping


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("1 + 2 * 3", 7),
        ("(1 + 2) * 3", 9),
        ("2 * 3 % 4", 2),  # (2*3)%4
        ("2 * (3 % 4)", 6),
        ("10 - 4 - 3", 3),  # left to right
        ("100 / 10 / 5", 2),
        ("-3 / 2 * 2", -2),  # ((-3)/2)*2
        ("-2 * 3", -6),
        ("- 2 - 3", -5),
        ("!0 + 1", 2),  # unary binds tighter than +
        ("!(0 + 1)", 0),
        ("!2 * 0", 0),  # (!2)*0, not !(2*0)
        ("- -3", 3),
        ("!!5", 1),
        ("2 + 3 < 4 + 5", 1),  # additive above relational
        ("1 < 2 == 1", 1),  # relational above equality
        ("1 == 2 < 3", 1),  # 1 == (2<3)
        ("3 > 2 > 1", 0),  # (3>2) > 1: the C trap
        ("1 == 1 && 0 == 1", 0),  # equality above &&
        ("0 || 1 && 0", 0),  # && above ||
        ("1 || 0 && 0", 1),
        ("1 < 2 && 2 < 3", 1),
        ("1 + 1 ? 7 : 8", 7),  # ?: lowest
        ("0 || 0 ? 7 : 8", 8),
        ("0 ? 1 : 2 + 3", 5),
        ("1 ? 2 : 3 ? 4 : 5", 2),  # right to left
        ("0 ? 2 : 0 ? 4 : 5", 5),
        ("0 ? 2 : 1 ? 4 : 5", 4),
        ("1 ? 1 ? 2 : 3 : 4", 2),  # a ?: in the middle
        ("0 ? 1 ? 2 : 3 : 4", 4),
        ("1 ? 0 ? 2 : 3 : 4", 3),
        ("(0 ? 1 : 0) ? 8 : 9", 9),
        ("2 * 3 + 4 * 5 - 6 / 2 % 4", 23),
        ("1 - 2 + 3", 2),
        ("1 + -2 * -3", 7),
        ("min(1 ? 2 : 3, 4)", 2),
    ],
)
def test_precedence(text: str, want: int) -> None:
    got = ev(text)
    assert same(got, want), (text, got, want)


def test_long_flat_chains_do_not_recurse() -> None:
    text = "+".join(["1"] * 5000)
    assert len(text) <= MAX_LENGTH
    assert ev(text) == 5000
    assert ev("-".join(["T"] * 3000), 1.0) == -2998.0
    assert ev(" && ".join(["1"] * 2000)) == 1
    assert ev(" || ".join(["0"] * 2000)) == 0
    want = 0  # ((T<T)<T)<…: 0, then 0<1 = 1, then 1<1 = 0, and so on
    for _ in range(1998):
        want = 1 if want < 1.0 else 0
    assert same(ev("<".join(["T"] * 2000), 1.0), want)


def test_comparison_chain_types() -> None:
    assert same(ev("T < 1 < 2.5", 0.0), 1)  # (T<1) is the int 1; 1 < 2.5
    assert same(ev("1 + 2 + T + 3", 1.0), 7.0)  # int, then double from T on
    assert same(ev("1 + 2 + 3"), 6)


# --------------------------------------------------------------------------------------------
# errors, each with its column


@pytest.mark.parametrize(
    ("text", "T", "column", "fragment"),
    [
        # runtime: the column of the operator or function, the message has T
        ("1/0", 0, 2, "division by zero at T=0"),
        ("T/(T-50)", 50, 2, "division by zero at T=50"),
        ("T/(T-50)", 50.5, None, None),  # fine there
        ("7 % 0", 0, 3, "modulo by zero at T=0"),
        ("T % (T - T)", 2.5, 3, "modulo by zero at T=2.5"),
        ("sqrt(-1)", 0, 1, "domain error in sqrt(-1) at T=0"),
        ("  log(0)", 0, 3, "domain error in log(0) at T=0"),
        ("1 + asin(2)", 0, 5, "domain error in asin(2)"),
        ("1 + acos(T)", 2, 5, "domain error in acos(2) at T=2"),
        ("pow(-8, 1/3.0)", 0, 1, "domain error in pow"),
        ("exp(1000)", 0, 1, "overflow in exp(1000)"),
        ("pow(10, 400)", 0, 1, "overflow in pow"),
        ("1e308 * 10", 0, 7, "overflow in '*' at T=0"),
        ("T * T", 1e200, 3, "overflow in '*' at T=1e+200"),
        ("1e308 + 1e308", 0, 7, "overflow in '+'"),
        ("1e308 / 0.1", 0, 7, "overflow in '/'"),
        ("9223372036854775807 + 1", 0, 21, "integer overflow in '+'"),
        ("-9223372036854775807 - 2", 0, 22, "integer overflow in '-'"),
        ("3037000500 * 3037000500", 0, 12, "integer overflow in '*'"),
        ("-(-9223372036854775807 - 1)", 0, 1, "integer overflow in '-'"),
        ("abs(-9223372036854775807 - 1)", 0, 1, "integer overflow in abs"),
        ("(-9223372036854775807 - 1) / -1", 0, 28, "integer overflow in '/'"),
        # arity
        ("sin(1, 2)", 0, 1, "sin takes 1 argument, got 2"),
        ("1 + atan2(1)", 0, 5, "atan2 takes 2 arguments, got 1"),
        ("min()", 0, 1, "min takes 2 arguments, got 0"),
        ("pow(1, 2, 3)", 0, 1, "pow takes 2 arguments, got 3"),
        # unknown names
        ("t", 0, 1, "unknown name 't': only T and pi are known"),
        ("2*x", 0, 3, "unknown name 'x': only T and pi are known"),
        ("PI", 0, 1, "only T and pi are known (names are case-sensitive)"),
        ("time + 1", 0, 1, "unknown name 'time'"),
        ("foo(1)", 0, 1, "unknown function 'foo'"),
        ("sin + 1", 0, 1, "'sin' is a function"),
        # syntax
        ("", 0, 1, "empty expression"),
        ("   ", 0, 1, "empty expression"),
        ("(1+2", 0, 1, "unclosed '('"),
        ("((T < 1) ? 2 : 3", 0, 1, "unclosed '('"),
        ("1+2)", 0, 4, "unmatched ')'"),
        ("(1))", 0, 4, "unmatched ')'"),
        ("1 2", 0, 3, "missing operator before the number 2"),
        ("T T", 0, 3, "missing operator before 'T'"),
        ("T(2)", 0, 2, "missing operator before '('"),
        ("2 (3)", 0, 3, "missing operator before '('"),
        ("1 +", 0, 4, "operand was expected"),
        ("1 + * 2", 0, 5, "expected an operand before '*'"),
        ("* 2", 0, 1, "expected an operand before '*'"),
        ("()", 0, 2, "empty parentheses"),
        ("(1 + )", 0, 6, "expected an operand before ')'"),
        ("1 ? 2", 0, 3, "'?' without ':'"),
        ("(1 ? 2)", 0, 7, "expected ':' for the '?' at column 4"),
        ("1 : 2", 0, 3, "':' without a matching '?'"),
        ("1 , 2", 0, 3, "',' outside a function call"),
        ("(1 , 2)", 0, 4, "',' outside a function call"),
        ("sin(1", 0, 4, "unclosed '(' of sin"),
        ("sin(1 :", 0, 7, "expected ',' or ')' in sin"),
        ("max(1,)", 0, 7, "expected an operand before ')'"),
        ("a = 1", 0, 3, "'=' is not an operator"),
        ("T = 1", 0, 3, "use '=='"),
        ("1 & 2", 0, 3, "did you mean '&&'"),
        ("1 | 2", 0, 3, "did you mean '||'"),
        ("1 @ 2", 0, 3, "unexpected character '@'"),
        ("1 $ 2", 0, 3, "unexpected '$'"),
        ("1 ^ 2", 0, 3, "unexpected character '^'"),
        ("1.2.3", 0, 1, "malformed number '1.2.3'"),
        ("1 + 2x", 0, 5, "malformed number '2x'"),
        ("0x1F", 0, 1, "malformed number '0x1F'"),
        ("1.5f", 0, 1, "malformed number '1.5f'"),
        ("1e", 0, 1, "malformed number '1e'"),
        ("010", 0, 1, "leading zero"),
        ("1e999", 0, 1, "out of range"),
        ("99999999999999999999", 0, 1, "too large"),
        ("9223372036854775808", 0, 1, "too large"),
    ],
)
def test_errors(text: str, T: float, column: int | None, fragment: str | None) -> None:
    if fragment is None:
        compile_expr(text)(T)
        return
    e = err(text, T)
    assert fragment in e.message, e.message
    assert (e.line, e.column) == (1, column), (text, e.line, e.column, e.message)


def test_error_positions_in_the_file() -> None:
    e = err("1/0", filename="scene.ug", line=10, column=20)
    assert (e.filename, e.line, e.column) == ("scene.ug", 10, 21)
    assert str(e) == "scene.ug:10:21: division by zero at T=0"
    e = err("1 +\n  foo", filename="s.ug", line=5, column=9)
    assert (e.line, e.column) == (6, 3)
    e = err("1 +\n\n  (2\n", line=5, column=9)
    assert (e.line, e.column) == (7, 3) and e.message == "unclosed '('"
    e = err("1 +\n", line=5, column=9)  # the end of the text: just after the last newline
    assert (e.line, e.column) == (6, 1)
    e = err("sqrt(T - 3)", T=1, filename="s.ug", line=2, column=4)
    assert (e.line, e.column) == (2, 4) and e.message == "domain error in sqrt(-2) at T=1"


def test_errors_in_branches_not_taken_do_not_fire() -> None:
    e = compile_expr("T < 1 ? 1/0 : sqrt(T - 1)")
    assert e(5) == 2.0
    with pytest.raises(UfoError, match=r"division by zero at T=0\.5"):
        e(0.5)
    e = compile_expr("1/0")  # a constant that fails fails when evaluated, each time
    for T in (0, 1):
        with pytest.raises(UfoError, match=f"division by zero at T={T}"):
            e(T)


def test_limits() -> None:
    ok = "(" * MAX_DEPTH + "T" + ")" * MAX_DEPTH
    assert compile_expr(ok)(2.0) == 2.0
    deep = "(" * (MAX_DEPTH + 1) + "T" + ")" * (MAX_DEPTH + 1)
    with pytest.raises(LimitError, match="nested more than 200 levels"):
        compile_expr(deep)
    assert ev("-" * MAX_DEPTH + "1") == 1
    with pytest.raises(LimitError) as info:
        compile_expr("-" * 300 + "1")
    assert info.value.column == MAX_DEPTH + 2  # where the operand of the 201st '-' begins
    with pytest.raises(LimitError):
        compile_expr("sin(" * 300 + "1" + ")" * 300)
    with pytest.raises(LimitError):
        compile_expr("1?" * 300 + "1" + ":1" * 300)
    with pytest.raises(LimitError):
        compile_expr("1+(" * 300 + "1" + ")" * 300)
    assert compile_expr("-(" * 90 + "T" + ")" * 90)(1.0) == 1.0
    long = "1" + "+1" * (MAX_LENGTH // 2)
    with pytest.raises(LimitError, match="characters long") as info:
        compile_expr(long, line=3, column=7)
    assert (info.value.line, info.value.column) == (3, 7)


def stack_depth() -> int:
    n, frame = 0, sys._getframe()
    while frame is not None:
        n, frame = n + 1, frame.f_back
    return n


def test_a_deep_caller_gets_a_limit_error_not_a_recursion_error() -> None:
    deep = "(" * MAX_DEPTH + "T" + ")" * MAX_DEPTH  # about 400 frames to parse
    e = compile_expr("-" * (MAX_DEPTH - 1) + "T")  # about 200 frames to evaluate

    def nest(n: int, action: Callable[[], object]) -> object:
        return nest(n - 1, action) if n else action()

    room = sys.getrecursionlimit() - stack_depth() - 120  # leave about 120 frames
    with pytest.raises(LimitError):
        nest(room, lambda: compile_expr(deep))
    with pytest.raises(LimitError):
        nest(room, lambda: e(1.0))
    assert e(1.0) == -1.0


def test_limits_length_boundary() -> None:
    assert ev("1" + " " * (MAX_LENGTH - 1)) == 1
    with pytest.raises(LimitError):
        compile_expr("1" + " " * MAX_LENGTH)


def test_non_finite_time() -> None:
    e = compile_expr("T + 1")
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(UfoError, match="not finite"):
            e(bad)


# --------------------------------------------------------------------------------------------
# the Expr object


def test_expr_attributes() -> None:
    e = compile_expr("T*5+5", filename="f.ug", line=3, column=4)
    assert e.text == "T*5+5"
    assert e.uses_time
    assert (e.filename, e.line, e.column) == ("f.ug", 3, 4)
    assert not compile_expr("1 + 2*pi").uses_time
    assert compile_expr("0 ? T : 1").uses_time  # T occurs, even where it is not evaluated
    assert same(compile_expr("1 + 2")(123.0), 3)
    assert same(compile_expr("T")(2), 2.0)  # T is a double even when given an int
    assert "T*5+5" in repr(e)


def test_compiled_once(monkeypatch: pytest.MonkeyPatch) -> None:
    e = compile_expr(UGSTAR_SMALLER)

    def boom(*args: object) -> None:
        raise AssertionError("re-tokenized at call time")

    monkeypatch.setattr(expr_module, "tokenize", boom)
    monkeypatch.setattr(expr_module, "_Parser", boom)
    assert [e(T) for T in (0, 75, 100)] == [2.5, 1.25, 0.0]


def test_no_python_eval_anywhere() -> None:
    banned = {"eval", "exec", "compile", "__import__", "getattr", "globals", "locals", "vars"}
    folder = Path(expr_module.__file__).parent
    files = sorted(folder.glob("expr*.py"))
    assert [f.name for f in files] == ["expr.py", "expr_nodes.py", "expr_text.py"]
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in banned, (path.name, node.func.id)


# --------------------------------------------------------------------------------------------
# format_number

UFO_NUMBER = re.compile(r"-?[0-9]+(\.[0-9]+)?(e[+-][0-9]+)?")


@pytest.mark.parametrize(
    ("x", "text"),
    [
        (3, "3"),
        (-7, "-7"),
        (0, "0"),
        (2**63 - 1, "9223372036854775807"),
        (0.0, "0"),
        (-0.0, "0"),
        (2.5, "2.5"),
        (-2.5, "-2.5"),
        (0.1, "0.1"),
        (-0.5, "-0.5"),
        (1 / 3, "0.3333333333333333"),
        (480.0, "480"),
        (-35.0, "-35"),
        (1e16, "1e+16"),
        (1.5e300, "1.5e+300"),
        (1e-5, "1e-05"),
        (5e-324, "5e-324"),
        (123456789012345.0, "123456789012345"),
    ],
)
def test_format_number(x: float | int, text: str) -> None:
    assert format_number(x) == text


@pytest.mark.parametrize("x", [math.inf, -math.inf, math.nan])
def test_format_number_non_finite(x: float) -> None:
    with pytest.raises(UfoError, match="expression gave a non-finite value"):
        format_number(x)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_format_number_round_trips(x: float) -> None:
    text = format_number(x)
    assert float(text) == x
    assert text not in ("-0", "-0.0")
    assert UFO_NUMBER.fullmatch(text), text
    assert "inf" not in text and "nan" not in text


# --------------------------------------------------------------------------------------------
# hypothesis: token soups never raise anything but UfoError, and never hang

SOUP_TOKENS = [
    "0", "1", "2", "7", "12", "1.5", ".5", "1.", "1e-3", "2.5E+2", "1e308", "9223372036854775807",
    "010", "1e", "T", "pi", "t", "x", "PI", "sin", "cos", "atan2", "sqrt", "log", "pow", "min",
    "abs", "floor", "foo", "(", ")", ")", "(", ",", "?", ":", "+", "-", "*", "/", "%", "!", "<",
    ">", "<=", ">=", "==", "!=", "&&", "||", "=", "&", "|", "$", "@", "\\", "\\\n", "\n", " ",
    "\t", ".", "_", "é",
]  # fmt: skip


@settings(max_examples=4 * N, deadline=1000, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(st.sampled_from(SOUP_TOKENS), max_size=40),
    st.lists(st.sampled_from(["", " ", "  "]), min_size=40, max_size=40),
)
def test_token_soup_only_raises_ufo_error(tokens: list[str], gaps: list[str]) -> None:
    text = "".join(tok + gap for tok, gap in zip(tokens, gaps, strict=False))
    try:
        e = compile_expr(text, filename="soup.ug", line=3, column=5)
    except UfoError as exc:
        assert exc.line is not None and exc.line >= 3 and exc.column is not None
        assert exc.column >= 1
        return
    for T in (0.0, 1.0, -2.5, 50.0, 1e300, -1e-300):
        try:
            value = e(T)
        except UfoError as exc:
            assert exc.line is not None and exc.column is not None
            continue
        assert type(value) in (int, float)
        assert isinstance(value, int) or math.isfinite(value)
        format_number(value)


@settings(max_examples=N, deadline=2000)
@given(st.text(max_size=200))
def test_arbitrary_text_only_raises_ufo_error(text: str) -> None:
    try:
        e = compile_expr(text)
    except UfoError:
        return
    try:
        format_number(e(1.0))
    except UfoError:
        pass


# --------------------------------------------------------------------------------------------
# hypothesis: random expression trees, rendered and compared with a direct evaluation

INT_MIN, INT_MAX = -(2**63), 2**63 - 1


class RefError(Exception):
    def __init__(self, kind: str) -> None:
        super().__init__(kind)
        self.kind = kind


DOUBLE_FUNCS = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "sqrt": math.sqrt, "exp": math.exp, "log": math.log,
    "floor": lambda x: float(math.floor(x)), "ceil": lambda x: float(math.ceil(x)),
    "atan2": math.atan2, "pow": math.pow,
}  # fmt: skip
ARITY = {name: 2 if name in ("atan2", "pow", "min", "max") else 1 for name in DOUBLE_FUNCS}
ARITY.update(abs=1, min=2, max=2)
PREC = {"||": 1, "&&": 2, "==": 3, "!=": 3, "<": 4, ">": 4, "<=": 4, ">=": 4,
        "+": 5, "-": 5, "*": 6, "/": 6, "%": 6}  # fmt: skip


def ctype(tree: tuple) -> type:
    """The static C type of a tree: int or float (for double)."""
    kind = tree[0]
    if kind == "int":
        return int
    if kind in ("float", "T", "pi"):
        return float
    if kind == "un":
        return int if tree[1] == "!" else ctype(tree[2])
    if kind == "bin":
        op = tree[1]
        if PREC[op] <= 4:
            return int
        return float if float in (ctype(tree[2]), ctype(tree[3])) else int
    if kind == "tern":
        return float if float in (ctype(tree[2]), ctype(tree[3])) else int
    name, args = tree[1], tree[2]
    if name == "abs":
        return ctype(args[0])
    if name in ("min", "max"):
        return float if float in (ctype(args[0]), ctype(args[1])) else int
    return float


def finite(x: float) -> float:
    if math.isinf(x) or math.isnan(x):
        raise RefError("overflow")
    return x


def checked(x: int) -> int:
    if not INT_MIN <= x <= INT_MAX:
        raise RefError("overflow")
    return x


def c_div(a: int, b: int) -> int:
    q = abs(a) // abs(b)
    return -q if (a < 0) != (b < 0) else q


def reference(tree: tuple, T: float) -> int | float:
    """Evaluate a tree directly, as a C compiler with 64-bit ints would."""
    kind = tree[0]
    if kind in ("int", "float"):
        return tree[1]
    if kind == "T":
        return T
    if kind == "pi":
        return math.pi
    if kind == "un":
        v = reference(tree[2], T)
        if tree[1] == "!":
            return 1 if v == 0 else 0
        if tree[1] == "+":
            return v
        return checked(-v) if isinstance(v, int) else -v
    if kind == "tern":
        want = ctype(tree)
        v = reference(tree[2], T) if reference(tree[1], T) != 0 else reference(tree[3], T)
        return float(v) if want is float else v
    if kind == "call":
        name, args = tree[1], tree[2]
        values = [reference(a, T) for a in args]
        if name == "abs":
            (v,) = values
            return checked(abs(v)) if isinstance(v, int) else abs(v)
        if name in ("min", "max"):
            if ctype(tree) is float:
                values = [float(v) for v in values]
            x, y = values
            if name == "min":
                return x if x <= y else y
            return x if x >= y else y
        try:
            return finite(DOUBLE_FUNCS[name](*[float(v) for v in values]))
        except ValueError:
            raise RefError("domain") from None
        except OverflowError:
            raise RefError("overflow") from None
    op = tree[1]
    if op == "&&":
        return 1 if reference(tree[2], T) != 0 and reference(tree[3], T) != 0 else 0
    if op == "||":
        return 1 if reference(tree[2], T) != 0 or reference(tree[3], T) != 0 else 0
    a = reference(tree[2], T)
    b = reference(tree[3], T)
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
    if op in ("<", ">", "<=", ">=", "==", "!="):
        result = {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b, "==": a == b,
                  "!=": a != b}[op]  # fmt: skip
        return 1 if result else 0
    if isinstance(a, float):
        if op in "/%" and b == 0.0:
            raise RefError("division" if op == "/" else "modulo")
        if op == "%":
            return math.fmod(a, b)
        return finite({"+": a + b, "-": a - b, "*": a * b, "/": a / b if b else 0.0}[op])
    if op in "/%" and b == 0:
        raise RefError("division" if op == "/" else "modulo")
    if op == "+":
        return checked(a + b)
    if op == "-":
        return checked(a - b)
    if op == "*":
        return checked(a * b)
    if op == "/":
        return checked(c_div(a, b))
    return a - b * c_div(a, b)


def render(tree: tuple, full: bool) -> tuple[str, int]:
    """C text for a tree and its precedence (8 for atoms); ``full`` parenthesizes everything."""

    def sub(child: tuple, need: bool) -> str:
        text, prec = render(child, full)
        return f"({text})" if (need(prec) or (full and prec < 8)) else text

    kind = tree[0]
    if kind == "int":
        return str(tree[1]), 8
    if kind == "float":
        return repr(tree[1]), 8
    if kind == "T":
        return "T", 8
    if kind == "pi":
        return "pi", 8
    if kind == "un":
        text = sub(tree[2], lambda prec: prec < 7)
        space = " " if text[0] in "+-" else ""
        return f"{tree[1]}{space}{text}", 7
    if kind == "bin":
        p = PREC[tree[1]]
        left = sub(tree[2], lambda prec: prec < p)  # left to right: (a-b)-c needs none
        right = sub(tree[3], lambda prec: prec <= p)  # a-(b-c) does
        return f"{left} {tree[1]} {right}", p
    if kind == "tern":
        cond = sub(tree[1], lambda prec: prec <= 0)  # the condition is a ||-expression
        middle = sub(tree[2], lambda prec: False)  # the middle is any expression
        other = sub(tree[3], lambda prec: False)  # ?: groups right to left
        return f"{cond} ? {middle} : {other}", 0
    args = ", ".join(render(a, full)[0] for a in tree[2])
    return f"{tree[1]}({args})", 8


SMALL_INTS = st.integers(0, 9).map(lambda n: ("int", n))
LEAVES = st.one_of(
    SMALL_INTS,
    st.integers(0, 100).map(lambda n: ("int", n)),
    st.integers(0, INT_MAX).map(lambda n: ("int", n)),
    st.sampled_from([0.5, 2.5, 12.5, 0.1, 0.0, 1.0, 100.0]).map(lambda x: ("float", x)),
    st.floats(0, 1e308, allow_nan=False, allow_infinity=False).map(lambda x: ("float", x)),
    st.just(("T",)),
    st.just(("T",)),
    st.just(("pi",)),
)


def extend(children: st.SearchStrategy[tuple]) -> st.SearchStrategy[tuple]:
    return st.one_of(
        st.tuples(st.just("un"), st.sampled_from(["-", "+", "!"]), children),
        st.tuples(st.just("bin"), st.sampled_from(sorted(PREC)), children, children),
        st.tuples(st.just("tern"), children, children, children),
        st.sampled_from(sorted(ARITY)).flatmap(
            lambda name: st.tuples(
                st.just("call"),
                st.just(name),
                st.lists(children, min_size=ARITY[name], max_size=ARITY[name]),
            )
        ),
    )


TREES = st.recursive(LEAVES, extend, max_leaves=25)


def extend_ints(children: st.SearchStrategy[tuple]) -> st.SearchStrategy[tuple]:
    """Operators only: where C's integer rules and the precedence table show."""
    ops = st.sampled_from([*sorted(PREC), "/", "%", "%", "*", "-", "&&", "||"])
    binary = st.tuples(st.just("bin"), ops, children, children)
    return st.one_of(
        st.tuples(st.just("un"), st.sampled_from(["-", "-", "!", "+"]), children),
        binary,
        binary,
        binary,
        st.tuples(st.just("tern"), children, children, children),
    )


def small_leaf(n: int) -> tuple:
    if n == 10:
        return ("float", 2.5)
    if n == 11:
        return ("T",)
    return ("int", n) if n >= 0 else ("un", "-", ("int", -n))


# Mostly small ints, negative ones through unary minus, with the odd double and T.
OPERATOR_TREES = st.recursive(st.integers(-9, 11).map(small_leaf), extend_ints, max_leaves=12)


TIMES = st.one_of(
    st.sampled_from([0.0, 1.0, -1.0, 0.5, 50.0, 12.5, -0.0]),
    st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False),
    st.floats(allow_nan=False, allow_infinity=False),
)
KINDS = {
    "division": "division by zero",
    "modulo": "modulo by zero",
    "domain": "domain error",
    "overflow": "overflow",
}


def check_against_reference(tree: tuple, full: bool, times: list[float]) -> None:
    text, _ = render(tree, full)
    e = compile_expr(text)
    for T in times:
        try:
            want = reference(tree, T)
        except RefError as exc:
            with pytest.raises(UfoError) as info:
                e(T)
            assert KINDS[exc.kind] in info.value.message, (text, T, info.value.message)
            continue
        got = e(T)
        assert type(got) is type(want), (text, T, got, want)
        if isinstance(want, float):
            assert repr(got) == repr(want), (text, T, got, want)
        else:
            assert got == want, (text, T, got, want)


@settings(max_examples=6 * N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(TREES, st.booleans(), st.lists(TIMES, min_size=1, max_size=3))
def test_differential_against_direct_evaluation(
    tree: tuple, full: bool, times: list[float]
) -> None:
    check_against_reference(tree, full, times)


@settings(max_examples=6 * N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(OPERATOR_TREES, st.booleans(), st.sampled_from([-1.5, 0.0, 2.0, 7.25]))
def test_differential_operators_on_small_numbers(tree: tuple, full: bool, T: float) -> None:
    check_against_reference(tree, full, [T])


def test_every_pair_of_binary_operators() -> None:
    """``a op1 b op2 c`` without parentheses groups as C's precedence table says."""
    leaves = [("int", 0), ("int", 1), ("int", 2), ("int", 5), ("un", "-", ("int", 3)), ("T",)]
    for op1, op2 in itertools.product(PREC, repeat=2):
        for a, b, c in itertools.product(leaves, repeat=3):
            if PREC[op2] > PREC[op1]:
                tree = ("bin", op1, a, ("bin", op2, b, c))
            else:
                tree = ("bin", op2, ("bin", op1, a, b), c)
            flat = f"{render(a, False)[0]} {op1} {render(b, False)[0]} {op2} {render(c, False)[0]}"
            assert render(tree, False)[0] == flat  # no parentheses needed, none written
            check_against_reference(tree, False, [2.5])


@settings(max_examples=3 * N, deadline=None)
@given(st.one_of(TREES, OPERATOR_TREES))
def test_minimal_and_full_parentheses_agree(tree: tuple) -> None:
    a = compile_expr(render(tree, False)[0])
    b = compile_expr(render(tree, True)[0])
    for T in (0.0, 1.5, -3.0):
        try:
            x = a(T)
        except UfoError as exc:
            with pytest.raises(UfoError) as info:
                b(T)
            assert info.value.message == exc.message
            continue
        assert repr(b(T)) == repr(x)
