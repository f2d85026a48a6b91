"""The safe evaluator for the ``$…$`` fields of ``meval`` and ``mexecute`` (semantics §15).

A ``$…$`` field holds a C expression of ``T``, the global time. :func:`compile_expr` reads the
text once (a hand-written tokenizer and a precedence-climbing parser) and turns it into a tree of
small closures; the :class:`Expr` it returns is then called once per frame with the time. Python
``eval``/``exec``/``compile`` are never used: the only names an expression can reach are ``T``,
``pi`` and the functions listed in :data:`FUNCTIONS`.

The language
    numbers as C writes them (``12``, ``1.5``, ``.5``, ``1.``, ``1e-3``, ``2.5E+2``; an integer
    with a leading zero is refused, because C would read it as octal), ``T``, ``pi``, parentheses,
    unary ``- + !``, ``* / %``, ``+ -``, ``< > <= >=``, ``== !=``, ``&&``, ``||`` and ``?:``, in C's
    order of precedence from tightest to loosest. Binary operators group left to right, ``?:``
    right to left. The functions are sin cos tan asin acos atan atan2 sqrt abs floor ceil min max
    pow exp log (radians, as in C; ``atan2 min max pow`` take two arguments, the others one).
    A backslash at the end of a line is a line continuation (the report's robot writes its long
    ``mexecute`` fields that way) and counts as white space. ``--`` is read as two minus signs.

C number semantics
    Every sub-expression has a static C type, ``int`` or ``double``, fixed when the text is
    compiled. Integer literals are ``int``; ``T``, ``pi`` and decimal literals are ``double``.
    ``int op int`` stays ``int`` (division truncates toward zero, ``%`` takes the sign of the
    dividend); a ``double`` on either side makes the operation ``double`` (``%`` is then C's
    ``fmod``). The branches of ``?:`` are brought to their common type, as C does, so
    ``1 ? 2 : 3.5`` is the double ``2.0``. Comparisons, ``!``, ``&&`` and ``||`` give the ints 1 and
    0; ``&&``, ``||`` and ``?:`` evaluate only what they need. ``sin``…``pow`` give doubles;
    ``floor`` and ``ceil`` give doubles as in C; ``abs``, ``min`` and ``max`` keep the common type
    of their arguments. Integers are 64-bit: a result outside ``[-2**63, 2**63 - 1]`` is an error.

Errors
    Every failure is a :class:`~bump_blender.core.errors.UfoError` that points at the offending
    token: a syntax error (unbalanced parentheses, a missing operator, a missing operand, an
    empty expression, a malformed number), an unknown name, a wrong number of arguments, or,
    when the expression is evaluated, division or modulo by zero, a domain error (``sqrt(-1)``,
    ``log(0)``, ``asin(2)``) or an overflow; the latter name the operator or function and the
    value of ``T``. A text longer than :data:`MAX_LENGTH` characters or nested deeper than
    :data:`MAX_DEPTH` levels is a :class:`~bump_blender.core.errors.LimitError`.
"""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Callable
from typing import Any

from .errors import LimitError, UfoError

__all__ = ["FUNCTIONS", "MAX_DEPTH", "MAX_LENGTH", "Expr", "compile_expr", "format_number"]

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

_INF = math.inf
_INT_MIN = -(2**63)
_INT_MAX = 2**63 - 1
_INT = "int"
_DOUBLE = "double"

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
    if not -_INF < value < _INF:
        raise UfoError("expression gave a non-finite value")
    if value == 0.0:
        return "0"
    text = repr(value)
    if text.endswith(".0"):
        text = text[:-2]
    return text


def _show(x: object) -> str:
    """A number for a message (never raises)."""
    try:
        return format_number(x)  # type: ignore[arg-type]
    except UfoError:
        return repr(x)


# --------------------------------------------------------------------------------------------
# source positions


class _Source:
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


def _runtime(message: str, where: Where, T: float) -> UfoError:
    filename, line, column = where
    return UfoError(f"{message} at T={_show(T)}", filename, line, column)


# --------------------------------------------------------------------------------------------
# tokens


class _Tok:
    __slots__ = ("index", "kind", "value")

    def __init__(self, kind: str, value: Any, index: int) -> None:
        self.kind = kind  # "num", "name", "op" or "end"
        self.value = value
        self.index = index

    def describe(self) -> str:
        if self.kind == "end":
            return "the end of the expression"
        if self.kind == "num":
            return f"the number {_show(self.value)}"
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


def _tokenize(src: _Source) -> list[_Tok]:
    text = src.text
    n = len(text)
    toks: list[_Tok] = []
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
            toks.append(_Tok("num", _number_value(src, text[i:j], i), i))
            i = j
            continue
        if c == "_" or ("a" <= c <= "z") or ("A" <= c <= "Z"):
            m = _NAME.match(text, i)
            assert m is not None
            toks.append(_Tok("name", m.group(), i))
            i = m.end()
            continue
        two = text[i : i + 2]
        if two in _OPS2:
            toks.append(_Tok("op", two, i))
            i += 2
            continue
        if c in _OPS1:
            toks.append(_Tok("op", c, i))
            i += 1
            continue
        if c in _HINTS:
            raise src.error(_HINTS[c], i)
        shown = repr(c) if c.isprintable() else f"U+{ord(c):04X}"
        raise src.error(f"unexpected character {shown}", i)
    toks.append(_Tok("end", None, n))
    return toks


def _number_value(src: _Source, s: str, index: int) -> int | float:
    if "." in s or "e" in s or "E" in s:
        value = float(s)
        if value == _INF:
            raise src.error(f"number '{s}' is out of range", index)
        return value
    if len(s) > 1 and s[0] == "0":
        raise src.error(
            f"integer '{s}' has a leading zero (C would read it as octal); "
            f"write {s.lstrip('0') or '0'}",
            index,
        )
    if len(s) > 19 or int(s) > _INT_MAX:
        raise src.error(f"integer '{s}' is too large (the limit is {_INT_MAX})", index)
    return int(s)


# --------------------------------------------------------------------------------------------
# nodes: a closure of T with a static C type


class _Node:
    __slots__ = ("fn", "typ", "uses_t")

    def __init__(self, fn: Fn, typ: str, uses_t: bool) -> None:
        self.fn = fn
        self.typ = typ
        self.uses_t = uses_t


def _const_fn(value: Any) -> Fn:
    def fn(T: float) -> Any:
        return value

    return fn


def _folded(node: _Node) -> _Node:
    """Replace a node that does not depend on T by its value, unless evaluating it fails (a
    failing constant, ``1/0`` say, must fail only when and if it is evaluated)."""
    if not node.uses_t:
        try:
            value = node.fn(0.0)
        except UfoError:
            return node
        node.fn = _const_fn(value)
    return node


def _to_double(node: _Node) -> _Node:
    if node.typ == _DOUBLE:
        return node
    f = node.fn

    def fn(T: float) -> float:
        return float(f(T))

    return _folded(_Node(fn, _DOUBLE, node.uses_t))


def _common(a: str, b: str) -> str:
    return _DOUBLE if _DOUBLE in (a, b) else _INT


# Binary steps: step(a, b, T) -> value, for operands already of the step's type.

_Step = Callable[[Any, Any, float], Any]
_COMPARE: dict[str, _Step] = {
    "<": lambda a, b, T: 1 if a < b else 0,
    ">": lambda a, b, T: 1 if a > b else 0,
    "<=": lambda a, b, T: 1 if a <= b else 0,
    ">=": lambda a, b, T: 1 if a >= b else 0,
    "==": lambda a, b, T: 1 if a == b else 0,
    "!=": lambda a, b, T: 1 if a != b else 0,
}


def _int_step(op: str, w: Where) -> _Step:
    overflow = f"integer overflow in '{op}'"
    if op == "+":

        def step(a: int, b: int, T: float) -> int:
            r = a + b
            if _INT_MIN <= r <= _INT_MAX:
                return r
            raise _runtime(overflow, w, T)

    elif op == "-":

        def step(a: int, b: int, T: float) -> int:
            r = a - b
            if _INT_MIN <= r <= _INT_MAX:
                return r
            raise _runtime(overflow, w, T)

    elif op == "*":

        def step(a: int, b: int, T: float) -> int:
            r = a * b
            if _INT_MIN <= r <= _INT_MAX:
                return r
            raise _runtime(overflow, w, T)

    elif op == "/":

        def step(a: int, b: int, T: float) -> int:
            if b == 0:
                raise _runtime("division by zero", w, T)
            q = abs(a) // abs(b)
            if (a < 0) != (b < 0):
                q = -q
            if q <= _INT_MAX:
                return q
            raise _runtime(overflow, w, T)

    else:  # "%"

        def step(a: int, b: int, T: float) -> int:
            if b == 0:
                raise _runtime("modulo by zero", w, T)
            r = abs(a) % abs(b)
            return -r if a < 0 else r

    return step


def _double_step(op: str, w: Where) -> _Step:
    overflow = f"overflow in '{op}'"
    if op == "+":

        def step(a: float, b: float, T: float) -> float:
            r = a + b
            if -_INF < r < _INF:
                return r
            raise _runtime(overflow, w, T)

    elif op == "-":

        def step(a: float, b: float, T: float) -> float:
            r = a - b
            if -_INF < r < _INF:
                return r
            raise _runtime(overflow, w, T)

    elif op == "*":

        def step(a: float, b: float, T: float) -> float:
            r = a * b
            if -_INF < r < _INF:
                return r
            raise _runtime(overflow, w, T)

    elif op == "/":

        def step(a: float, b: float, T: float) -> float:
            if b == 0.0:
                raise _runtime("division by zero", w, T)
            r = a / b
            if -_INF < r < _INF:
                return r
            raise _runtime(overflow, w, T)

    else:  # "%"
        fmod = math.fmod

        def step(a: float, b: float, T: float) -> float:
            if b == 0.0:
                raise _runtime("modulo by zero", w, T)
            return fmod(a, b)

    return step


def _make_step(op: str, typ: str, w: Where) -> tuple[_Step, str]:
    """The step for ``a op b`` with both operands of type ``typ``, and its result type."""
    if op in _COMPARE:
        return _COMPARE[op], _INT
    return (_double_step(op, w) if typ == _DOUBLE else _int_step(op, w)), typ


def _acc_to_double(step: _Step) -> _Step:
    def widened(a: Any, b: Any, T: float) -> Any:
        return step(float(a), b, T)

    return widened


# Functions: (math function, kind) where kind says how argument and result types work.

_DOUBLE_FUNCS: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "sqrt": math.sqrt, "exp": math.exp, "log": math.log,
    "floor": lambda x: float(math.floor(x)), "ceil": lambda x: float(math.ceil(x)),
    "atan2": math.atan2, "pow": math.pow,
}  # fmt: skip


def _call_node(name: str, args: list[_Node], w: Where) -> _Node:
    uses_t = any(a.uses_t for a in args)
    if name in _DOUBLE_FUNCS:
        mf = _DOUBLE_FUNCS[name]
        fns = [_to_double(a).fn for a in args]

        def fail(exc: Exception, values: tuple[float, ...], T: float) -> UfoError:
            shown = f"{name}({', '.join(_show(v) for v in values)})"
            if isinstance(exc, ValueError):
                return _runtime(f"domain error in {shown}", w, T)
            return _runtime(f"overflow in {shown}", w, T)

        if len(fns) == 1:
            (f,) = fns

            def fn(T: float) -> float:
                x = f(T)
                try:
                    r = mf(x)
                except (ValueError, OverflowError) as exc:
                    raise fail(exc, (x,), T) from None
                if -_INF < r < _INF:
                    return r
                raise fail(OverflowError(), (x,), T)

        else:
            f, g = fns

            def fn(T: float) -> float:
                x = f(T)
                y = g(T)
                try:
                    r = mf(x, y)
                except (ValueError, OverflowError) as exc:
                    raise fail(exc, (x, y), T) from None
                if -_INF < r < _INF:
                    return r
                raise fail(OverflowError(), (x, y), T)

        return _folded(_Node(fn, _DOUBLE, uses_t))

    if name == "abs":
        (a,) = args
        f = a.fn
        if a.typ == _DOUBLE:

            def fn(T: float) -> Any:
                return abs(f(T))

        else:

            def fn(T: float) -> Any:
                r = abs(f(T))
                if r <= _INT_MAX:
                    return r
                raise _runtime("integer overflow in abs", w, T)

        return _folded(_Node(fn, a.typ, uses_t))

    # min, max
    typ = _common(args[0].typ, args[1].typ)
    if typ == _DOUBLE:
        args = [_to_double(a) for a in args]
    f, g = args[0].fn, args[1].fn
    if name == "min":

        def fn(T: float) -> Any:
            x = f(T)
            y = g(T)
            return x if x <= y else y

    else:

        def fn(T: float) -> Any:
            x = f(T)
            y = g(T)
            return x if x >= y else y

    return _folded(_Node(fn, typ, uses_t))


# --------------------------------------------------------------------------------------------
# the parser

_BINARY = {
    "||": 1, "&&": 2, "==": 3, "!=": 3, "<": 4, ">": 4, "<=": 4, ">=": 4,
    "+": 5, "-": 5, "*": 6, "/": 6, "%": 6,
}  # fmt: skip
_UNARY_PREC = 7
_OPERAND_START = frozenset("(-+!")


def _starts_operand(tok: _Tok) -> bool:
    return tok.kind in ("num", "name") or (tok.kind == "op" and tok.value in "(!")


class _Parser:
    def __init__(self, src: _Source, toks: list[_Tok]) -> None:
        self.src = src
        self.toks = toks
        self.pos = 0
        self.uses_time = False

    def peek(self) -> _Tok:
        return self.toks[self.pos]

    def advance(self) -> _Tok:
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def error(self, message: str, tok: _Tok) -> UfoError:
        return self.src.error(message, tok.index)

    def where(self, tok: _Tok) -> Where:
        return self.src.where(tok.index)

    def is_op(self, tok: _Tok, value: str) -> bool:
        return tok.kind == "op" and tok.value == value

    # The token after a complete operand was not what the context wanted.
    def after_operand(self, tok: _Tok) -> UfoError:
        if _starts_operand(tok):
            return self.error(f"missing operator before {tok.describe()}", tok)
        if self.is_op(tok, ")"):
            return self.error("unmatched ')'", tok)
        if self.is_op(tok, ":"):
            return self.error("':' without a matching '?'", tok)
        if self.is_op(tok, ","):
            return self.error("',' outside a function call", tok)
        return self.error(f"unexpected {tok.describe()}", tok)

    def parse(self) -> _Node:
        first = self.peek()
        if first.kind == "end":
            raise self.error("empty expression", _Tok("end", None, 0))
        node = self.expression(0, 0)
        tok = self.peek()
        if tok.kind != "end":
            raise self.after_operand(tok)
        return node

    def expression(self, min_prec: int, depth: int) -> _Node:
        if depth > MAX_DEPTH:
            raise self.src.error(
                f"expression nested more than {MAX_DEPTH} levels deep",
                self.peek().index,
                LimitError,
            )
        lhs = self.operand(depth)
        chain_prec = 0
        steps: list[tuple[_Tok, _Node]] = []
        while True:
            tok = self.peek()
            if tok.kind != "op":
                break
            op = tok.value
            if op == "?":
                if min_prec > 0:
                    break
                if steps:
                    lhs, steps = self.chain(lhs, steps), []
                self.advance()
                middle = self.expression(0, depth + 1)
                colon = self.peek()
                if not self.is_op(colon, ":"):
                    if colon.kind == "end":
                        raise self.error("'?' without ':'", tok)
                    if _starts_operand(colon):
                        raise self.after_operand(colon)
                    raise self.error(
                        f"expected ':' for the '?' at column {self.where(tok)[2]}, "
                        f"found {colon.describe()}",
                        colon,
                    )
                self.advance()
                otherwise = self.expression(0, depth + 1)
                lhs = self.ternary(lhs, middle, otherwise)
                continue
            prec = _BINARY.get(op)
            if prec is None or prec < min_prec:
                break
            self.advance()
            rhs = self.expression(prec + 1, depth + 1)
            if steps and chain_prec != prec:
                lhs, steps = self.chain(lhs, steps), []
            chain_prec = prec
            steps.append((tok, rhs))
        if steps:
            lhs = self.chain(lhs, steps)
        return lhs

    def operand(self, depth: int) -> _Node:
        tok = self.advance()
        if tok.kind == "num":
            value = tok.value
            return _Node(_const_fn(value), _INT if isinstance(value, int) else _DOUBLE, False)
        if tok.kind == "name":
            lp = self.peek()
            if tok.value in FUNCTIONS and self.is_op(lp, "("):
                # A call, parsed here rather than in a helper to spend one Python frame less
                # per nesting level.
                self.advance()
                args: list[_Node] = []
                if self.is_op(self.peek(), ")"):
                    self.advance()
                    return self.call(tok, lp, args)
                while True:
                    args.append(self.expression(0, depth + 1))
                    after = self.peek()
                    if self.is_op(after, ","):
                        self.advance()
                    elif self.is_op(after, ")"):
                        self.advance()
                        return self.call(tok, lp, args)
                    elif after.kind == "end":
                        raise self.error(f"unclosed '(' of {tok.value}(…)", lp)
                    elif _starts_operand(after):
                        raise self.after_operand(after)
                    else:
                        raise self.error(
                            f"expected ',' or ')' in {tok.value}(…), found {after.describe()}",
                            after,
                        )
            return self.name(tok)
        if tok.kind == "op":
            op = tok.value
            if op == "(":
                if self.is_op(self.peek(), ")"):
                    raise self.error("empty parentheses", self.peek())
                inner = self.expression(0, depth + 1)
                close = self.peek()
                if self.is_op(close, ")"):
                    self.advance()
                    return inner
                if close.kind == "end":
                    raise self.error("unclosed '('", tok)
                raise self.after_operand(close)
            if op in _OPERAND_START:
                return self.unary(tok, self.expression(_UNARY_PREC, depth + 1))
            raise self.error(f"expected an operand before '{op}'", tok)
        raise self.error("the expression ends where an operand was expected", tok)

    def name(self, tok: _Tok) -> _Node:
        """A name that is not a call: T, pi, or an error."""
        name = tok.value
        if name == "T":
            self.uses_time = True
            return _Node(lambda T: T, _DOUBLE, True)
        if name == "pi":
            return _Node(_const_fn(math.pi), _DOUBLE, False)
        if name in FUNCTIONS:
            raise self.error(f"'{name}' is a function: write {name}(…)", tok)
        if self.is_op(self.peek(), "("):
            raise self.error(
                f"unknown function '{name}': the functions are {', '.join(FUNCTIONS)}", tok
            )
        hint = ""
        if name.lower() in ("t", "pi") or name.lower() in FUNCTIONS:
            hint = " (names are case-sensitive)"
        raise self.error(f"unknown name '{name}': only T and pi are known{hint}", tok)

    def call(self, name_tok: _Tok, lp: _Tok, args: list[_Node]) -> _Node:
        name = name_tok.value
        want = FUNCTIONS[name]
        if len(args) != want:
            plural = "argument" if want == 1 else "arguments"
            raise self.error(f"{name} takes {want} {plural}, got {len(args)}", name_tok)
        return _call_node(name, args, self.where(name_tok))

    # node builders

    def unary(self, tok: _Tok, a: _Node) -> _Node:
        op = tok.value
        f = a.fn
        if op == "+":
            return a
        if op == "!":

            def fn(T: float) -> int:
                return 0 if f(T) else 1

            return _folded(_Node(fn, _INT, a.uses_t))
        if a.typ == _DOUBLE:

            def fn(T: float) -> Any:
                return -f(T)

        else:
            w = self.where(tok)

            def fn(T: float) -> Any:
                r = -f(T)
                if r <= _INT_MAX:
                    return r
                raise _runtime("integer overflow in '-'", w, T)

        return _folded(_Node(fn, a.typ, a.uses_t))

    def ternary(self, cond: _Node, a: _Node, b: _Node) -> _Node:
        typ = _common(a.typ, b.typ)
        if typ == _DOUBLE:
            a, b = _to_double(a), _to_double(b)
        c, f, g = cond.fn, a.fn, b.fn

        def fn(T: float) -> Any:
            return f(T) if c(T) else g(T)

        return _folded(_Node(fn, typ, cond.uses_t or a.uses_t or b.uses_t))

    def chain(self, first: _Node, steps: list[tuple[_Tok, _Node]]) -> _Node:
        """``first op1 x1 op2 x2 …``, all of one precedence, grouped left to right."""
        uses_t = first.uses_t or any(x.uses_t for _, x in steps)
        op0 = steps[0][0].value
        if op0 in ("&&", "||"):
            fns = [first.fn] + [x.fn for _, x in steps]
            if len(fns) == 2:
                f, g = fns
                if op0 == "&&":

                    def fn(T: float) -> int:
                        return 1 if f(T) and g(T) else 0

                else:

                    def fn(T: float) -> int:
                        return 1 if f(T) or g(T) else 0

            elif op0 == "&&":

                def fn(T: float) -> int:
                    for h in fns:
                        if not h(T):
                            return 0
                    return 1

            else:

                def fn(T: float) -> int:
                    for h in fns:
                        if h(T):
                            return 1
                    return 0

            return _folded(_Node(fn, _INT, uses_t))

        if len(steps) == 1:
            tok, rhs = steps[0]
            typ = _common(first.typ, rhs.typ)
            if typ == _DOUBLE:
                first, rhs = _to_double(first), _to_double(rhs)
            step, rtyp = _make_step(tok.value, typ, self.where(tok))
            f, g = first.fn, rhs.fn

            def fn(T: float) -> Any:
                return step(f(T), g(T), T)

            return _folded(_Node(fn, rtyp, uses_t))

        acc = first.typ
        pairs: list[tuple[_Step, Fn]] = []
        for tok, rhs in steps:
            typ = _common(acc, rhs.typ)
            step, rtyp = _make_step(tok.value, typ, self.where(tok))
            if typ == _DOUBLE:
                rhs = _to_double(rhs)
                if acc == _INT:
                    step = _acc_to_double(step)
            pairs.append((step, rhs.fn))
            acc = rtyp
        f0 = first.fn
        chain = tuple(pairs)

        def fn(T: float) -> Any:
            value = f0(T)
            for step, g in chain:
                value = step(value, g(T), T)
            return value

        return _folded(_Node(fn, acc, uses_t))


# --------------------------------------------------------------------------------------------
# the public face


class Expr:
    """A compiled ``$…$`` expression: call it with the global time to get its value."""

    __slots__ = ("_fn", "_where", "column", "filename", "line", "text", "uses_time")

    def __init__(self, text: str, fn: Fn, uses_time: bool, where: Where) -> None:
        self.text = text
        self.uses_time = uses_time
        self.filename, self.line, self.column = where
        self._fn = fn
        self._where = where

    def __call__(self, T: float) -> float | int:
        t = float(T)
        if not -_INF < t < _INF:
            filename, line, column = self._where
            raise UfoError(f"the time T={t!r} is not finite", filename, line, column)
        try:
            return self._fn(t)
        except RecursionError:
            filename, line, column = self._where
            raise LimitError(
                "expression nested too deeply to evaluate", filename, line, column
            ) from None

    def __repr__(self) -> str:
        return f"Expr({self.text!r})"


def compile_expr(
    text: str,
    *,
    filename: str | None = None,
    line: int | None = None,
    column: int | None = None,
) -> Expr:
    """Compile the text of a ``$…$`` field once, for evaluation at many times.

    ``line`` and ``column`` (1-based) locate the first character of ``text`` in ``filename``;
    errors report the line and column of the offending token, counting newlines inside ``text``.
    Without them the text is taken to start at line 1, column 1.
    """
    src = _Source(text, filename, line, column)
    if len(text) > MAX_LENGTH:
        raise src.error(
            f"expression is {len(text)} characters long (the limit is {MAX_LENGTH})", 0, LimitError
        )
    parser = _Parser(src, _tokenize(src))
    try:
        node = parser.parse()
    except RecursionError:
        raise src.error("expression nested too deeply", 0, LimitError) from None
    return Expr(text, node.fn, parser.uses_time, src.where(0))
