"""Many ``$…$`` fields evaluated at once with numpy, exactly as each one's own closure would.

The fields of a meval def are grouped by shape: their trees (:class:`.expr_nodes.Node`) with the
constants taken out. The fields of one shape are evaluated together, each constant slot an array
(one value per field) and T one number, by the same IEEE operations as the closures: ``+ - * /``
on doubles, ``-``, ``abs``, ``min``/``max``, int-to-double conversion, and the functions of
``math`` called once per value (numpy's own sin or exp may round differently). A shape with
anything else (integer arithmetic on T, comparisons, ``?:``, ``&&``…) is evaluated field by
field by the closures. Any value where a closure would raise (division by zero, a domain error,
an overflow) makes :meth:`FieldSet.values` evaluate every field by its closure, in order, so
that the first error is the one the scalar path raises, with its exact position.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterator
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


def _finite(r: np.ndarray) -> np.ndarray:
    if not np.isfinite(r).all():
        raise _Fails
    return r


def _evaluate(key: Tree, consts: Iterator[np.ndarray], T: float, n: int) -> Value:
    """The values of one shape: ``consts`` is an iterator over its constant arrays."""
    kind = key[0]
    if kind == "c":
        return next(consts)
    if kind == "T":
        return T
    if kind == "dbl":
        a = _evaluate(key[2], consts, T, n)
        return a.astype(np.float64) if isinstance(a, np.ndarray) else float(a)
    if kind == "neg":
        return -_evaluate(key[2], consts, T, n)
    if kind == "abs":
        return np.abs(_evaluate(key[2], consts, T, n))
    if kind in ("min", "max"):
        a, b = _evaluate(key[2], consts, T, n), _evaluate(key[3], consts, T, n)
        return np.where(a <= b, a, b) if kind == "min" else np.where(a >= b, a, b)
    if kind == "bin":
        a, b = _evaluate(key[3], consts, T, n), _evaluate(key[4], consts, T, n)
        op = key[2]
        if op == "+":
            return _finite(np.add(a, b))
        if op == "-":
            return _finite(np.subtract(a, b))
        if op == "*":
            return _finite(np.multiply(a, b))
        if np.any(np.asarray(b) == 0.0):
            raise _Fails
        return _finite(np.divide(a, b))
    if kind == "call":
        fn = _MATH[key[2]]
        args = [np.broadcast_to(_evaluate(a, consts, T, n), (n,)).tolist()
                for a in key[3:]]
        try:
            out = np.fromiter(map(fn, *args), dtype=np.float64, count=n)
        except (ValueError, OverflowError):
            raise _Fails from None
        return _finite(out)
    raise _Unsupported(kind)  # pragma: no cover - supported() said no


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
        self.groups: list[tuple[Tree, np.ndarray, list[np.ndarray]]] = []
        for key, members in groups.items():
            index = np.array([k for k, _ in members], dtype=np.int64)
            columns = list(zip(*(c for _, c in members), strict=True))
            arrays = [np.array(col, dtype=np.float64 if isinstance(col[0], float) else np.int64)
                      for col in columns]
            self.groups.append((key, index, arrays))

    def values(self, T: float) -> np.ndarray:
        """Every field's value at T, as a double (an int field's value converted, as the
        parser converts the number it prints); raises what the first failing field raises."""
        out = np.empty(len(self.fields), dtype=np.float64)
        t = float(T)
        try:
            if not math.isfinite(t):
                raise _Fails
            with np.errstate(all="ignore"):  # (what would warn is refused by _finite)
                for key, index, arrays in self.groups:
                    out[index] = _evaluate(key, iter(arrays), t, len(index))
        except _Fails:
            return self.values_slowly(T)
        for k in self.scalar:
            out[k] = float(self.fields[k](T))
        return out

    def values_slowly(self, T: float) -> np.ndarray:
        return np.array([float(e(T)) for e in self.fields], dtype=np.float64)

