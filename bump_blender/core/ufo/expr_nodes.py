"""The nodes of a compiled ``$…$`` expression (:mod:`.expr`): closures of T with a static C type
(``int`` or ``double``), the C arithmetic of each operator and the function calls."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeAlias

from ..errors import UfoError
from .expr_text import DOUBLE, INF, INT, INT_MAX, INT_MIN, Fn, Where, runtime_error, show_number

# --------------------------------------------------------------------------------------------
# nodes: a closure of T with a static C type

# what a node computes: nested tuples ``(kind, type, operands…)`` (see :class:`Node`)
Tree: TypeAlias = tuple[Any, ...]


class Node:
    """``tree`` says what the closure computes, as nested tuples ``(kind, type, operands…)``:
    ``("c", t, value)``, ``("T", double)``, ``("dbl", double, a)``, ``("neg", t, a)``,
    ``("bin", t, op, a, b)`` (operands of type t), ``("call", double, name, a[, b])``,
    ``("abs", t, a)``, ``("min"/"max", t, a, b)``; anything else ``("?", t)``. A vectorised
    evaluator reads it (core/engine/vector_expr.py); the closure stays the reference."""

    __slots__ = ("fn", "tree", "typ", "uses_t")

    def __init__(self, fn: Fn, typ: str, uses_t: bool, tree: Tree | None = None) -> None:
        self.fn = fn
        self.typ = typ
        self.uses_t = uses_t
        self.tree = tree if tree is not None else ("?", typ)


def const_fn(value: Any) -> Fn:
    def fn(T: float) -> Any:
        return value

    return fn


def folded(node: Node) -> Node:
    """Replace a node that does not depend on T by its value, unless evaluating it fails (a
    failing constant, ``1/0`` say, must fail only when and if it is evaluated)."""
    if not node.uses_t:
        try:
            value = node.fn(0.0)
        except UfoError:
            return node
        node.fn = const_fn(value)
        node.tree = ("c", node.typ, value)
    return node


def to_double(node: Node) -> Node:
    if node.typ == DOUBLE:
        return node
    f = node.fn

    def fn(T: float) -> float:
        return float(f(T))

    return folded(Node(fn, DOUBLE, node.uses_t, ("dbl", DOUBLE, node.tree)))


def common_type(a: str, b: str) -> str:
    return DOUBLE if DOUBLE in (a, b) else INT


# Binary steps: step(a, b, T) -> value, for operands already of the step's type.

Step = Callable[[Any, Any, float], Any]
COMPARE: dict[str, Step] = {
    "<": lambda a, b, T: 1 if a < b else 0,
    ">": lambda a, b, T: 1 if a > b else 0,
    "<=": lambda a, b, T: 1 if a <= b else 0,
    ">=": lambda a, b, T: 1 if a >= b else 0,
    "==": lambda a, b, T: 1 if a == b else 0,
    "!=": lambda a, b, T: 1 if a != b else 0,
}


def int_step(op: str, w: Where) -> Step:
    overflow = f"integer overflow in '{op}'"
    if op == "+":

        def step(a: int, b: int, T: float) -> int:
            r = a + b
            if INT_MIN <= r <= INT_MAX:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "-":

        def step(a: int, b: int, T: float) -> int:
            r = a - b
            if INT_MIN <= r <= INT_MAX:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "*":

        def step(a: int, b: int, T: float) -> int:
            r = a * b
            if INT_MIN <= r <= INT_MAX:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "/":

        def step(a: int, b: int, T: float) -> int:
            if b == 0:
                raise runtime_error("division by zero", w, T)
            q = abs(a) // abs(b)
            if (a < 0) != (b < 0):
                q = -q
            if q <= INT_MAX:
                return q
            raise runtime_error(overflow, w, T)

    else:  # "%"

        def step(a: int, b: int, T: float) -> int:
            if b == 0:
                raise runtime_error("modulo by zero", w, T)
            r = abs(a) % abs(b)
            return -r if a < 0 else r

    return step


def double_step(op: str, w: Where) -> Step:
    overflow = f"overflow in '{op}'"
    if op == "+":

        def step(a: float, b: float, T: float) -> float:
            r = a + b
            if -INF < r < INF:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "-":

        def step(a: float, b: float, T: float) -> float:
            r = a - b
            if -INF < r < INF:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "*":

        def step(a: float, b: float, T: float) -> float:
            r = a * b
            if -INF < r < INF:
                return r
            raise runtime_error(overflow, w, T)

    elif op == "/":

        def step(a: float, b: float, T: float) -> float:
            if b == 0.0:
                raise runtime_error("division by zero", w, T)
            r = a / b
            if -INF < r < INF:
                return r
            raise runtime_error(overflow, w, T)

    else:  # "%"
        fmod = math.fmod

        def step(a: float, b: float, T: float) -> float:
            if b == 0.0:
                raise runtime_error("modulo by zero", w, T)
            return fmod(a, b)

    return step


def make_step(op: str, typ: str, w: Where) -> tuple[Step, str]:
    """The step for ``a op b`` with both operands of type ``typ``, and its result type."""
    if op in COMPARE:
        return COMPARE[op], INT
    return (double_step(op, w) if typ == DOUBLE else int_step(op, w)), typ


def acc_to_double(step: Step) -> Step:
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


def call_node(name: str, args: list[Node], w: Where) -> Node:
    uses_t = any(a.uses_t for a in args)
    if name in _DOUBLE_FUNCS:
        mf = _DOUBLE_FUNCS[name]
        dargs = [to_double(a) for a in args]
        fns = [a.fn for a in dargs]
        tree = ("call", DOUBLE, name, *(a.tree for a in dargs))

        def fail(exc: Exception, values: tuple[float, ...], T: float) -> UfoError:
            shown = f"{name}({', '.join(show_number(v) for v in values)})"
            if isinstance(exc, ValueError):
                return runtime_error(f"domain error in {shown}", w, T)
            return runtime_error(f"overflow in {shown}", w, T)

        if len(fns) == 1:
            (f,) = fns

            def fn(T: float) -> Any:
                x = f(T)
                try:
                    r = mf(x)
                except (ValueError, OverflowError) as exc:
                    raise fail(exc, (x,), T) from None
                if -INF < r < INF:
                    return r
                raise fail(OverflowError(), (x,), T)

        else:
            f, g = fns

            def fn(T: float) -> Any:
                x = f(T)
                y = g(T)
                try:
                    r = mf(x, y)
                except (ValueError, OverflowError) as exc:
                    raise fail(exc, (x, y), T) from None
                if -INF < r < INF:
                    return r
                raise fail(OverflowError(), (x, y), T)

        return folded(Node(fn, DOUBLE, uses_t, tree))

    if name == "abs":
        (a,) = args
        f = a.fn
        if a.typ == DOUBLE:

            def fn(T: float) -> Any:
                return abs(f(T))

        else:

            def fn(T: float) -> Any:
                r = abs(f(T))
                if r <= INT_MAX:
                    return r
                raise runtime_error("integer overflow in abs", w, T)

        return folded(Node(fn, a.typ, uses_t, ("abs", a.typ, a.tree)))

    # min, max
    typ = common_type(args[0].typ, args[1].typ)
    if typ == DOUBLE:
        args = [to_double(a) for a in args]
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

    return folded(Node(fn, typ, uses_t, (name, typ, args[0].tree, args[1].tree)))
