"""The parsed form of an extended UFO file: plain data, in source order.

A :class:`Block` is the contents of a ``def`` or of a whole file: a list of statements, each
remembering where it came from (its :class:`Source` and character offset), so that every later
stage can report ``file:line:col``. Vertices and faces of big files arrive in bulk chunks (numpy
coordinates, lists of names) rather than one object per statement, which is what keeps a 10 MB
mesh fast.

Names are resolved later (:mod:`.scope`), not here, so forward references and the keyword-named
identifiers of real files (``c_rgb f …;``, ``f end (…) nb;``) need nothing special.
"""

from __future__ import annotations

import bisect
from array import array
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeAlias, TypeVar

import numpy as np

from ..errors import UfoError
from .patterns import bulk_statement_offsets

if TYPE_CHECKING:
    from .expr import Expr


# A meval's rendered text's origin: (the template's text, offset in the rendered text → offset
# in the template).
Origin: TypeAlias = tuple[str, Callable[[int], int]]


class Source:
    """One text that was parsed: a file, an include, or the evaluated text of a meval.

    Offsets are character indices into ``text``. ``# line "file"`` markers (cpp output) change
    what an offset is reported as, so positions go through :meth:`where`.
    """

    def __init__(self, text: str, filename: str = "<input>", *, line: int = 1, column: int = 1,
                 origin: Origin | None = None):
        """``origin``: for text rendered from a meval template, (template text, a function from
        offsets in ``text`` to offsets in the template); positions are reported in the template."""
        self.text = text
        self._origin = origin
        self.filename = filename
        self._line0 = line  # where this text starts in its file (for meval text)
        self._column0 = column
        self._line_starts: list[int] | None = None
        self._markers: list[tuple[int, str, int]] = []  # (offset after marker, file, line there)

    def add_marker(self, offset: int, filename: str, line: int) -> None:
        self._markers.append((offset, filename, line))

    def where(self, offset: int) -> tuple[str, int, int]:
        """(filename, line, column), 1-based, of a character offset."""
        if self._origin is not None:
            text, back = self._origin
            offset = back(offset)
        else:
            text = self.text
        if self._line_starts is None:
            starts = [0]
            find = text.find
            i = find("\n")
            while i >= 0:
                starts.append(i + 1)
                i = find("\n", i + 1)
            self._line_starts = starts
        starts = self._line_starts
        offset = max(0, min(offset, len(text)))
        row = bisect.bisect_right(starts, offset) - 1
        column = offset - starts[row] + 1
        filename, line = self.filename, self._line0 + row
        if row == 0:
            column += self._column0 - 1
        k = bisect.bisect_right(self._markers, (offset, "\U0010ffff", 0)) - 1
        if k >= 0:
            moff, mfile, mline = self._markers[k]
            mrow = bisect.bisect_right(starts, moff) - 1
            filename, line = mfile, mline + (row - mrow)
        return filename, line, column

    def error(self, message: str, offset: int) -> UfoError:
        return UfoError(message, *self.where(offset))


@dataclass(slots=True, eq=False)
class Node:
    """Base of every statement: where it was written."""

    source: Source
    offset: int

    def error(self, message: str) -> UfoError:
        return self.source.error(message, self.offset)


@dataclass(slots=True, frozen=True)
class Transform:
    """One transformation flag and its numbers, e.g. ``-tx 5`` or ``-M4`` with 16 numbers."""

    op: str
    args: tuple[float, ...]


@dataclass(slots=True, eq=False)
class VertexChunk(Node):
    """Consecutive ``v`` statements: names and an (n, 3) float array.

    ``offsets`` gives each statement's offset, or is None for a bulk chunk (its positions are
    found again by scanning ``span`` only when an error needs one). A bulk chunk may carry its
    names as numbers too (``keys``: :func:`.bulk_words.name_keys`), which resolution looks up
    in bulk.
    """

    names: Sequence[str]  # a list, or a bulk run's lazily made .bulk_text.LazyTexts
    coords: np.ndarray
    offsets: list[int] | None = None
    span: tuple[int, int] = (0, 0)
    keys: np.ndarray | None = None

    def offset_of(self, k: int) -> int:
        if self.offsets is not None:
            return self.offsets[k]
        return bulk_statement_offsets(self.source.text, self.span, "v")[k]


@dataclass(slots=True, eq=False)
class FaceChunk(Node):
    """Consecutive ``f`` (or ``w``) statements.

    ``contours[k]`` is the list of contours of statement k, each a list of vertex names;
    for bulk chunks each face has one contour and ``contours[k]`` is its raw text (names
    separated by white space) until :func:`FaceChunk.contour_names` splits it.
    """

    kind: str  # "f" or "w"
    names: list[str | None]
    contours: Sequence[list[list[str]] | str]  # a list, or a bulk run's .bulk_text.LazyTexts
    colors: list[str | None]
    offsets: list[int] | None = None
    span: tuple[int, int] = (0, 0)
    # a bulk chunk's contour words as numbers (.bulk_words.name_keys), each face's count of them
    word_keys: tuple[np.ndarray, np.ndarray] | None = None
    # a bulk chunk's distinct colours (None among them if a face has none), or None if unknown
    color_set: set[str | None] | None = None

    def contour_names(self, k: int) -> list[list[str]]:
        c = self.contours[k]
        return [c.split()] if isinstance(c, str) else c

    def offset_of(self, k: int) -> int:
        if self.offsets is not None:
            return self.offsets[k]
        return bulk_statement_offsets(self.source.text, self.span, self.kind)[k]


@dataclass(slots=True, eq=False)
class Color(Node):
    """``c name v [h [s [t]]]`` (``rgb`` False) or ``c_rgb name r g b`` (``rgb`` True)."""

    name: str | None
    values: tuple[float, ...]
    rgb: bool = False


@dataclass(slots=True, eq=False)
class Light(Node):
    """``l [name] intensity [x y z [radius]] [colour]``."""

    name: str | None
    values: tuple[float, ...]
    color: str | None = None


@dataclass(slots=True, eq=False)
class Instance(Node):
    """``i [name] (def [colour] tforms)`` or, with ``count`` set, an array ``a``."""

    name: str | None
    def_name: str
    color: str | None
    transforms: list[Transform]
    count: int | None = None  # arrays only
    increment: list[Transform] = field(default_factory=list)  # arrays only

    @property
    def is_array(self) -> bool:
        return self.count is not None


@dataclass(slots=True, eq=False)
class Definition(Node):
    name: str
    block: Block


@dataclass(slots=True, eq=False)
class Camera(Node):
    name: str | None
    options: list[Transform]  # -ep, -vc, -ud, -va, -fs, -fl, -cl, -ph, -og, -ps


@dataclass(slots=True, eq=False)
class Escape(Node):
    """An escape statement bump does not understand, kept verbatim (parentheses included)."""

    text: str


@dataclass(slots=True, eq=False)
class Execute(Node):
    """``execute file;`` (ug(5)); kept, never run: its meaning is unknown (semantics §S.2)."""

    path: str


# --- bump statements -------------------------------------------------------------------------- --


@dataclass(slots=True, frozen=True)
class Key:
    time: float
    params: tuple[float, ...]


@dataclass(slots=True, eq=False)
class TransformComponent(Node):
    """``(style -op (time p…) …)``: one time-dependent transformation.

    Its keys are kept as two flat arrays of doubles, ``times`` (one per key) and ``values``
    (``width`` per key, key after key), not one object per key: a million keys cost 16 MB,
    not the 150 MB of a million tuples. :attr:`keys` gives them as :class:`Key` objects.
    """

    style: str
    op: str
    times: array[float]
    values: array[float]
    width: int

    @property
    def keys(self) -> list[Key]:
        w, v = self.width, self.values
        return [Key(t, tuple(v[k * w : (k + 1) * w])) for k, t in enumerate(self.times)]

    @property
    def key_count(self) -> int:
        return len(self.times)


@dataclass(slots=True, eq=False)
class MotionRef(Node):
    """``(name start duration [repetitions])``: a nested motion, or appear/disappear."""

    name: str
    start: float
    duration: float
    repetitions: int | None = None

    @property
    def is_pseudo(self) -> bool:
        return self.name in ("appear", "disappear")


Component = TransformComponent | MotionRef


@dataclass(slots=True, eq=False)
class MotionDef(Node):
    """``(mdef name start duration components…)``."""

    name: str
    start: float
    duration: float
    components: list[Component]


@dataclass(slots=True, eq=False)
class Move(Node):
    """``(move target [start duration] components…)``; times are global."""

    target: str
    start: float | None
    duration: float | None
    components: list[Component]


@dataclass(slots=True, eq=False)
class MApply(Node):
    """``(mapply target (motion start duration [reps])…)``."""

    target: str
    components: list[MotionRef]


@dataclass(slots=True, eq=False)
class Template(Node):
    """The text of a meval or mexecute, with its ``$…$`` fields compiled once.

    ``parts`` alternates literal text and compiled expressions (see :mod:`.template`).
    """

    kind: str  # "meval" or "mexecute"
    text: str
    parts: Sequence[str | Expr]
    text_offset: int = 0  # offset of ``text`` in the source
    spans: Sequence[int] = ()  # characters of ``text`` each part stands for


Statement = (
    VertexChunk
    | FaceChunk
    | Color
    | Light
    | Instance
    | Definition
    | Camera
    | Escape
    | Execute
    | MotionDef
    | Move
    | MApply
    | Template
)


_S = TypeVar("_S")


@dataclass(slots=True, eq=False)
class Block:
    """The statements of a def body or a file, in order."""

    statements: list[Statement] = field(default_factory=list)

    def walk(self, kind: type[_S] | tuple[type[_S], ...]) -> Iterator[_S]:
        """Yield this block's statements of a type (not those inside nested defs)."""
        for s in self.statements:
            if isinstance(s, kind):
                yield s

    def definitions(self) -> list[Definition]:
        return list(self.walk(Definition))


@dataclass(slots=True, eq=False)
class Scene:
    """A parsed top-level file."""

    block: Block
    source: Source
    sources: list[Source] = field(default_factory=list)  # the file and everything it included
