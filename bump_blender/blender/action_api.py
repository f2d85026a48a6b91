"""The one place where actions and F-curves are created (Blender 4.5 LTS and 5.x).

Only the *slotted* action API is used (layers → keyframe strip → channelbag per slot), which
exists from 4.4 on and is the only one left in 5.0+ (``Action.fcurves`` is gone there).  The
explicit calls are used rather than ``bpy_extras.anim_utils.action_ensure_channelbag_for_slot``
because 4.5 does not have that helper yet.

Keys are written in bulk: ``keyframe_points.add(n)`` plus ``foreach_set`` for every attribute,
enum attributes as their integer values from ``bl_rna``, then a single ``fcurve.update()``.
Handle x at exactly h/3 from the key reproduces a cubic segment (semantics §BL.1); ``update()``
never moves FREE handles, and turns ALIGNED ones onto one line, which moves nothing (beyond
float32 rounding) when they are collinear already
(:mod:`.core.plan.fcurves` writes ALIGNED only there).

Typical use::

    action_api.ensure_action(obj, "bump motion")
    action_api.new_fcurve(obj, "location", 2, Keys(co=co, handle_left=hl, handle_right=hr),
                          group_name="Object Transforms")
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import bpy
import numpy as np

__all__ = ["CurveSpec", "CurveWriter", "KeyBlock", "Keys", "channelbag_for", "chord_handles",
           "ensure_action", "ensure_slot", "fcurves_of", "new_fcurve", "new_fcurves",
           "share_action"]

EnumValues = str | int | Sequence[str] | Sequence[int] | np.ndarray


@dataclass
class Keys:
    """Keyframes of one F-curve, as arrays (n keys).

    ``co``, ``handle_left`` and ``handle_right`` are (n, 2) arrays of absolute (frame, value)
    points.  Handles default to the chord at ±h/3, i.e. a straight segment; the outer handles
    of the end keys continue the end chords.  ``interpolation`` and the handle types are one
    name for all keys or n names / enum integers; interpolation on key i governs the segment
    from key i to key i+1.  ``extrapolation`` is "CONSTANT" or "LINEAR" for the whole curve.
    """

    co: np.ndarray
    handle_left: np.ndarray | None = None
    handle_right: np.ndarray | None = None
    interpolation: EnumValues = "BEZIER"
    handle_left_type: EnumValues = "FREE"
    handle_right_type: EnumValues = "FREE"
    extrapolation: str = "CONSTANT"

    def __post_init__(self) -> None:
        self.co = np.asarray(self.co, dtype=np.float64).reshape(-1, 2)
        hl, hr = chord_handles(self.co)
        if self.handle_left is not None:
            hl = np.asarray(self.handle_left, dtype=np.float64)
        if self.handle_right is not None:
            hr = np.asarray(self.handle_right, dtype=np.float64)
        self.handle_left, self.handle_right = hl, hr
        for name in ("handle_left", "handle_right"):
            if getattr(self, name).shape != self.co.shape:
                raise ValueError(
                    f"{name} has shape {getattr(self, name).shape}, expected {self.co.shape}"
                )

    def __len__(self) -> int:
        return len(self.co)


def chord_handles(co: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Handles at ±1/3 of each neighbouring segment, on the chord (straight segments)."""
    co = np.asarray(co, dtype=np.float64).reshape(-1, 2)
    if len(co) < 2:
        step = np.array([[1.0 / 3.0, 0.0]] * len(co))
        return co - step, co + step
    seg = np.diff(co, axis=0) / 3.0  # (n-1, 2): a third of each chord
    right = np.vstack([seg, seg[-1:]])  # last key's outer handle continues the last chord
    left = np.vstack([seg[:1], seg])  # first key's outer handle continues the first chord
    return co - left, co + right


def ensure_action(
    id_data: bpy.types.ID, name: str, action: bpy.types.Action | None = None,
    reuse_slot: bool = True,
) -> bpy.types.Action:
    """Give ``id_data`` an assigned action and slot, and return the action.

    If ``id_data`` already has an action with an assigned slot, that action is returned
    unchanged.  Otherwise ``action`` (or a new action called ``name``) gets a slot for this ID
    (reusing one with the same identifier if it exists), and both are assigned.  Passing the
    same ``action`` for several IDs gives one action with one slot per ID.
    """
    anim = id_data.animation_data or id_data.animation_data_create()
    if anim.action is not None and anim.action_slot is not None:
        return anim.action
    if action is None:
        action = bpy.data.actions.new(name)
    elif not reuse_slot:  # the caller knows this ID has no slot there yet: skip the search
        anim.action = action
        anim.action_slot = action.slots.new(id_type=id_data.id_type, name=id_data.name)
        return action
    slot = next(
        (
            s
            for s in action.slots
            if s.target_id_type == id_data.id_type and s.name_display == id_data.name
        ),
        None,
    ) or action.slots.new(id_type=id_data.id_type, name=id_data.name)
    anim.action = action
    anim.action_slot = slot
    return action


def channelbag_for(id_data: bpy.types.ID) -> bpy.types.ActionChannelbag:
    """The channelbag (F-curves and groups) of the action slot assigned to ``id_data``,
    creating its layer, keyframe strip and channelbag if needed.  Call ensure_action first."""
    anim = id_data.animation_data
    if anim is None or anim.action is None or anim.action_slot is None:
        raise ValueError(f"{id_data.name!r} has no assigned action slot; call ensure_action")
    action = anim.action
    layer = action.layers[0] if action.layers else action.layers.new("Layer")
    strip = layer.strips[0] if layer.strips else layer.strips.new(type="KEYFRAME")
    return strip.channelbag(anim.action_slot, ensure=True)


def new_fcurve(
    id_data: bpy.types.ID, data_path: str, index: int, keys: Keys, group_name: str | None = None
) -> bpy.types.FCurve:
    """Create (or replace) the F-curve ``data_path[index]`` of ``id_data`` holding ``keys``.

    Everything is written with ``foreach_set``: handle types first, then ``co``,
    interpolation and the handles, then one ``update()``.  Returns the F-curve.
    """
    n = len(keys)
    enums = {
        attr: _enum_values(attr, getattr(keys, attr), n)  # checked before any change
        for attr in ("handle_left_type", "handle_right_type", "interpolation")
    }
    bag = channelbag_for(id_data)
    old = bag.fcurves.find(data_path, index=index)
    if old is not None:
        bag.fcurves.remove(old)
    fcurve = bag.fcurves.new(data_path, index=index)
    if group_name:
        fcurve.group = bag.groups.get(group_name) or bag.groups.new(group_name)

    points = fcurve.keyframe_points
    points.add(n)
    for attr, values in enums.items():
        points.foreach_set(attr, values)
    for attr in ("co", "handle_left", "handle_right"):
        points.foreach_set(attr, np.ascontiguousarray(getattr(keys, attr), np.float32).ravel())
    fcurve.extrapolation = keys.extrapolation
    fcurve.update()
    return fcurve


def share_action(ids: Sequence[bpy.types.ID], name: str) -> bpy.types.Action | None:
    """Assign one new action called ``name`` to each of ``ids`` that has no assigned slot yet,
    and return it (None: every ID had one). Their slots come with their first curves
    (:func:`new_fcurves`), or from :func:`ensure_slot`. Assigned while the action has no slot,
    an ID costs Blender no search for one."""
    bare = [i for i in ids if i.animation_data is None or i.animation_data.action is None
            or i.animation_data.action_slot is None]
    if not bare:
        return None
    action = bpy.data.actions.new(name)
    for id_data in bare:
        (id_data.animation_data or id_data.animation_data_create()).action = action
    return action


def ensure_slot(id_data: bpy.types.ID) -> None:
    """Give ``id_data``, whose action is assigned, a slot if it has none yet."""
    anim = id_data.animation_data
    if anim.action_slot is None:
        anim.action_slot = anim.action.slots.new(id_type=id_data.id_type, name=id_data.name)


@dataclass
class KeyBlock:
    """The keys of many F-curves concatenated, as Blender stores them: float32 (n, 2) points
    and enum integers (the handle types both sides alike), for ``foreach_set`` of row ranges.
    Enum lists are Python lists: ``foreach_set`` reads a short list faster than an array."""

    co: np.ndarray
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: list[int]
    handle_type: list[int]

    @classmethod
    def of(cls, co: np.ndarray, handle_left: np.ndarray, handle_right: np.ndarray,
           interpolation: np.ndarray, names: Sequence[str], free: np.ndarray) -> KeyBlock:
        """From float64 points, interpolation codes into ``names``, and FREE (else ALIGNED)
        handles per key."""
        ipo = np.array(_enum_values("interpolation", names, len(names)), dtype=np.int64)
        kind = np.array(_enum_values("handle_left_type", ["ALIGNED", "FREE"], 2), dtype=np.int64)
        def single(a: np.ndarray) -> np.ndarray:
            return np.ascontiguousarray(a, dtype=np.float32)

        return cls(single(co), single(handle_left), single(handle_right),
                   ipo[interpolation].tolist(), kind[free.astype(np.intp)].tolist())


class CurveSpec(NamedTuple):
    """One F-curve of a :class:`KeyBlock`: ``data_path[array_index]``, keys ``rows`` (start,
    stop), in the channel group ``group`` (None: none)."""

    data_path: str
    array_index: int
    group: str | None
    rows: tuple[int, int]


def new_fcurves(id_data: bpy.types.ID, specs: Sequence[CurveSpec], block: KeyBlock) -> int:
    """Write the F-curves ``specs`` of ``id_data`` (its action assigned), each holding its rows
    of ``block``; return how many (:class:`CurveWriter`, for one ID)."""
    return CurveWriter(block).write(id_data, specs)


class CurveWriter:
    """Writes F-curves of many IDs from one :class:`KeyBlock`. Each curve comes from
    ``Action.fcurve_ensure_for_datablock``, which also makes the ID's slot, the layer, the
    strip and the channelbag where they are missing (and on 5.x the group), all in C, unlike
    ``slots.new``, which looks at every ID of the file; an existing curve of that channel loses
    its keys. Then one ``foreach_set`` per attribute (handle types first, as
    :func:`new_fcurve`) and one ``update()``. Extrapolation stays CONSTANT, Blender's
    default."""

    def __init__(self, block: KeyBlock) -> None:
        self.block = block
        self.in_c = _ensure_takes_group()  # 5.x makes the group too
        self.strips: dict[bpy.types.Action, bpy.types.ActionKeyframeStrip] = {}

    def write(self, id_data: bpy.types.ID, specs: Sequence[CurveSpec]) -> int:
        """The curves ``specs`` of ``id_data``, whose action is assigned; returns how many."""
        action = id_data.animation_data.action
        ensure = action.fcurve_ensure_for_datablock
        groups: dict[str, bpy.types.ActionGroup] = {}
        for spec in specs:
            if self.in_c:
                fcurve = ensure(id_data, spec.data_path, index=spec.array_index,
                                group_name=spec.group or "")
            else:  # 4.5: no group_name; the group goes in by hand
                fcurve = ensure(id_data, spec.data_path, index=spec.array_index)
            points = fcurve.keyframe_points
            old = len(points)  # a curve written before: ensure leaves its group as it was
            if spec.group and (old or not self.in_c) and (
                    not old or fcurve.group is None or fcurve.group.name != spec.group):
                fcurve.group = groups.get(spec.group) or self._group(id_data, spec.group,
                                                                     groups)
            _fill(fcurve, points, old, self.block, *spec.rows)
        return len(specs)

    def _group(self, id_data: bpy.types.ID, name: str,
               groups: dict[str, bpy.types.ActionGroup]) -> bpy.types.ActionGroup:
        """The channel group ``name`` of the slot assigned to ``id_data`` (made if missing),
        through the action's strip, found once (the ensure call made it)."""
        anim = id_data.animation_data
        strip = self.strips.get(anim.action)
        if strip is None:
            strip = self.strips[anim.action] = anim.action.layers[0].strips[0]
        bag = strip.channelbag(anim.action_slot)
        group = groups[name] = bag.groups.get(name) or bag.groups.new(name)
        return group


def _fill(fcurve: bpy.types.FCurve, points: bpy.types.FCurveKeyframePoints, old: int,
          block: KeyBlock, start: int, stop: int) -> None:
    """The keys ``start:stop`` of ``block`` as the keys of ``fcurve`` (``points``, of which
    there are ``old`` to drop)."""
    if old:
        points.clear()
    points.add(stop - start)
    kinds = block.handle_type[start:stop]
    points.foreach_set("handle_left_type", kinds)
    points.foreach_set("handle_right_type", kinds)
    points.foreach_set("interpolation", block.interpolation[start:stop])
    points.foreach_set("co", block.co[start:stop].ravel())
    points.foreach_set("handle_left", block.handle_left[start:stop].ravel())
    points.foreach_set("handle_right", block.handle_right[start:stop].ravel())
    fcurve.update()


@functools.cache
def _ensure_takes_group() -> bool:
    """Whether ``fcurve_ensure_for_datablock`` takes a group name (Blender 5.0 on)."""
    params = bpy.types.Action.bl_rna.functions["fcurve_ensure_for_datablock"].parameters
    return "group_name" in params.keys()


def fcurves_of(id_data: bpy.types.ID) -> list[bpy.types.FCurve]:
    """The F-curves in the channelbag of the slot assigned to ``id_data`` (empty if none)."""
    anim = id_data.animation_data
    if anim is None or anim.action is None or anim.action_slot is None:
        return []
    for layer in anim.action.layers:
        for strip in layer.strips:
            bag = strip.channelbag(anim.action_slot)
            if bag is not None:
                return list(bag.fcurves)
    return []


_ENUMS: dict[str, dict[str, int]] = {}


def _enum_values(attr: str, values: EnumValues, n: int) -> list[int]:
    """Keyframe enum ``attr`` as n integers; ``values`` is one name/int or n of them."""
    items = _ENUMS.get(attr)
    if items is None:  # RNA lookups are slow: read each enum once
        rna = bpy.types.Keyframe.bl_rna.properties[attr].enum_items
        items = _ENUMS[attr] = {item.identifier: item.value for item in rna}
    if isinstance(values, str | int | np.integer):
        one = values if isinstance(values, int | np.integer) else items[values]
        return [int(one)] * n
    out = [int(v) if isinstance(v, int | np.integer) else items[v] for v in values]
    if len(out) != n:
        raise ValueError(f"{attr}: {len(out)} values for {n} keys")
    return out
