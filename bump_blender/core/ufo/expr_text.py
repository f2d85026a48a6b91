"""The text side of the ``$…$`` expressions (:mod:`.expr`): their limits and functions, numbers
written as C prints them, where a character stands in its file, and the tokenizer."""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Callable
from typing import Any

from ..errors import UfoError

MAX_LENGTH = 10_000
"""The longest expression text accepted, in characters."""

MAX_DEPTH = 200
"""How deeply sub-expressions may nest. Each parenthesis, unary operator, function argument,
``?:`` branch and step down the precedence ladder (the right operand of a tighter operator)
counts one level; a chain of operators of one precedence (``1+2+3+…``) does not nest."""

FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "atan2": 2, "sqrt": 1,
    "abs": 1, "floor": 1, "ceil": 1, "min": 2, "max": 2, "pow": 2, "exp": 1, "log": 1,
}  # fmt: skip
"""The functions an expression may call, with the number of arguments each takes."""

INF = math.inf
INT_MIN = -(2**63)
INT_MAX = 2**63 - 1
INT = "int"
DOUBLE = "double"

Where = tuple[str | None, int, int]
Fn = Callable[[float], Any]


# --------------------------------------------------------------------------------------------
# numbers out


def format_number(x: float | int) -> str:
    """Render an expression's value as a UFO number field.

    Integers print as integers. A double prints as the shortest text that reads back as the same
    double (Python's ``repr``), without a trailing ``.0`` (``480.0`` prints ``480``), so the text
    is always ``-?digits[.digits][e±digits]``. Zero prints ``0``, never ``-0``. An infinite or NaN
    value raises :class:`UfoError` "expression gave a non-finite value".
    """
    if isinstance(x, int):
        return str(int(x))
    try:
        value = float(x)
    except (TypeError, ValueError, OverflowError) as exc:
        raise UfoError(f"expression gave a value that is not a number: {x!r}") from exc
    if not -INF < value < INF:
        raise UfoError("expression gave a non-finite value")
    if value == 0.0:
        return "0"
    text = repr(value)
    if text.endswith(".0"):
        text = text[:-2]
    return text


def show_number(x: object) -> str:
    """A number for a message (never raises)."""
    try:
        # format_number turns what float() refuses into a UfoError: any object will do
        return format_number(x)  # type: ignore[arg-type]
    except UfoError:
        return repr(x)


# --------------------------------------------------------------------------------------------
# source positions


class ExprSource:
    """The expression text and where it stands in its file."""

    def __init__(self, text: str, filename: str | None, line: int | None, column: int | None):
        self.text = text
        self.filename = filename
        self.line = 1 if line is None else line
        self.column = 1 if column is None else column
        self.newlines = [i for i, c in enumerate(text) if c == "\n"]

    def where(self, index: int) -> Where:
        """File, line and column of ``text[index]`` (``index == len(text)``: just past the end)."""
        k = bisect.bisect_left(self.newlines, index)
        if k == 0:
            return self.filename, self.line, self.column + index
        return self.filename, self.line + k, index - self.newlines[k - 1]

    def error(self, message: str, index: int, cls: type[UfoError] = UfoError) -> UfoError:
        filename, line, column = self.where(index)
        return cls(message, filename, line, column)


def runtime_error(message: str, where: Where, T: float) -> UfoError:
    filename, line, column = where
    return UfoError(f"{message} at T={show_number(T)}", filename, line, column)


# --------------------------------------------------------------------------------------------
# tokens


class ExprToken:
    __slots__ = ("index", "kind", "value")

    def __init__(self, kind: str, value: Any, index: int) -> None:
        self.kind = kind  # "num", "name", "op" or "end"
        self.value = value
        self.index = index

    def describe(self) -> str:
        if self.kind == "end":
            return "the end of the expression"
        if self.kind == "num":
            return f"the number {show_number(self.value)}"
        return f"'{self.value}'"


_NUMBER = re.compile(r"[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?")
_NUMBER_TAIL = re.compile(r"[A-Za-z0-9_.]*")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_WORD_CHARS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.")
_OPS2 = frozenset({"<=", ">=", "==", "!=", "&&", "||"})
_OPS1 = frozenset("()+-*/%!<>?:,")
_SPACE = frozenset(" \t\r\n\f\v")
_HINTS = {
    "=": "'=' is not an operator here (use '==' to compare)",
    "&": "'&' is not an operator here (did you mean '&&'?)",
    "|": "'|' is not an operator here (did you mean '||'?)",
    "$": "unexpected '$' (a '$' ends the expression)",
    "\\": "unexpected '\\' (a backslash may only end a line)",
}


def tokenize(src: ExprSource) -> list[ExprToken]:
    text = src.text
    n = len(text)
    toks: list[ExprToken] = []
    i = 0
    while i < n:
        c = text[i]
        if c in _SPACE:
            i += 1
            continue
        if c == "\\":
            if text.startswith("\n", i + 1):
                i += 2
                continue
            if text.startswith("\r\n", i + 1):
                i += 3
                continue
            raise src.error(_HINTS["\\"], i)
        if "0" <= c <= "9" or (c == "." and i + 1 < n and "0" <= text[i + 1] <= "9"):
            m = _NUMBER.match(text, i)
            assert m is not None
            j = m.end()
            if j < n and text[j] in _WORD_CHARS:
                tail = _NUMBER_TAIL.match(text, j)
                assert tail is not None
                raise src.error(f"malformed number '{text[i : tail.end()]}'", i)
            toks.append(ExprToken("num", number_value(src, text[i:j], i), i))
            i = j
            continue
        if c == "_" or ("a" <= c <= "z") or ("A" <= c <= "Z"):
            m = _NAME.match(text, i)
            assert m is not None
            toks.append(ExprToken("name", m.group(), i))
            i = m.end()
            continue
        two = text[i : i + 2]
        if two in _OPS2:
            toks.append(ExprToken("op", two, i))
            i += 2
            continue
        if c in _OPS1:
            toks.append(ExprToken("op", c, i))
            i += 1
            continue
        if c in _HINTS:
            raise src.error(_HINTS[c], i)
        shown = repr(c) if c.isprintable() else f"U+{ord(c):04X}"
        raise src.error(f"unexpected character {shown}", i)
    toks.append(ExprToken("end", None, n))
    return toks


def number_value(src: ExprSource, s: str, index: int) -> int | float:
    if "." in s or "e" in s or "E" in s:
        value = float(s)
        if value == INF:
            raise src.error(f"number '{s}' is out of range", index)
        return value
    if len(s) > 1 and s[0] == "0":
        raise src.error(
            f"integer '{s}' has a leading zero (C would read it as octal); "
            f"write {s.lstrip('0') or '0'}",
            index,
        )
    if len(s) > 19 or int(s) > INT_MAX:
        raise src.error(f"integer '{s}' is too large (the limit is {INT_MAX})", index)
    return int(s)
