"""Parse extended UFO text into the model of :mod:`.model`.

lark (LALR, grammar in ``ufo.lark``) parses the token stream of :mod:`.lexer`; the small tree it
builds (big v/f runs are single BULK leaves) is turned into model statements here, where the
checks that need words rather than grammar live: argument counts, integer counts, include
search and cycles, and the compilation of meval/mexecute templates.
"""

from __future__ import annotations

import gc
import math
import os
import sys
import threading
from array import array
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any, Protocol, cast

import numpy as np
from lark import Lark, Token, Transformer, Tree
from lark.exceptions import UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.tree import Meta

from ..errors import LimitError, UfoError
from ..limits import DEFAULT_LIMITS, Limits
from . import model as m
from .files import locate_include, read_text
from .lexer import LexInput, UfoLexer
from .statements import Statements
from .template import compile_template
from .transform_flags import ARITY, problem

STYLES = ("step", "linear", "cspline", "bspline")
_STYLE_NAMES = {name: name for name in STYLES}  # one string each, not one per component

# Camera options (ug(5) `cam`) and how many numbers each takes.
CAMERA_ARITY: dict[str, tuple[int, ...]] = {
    "-vc": (3,), "-ep": (3,), "-ud": (3,), "-cl": (2,), "-ph": (4,),
    "-va": (1, 2), "-fs": (1, 2), "-fl": (1,), "-og": (0,), "-ps": (0,),
}  # fmt: skip

_FRIENDLY = {
    "SEMICOLON": "';'", "LPAR": "'('", "RPAR": "')'", "NAME": "a name", "NUMBER": "a number",
    "FLAG": "a transformation flag", "FILENAME": "a file name", "END": "'end'",
    "$END": "end of file",
}  # fmt: skip


class _Node(Protocol):
    """A parse tree node as the builder reads it (a lark Tree): its children are tokens, None
    (an optional part left out) or what the stream below made of a rule (a _Keys, a list)."""

    @property
    def data(self) -> str: ...
    @property
    def children(self) -> list[Any]: ...
    @property
    def meta(self) -> Meta: ...


@cache
def _lark() -> Lark:
    # cache=True keeps the LALR tables in the temp folder, keyed by the grammar and options:
    # building them takes ~60 ms, which every short-lived process (a filter called by
    # mexecute each frame, the bump command) would otherwise pay; loading them takes ~5 ms
    return Lark.open("ufo.lark", rel_to=__file__, parser="lalr", lexer=UfoLexer,
                     propagate_positions=True, cache=True, transformer=_STREAM)


class _Stream(Transformer[Token, Any]):
    """Embedded in the LALR parser, so it runs at each reduction: every statement (and every
    motion key and contour name) is turned into the model by the builder of the parse under
    way the moment it is complete, and its tree and tokens are let go. Peak memory is then that
    of the model plus one statement, not of a parse tree of the whole file (which took 90× to
    120× the file's size for files of wires or colours)."""

    def __init__(self) -> None:
        super().__init__()
        self.local = threading.local()

    def builder(self) -> _Builder:
        return cast(_Builder, self.local.stack[-1])

    def stmts(self, children: list[Any]) -> Statements:
        return self.builder().add_statement(children)

    def keys(self, children: list[Any]) -> _Keys:
        return self.builder().add_key(children)

    def names(self, children: list[Any]) -> list[str]:  # (interned: a name recurs in faces)
        if len(children) == 1:
            return [sys.intern(str(children[0]))]
        children[0].append(sys.intern(str(children[1])))
        return cast(list[str], children[0])


_STREAM = _Stream()


@dataclass
class _Keys:
    """The (time value…) keys of one transformation component so far, as flat arrays."""

    times: array[float] = field(default_factory=lambda: array("d"))
    values: array[float] = field(default_factory=lambda: array("d"))
    counts: array[int] = field(default_factory=lambda: array("q"))  # values per key
    offsets: array[int] = field(default_factory=lambda: array("q"))


def parse_file(
    path: str | os.PathLike[str],
    *,
    search_path: Sequence[str | os.PathLike[str]] | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> m.Scene:
    """Parse a file; includes are searched for as :func:`find_include` says."""
    path = Path(path)
    text = read_text(path, limits, None)
    return parse_text(text, str(path), base_dir=path.parent, search_path=search_path,
                      limits=limits, _stack=(path.resolve(),))


def parse_text(
    text: str,
    filename: str = "<input>",
    *,
    base_dir: str | os.PathLike[str] | None = None,
    search_path: Sequence[str | os.PathLike[str]] | None = None,
    limits: Limits = DEFAULT_LIMITS,
    line: int = 1,
    column: int = 1,
    origin: m.Origin | None = None,
    within: str | None = None,
    _stack: tuple[Path, ...] = (),
) -> m.Scene:
    """Parse UFO text. ``line``/``column`` say where the text starts in ``filename``, ``origin``
    how its offsets go back to a meval template (see :class:`.model.Source`), ``within`` the
    one folder includes may come from (an untrusted .blend's: :func:`.files.locate_include`)."""
    source = m.Source(text, filename, line=line, column=column, origin=origin)
    builder = _Builder(source, Path(base_dir) if base_dir else Path.cwd(), search_path, limits,
                       _stack, _Budget(within=within))
    # A big file allocates hundreds of thousands of tuples and strings that all stay alive;
    # the cyclic collector would walk them again and again for nothing, so it waits.
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        block = builder.build()
    finally:
        if was_enabled:
            gc.enable()
    return m.Scene(block, source, builder.sources)


@dataclass
class _Budget:
    """What one parse has used of the limits shared by a file and everything it includes."""

    includes: int = 0
    include_bytes: int = 0
    keys: int = 0
    within: str | None = None  # includes only inside this folder or the shape library (files.py)


def _as_name(t: Token | None) -> str | None:
    return None if t is None else sys.intern(str(t))


class _Builder:
    """Turns one source's parse tree into a Block (and the includes it pulls in)."""

    def __init__(self, source: m.Source, base_dir: Path,
                 search_path: Sequence[str | os.PathLike[str]] | None, limits: Limits,
                 stack: tuple[Path, ...], budget: _Budget) -> None:
        self.source = source
        self.budget = budget
        self.base_dir = base_dir
        self.search_path = search_path
        self.limits = limits
        self.stack = stack
        self.sources = [source]
        self.inp = LexInput(source, limits.max_nesting, limits, budget)

    def error(self, message: str, offset: int) -> UfoError:
        return self.source.error(message, offset)

    def build(self) -> m.Block:
        stack = _STREAM.local.__dict__.setdefault("stack", [])
        stack.append(self)
        try:
            tree = _lark().parse(self.inp)
        except UnexpectedToken as e:
            raise self._unexpected(e) from None
        except UnexpectedEOF as e:
            raise self.error(f"unexpected end of file; expected {self._expected(e.expected)}",
                             len(self.source.text)) from None
        except UnexpectedInput as e:  # pragma: no cover - the lexer raises UfoError itself
            raise self.error(str(e), getattr(e, "pos_in_stream", 0) or 0) from None
        finally:
            stack.pop()
        return self.block(cast(Statements, tree.children[0]) if tree.children else None)

    def _expected(self, names: Collection[str]) -> str:
        words = sorted({_FRIENDLY.get(n, "a statement") for n in names})
        return " or ".join(words) if len(words) < 6 else "a statement"

    def _unexpected(self, e: UnexpectedToken) -> UfoError:
        tok = e.token
        if tok.type == "$END":
            return self.error(f"unexpected end of file; expected {self._expected(e.expected)}",
                              len(self.source.text))
        shown = {"NAME": f"name '{tok}'", "NUMBER": f"number '{tok}'",
                 "FLAG": f"flag '{tok}'"}.get(tok.type, f"'{tok}'")
        if tok.type in ("BULK", "ESCAPE", "MEVAL", "MEXECUTE"):
            shown = "a statement"
        msg = f"unexpected {shown}; expected {self._expected(e.expected)}"
        if tok.type == "END":
            msg = "'end' without 'def'" if "END" not in e.expected else msg
        return self.error(msg, tok.start_pos)

    # --- statements -------------------------------------------------------------------------
    def add_statement(self, children: list[Any]) -> Statements:
        """One more statement of a block (the ``stmts`` rule's reduction)."""
        acc, item = (Statements(self.source), children[0]) if len(children) == 1 else children
        if isinstance(item, Tree) and item.data == "vertex":
            name, x, y, z = item.children
            acc.vertices.append((str(name), self.num(x), self.num(y), self.num(z),
                                 item.meta.start_pos))
            return acc
        acc.add(self.statement(item))
        return acc

    def block(self, acc: Statements | None) -> m.Block:
        if acc is None:
            return m.Block([])
        acc.flush()
        return m.Block(acc.out)

    def statement(self, t: _Node) -> list[m.Statement]:
        kind = t.data
        src = self.source
        c = t.children
        off = _offset(t)
        if kind == "bulk":
            return list(self.inp.bulk.pop(c[0].start_pos))
        if kind in ("face", "wire"):
            name, *contours, color = c
            return [m.FaceChunk(src, off, kind[0], [_as_name(name)],
                                [[ct.children[0] for ct in contours]], [_as_name(color)],
                                [off])]
        if kind == "color":
            name, *nums = c
            values = tuple(self.num(x) for x in nums)
            if not 1 <= len(values) <= 4:
                raise self.error(f"colour takes 1 to 4 numbers (intensity [hue [saturation "
                                 f"[translucency]]]), got {len(values)}", off)
            return [m.Color(src, off, _as_name(name), values)]
        if kind == "color_rgb":
            name, *nums = c
            return [m.Color(src, off, str(name), tuple(self.num(x) for x in nums), rgb=True)]
        if kind == "light":
            name, *nums, color = c
            values = tuple(self.num(x) for x in nums)
            if len(values) not in (1, 4, 5):
                raise self.error("light takes 1 number (ambient), 4 (intensity x y z) or 5 "
                                 f"(… radius), got {len(values)}", off)
            return [m.Light(src, off, _as_name(name), values, _as_name(color))]
        if kind in ("instance", "array"):
            return [self.instance(t, off)]
        if kind == "definition":
            name, body = c
            return [m.Definition(src, off, str(name), self.block(body))]
        if kind == "include":
            return self.include(c[0], off)
        if kind == "execute":
            return [m.Execute(src, off, str(c[0]))]
        if kind == "camera":
            name, *opts = c
            options = [self.tform(x, CAMERA_ARITY, "camera option") for x in opts]
            return [m.Camera(src, off, _as_name(name), options)]
        if kind == "escape":
            return [m.Escape(src, off, str(c[0]))]
        if kind in ("meval", "mexecute"):
            tok, text = c[0], str(c[0])  # (one copy of the text, not two)
            start = self.inp.text_starts[tok.start_pos]
            parts, spans = compile_template(kind, text, src, start)
            return [m.Template(src, off, kind, text, parts, start, spans)]
        if kind == "mdef":
            name, start, duration, *comps = c
            s, d = self.num(start), self.window_duration(duration)
            return [m.MotionDef(src, off, str(name), s, d, [self.component(x) for x in comps])]
        if kind == "move":
            target, start, duration, *comps = c
            ms = None if start is None else self.num(start)
            md = None if duration is None else self.window_duration(duration)
            return [m.Move(src, off, _target(target), ms, md,
                           [self.component(x) for x in comps])]
        if kind == "mapply":
            target, *comps = c
            refs = [self.component(x) for x in comps]
            for r in refs:
                if not isinstance(r, m.MotionRef):
                    raise r.error("mapply takes (motion start duration [repetitions]), not a "
                                  "transformation component; use move or mdef for those")
            return [m.MApply(src, off, _target(target), cast(list[m.MotionRef], refs))]
        raise self.error(f"unsupported statement {kind}", off)  # pragma: no cover

    def instance(self, t: _Node, off: int) -> m.Instance:
        c = t.children
        name, def_name, color = c[0], c[1], c[2]
        rest = c[3:]
        tforms = [x for x in rest if isinstance(x, Tree) and x.data == "tform"]
        if t.data == "instance":
            return m.Instance(self.source, off, _as_name(name), cast(str, _as_name(def_name)),
                              _as_name(color), [self.tform(x) for x in tforms])
        count_tree: _Node = next(x for x in rest if isinstance(x, Tree) and x.data == "number")
        k = rest.index(count_tree)
        inner = [self.tform(x) for x in rest[:k]]
        increment = [self.tform(x) for x in rest[k + 1 :]]
        tok = count_tree.children[0]
        value = self.num(count_tree)
        if value != int(value) or value < 0:
            raise self.error(f"array size must be a whole number ≥ 0, got {tok}", tok.start_pos)
        if value > self.limits.max_array_count:
            raise LimitError(f"array of {int(value)} copies is over the limit of "
                             f"{self.limits.max_array_count} (max_array_count)",
                             *self.source.where(tok.start_pos))
        return m.Instance(self.source, off, _as_name(name), cast(str, _as_name(def_name)),
                          _as_name(color), inner, int(value), increment)

    def tform(self, t: _Node, arity: dict[str, tuple[int, ...]] = ARITY,
              what: str = "transformation") -> m.Transform:
        flag, *nums = t.children
        op = sys.intern(str(flag))  # one string per flag, however many statements use it
        if op not in arity:
            raise self.error(f"unknown {what} '{op}'", flag.start_pos)
        args = tuple(self.num(x) for x in nums)
        if len(args) not in arity[op]:
            want = " or ".join(map(str, arity[op]))
            raise self.error(f"{op} takes {want} number{'s' if arity[op] != (1,) else ''}, "
                             f"got {len(args)}", flag.start_pos)
        wrong = problem(op, args) if arity is ARITY else None
        if wrong:
            raise self.error(wrong, flag.start_pos)
        return m.Transform(op, args)

    def num(self, t: _Node | Token) -> float:
        tok: Token = t if isinstance(t, Token) else t.children[0]
        value = float(tok)
        if not math.isfinite(value):
            raise self.error(f"number '{tok}' is out of range", cast(int, tok.start_pos))
        return value

    def window_duration(self, t: _Node) -> float:
        d = self.num(t)
        if d < 0:
            raise self.error("a duration cannot be negative", t.children[0].start_pos)
        return d

    def component(self, t: _Node) -> m.Component:
        off = _offset(t)
        if t.data == "motion_ref":
            name, start, duration, reps = t.children
            r = None
            if reps is not None:
                value = self.num(reps)
                if value != int(value) or value < 1:
                    raise self.error(f"repetitions must be a whole number ≥ 1, got "
                                     f"{reps.children[0]}", reps.children[0].start_pos)
                if value > self.limits.max_repetitions:
                    raise LimitError(f"{int(value)} repetitions is over the limit of "
                                     f"{self.limits.max_repetitions} (max_repetitions)",
                                     *self.source.where(reps.children[0].start_pos))
                r = int(value)
            return m.MotionRef(self.source, off, str(name), self.num(start),
                               self.window_duration(duration), r)
        style, flag, keys = t.children
        if str(style) not in STYLES:
            raise self.error(f"unknown motion style '{style}' (step, linear, cspline or "
                             "bspline)", style.start_pos)
        op = str(flag)
        if op not in ARITY:
            raise self.error(f"unknown transformation '{op}'", flag.start_pos)
        if keys is None:
            raise self.error(f"({style} {op}) has no (time value) keys", off)
        width = self._check_keys(op, keys)
        return m.TransformComponent(self.source, off, _STYLE_NAMES[str(style)], sys.intern(op),
                                    keys.times, keys.values, width)

    def add_key(self, children: list[Any]) -> _Keys:
        """One more (time value…) key of a component (the ``keys`` rule's reduction)."""
        acc, key = (_Keys(), children[0]) if len(children) == 1 else children
        budget = self.budget
        budget.keys += 1
        if budget.keys > self.limits.max_keys:
            raise LimitError(f"more than {self.limits.max_keys} motion keys in one parse "
                             "(max_keys)", *self.source.where(_offset(key)))
        time, *params = (self.num(x) for x in key.children)
        acc.times.append(time)
        acc.values.extend(params)
        acc.counts.append(len(params))
        acc.offsets.append(_offset(key))
        return acc

    def _check_keys(self, op: str, keys: _Keys) -> int:
        """Every key has as many values as the first, a number ``op`` takes, and no time is
        before the one of the key before; returns that number."""
        counts, times = keys.counts, keys.times
        count = counts[0]
        bad_count = count not in ARITY[op] or counts.count(count) != len(counts)
        decreasing = bool((np.diff(np.frombuffer(times, dtype=float)) < 0).any())
        if not (bad_count or decreasing):
            return count
        for k in range(len(counts)):
            n = counts[k]
            if n not in ARITY[op] or (k and n != count):
                wanted = (count,) if k else ARITY[op]
                want = " or ".join(map(str, wanted))
                plural = "" if wanted == (1,) else "s"
                raise self.error(f"{op} takes {want} value{plural} per key, got {n}",
                                 keys.offsets[k])
            if k and times[k] < times[k - 1]:
                raise self.error(f"key times must not decrease ({times[k]:g} after "
                                 f"{times[k - 1]:g})", keys.offsets[k])
        raise AssertionError("unreachable")  # pragma: no cover

    def include(self, tok: Token, off: int) -> list[m.Statement]:
        path, why = locate_include(str(tok), self.base_dir, self.search_path, self.budget.within)
        if path is None:
            raise self.error(why, cast(int, tok.start_pos))
        real = path.resolve()
        if real in self.stack:
            chain = " -> ".join(p.name for p in (*self.stack, real))
            raise self.error(f"include cycle: {chain}", off)
        if len(self.stack) > self.limits.max_nesting:
            raise LimitError(f"includes nested more than {self.limits.max_nesting} deep "
                             "(max_nesting)", *self.source.where(off))
        budget, limits = self.budget, self.limits
        budget.includes += 1
        if budget.includes > limits.max_includes:
            raise LimitError(f"more than {limits.max_includes} includes in one parse "
                             "(max_includes)", *self.source.where(off))
        node = m.Node(self.source, off)
        left = limits.max_include_bytes - budget.include_bytes
        text = read_text(path, limits, node, max(left, 0), "max_include_bytes: the text of all "
                         "the files one parse includes") if left < limits.max_text_bytes \
            else read_text(path, limits, node)
        budget.include_bytes += len(text)
        sub = _Builder(m.Source(text, str(path)), path.parent, self.search_path, limits,
                       (*self.stack, real), budget)
        block = sub.build()
        self.sources.extend(sub.sources)
        return block.statements


def _offset(t: _Node) -> int:
    """Offset of a tree's first token, keywords and parentheses included."""
    if not t.meta.empty:
        return t.meta.start_pos
    node: Any = t  # a tree, then its first child, … down to a token
    while isinstance(node, Tree):
        for ch in node.children:
            if ch is not None:
                node = ch
                break
        else:  # pragma: no cover - every rule has a token
            return 0
    return cast(int, node.start_pos)


def _target(t: _Node) -> str:
    return str(t.children[0])
