"""UNIGRAFIX face and wire arrays → the flat arrays of one mesh, bpy-free.

:func:`mesh_arrays` turns a def's :class:`~..engine.scope.Geometry` into the arrays Blender
wants (vertex coordinates, corner vertices, face starts, a material slot and the UG face index per
polygon, loose edges), with numpy and no Python loop per face; only faces with holes (or with a
vertex repeated) go one by one through the ``tessellate`` function the caller passes (the
Blender layer's is ``mathutils.geometry.tessellate_polygon``).

Rules: a face with one contour stays one polygon (n-gons stay n-gons); consecutive repeated
vertices are dropped and faces left with fewer than three are skipped; a face with holes (or a
repeated vertex) becomes triangles that cover the outline minus the holes, turned like the
outline; a wire contour is an open polyline of loose edges. ``flip`` reverses every face (the
mesh a mirrored instance needs when Blender's own negative-scale flip does not apply, see
:mod:`.import_plan`). ``ug_face`` holds each polygon's face index in the def.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..engine.scope import Geometry

__all__ = ["MeshArrays", "Tessellate", "concat", "mesh_arrays"]

Tessellate = Callable[[list[np.ndarray]], Sequence[Sequence[int]]]
"""Triangles covering an outline minus its holes: given each contour's (n, 3) points, the
corner indices (into the contours' points, concatenated) of each triangle."""


@dataclass
class MeshArrays:
    """One mesh as flat arrays (vertex indices are into ``coords``)."""

    coords: np.ndarray  # (n, 3)
    corner_verts: np.ndarray  # vertex index per corner
    face_starts: np.ndarray  # first corner of each polygon
    face_slots: np.ndarray  # material slot per polygon
    ug_face: np.ndarray  # the UG face (index in its Geometry) each polygon comes from
    edges: np.ndarray  # (m, 2) loose edges (wires)
    skipped: int = 0  # degenerate faces dropped
    vertices: np.ndarray | None = None  # the index in the def of each of ``coords``
    # per polygon, the UG face shown on its back, -1 for none (:mod:`.two_sided`); None: the
    # faces were not merged
    ug_back_face: np.ndarray | None = None

    @property
    def polygon_count(self) -> int:
        return len(self.face_starts)


def _empty_i() -> np.ndarray:
    return np.zeros(0, dtype=np.int64)


def _contour_next(cs: np.ndarray, total: int) -> np.ndarray:
    """For every corner, the index of the next corner of its contour (cyclic)."""
    lengths = np.diff(cs)
    nxt = np.arange(1, total + 1, dtype=np.int64)
    ends = cs[1:][lengths > 0] - 1
    nxt[ends] = cs[:-1][lengths > 0]
    return nxt


def mesh_arrays(
    coords: np.ndarray,
    faces: Geometry | None,
    wires: Geometry | None,
    face_slots: np.ndarray | None = None,
    flip: bool = False,
    tessellate: Tessellate | None = None,
) -> MeshArrays:
    """The mesh of one def's faces and wires (``face_slots``: material slot per UG face).
    ``tessellate`` triangulates the faces with holes (or a repeated vertex); without it such
    a face is a ValueError (the Blender layer passes ``mathutils``' own)."""
    coords = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    corner_parts: list[np.ndarray] = []
    length_parts: list[np.ndarray] = []
    slot_parts: list[np.ndarray] = []
    face_parts: list[np.ndarray] = []
    skipped = 0
    if faces is not None and faces.face_count:
        nf = faces.face_count
        slots = (np.zeros(nf, dtype=np.int64) if face_slots is None
                 else np.asarray(face_slots, dtype=np.int64))
        loops = np.asarray(faces.loops, dtype=np.int64)
        cs = np.asarray(faces.contour_start, dtype=np.int64)
        fs = np.asarray(faces.face_start, dtype=np.int64)
        ncont = len(cs) - 1
        clen = np.diff(cs)
        corner_contour = np.repeat(np.arange(ncont), clen)
        # drop consecutive repeats (cyclically) inside every contour
        keep = loops != loops[_contour_next(cs, len(loops))] if len(loops) else np.zeros(0, bool)
        kept_len = np.bincount(corner_contour[keep], minlength=ncont)
        # contours still repeating a vertex somewhere: only possible with four or more corners
        # left (with three, all differ), so triangle meshes skip the sort
        rep = np.zeros(ncont, dtype=bool)
        many = keep & (kept_len >= 4)[corner_contour]
        if many.any():
            order = np.lexsort((loops[many], corner_contour[many]))
            kc, kv = corner_contour[many][order], loops[many][order]
            same = (kc[1:] == kc[:-1]) & (kv[1:] == kv[:-1])
            rep[kc[1:][same]] = True
        single = np.diff(fs) == 1
        first = fs[:-1]  # the outline contour of each face
        simple = single & ~rep[first]
        simple_faces = np.flatnonzero(simple)
        too_small = kept_len[first[simple_faces]] < 3
        skipped += int(too_small.sum())
        simple_faces = simple_faces[~too_small]
        if len(simple_faces) == nf and ncont == nf and keep.all():
            corners, lengths = loops, clen  # the usual case: nothing to drop
        elif len(simple_faces):
            take = np.zeros(ncont, dtype=bool)
            take[first[simple_faces]] = True
            mask = keep & take[corner_contour]
            corners = loops[mask]  # faces in order, since contours are in face order
            lengths = kept_len[first[simple_faces]]
        if len(simple_faces):
            if flip:
                starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
                owner = np.repeat(np.arange(len(lengths)), lengths)
                pos = np.arange(len(corners))
                corners = corners[2 * starts[owner] + lengths[owner] - 1 - pos]
            corner_parts.append(corners)
            length_parts.append(lengths)
            slot_parts.append(slots[simple_faces])
            face_parts.append(simple_faces)
        for k in np.flatnonzero(~simple):
            tris = _tessellate(coords, faces.contours(int(k)), flip, tessellate)
            if not len(tris):
                skipped += 1
                continue
            corner_parts.append(tris.ravel())
            length_parts.append(np.full(len(tris), 3, dtype=np.int64))
            slot_parts.append(np.full(len(tris), slots[k], dtype=np.int64))
            face_parts.append(np.full(len(tris), k, dtype=np.int64))
    edges = _wire_edges(wires)
    corners = np.concatenate(corner_parts) if corner_parts else _empty_i()
    lengths = np.concatenate(length_parts) if length_parts else _empty_i()
    # keep only the vertices faces and wires use (in their order in the def)
    in_use = np.zeros(len(coords), dtype=bool)
    in_use[corners] = True
    in_use[edges.ravel()] = True
    used = np.flatnonzero(in_use)
    remap = np.full(len(coords), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    return MeshArrays(
        coords=coords[used],
        corner_verts=remap[corners],
        face_starts=np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)
        if len(lengths) else _empty_i(),
        face_slots=np.concatenate(slot_parts) if slot_parts else _empty_i(),
        ug_face=np.concatenate(face_parts) if face_parts else _empty_i(),
        edges=remap[edges].reshape(-1, 2),
        skipped=skipped,
        vertices=used,
    )


def _wire_edges(wires: Geometry | None) -> np.ndarray:
    """Open polylines: an edge between consecutive vertices of each wire contour."""
    if wires is None or not wires.face_count or not len(wires.loops):
        return np.zeros((0, 2), dtype=np.int64)
    loops = np.asarray(wires.loops, dtype=np.int64)
    cs = np.asarray(wires.contour_start, dtype=np.int64)
    last = np.zeros(len(loops), dtype=bool)
    last[cs[1:][np.diff(cs) > 0] - 1] = True
    a = np.flatnonzero(~last)
    pairs: np.ndarray = np.stack((loops[a], loops[a + 1]), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    if not len(pairs):
        return np.zeros((0, 2), dtype=np.int64)
    _, first = np.unique(np.sort(pairs, axis=1), axis=0, return_index=True)
    edges: np.ndarray = pairs[np.sort(first)]
    return edges


def _newell(points: np.ndarray) -> np.ndarray:
    nxt = np.roll(points, -1, axis=0)
    return np.array((
        np.sum((points[:, 1] - nxt[:, 1]) * (points[:, 2] + nxt[:, 2])),
        np.sum((points[:, 2] - nxt[:, 2]) * (points[:, 0] + nxt[:, 0])),
        np.sum((points[:, 0] - nxt[:, 0]) * (points[:, 1] + nxt[:, 1])),
    ))


def _tessellate(coords: np.ndarray, contours: list[np.ndarray], flip: bool,
                tessellate: Tessellate | None) -> np.ndarray:
    """Triangles (vertex indices, (t, 3)) covering the outline minus the holes, turned like
    the outline (reversed with ``flip``)."""
    conts = []
    for j, c in enumerate(contours):
        c = np.asarray(c, dtype=np.int64)
        if len(c) > 1:
            c = c[c != np.roll(c, -1)]
        if len(c) >= 3:
            conts.append(c)
        elif j == 0:  # no outline, no face
            return np.zeros((0, 3), dtype=np.int64)
    ids = np.concatenate(conts)
    if tessellate is None:
        raise ValueError("a face with holes (or a repeated vertex) needs a tessellator")
    tris = tessellate([coords[c] for c in conts])
    if not tris:
        return np.zeros((0, 3), dtype=np.int64)
    t: np.ndarray = ids[np.array(tris, dtype=np.int64).reshape(-1, 3)]
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    normal = _newell(coords[conts[0]])
    if flip:
        normal = -normal
    p = coords[t]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    wrong = cross @ normal < 0
    t[wrong] = t[wrong][:, ::-1]
    oriented: np.ndarray = t
    return oriented


def concat(parts: list[MeshArrays]) -> MeshArrays:
    """Several meshes as one (indices shifted); at least one part."""
    if len(parts) == 1:
        return parts[0]
    vshift = np.cumsum([0, *(len(p.coords) for p in parts)])[:-1]
    cshift = np.cumsum([0, *(len(p.corner_verts) for p in parts)])[:-1]
    pairs = list(zip(parts, vshift, cshift, strict=True))
    return MeshArrays(
        coords=np.concatenate([p.coords for p in parts]),
        corner_verts=np.concatenate([p.corner_verts + v for p, v, _ in pairs]),
        face_starts=np.concatenate([p.face_starts + c for p, _, c in pairs]),
        face_slots=np.concatenate([p.face_slots for p in parts]),
        ug_face=np.concatenate([p.ug_face for p in parts]),
        edges=np.concatenate([p.edges + v for p, v, _ in pairs]),
        skipped=sum(p.skipped for p in parts),
        ug_back_face=None if any(p.ug_back_face is None for p in parts)
        else np.concatenate([p.ug_back_face for p in parts if p.ug_back_face is not None]),
    )
