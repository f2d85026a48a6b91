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

import math
from collections.abc import Callable
from typing import Any

from ..errors import LimitError, UfoError
from .expr_nodes import (
    Node,
    Step,
    Tree,
    acc_to_double,
    call_node,
    common_type,
    const_fn,
    folded,
    make_step,
    to_double,
)
from .expr_text import (
    DOUBLE,
    FUNCTIONS,
    INF,
    INT,
    INT_MAX,
    MAX_DEPTH,
    MAX_LENGTH,
    ExprSource,
    ExprToken,
    Fn,
    Where,
    format_number,
    runtime_error,
    tokenize,
)

__all__ = ["FUNCTIONS", "MAX_DEPTH", "MAX_LENGTH", "Expr", "compile_expr", "format_number"]


# --------------------------------------------------------------------------------------------
# the parser

_BINARY = {
    "||": 1, "&&": 2, "==": 3, "!=": 3, "<": 4, ">": 4, "<=": 4, ">=": 4,
    "+": 5, "-": 5, "*": 6, "/": 6, "%": 6,
}  # fmt: skip
_UNARY_PREC = 7
_OPERAND_START = frozenset("(-+!")


_ARITHMETIC = frozenset("+-*/%")


def _starts_operand(tok: ExprToken) -> bool:
    return tok.kind in ("num", "name") or (tok.kind == "op" and tok.value in "(!")


class _Parser:
    def __init__(self, src: ExprSource, toks: list[ExprToken]) -> None:
        self.src = src
        self.toks = toks
        self.pos = 0
        self.uses_time = False

    def peek(self) -> ExprToken:
        return self.toks[self.pos]

    def advance(self) -> ExprToken:
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def error(self, message: str, tok: ExprToken) -> UfoError:
        return self.src.error(message, tok.index)

    def where(self, tok: ExprToken) -> Where:
        return self.src.where(tok.index)

    def is_op(self, tok: ExprToken, value: str) -> bool:
        return tok.kind == "op" and tok.value == value

    # The token after a complete operand was not what the context wanted.
    def after_operand(self, tok: ExprToken) -> UfoError:
        if _starts_operand(tok):
            return self.error(f"missing operator before {tok.describe()}", tok)
        if self.is_op(tok, ")"):
            return self.error("unmatched ')'", tok)
        if self.is_op(tok, ":"):
            return self.error("':' without a matching '?'", tok)
        if self.is_op(tok, ","):
            return self.error("',' outside a function call", tok)
        return self.error(f"unexpected {tok.describe()}", tok)

    def parse(self) -> Node:
        first = self.peek()
        if first.kind == "end":
            raise self.error("empty expression", ExprToken("end", None, 0))
        node = self.expression(0, 0)
        tok = self.peek()
        if tok.kind != "end":
            raise self.after_operand(tok)
        return node

    def expression(self, min_prec: int, depth: int) -> Node:
        if depth > MAX_DEPTH:
            raise self.src.error(
                f"expression nested more than {MAX_DEPTH} levels deep",
                self.peek().index,
                LimitError,
            )
        lhs = self.operand(depth)
        chain_prec = 0
        steps: list[tuple[ExprToken, Node]] = []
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

    def operand(self, depth: int) -> Node:
        tok = self.advance()
        if tok.kind == "num":
            value = tok.value
            typ = INT if isinstance(value, int) else DOUBLE
            return Node(const_fn(value), typ, False, ("c", typ, value))
        if tok.kind == "name":
            lp = self.peek()
            if tok.value in FUNCTIONS and self.is_op(lp, "("):
                # A call, parsed here rather than in a helper to spend one Python frame less
                # per nesting level.
                self.advance()
                args: list[Node] = []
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

    def name(self, tok: ExprToken) -> Node:
        """A name that is not a call: T, pi, or an error."""
        name = tok.value
        if name == "T":
            self.uses_time = True
            return _TIME  # (one for all: nodes that use T are never changed, see folded)
        if name == "pi":
            return Node(const_fn(math.pi), DOUBLE, False, ("c", DOUBLE, math.pi))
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

    def call(self, name_tok: ExprToken, lp: ExprToken, args: list[Node]) -> Node:
        name = name_tok.value
        want = FUNCTIONS[name]
        if len(args) != want:
            plural = "argument" if want == 1 else "arguments"
            raise self.error(f"{name} takes {want} {plural}, got {len(args)}", name_tok)
        return call_node(name, args, self.where(name_tok))

    # node builders

    def unary(self, tok: ExprToken, a: Node) -> Node:
        op = tok.value
        f = a.fn
        if op == "+":
            return a
        if op == "!":

            def fn(T: float) -> Any:
                return 0 if f(T) else 1

            return folded(Node(fn, INT, a.uses_t))
        if a.typ == DOUBLE:

            def fn(T: float) -> Any:
                return -f(T)

        else:
            w = self.where(tok)

            def fn(T: float) -> Any:
                r = -f(T)
                if r <= INT_MAX:
                    return r
                raise runtime_error("integer overflow in '-'", w, T)

        return folded(Node(fn, a.typ, a.uses_t, ("neg", a.typ, a.tree)))

    def ternary(self, cond: Node, a: Node, b: Node) -> Node:
        typ = common_type(a.typ, b.typ)
        if typ == DOUBLE:
            a, b = to_double(a), to_double(b)
        c, f, g = cond.fn, a.fn, b.fn

        def fn(T: float) -> Any:
            return f(T) if c(T) else g(T)

        return folded(Node(fn, typ, cond.uses_t or a.uses_t or b.uses_t))

    def chain(self, first: Node, steps: list[tuple[ExprToken, Node]]) -> Node:
        """``first op1 x1 op2 x2 …``, all of one precedence, grouped left to right."""
        uses_t = first.uses_t or any(x.uses_t for _, x in steps)
        op0 = steps[0][0].value
        if op0 in ("&&", "||"):
            fns = [first.fn] + [x.fn for _, x in steps]
            if len(fns) == 2:
                f, g = fns
                if op0 == "&&":

                    def fn(T: float) -> Any:
                        return 1 if f(T) and g(T) else 0

                else:

                    def fn(T: float) -> Any:
                        return 1 if f(T) or g(T) else 0

            elif op0 == "&&":

                def fn(T: float) -> Any:
                    for h in fns:
                        if not h(T):
                            return 0
                    return 1

            else:

                def fn(T: float) -> Any:
                    for h in fns:
                        if h(T):
                            return 1
                    return 0

            return folded(Node(fn, INT, uses_t))

        if len(steps) == 1:
            tok, rhs = steps[0]
            typ = common_type(first.typ, rhs.typ)
            if typ == DOUBLE:
                first, rhs = to_double(first), to_double(rhs)
            step, rtyp = make_step(tok.value, typ, self.where(tok))
            f, g = first.fn, rhs.fn

            def fn(T: float) -> Any:
                return step(f(T), g(T), T)

            tree: Tree | None = (("bin", typ, tok.value, first.tree, rhs.tree)
                                 if tok.value in _ARITHMETIC else None)
            return folded(Node(fn, rtyp, uses_t, tree))

        acc = first.typ
        pairs: list[tuple[Step, Fn]] = []
        tree = first.tree
        for tok, rhs in steps:
            typ = common_type(acc, rhs.typ)
            step, rtyp = make_step(tok.value, typ, self.where(tok))
            if typ == DOUBLE:
                rhs = to_double(rhs)
                if acc == INT:
                    step = acc_to_double(step)
                    tree = tree and ("dbl", DOUBLE, tree)
            pairs.append((step, rhs.fn))
            tree = ((tree and tok.value in _ARITHMETIC and ("bin", typ, tok.value, tree, rhs.tree))
                    or None)
            acc = rtyp
        f0 = first.fn
        chain = tuple(pairs)

        def chained(T: float) -> Any:
            value = f0(T)
            for step, g in chain:
                value = step(value, g(T), T)
            return value

        return folded(Node(chained, acc, uses_t, tree))


# --------------------------------------------------------------------------------------------
# the public face


class Expr:
    """A compiled ``$…$`` expression: call it with the global time to get its value."""

    __slots__ = ("_fn", "column", "filename", "line", "text", "tree", "uses_time")

    def __init__(self, text: str, fn: Fn, uses_time: bool, where: Where,
                 tree: Tree = ("?", "double")) -> None:
        self.text = text
        self.tree = tree  # what it computes (expr_nodes.Node)
        self.uses_time = uses_time
        self.filename, self.line, self.column = where
        self._fn: Callable[[float], float | int] = fn  # (where is not kept: 64 bytes a field)

    def __call__(self, T: float) -> float | int:
        t = float(T)
        if not -INF < t < INF:
            filename, line, column = self.filename, self.line, self.column
            raise UfoError(f"the time T={t!r} is not finite", filename, line, column)
        try:
            return self._fn(t)
        except RecursionError:
            filename, line, column = self.filename, self.line, self.column
            raise LimitError(
                "expression nested too deeply to evaluate", filename, line, column
            ) from None

    def __repr__(self) -> str:
        return f"Expr({self.text!r})"


def _time(T: float) -> float:
    return T


_TIME = Node(_time, DOUBLE, True, ("T", DOUBLE))  # the name T: every $T$ of a file shares it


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
    src = ExprSource(text, filename, line, column)
    if len(text) > MAX_LENGTH:
        raise src.error(
            f"expression is {len(text)} characters long (the limit is {MAX_LENGTH})", 0, LimitError
        )
    parser = _Parser(src, tokenize(src))
    try:
        node = parser.parse()
    except RecursionError:
        raise src.error("expression nested too deeply", 0, LimitError) from None
    return Expr(text, node.fn, parser.uses_time, src.where(0), node.tree)
