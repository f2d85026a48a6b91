"""Material slots: which colour each face of a mesh shows, as the slot index of its polygon.

One table for every mesh the plan makes, static or rebuilt per frame (the import's and the
live handler's meshes alike): slots in first-use order, each a colour statement or None (the
object's inherited colour, linked per object in Blender). A face naming no colour shows the
colour it inherits (semantics §5). (A colour name its scope does not know never gets here: the
scope resolver reports it where it is written.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine.scope import Geometry, Scope
from ..ufo import model as m


@dataclass(frozen=True, eq=False)
class TwoSided:
    """The slot of a two-sided polygon whose faces have different colours (:mod:`.two_sided`):
    ``front`` on the side its normal points to, ``back`` on the other; None: the object's
    inherited colour (in a mesh plan's slots), or the neutral default (in a material)."""

    front: m.Color | None
    back: m.Color | None

    @property
    def name(self) -> str:
        """``front|back`` (its material's name)."""
        return f"{_name(self.front)}|{_name(self.back)}"

    @property
    def inherits(self) -> bool:
        """Whether a side shows the object's inherited colour (the slot is linked per object)."""
        return self.front is None or self.back is None


def _name(color: m.Color | None) -> str:
    return "UG default" if color is None else (color.name or "UG colour")


SlotColor = m.Color | TwoSided | None
"""What a material slot shows: a colour, both sides' colours, or None (the inherited one)."""


def slot_key(color: SlotColor) -> object:
    """A slot's identity: its colour statement's, or its two colours'."""
    if isinstance(color, TwoSided):
        return (id(color.front), id(color.back))
    return id(color) if color is not None else 0


class SlotTable:
    """The slots of one mesh, in first-use order; one lookup per distinct colour name."""

    def __init__(self) -> None:
        self.colors: list[SlotColor] = []
        self._index: dict[object, int] = {}

    def pair(self, front: int, back: int, inherited_sides: bool = False) -> int | None:
        """The slot of a two-sided polygon whose front shows slot ``front`` and back slot
        ``back``; None (not merged) where a side is already two-sided, or is the object's
        inherited colour and ``inherited_sides`` is off (a mesh rebuilt per frame: its
        objects link no per-object two-sided slot)."""
        a, b = self.colors[front], self.colors[back]
        if isinstance(a, TwoSided) or isinstance(b, TwoSided):
            return None
        if (a is None or b is None) and not inherited_sides:
            return None
        return self.index(TwoSided(a, b))

    def index(self, color: SlotColor) -> int:
        """The slot of ``color`` (None: the inherited one), added if it is new."""
        key = slot_key(color)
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
