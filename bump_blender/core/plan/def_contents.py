"""What a meval/mexecute def shows at one time, as one mesh: the import's first mesh, the live
handler's mesh at each frame change and the bake's frame all come from here.

The live handler asks for the same def at frame after frame, and most frames change only
coordinates: the fast meval path (:mod:`..engine.meval_fast`) shares the def's face and wire
arrays from frame to frame, and a static def instanced by a meval keeps its own. So the last
mesh of each (def, flip) is kept with what it was made from (:class:`_Kept`): when every piece
has the very same arrays, colour names, inherited colour and mirror, and each colour name its
faces use still finds the same colour, the mesh is the kept one with the new coordinates; the
face slots and the topology are not computed again. A piece whose faces needed the tessellator
(which reads coordinates) is never kept.
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Sequence

import numpy as np

from ..engine.compiled_scene import CompiledScene
from ..engine.flatten import Piece, PlacedLight
from ..engine.scope import Geometry
from ..engine.transforms import apply
from ..ufo import model as m
from .mesh_arrays import MeshArrays, Tessellate, concat, mesh_arrays
from .slots import SlotColor, SlotTable
from .two_sided import merge_two_sided as merge

USE_CACHE = True  # (the tests compare with and without)


@dataclasses.dataclass(eq=False)
class _PieceSource:
    """What one piece's part of the mesh was made from (held, so identity stays meaningful)."""

    arrays: tuple[object, ...]  # the faces' and wires' arrays and colour names, or None each
    flip: bool
    inherited: m.Color | None
    lookups: tuple[tuple[str, object], ...]  # each colour name its faces use, and its colour
    used: np.ndarray | None  # the def's vertices the part uses (None: all, in order)

    def holds_for(self, piece: Piece, flip: bool) -> bool:
        if self.flip != (piece.flip != flip) or self.inherited is not piece.inherited:
            return False
        now = _sources(piece)
        if any(a is not b for a, b in zip(self.arrays, now, strict=True)):
            return False
        return all(piece.scope.lookup("colors", n) is c for n, c in self.lookups)


@dataclasses.dataclass(eq=False)
class _Kept:
    pieces: list[_PieceSource]
    arrays: MeshArrays
    colors: list[SlotColor]

    def reuse(self, pieces: Sequence[Piece], flip: bool) -> MeshArrays | None:
        """The kept mesh with the pieces' coordinates now, if nothing else can differ."""
        if len(pieces) != len(self.pieces) or not all(
                s.holds_for(p, flip) for s, p in zip(self.pieces, pieces, strict=True)):
            return None
        parts = []
        for s, p in zip(self.pieces, pieces, strict=True):
            world = world_coords(p.matrix, p.scope.coords)
            parts.append(world if s.used is None else world[s.used])
        if not parts:  # nothing shown: the kept empty mesh
            return dataclasses.replace(self.arrays)
        coords = parts[0] if len(parts) == 1 else np.concatenate(parts)
        return dataclasses.replace(self.arrays, coords=np.asarray(coords, dtype=np.float64))


_KeptKey = tuple[m.Definition | None, bool, bool]  # the def, flipped, two-sided faces merged
_KEPT: weakref.WeakKeyDictionary[CompiledScene, dict[_KeptKey, _Kept]] = (
    weakref.WeakKeyDictionary())


def contents_at(anim: CompiledScene, definition: m.Definition | None, T: float, flip: bool,
                tessellate: Tessellate, merge_two_sided: bool = True
                ) -> tuple[MeshArrays, list[SlotColor]]:
    """The def's contents at T as one mesh's arrays, in the def's own frame, and the colour of
    each material slot (None: the object's inherited colour); ``merge_two_sided``: a face
    written twice, once each way round, is one polygon (:mod:`.two_sided`)."""
    frame = anim.frame(T, definition=definition)
    _LIGHTS[anim] = (definition, T, frame.lights)
    kept = _KEPT.setdefault(anim, {}) if USE_CACHE else None
    key = (definition, flip, merge_two_sided)
    if kept is not None and key in kept:
        again = kept[key].reuse(frame.pieces, flip)
        if again is not None:
            return again, list(kept[key].colors)
    parts: list[MeshArrays] = []
    sources: list[_PieceSource] = []
    table = SlotTable()
    tessellated: list[int] = []

    def counted(contours: list[np.ndarray]) -> Sequence[Sequence[int]]:
        tessellated.append(1)
        return tessellate(contours)

    for piece in frame.pieces:
        sc = piece.scope
        faces = _nonempty(sc.faces)
        face_slots = table.face_slots(sc, faces, piece.inherited) if faces is not None else None
        part = mesh_arrays(piece.world_coords(), faces, _nonempty(sc.wires), face_slots,
                           piece.flip != flip, counted)
        parts.append(part)
        sources.append(_source(piece, flip, part))
    if not parts:
        parts.append(mesh_arrays(np.zeros((0, 3)), None, None))
    arrays = concat(parts)
    if merge_two_sided:
        arrays = merge(arrays, table.pair)
    if kept is not None:
        kept.pop(key, None)
        if not tessellated:
            kept[key] = _Kept(sources, arrays, list(table.colors))
    return arrays, table.colors


# the lights of the last contents_at of each scene: (def, T, its frame's lights)
_LIGHTS: weakref.WeakKeyDictionary[CompiledScene, tuple[m.Definition | None, float,
                                                        list[PlacedLight]]] = (
    weakref.WeakKeyDictionary())


def lights_at(anim: CompiledScene, definition: m.Definition | None, T: float
              ) -> list[PlacedLight]:
    """The directed lights the def's contents make at T, in the def's own frame (its own
    ``l`` statements, which the import shows as Suns of their own, left out); those of the last
    :func:`contents_at` of the same def and T, not computed again."""
    last = _LIGHTS.get(anim)
    if last is not None and last[0] is definition and last[1] == T:
        lights = last[2]
    else:
        lights = anim.frame(T, definition=definition).lights
    scope = anim.root if definition is None else anim.def_scope(definition)
    own = {id(light) for light in scope.lights}
    return [pl for pl in lights if not pl.is_ambient and id(pl.light) not in own]


def world_coords(matrix: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """``transforms.apply(matrix, coords)``, without the product for an identity matrix whose
    translation is +0 (a def's own piece in its own frame): there each coordinate is p·1 plus
    zeros, plus the translation's +0, which is p + 0.0 for finite p (-0 becomes +0), whatever
    the order of the sums."""
    if (matrix.shape == (4, 4) and np.array_equal(matrix, _IDENTITY)
            and not np.signbit(matrix[:3, 3]).any() and np.isfinite(coords).all()):
        return np.asarray(coords, dtype=np.float64) + 0.0
    return apply(matrix, coords)


_IDENTITY = np.eye(4)


def _nonempty(geo: Geometry | None) -> Geometry | None:
    return geo if geo is not None and geo.face_count else None


def _sources(piece: Piece) -> tuple[object, ...]:
    out: list[object] = []
    for geo in (_nonempty(piece.scope.faces), _nonempty(piece.scope.wires)):
        if geo is None:
            out += [None] * 4
        else:
            out += [geo.loops, geo.contour_start, geo.face_start, geo.colors]
    return tuple(out)


def _source(piece: Piece, flip: bool, part: MeshArrays) -> _PieceSource:
    faces = _nonempty(piece.scope.faces)
    names = [] if faces is None else [n for n in dict.fromkeys(faces.colors) if n is not None]
    used = part.vertices
    if used is not None and len(used) == len(piece.scope.coords):
        used = None  # every vertex, in order (used is sorted and unique)
    lookups = tuple((n, piece.scope.lookup("colors", n)) for n in names)
    return _PieceSource(_sources(piece), piece.flip != flip, piece.inherited, lookups, used)
