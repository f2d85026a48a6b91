"""Many placed copies of one def written as one stack (``bump -p`` of arrays and instances).

A frame of 10,000 copies of a small def is 10,000 pieces; written one at a time, each costs
the fixed price of some thirty numpy calls, far more than its few lines. Here consecutive
pieces of the same def are written together: each piece's world coordinates are worked out as
the piece-at-a-time writer works them out (the same operations, so the same bits), and then the
text of all their vertices and corners is made in one pass of :mod:`geometry_text` rows, the
rows of each piece in its order (its vertices, then its faces), and compacted once. The text is
byte for byte the piece-at-a-time writer's (``tests/core/test_speed_paths.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence

import numpy as np

from . import geometry_text
from .flatten import Piece
from .format_g import compact
from .scope import Geometry
from .transforms import apply

STACK_ROWS = geometry_text.BLOCK  # at most about this many rows in one stack
TailsOf = Callable[[Piece, Geometry], "tuple[list[bytes], np.ndarray] | None"]


def stacks(pieces: Sequence[Piece]) -> Iterator[tuple[int, int]]:
    """(start, stop) of each run of consecutive pieces of one def that has faces or wires
    (not both) and few enough rows to be stacked; any other piece is a run of its own."""
    k, n = 0, len(pieces)
    while k < n:
        sc = pieces[k].scope
        geo = _only_geometry(pieces[k])
        rows = 0 if geo is None else len(sc.coords) + len(geo.loops)
        per_stack = STACK_ROWS // rows if 0 < rows <= STACK_ROWS // 2 else 1
        stop = k + 1
        while stop < n and stop - k < per_stack and pieces[stop].scope is sc:
            stop += 1
        yield k, stop
        k = stop


def _only_geometry(piece: Piece) -> Geometry | None:
    faces, wires = piece.scope.faces, piece.scope.wires
    has_faces = faces is not None and faces.face_count > 0
    has_wires = wires is not None and wires.face_count > 0
    if has_faces == has_wires:
        return None
    return faces if has_faces else wires


def stack_text(pieces: Sequence[Piece], serial: int, tails_of: TailsOf,
               num: Callable[[float], str]) -> tuple[str, int] | None:
    """The text of ``pieces`` (two or more of one def, :func:`stacks`) and the names it used,
    or None where the piece-at-a-time writer must write them (what it does not do alike)."""
    geo = _only_geometry(pieces[0])
    if geo is None or len(pieces) < 2:
        return None
    word = "f" if geo is pieces[0].scope.faces else "w"
    cs, fs = geo.contour_start, geo.face_start
    seen = np.zeros(len(pieces[0].scope.coords), dtype=bool)
    seen[geo.loops] = True
    used = np.flatnonzero(seen)
    n_used, n_pieces = len(used), len(pieces)
    if (not len(cs) > 1 or not np.diff(cs).all() or not np.diff(fs).all()
            or serial + n_used * n_pieces > geometry_text.MAX_NAMES):
        return None
    xyz = _stacked_world(pieces, used)
    tails = _stacked_tails(pieces, geo, tails_of)
    if tails is None or not np.isfinite(xyz).all():
        return None
    corners = _stacked_corners(pieces, geo, seen, cs, n_used)
    names = geometry_text.Names(serial, n_used * n_pieces)
    v_chars, v_keep = geometry_text.vertex_rows(xyz, names, num)
    c_chars, c_keep = geometry_text.face_rows(word, _tiled(cs, n_pieces), _tiled(fs, n_pieces),
                                              corners, names, *tails)
    text = compact(*_interleaved(v_chars, v_keep, c_chars, c_keep, n_pieces))
    return text.decode("latin-1"), n_used * n_pieces


def _stacked_world(pieces: Sequence[Piece], used: np.ndarray) -> np.ndarray:
    """The used vertices of every piece in world coordinates, piece after piece, as the piece
    writer (``frame_writer._world_of_used``) works them out, so the same bits: where a piece's
    matrix only scales and moves, all such pieces at once by the same elementwise products and
    sums; the others by :func:`transforms.apply` on all the def's vertices, then the used."""
    mats = np.stack([p.matrix for p in pieces])
    scale = np.einsum("kii->ki", mats[:, :3, :3])
    affine = (mats[:, 3] == (0.0, 0.0, 0.0, 1.0)).all(axis=1)
    diagonal = ~((mats[:, :3, :3] != 0.0) & ~np.eye(3, dtype=bool)).any(axis=(1, 2))
    simple = affine & diagonal
    local = pieces[0].scope.coords[used]
    with np.errstate(over="ignore", invalid="ignore"):  # (not finite: the slow writer)
        out = local[None, :, :] * scale[:, None, :] + mats[:, None, :3, 3]
    coords = pieces[0].scope.coords
    for k in np.flatnonzero(~simple).tolist():  # (world_of's other branch, without its test)
        out[k] = apply(pieces[k].matrix, coords)[used]
    rows: np.ndarray = out.reshape(-1, 3)
    return rows


def _stacked_tails(pieces: Sequence[Piece], geo: Geometry, tails_of: TailsOf
                   ) -> tuple[list[bytes], np.ndarray] | None:
    """The distinct face tails of all the pieces and which each face of each piece has."""
    index: dict[bytes, int] = {}
    of_face = []
    by_color: dict[int, np.ndarray] = {}  # a piece's tails depend on its inherited colour only
    for p in pieces:
        ids = by_color.get(id(p.inherited))
        if ids is None:
            got = tails_of(p, geo)
            if got is None:
                return None
            tails, local = got
            remap = np.array([index.setdefault(t, len(index)) for t in tails], dtype=np.int64)
            ids = by_color[id(p.inherited)] = remap[local]
        of_face.append(ids)
    return list(index), np.concatenate(of_face)


def _stacked_corners(pieces: Sequence[Piece], geo: Geometry, seen: np.ndarray, cs: np.ndarray,
                     n_used: int) -> np.ndarray:
    """Each corner's vertex among the stack's named vertices, piece after piece (a mirrored
    piece's contours the other way round, as the piece-at-a-time writer turns them)."""
    jloops = (np.cumsum(seen) - 1)[geo.loops]
    flipped = jloops
    if any(p.flip for p in pieces):
        cs_of = np.repeat(np.arange(len(cs) - 1), np.diff(cs))
        flipped = jloops[cs[cs_of] + cs[cs_of + 1] - 1 - np.arange(len(jloops))]
    out = np.empty((len(pieces), len(jloops)), dtype=np.int64)
    for k, p in enumerate(pieces):
        out[k] = (flipped if p.flip else jloops) + k * n_used
    return out.reshape(-1)


def _tiled(starts: np.ndarray, n: int) -> np.ndarray:
    """A start array (ending with its total) for ``n`` copies of its items, one after another."""
    total = starts[-1]
    body = (starts[:-1][None, :] + (np.arange(n) * total)[:, None]).reshape(-1)
    return np.append(body, n * total)


def _interleaved(v_chars: np.ndarray, v_keep: np.ndarray, c_chars: np.ndarray,
                 c_keep: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows of each piece together: its vertex rows, then its corner rows (both padded to
    one width, the padding not kept)."""
    width = max(v_chars.shape[1], c_chars.shape[1])
    nv, nc = len(v_chars) // n, len(c_chars) // n
    chars = np.zeros((n, nv + nc, width), dtype=np.uint64)
    keep = np.zeros_like(chars)
    chars[:, :nv, : v_chars.shape[1]] = v_chars.reshape(n, nv, -1)
    keep[:, :nv, : v_chars.shape[1]] = v_keep.reshape(n, nv, -1)
    chars[:, nv:, : c_chars.shape[1]] = c_chars.reshape(n, nc, -1)
    keep[:, nv:, : c_chars.shape[1]] = c_keep.reshape(n, nc, -1)
    return chars, keep
