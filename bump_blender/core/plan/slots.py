"""Material slots: which colour each face of a mesh shows, as the slot index of its polygon.

One table for every mesh the plan makes, static or rebuilt per frame (the import's and the
live handler's meshes alike): slots in first-use order, each a colour statement or None (the
object's inherited colour, linked per object in Blender). A face naming no colour shows the
colour it inherits (semantics §5). (A colour name its scope does not know never gets here: the
scope resolver reports it where it is written.)
"""

from __future__ import annotations

import numpy as np

from ..engine.scope import Geometry, Scope
from ..ufo import model as m


class SlotTable:
    """The slots of one mesh, in first-use order; one lookup per distinct colour name."""

    def __init__(self) -> None:
        self.colors: list[m.Color | None] = []
        self._index: dict[int, int] = {}

    def index(self, color: m.Color | None) -> int:
        """The slot of ``color`` (None: the inherited one), added if it is new."""
        key = id(color) if color is not None else 0
        k = self._index.get(key)
        if k is None:
            k = self._index[key] = len(self.colors)
            self.colors.append(color)
        return k

    @property
    def inherited_slot(self) -> int | None:
        """The index of the None slot (the object's inherited colour), if there is one."""
        return self._index.get(0)

    def face_slots(self, scope: Scope, faces: Geometry, inherited: m.Color | None = None,
                   inherited_last: bool = False) -> np.ndarray:
        """Each face's slot. A face naming no colour shows ``inherited`` (None: the object's
        inherited slot); ``inherited_last`` puts a None slot after every named colour."""
        slot_of: dict[str | None, int] = {}
        later: list[str | None] = []
        for name in dict.fromkeys(faces.colors):
            c = inherited if name is None else scope.lookup("colors", name)
            if c is None and inherited_last:
                later.append(name)
                continue
            slot_of[name] = self.index(c)
        if later:
            slot_of.update(dict.fromkeys(later, self.index(None)))
        return np.fromiter(map(slot_of.__getitem__, faces.colors), dtype=np.int64,
                           count=len(faces.colors))
