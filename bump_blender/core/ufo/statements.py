"""A block's statements as the parser reduces them (core/ufo/parser.py's ``stmts`` rule): runs
of ordinary ``v`` statements become one VertexChunk, and runs of ordinary ``f`` (or ``w``)
statements one FaceChunk, so that a statement costs a few list entries, not an object with
lists of its own (faces with holes, on this path, once held 55x their text)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeAlias, cast

import numpy as np

from . import model as m

VertexRow: TypeAlias = tuple[str, float, float, float, int]  # name, x, y, z, offset


@dataclass
class Statements:
    """The statements of a block so far; consecutive ordinary ``v`` statements wait in
    ``vertices`` to become one chunk."""

    source: m.Source
    out: list[m.Statement] = field(default_factory=list)
    vertices: list[VertexRow] = field(default_factory=list)

    def add(self, statements: list[m.Statement]) -> None:
        """Statements after the vertices waiting; a face joins the face chunk before it."""
        self.flush()
        for statement in statements:
            last = self.out[-1] if self.out else None
            if isinstance(last, m.FaceChunk) and _joins(last, statement):
                _join(last, cast(m.FaceChunk, statement))
            else:
                self.out.append(statement)

    def flush(self) -> None:
        """The vertices waiting, as one chunk."""
        if self.vertices:
            self.out.append(vertex_chunk(self.source, self.vertices))
            self.vertices = []


def vertex_chunk(source: m.Source, rows: list[VertexRow]) -> m.VertexChunk:
    names = [r[0] for r in rows]
    coords = np.array([r[1:4] for r in rows], dtype=float).reshape(-1, 3)
    offsets = [r[4] for r in rows]
    return m.VertexChunk(source, offsets[0], names, coords, offsets)


def _joins(last: m.FaceChunk, statement: m.Statement) -> bool:
    """Whether ``statement`` is one ordinary face of ``last``'s kind and ``last`` an ordinary
    chunk (not a bulk run's, whose contours are texts and offsets found later)."""
    return (isinstance(statement, m.FaceChunk) and statement.kind == last.kind
            and isinstance(last.contours, list) and last.offsets is not None
            and statement.offsets is not None and last.word_keys is None
            and last.color_set is None and last.source is statement.source)


def _join(last: m.FaceChunk, face: m.FaceChunk) -> None:
    cast(list[list[list[str]]], last.contours).extend(cast(list[list[list[str]]], face.contours))
    last.names.extend(face.names)
    last.colors.extend(face.colors)
    assert last.offsets is not None and face.offsets is not None  # (_joins checked)
    last.offsets.extend(face.offsets)
