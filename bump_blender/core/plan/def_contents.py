"""What a meval/mexecute def shows at one time, as one mesh: the import's first mesh, the live
handler's mesh at each frame change and the bake's frame all come from here."""

from __future__ import annotations

import weakref

import numpy as np

from ..engine.compiled_scene import CompiledScene
from ..ufo import model as m
from .mesh_arrays import MeshArrays, Tessellate, TopologyCache, concat, mesh_arrays
from .slots import SlotTable

_CACHES: weakref.WeakKeyDictionary[CompiledScene, TopologyCache] = weakref.WeakKeyDictionary()
USE_CACHE = True  # (the tests compare with and without)


def contents_at(anim: CompiledScene, definition: m.Definition | None, T: float, flip: bool,
                tessellate: Tessellate) -> tuple[MeshArrays, list[m.Color | None]]:
    """The def's contents at T as one mesh's arrays, in the def's own frame, and the colour of
    each material slot (None: the object's inherited colour)."""
    frame = anim.frame(T, definition=definition)
    parts: list[MeshArrays] = []
    table = SlotTable()
    cache = _CACHES.setdefault(anim, TopologyCache()) if USE_CACHE else None
    for k, piece in enumerate(frame.pieces):
        sc = piece.scope
        faces = sc.faces if sc.faces is not None and sc.faces.face_count else None
        face_slots = table.face_slots(sc, faces, piece.inherited) if faces is not None else None
        wires = sc.wires if sc.wires is not None and sc.wires.face_count else None
        if cache is not None:
            parts.append(cache.arrays((definition, flip, k), piece.world_coords(), faces, wires,
                                      face_slots, piece.flip != flip, tessellate))
        else:
            parts.append(mesh_arrays(piece.world_coords(), faces, wires, face_slots,
                                     piece.flip != flip, tessellate))
    if not parts:
        parts.append(mesh_arrays(np.zeros((0, 3)), None, None))
    return concat(parts), table.colors
