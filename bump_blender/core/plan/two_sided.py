"""Two-sided faces: a face a file writes twice, once each way round, becomes one polygon.

UNIGRAFIX renderers drew only a face's front, so a file that wants a face seen from both sides
writes it twice with opposite windings (``platonic.ufo``'s box: ``f (Y YZ XYZ XY);`` and
``f (XY XYZ YZ Y);``). Blender draws both sides of every polygon, and two coincident polygons
fight in the render (Cycles' stripes). :func:`merge_two_sided` keeps the first of each such
pair, in file order, with its winding, and drops the second; the kept polygon's
``ug_back_face`` names the dropped face (``-1`` for a polygon that stands alone), so every UG
face is still accounted for: polygon *p* shows UG face ``ug_face[p]`` on its front (the side
its normal points to) and, where ``ug_back_face[p] >= 0``, UG face ``ug_back_face[p]`` on its
back — the same vertices in the reverse order. Where the two faces have different colours the
caller's ``pair_slot`` gives the polygon a slot that shows both (a two-sided material).

A pair is two polygons of the mesh on the same vertices (the same vertex indices, not merely
coincident points) in opposite cyclic orders; with three or more such faces, they pair up in
file order and the rest stand alone. numpy throughout, linear but for one sort: a hash of
each polygon's directed edges either way round; a pair the hashes find is checked vertex for
vertex (a collision can leave two faces unmerged, never merges two that differ).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .mesh_arrays import MeshArrays

__all__ = ["PairSlot", "merge_two_sided", "partners"]

PairSlot = Callable[[int, int], "int | None"]
"""The slot of a merged polygon from its front and back faces' slots, or None: not merged."""


def merge_two_sided(arrays: MeshArrays, pair_slot: PairSlot) -> MeshArrays:
    """``arrays`` with every two-sided pair as one polygon (``ug_back_face`` set)."""
    n = arrays.polygon_count
    back = np.full(n, -1, dtype=np.int64)
    if n < 2:
        return dataclasses.replace(arrays, ug_back_face=back)
    partner = partners(arrays.corner_verts, arrays.face_starts)
    slots = _merged_slots(arrays.face_slots, partner, pair_slot)
    drop = (partner >= 0) & (partner < np.arange(n))
    if not drop.any():
        return dataclasses.replace(arrays, ug_back_face=back)
    keep = ~drop
    paired = keep & (partner >= 0)
    back[paired] = arrays.ug_face[partner[paired]]
    return _kept(arrays, keep, slots, back)


def _merged_slots(face_slots: np.ndarray, partner: np.ndarray, pair_slot: PairSlot
                  ) -> np.ndarray:
    """Each front polygon's slot for both its faces (``pair_slot`` asked once per distinct
    pair of different slots); a pair it refuses is unpaired in ``partner``."""
    slots = face_slots.copy()
    front = np.flatnonzero(partner > np.arange(len(partner)))
    fs, bs = face_slots[front], face_slots[partner[front]]
    differ = fs != bs
    if not differ.any():
        return slots
    combos, inverse = np.unique(np.stack((fs[differ], bs[differ]), axis=1), axis=0,
                                return_inverse=True)
    merged = [pair_slot(int(a), int(b)) for a, b in combos]
    got = np.array([-1 if s is None else s for s in merged], dtype=np.int64)[inverse.ravel()]
    where = front[differ]
    refused = where[got < 0]
    partner[partner[refused]] = -1
    partner[refused] = -1
    slots[where[got >= 0]] = got[got >= 0]
    return slots


def partners(corner_verts: np.ndarray, face_starts: np.ndarray) -> np.ndarray:
    """For every polygon, the polygon it pairs with (same vertices, opposite cyclic order;
    paired in file order), or -1. Polygons are hashed by their directed edges (the same for
    every rotation, another for the reverse), paired by hash, then checked vertex for vertex."""
    n = len(face_starts)
    partner = np.full(n, -1, dtype=np.int64)
    if n < 2:
        return partner
    lengths = np.diff(np.append(face_starts, len(corner_verts)))
    following = np.arange(1, len(corner_verts) + 1, dtype=np.int64)
    following[face_starts + lengths - 1] = face_starts
    a = corner_verts.astype(np.uint64)
    b = a[following]
    size = lengths.astype(np.uint64) * _SIZE
    forward = np.add.reduceat(_mix(a, b), face_starts, dtype=np.uint64) + size
    reverse = np.add.reduceat(_mix(b, a), face_starts, dtype=np.uint64) + size
    maybe = _may_pair(forward, reverse)
    if len(maybe) < 2:
        return partner
    first, second = _pair_up(forward[maybe].view(np.int64), reverse[maybe].view(np.int64))
    first, second = maybe[first], maybe[second]
    ok = _reversed_rotations(corner_verts, face_starts, lengths, first, second)
    partner[first[ok]], partner[second[ok]] = second[ok], first[ok]
    return partner


_SIZE = np.uint64(0x9E3779B97F4A7C15)


def _mix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each directed edge a → b (splitmix64's finaliser; wraps modulo
    2**64)."""
    x: np.ndarray = a * np.uint64(0xBF58476D1CE4E5B9) + b * np.uint64(0x94D049BB133111EB)
    x += _SIZE
    x ^= x >> np.uint64(31)
    x *= np.uint64(0xD6E8FEB86659FD93)
    x ^= x >> np.uint64(32)
    return x


def _may_pair(forward: np.ndarray, reverse: np.ndarray) -> np.ndarray:
    """The polygons that may have a partner (a superset, in file order): those whose reverse
    hash lands in a bucket some forward hash fills, or the other way round (8 to 16 buckets a
    polygon, a power of two: a mesh without pairs sorts only a few)."""
    size = 1 << int(8 * len(forward)).bit_length()
    mask = np.uint64(size - 1)
    f, r = (forward & mask).astype(np.intp), (reverse & mask).astype(np.intp)
    has_f = np.zeros(size, dtype=bool)
    has_r = np.zeros(size, dtype=bool)
    has_f[f] = True
    has_r[r] = True
    return np.flatnonzero(has_f[r] | has_r[f])


def _pair_up(forward: np.ndarray, reverse: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidate pairs (first, second) by hash: polygons whose two hashes are the same pair
    (the smaller one, and which side it is on) are one vertex set, its polygons one way round
    pairing with those the other way round, the k-th with the k-th in file order."""
    n = len(forward)
    key = np.minimum(forward, reverse)
    side = forward > reverse
    order = np.lexsort((side, key))  # stable: file order within each (key, side)
    key_s, side_s = key[order], side[order]
    starts = np.flatnonzero(np.r_[True, key_s[1:] != key_s[:-1]])
    group = np.cumsum(np.r_[True, key_s[1:] != key_s[:-1]]) - 1
    other_way = np.add.reduceat(side_s.astype(np.int64), starts)
    one_way = np.diff(np.append(starts, n)) - other_way
    rank = np.arange(n) - starts[group]
    pick = ~side_s & (rank < other_way[group])
    pos = np.flatnonzero(pick)
    mate = pos + one_way[group[pos]]
    return order[pos], order[mate]


def _reversed_rotations(corner_verts: np.ndarray, face_starts: np.ndarray, lengths: np.ndarray,
                        first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether polygon ``second[k]`` is ``first[k]`` the other way round, vertex for vertex."""
    ok = np.zeros(len(first), dtype=bool)
    for length in np.unique(lengths[first]):
        k = np.flatnonzero((lengths[first] == length) & (lengths[second] == length))
        cols = np.arange(length)
        rows_a = corner_verts[face_starts[first[k]][:, None] + cols]
        rows_b = corner_verts[face_starts[second[k]][:, None] + cols][:, ::-1]
        ok[k] = (_canonical(rows_a) == _canonical(rows_b)).all(axis=1)
    return ok


def _canonical(rows: np.ndarray) -> np.ndarray:
    """Each row rotated to start at its smallest vertex (the vertices of a row differ)."""
    length = rows.shape[1]
    shift = np.argmin(rows, axis=1)
    cols = (shift[:, None] + np.arange(length)) % length
    out: np.ndarray = np.take_along_axis(rows, cols, axis=1)
    return out


def _kept(arrays: MeshArrays, keep: np.ndarray, slots: np.ndarray,
          back: np.ndarray) -> MeshArrays:
    """The polygons of ``keep`` (their corners in order); vertices and edges unchanged."""
    lengths = np.diff(np.append(arrays.face_starts, len(arrays.corner_verts)))
    corner_keep = np.repeat(keep, lengths)
    kept_lengths = lengths[keep]
    starts = np.concatenate(([0], np.cumsum(kept_lengths)[:-1])).astype(np.int64)
    return dataclasses.replace(
        arrays, corner_verts=arrays.corner_verts[corner_keep], face_starts=starts,
        face_slots=slots[keep], ug_face=arrays.ug_face[keep], ug_back_face=back[keep])
