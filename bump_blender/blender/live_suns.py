"""The Suns of live meval/mexecute defs: the directed lights a def's contents make at the current
frame (its text's ``l`` statements, and those of the defs it instances), as Sun objects below
the def's object, made when more are needed, turned and lit per frame, hidden when not needed or
when the object itself is hidden (issue 20). The bake keys them per frame instead.

A Sun's light comes from its +Z axis; only its rotation is set, so a shear or a scale in the
light's placement changes nothing but its direction, as in the engine.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import bpy
import numpy as np

from ..core.engine.colors import rgba
from ..core.engine.flatten import PlacedLight
from . import action_api
from .lights_camera import new_sun, sun_rotation

__all__ = ["SUN_PROP", "bake_suns", "hidden_at", "update_suns"]

SUN_PROP = "bump_live_sun"  # on a Sun a live def makes: its place among the def's lights


def hidden_at(obj: bpy.types.Object) -> Callable[[float], bool]:
    """``hidden(frame)``: whether the object itself is hidden there (its appear/disappear
    keys), which the objects made for it must follow: they are objects of their own."""
    curve = next((fc for fc in action_api.fcurves_of(obj) if fc.data_path == "hide_render"),
                 None)
    if curve is None:
        return lambda f: bool(obj.hide_render)
    return lambda f: bool(curve.evaluate(f) >= 0.5)


def _suns(obj: bpy.types.Object, count: int, lights: Sequence[PlacedLight]
          ) -> list[bpy.types.Object]:
    """The object's Suns, at least ``count`` of them (the new ones made from ``lights``)."""
    suns = sorted((c for c in obj.children if SUN_PROP in c), key=lambda c: int(c[SUN_PROP]))
    coll = obj.users_collection[0] if obj.users_collection else bpy.context.scene.collection
    for k in range(len(suns), count):
        pl = lights[k]
        sun = bpy.data.objects.new(pl.light.name or "light", new_sun(pl.light, pl.color))
        coll.objects.link(sun)
        sun.parent = obj
        sun.rotation_mode = "QUATERNION"
        sun[SUN_PROP] = k
        suns.append(sun)
    return suns


def _direction(pl: PlacedLight) -> list[float]:
    d = pl.matrix[:3, :3] @ np.asarray(pl.light.values[1:4], dtype=float)
    return [float(v) for v in d]


def _light(sun: bpy.types.Object, pl: PlacedLight) -> None:
    sun.rotation_quaternion = sun_rotation(_direction(pl))
    data = sun.data
    data.energy = float(pl.intensity)
    data.color = tuple(rgba(pl.color)[:3]) if pl.color is not None else (1.0, 1.0, 1.0)


def _show(sun: bpy.types.Object, shown: bool) -> None:
    if sun.hide_render == shown or sun.hide_viewport == shown:
        sun.hide_viewport = sun.hide_render = not shown


def update_suns(obj: bpy.types.Object, lights: Sequence[PlacedLight], hidden: bool) -> None:
    """Show ``lights`` (the def's now, in its frame) as the object's Suns."""
    if not lights and not any(SUN_PROP in c for c in obj.children):
        return
    for k, sun in enumerate(_suns(obj, len(lights), lights)):
        if k < len(lights):
            _light(sun, lights[k])
        _show(sun, k < len(lights) and not hidden)


def bake_suns(obj: bpy.types.Object, frames: Sequence[int],
              lights: Sequence[Sequence[PlacedLight]]) -> None:
    """Key the object's Suns per frame (CONSTANT): each frame's lights, in turn."""
    most = max((len(ls) for ls in lights), default=0)
    if not most:
        return
    hidden = hidden_at(obj)
    first = next(ls for ls in lights if len(ls) == most)
    for k, sun in enumerate(_suns(obj, most, first)):
        rows = []
        for f, ls in zip(frames, lights, strict=True):
            on = k < len(ls) and not hidden(f)
            q = sun_rotation(_direction(ls[k])) if k < len(ls) else sun.rotation_quaternion
            energy = float(ls[k].intensity) if k < len(ls) else 0.0
            rows.append((f, *q, energy, 0.0 if on else 1.0))
        _key(sun, np.array(rows, dtype=float))


def _key(sun: bpy.types.Object, rows: np.ndarray) -> None:
    action_api.ensure_action(sun, f"{sun.name} baked")
    paths = [("rotation_quaternion", i, 1 + i) for i in range(4)]  # (path, index, column)
    paths += [("energy", 0, 5), ("hide_viewport", 0, 6), ("hide_render", 0, 6)]
    for path, index, col in paths:
        keys = action_api.Keys(rows[:, [0, col]], interpolation="CONSTANT")
        owner = sun.data if path == "energy" else sun
        if owner is not sun:
            action_api.ensure_action(owner, f"{sun.name} baked energy")
        action_api.new_fcurve(owner, path, index, keys, group_name="baked meval/mexecute")
    del sun[SUN_PROP]  # keyed: no longer the handler's
