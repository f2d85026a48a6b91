"""Many ``$…$`` fields evaluated at once with numpy, exactly as each one's own closure would.

The fields of a meval def are grouped by shape: their trees (:class:`.expr_nodes.Node`) with the
constants taken out. The fields of one shape are evaluated together, each constant slot an array
(one value per field) and T one number, by the same IEEE operations as the closures: ``+ - * /``
on doubles, ``-``, ``abs``, ``min``/``max``, int-to-double conversion, and the functions of
``math`` called once per distinct argument (numpy's own sin or exp agree with libm's bit for
bit where numpy calls libm, but numpy may dispatch SIMD code of its own on another CPU). A
shape with anything else (integer arithmetic on T, comparisons, ``?:``, ``&&``…) is evaluated
field by field by the closures. Any value where a closure would raise (division by zero, a
domain error, an overflow) makes :meth:`FieldSet.values` evaluate every field by its closure,
in order, so that the first error is the one the scalar path raises, with its exact position.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from typing import Any, TypeAlias

import numpy as np

from ..ufo.expr import Expr
from ..ufo.expr_nodes import Tree

# a shape's value: one number (T, or a subtree of constants only) or an array, one per field
Value: TypeAlias = np.ndarray | float

_MATH: dict[str, Callable[..., float]] = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin, "acos": math.acos,
    "atan": math.atan, "sqrt": math.sqrt, "exp": math.exp, "log": math.log,
    "atan2": math.atan2, "pow": math.pow,
}  # fmt: skip


class _Unsupported(Exception):
    """A shape the vectorised evaluator does not do."""


class _Fails(Exception):
    """A value where a closure would raise."""


def shape(tree: Tree, consts: list[Any]) -> Tree:
    """The tree without its constants (appended to ``consts``), as a hashable key."""
    kind = tree[0]
    if kind == "c":
        consts.append(tree[2])
        return ("c", tree[1])
    if kind in ("T", "?"):
        return tree
    if kind == "bin":
        return ("bin", tree[1], tree[2], shape(tree[3], consts), shape(tree[4], consts))
    if kind == "call":
        return ("call", tree[1], tree[2], *(shape(a, consts) for a in tree[3:]))
    return (kind, tree[1], *(shape(a, consts) for a in tree[2:]))


def supported(key: Tree) -> bool:
    kind, typ = key[0], key[1]
    if kind == "c":
        return True
    if kind == "T":
        return True
    if kind == "dbl":
        return key[2][0] == "c" or supported(key[2])
    if typ != "double":
        return False
    if kind == "bin":
        return key[2] in "+-*/" and supported(key[3]) and supported(key[4])
    if kind == "call":
        return key[2] in _MATH and all(supported(a) for a in key[3:])
    if kind in ("neg", "abs", "min", "max"):
        return all(supported(a) for a in key[2:])
    return False


def _finite(r: Value) -> Value:
    if not np.isfinite(r).all():
        raise _Fails
    return r


Evaluator = Callable[[float], Value]


def _constants(key: Tree) -> int:
    """How many constant slots a shape has."""
    if key[0] == "c":
        return 1
    return sum(_constants(a) for a in key[2:] if isinstance(a, tuple))


def _compile(key: Tree, cols: list[np.ndarray], at: int) -> tuple[Evaluator, int]:
    """The evaluator of one shape over its constant columns ``cols[at:]`` (one value per
    field), and the index of the first column it does not use."""
    kind = key[0]
    if kind == "c":
        col = cols[at]
        return (lambda T: col), at + 1
    if kind == "T":
        return (lambda T: T), at
    if kind == "call":
        return _compile_call(key, cols, at)
    if kind == "bin":
        a, at = _compile(key[3], cols, at)
        b, at = _compile(key[4], cols, at)
        return _binary(key[2], a, b), at
    parts = []
    for sub in key[2:]:
        e, at = _compile(sub, cols, at)
        parts.append(e)
    return _unary(kind, parts), at


def _unary(kind: str, parts: list[Evaluator]) -> Evaluator:
    a = parts[0]
    if kind == "dbl":
        def dbl(T: float) -> Value:
            v = a(T)
            return v.astype(np.float64) if isinstance(v, np.ndarray) else float(v)
        return dbl
    if kind == "neg":
        return lambda T: -a(T)
    if kind == "abs":
        return lambda T: np.abs(a(T))
    b = parts[1]
    if kind == "min":
        def lo(T: float) -> Value:
            x, y = a(T), b(T)
            return np.where(x <= y, x, y)
        return lo

    def hi(T: float) -> Value:
        x, y = a(T), b(T)
        return np.where(x >= y, x, y)
    return hi


def _binary(op: str, a: Evaluator, b: Evaluator) -> Evaluator:
    if op == "/":
        def divide(T: float) -> Value:
            x, y = a(T), b(T)
            if np.any(np.asarray(y) == 0.0):
                raise _Fails
            return _finite(np.divide(x, y))
        return divide
    ufunc = {"+": np.add, "-": np.subtract, "*": np.multiply}[op]
    return lambda T: _finite(ufunc(a(T), b(T)))


def _compile_call(key: Tree, cols: list[np.ndarray], at: int) -> tuple[Evaluator, int]:
    """A function of ``math`` called once per distinct argument: fields whose arguments have
    the same constants have the same arguments at every T (a grid's wave: one sin per column,
    not per vertex), so the arguments are evaluated over those constants once each and the
    values spread back; the same function on the same doubles gives the same bits."""
    fn = _MATH[key[2]]
    end = at + sum(_constants(a) for a in key[3:])
    own = cols[at:end]
    spread: np.ndarray | None = None
    if own:
        rows = np.column_stack([c.view(np.int64) for c in own])  # (bits: -0.0 is not 0.0)
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        if 2 * len(first) <= len(rows):
            own, spread = [c[first] for c in own], inverse.reshape(-1)
    args = []
    k = 0
    for sub in key[3:]:
        e, k = _compile(sub, own, k)
        args.append(e)

    def call(T: float) -> Value:
        values = [e(T) for e in args]
        if all(np.ndim(v) == 0 for v in values):  # (min of two numbers is a 0-d array)
            try:
                return _finite(float(fn(*(float(v) for v in values))))
            except (ValueError, OverflowError):
                raise _Fails from None
        n = max(np.size(v) for v in values if np.ndim(v))
        lists = [np.broadcast_to(v, (n,)).tolist() for v in values]
        try:
            out = np.fromiter(map(fn, *lists), dtype=np.float64, count=n)
        except (ValueError, OverflowError):
            raise _Fails from None
        _finite(out)
        return out if spread is None else out[spread]

    return call, end


class FieldSet:
    """The fields of a def, in order, evaluated together at a time T."""

    def __init__(self, fields: list[Expr]) -> None:
        self.fields = fields
        groups: dict[Tree, list[tuple[int, list[Any]]]] = defaultdict(list)
        self.scalar: list[int] = []  # fields evaluated by their closures
        for k, e in enumerate(fields):
            consts: list[Any] = []
            key = shape(e.tree, consts)
            if e.uses_time and supported(key):
                groups[key].append((k, consts))
            else:
                self.scalar.append(k)
        self.groups: list[tuple[Tree, np.ndarray, Evaluator]] = []
        for key, members in groups.items():
            index = np.array([k for k, _ in members], dtype=np.int64)
            columns = list(zip(*(c for _, c in members), strict=True))
            arrays = [np.array(col, dtype=np.float64 if isinstance(col[0], float) else np.int64)
                      for col in columns]
            self.groups.append((key, index, _compile(key, arrays, 0)[0]))

    def values(self, T: float) -> np.ndarray:
        """Every field's value at T, as a double (an int field's value converted, as the
        parser converts the number it prints); raises what the first failing field raises."""
        out = np.empty(len(self.fields), dtype=np.float64)
        t = float(T)
        try:
            if not math.isfinite(t):
                raise _Fails
            with np.errstate(all="ignore"):  # (what would warn is refused by _finite)
                for _key, index, evaluate in self.groups:
                    out[index] = evaluate(t)
        except _Fails:
            return self.values_slowly(T)
        for k in self.scalar:
            out[k] = float(self.fields[k](T))
        return out

    def values_slowly(self, T: float) -> np.ndarray:
        return np.array([float(e(T)) for e in self.fields], dtype=np.float64)

