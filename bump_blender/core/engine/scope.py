"""Name resolution: a parsed Block becomes a :class:`Scope` that knows its geometry as arrays,
its colours, definitions, instances and motions, and refers to its enclosing scope.

Scoping (semantics §S.2, §16): names are looked up in the def where they are used, then
in the enclosing defs, up to the file; forward references are allowed. The text a meval or
mexecute produces is parsed into the scope of its def for that frame, so it may use anything
outside it (the report calls the contrary a defect).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn, TypeAlias, cast

import numpy as np

from ..ufo import model as m
from ..ufo.bulk_text import LazyTexts
from ..ufo.bulk_words import name_numbers

IndexOf: TypeAlias = Callable[[str], int | None]  # a vertex name → its index in the scope


@dataclass
class Geometry:
    """The faces (or wires) of one scope as flat arrays, ready for numpy and ``foreach_set``.

    Face k has contours ``face_start[k]:face_start[k+1]``; contour c has the vertex indices
    ``loops[contour_start[c]:contour_start[c+1]]`` into ``coords``. The first contour is the
    outline, the rest are holes (semantics §1).
    """

    coords: np.ndarray  # (n, 3)
    loops: np.ndarray  # vertex index per corner
    contour_start: np.ndarray  # (contours + 1,)
    face_start: np.ndarray  # (faces + 1,)
    colors: list[str | None]  # per face, as written (None: inherit)
    names: list[str | None]

    @property
    def face_count(self) -> int:
        return len(self.face_start) - 1

    def contours(self, k: int) -> list[np.ndarray]:
        """The vertex indices of each contour of face k."""
        cs = self.contour_start
        return [self.loops[cs[c] : cs[c + 1]] for c in range(self.face_start[k],
                                                             self.face_start[k + 1])]

    @staticmethod
    def empty(coords: np.ndarray) -> Geometry:
        """No faces: its index arrays shared by every empty geometry (read-only)."""
        return Geometry(coords, _NO_LOOPS, _ONE_ZERO, _ONE_ZERO, [], [])


_NO_LOOPS = np.zeros(0, dtype=np.int64)
_ONE_ZERO = np.zeros(1, dtype=np.int64)  # the starts of no contours, of no faces
_NO_LOOPS.flags.writeable = _ONE_ZERO.flags.writeable = False


@dataclass
class Scope:
    """A resolved def body (or file)."""

    block: m.Block
    parent: Scope | None
    name: str | None = None  # the def's name; None for the file
    vertex_names: Sequence[str] = field(default_factory=list)
    coords: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    _vertex_index: dict[str, int] | None = None  # (built from vertex_names when first asked)
    # the vertex names as numbers, sorted, and where each was (all the scope's vertex chunks
    # came from the bulk path with keys, and the names are not numbered, see below), for
    # looking up a bulk chunk's contours in bulk
    sorted_keys: tuple[np.ndarray, np.ndarray] | None = None
    # if vertex k's name is a prefix and the number k + first (p0, p1, …): the keys in file
    # order, the prefix's length and first (names are then looked up by their number)
    numbered: tuple[np.ndarray, int, int] | None = None
    faces: Geometry | None = None
    wires: Geometry | None = None
    colors: dict[str, m.Color] = field(default_factory=dict)
    defs: dict[str, m.Definition] = field(default_factory=dict)
    motions: dict[str, m.MotionDef] = field(default_factory=dict)
    instances: list[m.Instance] = field(default_factory=list)
    lights: list[m.Light] = field(default_factory=list)
    cameras: list[m.Camera] = field(default_factory=list)
    templates: list[m.Template] = field(default_factory=list)
    moves: list[m.Move | m.MApply] = field(default_factory=list)

    @property
    def vertex_index(self) -> dict[str, int]:
        if self._vertex_index is None:
            names = self.vertex_names
            self._vertex_index = dict(zip(names, range(len(names)), strict=True))
        return self._vertex_index

    @property
    def is_dynamic(self) -> bool:
        """Whether the def holds meval or mexecute text (its contents change with time)."""
        return bool(self.templates)

    def lookup(self, table: str, name: str) -> Any:  # the table's entry (a Color, …) or None
        s: Scope | None = self
        while s is not None:
            found = getattr(s, table).get(name)
            if found is not None:
                return found
            s = s.parent
        return None

    def find_vertex(self, name: str) -> tuple[Scope, int] | None:
        s: Scope | None = self
        while s is not None:
            k = s.vertex_index.get(name)
            if k is not None:
                return s, k
            s = s.parent
        return None


def declare(block: m.Block, parent: Scope | None, name: str | None = None) -> Scope:
    """Make a scope's symbol tables (names only: geometry comes in :func:`resolve`)."""
    sc = Scope(block, parent, name)
    chunks = []
    for st in block.statements:
        if isinstance(st, m.VertexChunk):
            chunks.append(st)
        elif isinstance(st, m.Color):
            if st.name is not None:
                sc.colors[st.name] = st  # a later definition replaces an earlier one
        elif isinstance(st, m.Definition):
            if st.name in sc.defs:
                first = sc.defs[st.name]
                raise st.error(f"def '{st.name}' is defined twice (first at line "
                               f"{first.source.where(first.offset)[1]})")
            sc.defs[st.name] = st
        elif isinstance(st, m.MotionDef):
            if st.name in sc.motions or st.name in ("appear", "disappear"):
                raise st.error(f"motion '{st.name}' is defined twice"
                               if st.name in sc.motions else
                               f"'{st.name}' is a pseudo-motion and cannot be redefined")
            sc.motions[st.name] = st
        elif isinstance(st, m.Instance):
            sc.instances.append(st)
        elif isinstance(st, m.Light):
            sc.lights.append(st)
        elif isinstance(st, m.Camera):
            sc.cameras.append(st)
        elif isinstance(st, m.Template):
            sc.templates.append(st)
        elif isinstance(st, (m.Move, m.MApply)):
            sc.moves.append(st)
    if chunks:
        sc.vertex_names = _joined_names(chunks) if len(chunks) > 1 else chunks[0].names
        sc.coords = (np.concatenate([c.coords for c in chunks]) if len(chunks) > 1
                     else chunks[0].coords)
        if _KEYS and all(c.keys is not None for c in chunks):
            keys = np.concatenate([c.keys for c in chunks])
            sc.numbered = _numbered(keys) if _NUMBERED else None
            if sc.numbered is None:  # (numbered names are distinct: no two have one number)
                sc.sorted_keys = _sorted_keys(keys, chunks)
        elif len(sc.vertex_index) != len(sc.vertex_names):
            _duplicate_vertex(chunks)
    return sc


_KEYS = True  # look bulk contours up by their keys (False: by name; the tests compare)
_NUMBERED = True  # look numbered names up by their numbers (False: by search; the tests compare)


def _sorted_keys(keys: np.ndarray, chunks: list[m.VertexChunk]) -> tuple[np.ndarray, np.ndarray]:
    """The keys sorted and where each was; the first vertex defined twice is an error."""
    order = np.argsort(keys, kind="stable")  # (timsort: names come nearly sorted)
    keys = keys[order]
    if (keys[1:] == keys[:-1]).any():
        _duplicate_vertex(chunks)
    return keys, order


def _numbered(keys: np.ndarray) -> tuple[np.ndarray, int, int] | None:
    """``(keys, prefix, first)`` if the k-th key's name is the same ``prefix`` bytes and the
    number ``k + first`` in digits (as :func:`name_numbers` reads it), else None."""
    if not len(keys):
        return None
    lead = int(keys[0]).to_bytes(8, "big").rstrip(b"\x00")
    prefix = len(lead.rstrip(b"0123456789"))
    numbers = name_numbers(keys, prefix)
    first = int(numbers[0])
    if not np.array_equal(numbers, np.arange(first, first + len(keys))):
        return None
    return keys, prefix, first


def _joined_names(chunks: list[m.VertexChunk]) -> LazyTexts:
    """The chunks' vertex names one after another, made when first asked for (a long bulk run
    comes in pieces whose names are looked up by their keys)."""
    return LazyTexts(sum(len(c.names) for c in chunks),
                     lambda: [n for c in chunks for n in c.names])


def _duplicate_vertex(chunks: list[m.VertexChunk]) -> None:
    seen: dict[str, tuple[m.VertexChunk, int]] = {}
    for c in chunks:
        for k, n in enumerate(c.names):
            if n in seen:
                first_chunk, first_k = seen[n]
                line = first_chunk.source.where(first_chunk.offset_of(first_k))[1]
                raise c.source.error(f"vertex '{n}' is defined twice (first at line {line})",
                                     c.offset_of(k))
            seen[n] = (c, k)


def resolve(sc: Scope) -> Scope:
    """Build the scope's face and wire arrays, checking every vertex and colour name."""
    borrowed: dict[tuple[int, int], int] = {}  # (id(scope), index) -> local index
    extra: list[np.ndarray] = []
    n_own = len(sc.vertex_names)

    def index_of(name: str) -> int | None:
        k = sc.vertex_index.get(name)
        if k is not None:
            return k
        found = sc.parent.find_vertex(name) if sc.parent else None
        if found is None:
            return None
        owner, j = found
        key = (id(owner), j)
        if key not in borrowed:  # a vertex of an enclosing def: copy its coordinates in
            borrowed[key] = n_own + len(extra)
            extra.append(owner.coords[j])
        return borrowed[key]

    for kind in ("f", "w"):
        chunks = [st for st in sc.block.statements
                  if isinstance(st, m.FaceChunk) and st.kind == kind]
        geo = _geometry(sc, chunks, index_of)
        if kind == "f":
            sc.faces = geo
        else:
            sc.wires = geo
    if extra:
        sc.coords = np.concatenate([sc.coords, np.array(extra)])
    assert sc.faces is not None and sc.wires is not None  # both set just above
    for geo in (sc.faces, sc.wires):
        geo.coords = sc.coords
    return sc


def _geometry(sc: Scope, chunks: list[m.FaceChunk], index_of: IndexOf) -> Geometry:
    loops: list[np.ndarray] = []
    contour_lengths: list[np.ndarray] = []
    face_contours: list[np.ndarray] = []
    colors: list[str | None] = []
    names: list[str | None] = []
    for ch in chunks:
        # errors come in text order: a face's colour is checked before its vertices (as the
        # ordinary path, one chunk per face, does), and face k before face k + 1
        bad_color = _first_unknown_colour(sc, ch.colors, ch.color_set)
        colors.extend(ch.colors)
        names.extend(ch.names)
        if ch.offsets is None:  # a bulk chunk: one contour per face, names as text
            idx, lengths = _bulk_indices(sc, ch, index_of, bad_color)
            loops.append(idx)
            contour_lengths.append(lengths)
            face_contours.append(np.ones(len(lengths), dtype=np.int64))
            continue
        for k in range(len(ch.names)):
            if k == bad_color:
                _unknown_colour(ch, k)
            conts = ch.contour_names(k)
            ids = []
            for cont in conts:
                for v in cont:
                    j = index_of(v)
                    if j is None:
                        raise ch.source.error(f"unknown vertex '{v}'", ch.offset_of(k))
                    ids.append(j)
            loops.append(np.array(ids, dtype=np.int64))
            contour_lengths.append(np.array([len(c) for c in conts], dtype=np.int64))
            face_contours.append(np.array([len(conts)], dtype=np.int64))
    if not colors:
        return Geometry.empty(sc.coords)
    lengths = np.concatenate(contour_lengths)
    per_face = np.concatenate(face_contours)
    return Geometry(
        sc.coords,
        np.concatenate(loops),
        np.concatenate(([0], np.cumsum(lengths))).astype(np.int64),
        np.concatenate(([0], np.cumsum(per_face))).astype(np.int64),
        colors,
        names,
    )


def _first_unknown_colour(sc: Scope, colors: list[str | None],
                          distinct: set[str | None] | None = None) -> int | None:
    """The index of the first face whose colour is unknown (each distinct name looked up once;
    ``distinct``: the distinct colours if known)."""
    if distinct is None:
        distinct = set(colors)
    bad = {c for c in distinct if c is not None and sc.lookup("colors", c) is None}
    if not bad:
        return None
    return next(k for k, c in enumerate(colors) if c in bad)


def _unknown_colour(ch: m.FaceChunk, k: int) -> NoReturn:
    raise ch.source.error(f"unknown colour '{ch.colors[k]}'", ch.offset_of(k))


def _bulk_indices(sc: Scope, ch: m.FaceChunk, index_of: IndexOf,
                  bad_color: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Vertex indices and contour lengths of a bulk chunk, without a Python loop per face.

    ``bad_color`` is the first face with an unknown colour: the first error in text order is
    reported, that one or an unknown vertex of an earlier face."""
    if ch.word_keys is not None and bad_color is None and (sc.sorted_keys is not None
                                                            or sc.numbered is not None):
        wk, lengths = ch.word_keys
        idx = _own_indices(sc, wk)
        if idx is not None:  # every word is one of the scope's own vertices
            return idx, lengths.astype(np.int64)
    joined = "\x00".join(cast(list[str], ch.contours))  # a bulk chunk's contours are text
    words = joined.replace("\x00", " ").split()
    try:  # the usual case: every name is the scope's own (one C loop, no list of ints)
        idx = np.fromiter(map(sc.vertex_index.__getitem__, words), dtype=np.int64,
                          count=len(words))
    except KeyError:
        idx = _indices_slowly(ch, words, sc.vertex_index, index_of, bad_color)
    if bad_color is not None:
        _unknown_colour(ch, bad_color)
    # names per contour = bytes that start a name (a name byte after a blank or a separator);
    # a contour's length is the number of starts between its separators
    b = np.frombuffer(joined.encode("latin-1"), dtype=np.uint8)
    blank = _BLANK[b]
    starts = np.flatnonzero(blank[:-1] & ~blank[1:]) + 1
    if len(b) and not blank[0]:
        starts = np.concatenate(([0], starts))
    before = np.searchsorted(starts, np.flatnonzero(b == 0))
    lengths = np.diff(np.concatenate(([0], before, [len(starts)])))
    return idx, lengths.astype(np.int64)


def _own_indices(sc: Scope, wk: np.ndarray) -> np.ndarray | None:
    """The indices of the vertices whose keys are ``wk``, or None if one is not the scope's
    own: by binary search in the sorted keys, or where the names are numbered by a name's
    number (a third of the cost), each checked against the key of the vertex it picks (a
    name that is one of them has its vertex's number: any other is none of them)."""
    if sc.numbered is None:
        assert sc.sorted_keys is not None  # (the one or the other is known)
        return _searched(sc.sorted_keys, wk)
    file_keys, prefix, first = sc.numbered
    idx = name_numbers(wk, prefix)
    idx -= first
    np.clip(idx, 0, len(file_keys) - 1, out=idx)
    return idx if (file_keys[idx] == wk).all() else None


def _searched(sorted_keys: tuple[np.ndarray, np.ndarray], wk: np.ndarray) -> np.ndarray | None:
    """The indices of the vertices whose keys are ``wk`` by binary search, or None if one is
    not there."""
    keys, order = sorted_keys
    at = np.minimum(np.searchsorted(keys, wk), len(keys) - 1)
    if not (keys[at] == wk).all():
        return None
    return order[at]


# the separator and the ASCII white space str.split() splits at (0x1c-0x1f too); the lexer
# leaves a contour holding any other character (0x85, 0xa0) to the ordinary path
_BLANK = np.zeros(256, dtype=bool)
_BLANK[[0, 9, 10, 11, 12, 13, 28, 29, 30, 31, 32]] = True


def _indices_slowly(ch: m.FaceChunk, words: list[str], own: dict[str, int], index_of: IndexOf,
                    bad_color: int | None) -> np.ndarray:
    """Indices of a bulk chunk's words when some are not the scope's own vertices."""
    idx = list(map(own.get, words))
    for j, v in enumerate(idx):
        if v is None:
            idx[j] = index_of(words[j])
            if idx[j] is None:
                face = _face_of_word(ch, j)
                if bad_color is not None and bad_color <= face:
                    _unknown_colour(ch, bad_color)
                raise ch.source.error(f"unknown vertex '{words[j]}'", ch.offset_of(face))
    return np.array(idx, dtype=np.int64)


def _face_of_word(ch: m.FaceChunk, j: int) -> int:
    total = 0
    for k, c in enumerate(cast(list[str], ch.contours)):  # a bulk chunk's: text
        total += len(c.split())
        if j < total:
            return k
    return len(ch.contours) - 1


def check_names(sc: Scope) -> None:
    """Check the names instances and lights use (colours and defs) in this scope."""
    for inst in sc.instances:
        if sc.lookup("defs", inst.def_name) is None:
            raise inst.error(f"unknown def '{inst.def_name}'")
        if inst.color is not None and sc.lookup("colors", inst.color) is None:
            raise inst.error(f"unknown colour '{inst.color}'")
    for light in sc.lights:
        if light.color is not None and sc.lookup("colors", light.color) is None:
            raise light.error(f"unknown colour '{light.color}'")

