"""Making an imported scene export faithfully with Blender's own exporters (glTF, USD, Alembic,
FBX): what ``bump-convert`` does before it exports, and what **Object ▸ Animation ▸ Prepare
UNIGRAFIX for Export** does to the open scene before File ▸ Export.

Two steps, over the scene's frame range:

1. **The live geometry baked** (:func:`.bake.bake`): no exporter runs the frame-change handler
   per frame in a way it can rely on, so meval/mexecute defs become shape keys (constant
   topology) or one mesh per frame switched by visibility keys (changing topology).
2. **Visibility as scale**: none of the four exporters carries animated visibility (glTF has
   no such channel, FBX writes one static ``Visibility``, USD and Alembic write the attribute
   but Blender reads back only its first sample), so every object whose appear/disappear keys
   hide it on some frame gets its scale keyed instead — its own scale where it is shown, zero
   where it is hidden: CONSTANT keys where its visibility keys were, or one key per frame if
   its scale moves too — and its visibility keys go. (A lamp scaled to zero still shines: a
   light's appear/disappear is not carried.) Collapsing the object also
   collapses its children, which the engine hides with it anyway (every object that shows
   geometry carries the visibility of its whole chain).

Objects hidden on every frame (a def's prototype, a hidden instance) stay hidden; the
exporters are told to leave them out where they can.
"""

from __future__ import annotations

import bpy
import numpy as np

from . import action_api, bake
from .farm_export import live_roots, needs_trust

__all__ = ["PrepareError", "prepare_for_export", "visibility_as_scale"]

VISIBILITY_PATHS = ("hide_viewport", "hide_render")
GROUP = "visibility as scale"


class PrepareError(Exception):
    """The scene cannot be made export-ready (a mexecute that may not run here)."""


def prepare_for_export(scene: bpy.types.Scene) -> dict[str, str]:
    """Bake every live import of ``scene`` over its frame range, then turn every visibility key
    into scale keys; returns {object: what was done}. Raises PrepareError (nothing changed)
    when baking would run a mexecute this session may not run."""
    from . import trust

    roots = [r for r in live_roots(bpy) if r.name in scene.objects]
    refused = [r.name for r in roots if needs_trust(r) and not trust.exec_allowed(r)]
    if refused:
        raise PrepareError(f"{', '.join(refused)}: {trust.REFUSED}")
    done: dict[str, str] = {}
    for root in roots:
        done.update(bake.bake(root, scene.frame_start, scene.frame_end))
    done.update(visibility_as_scale(scene))
    return done


def _visibility_curves(obj: bpy.types.Object) -> list[bpy.types.FCurve]:
    return [fc for fc in action_api.fcurves_of(obj) if fc.data_path in VISIBILITY_PATHS]


def visibility_as_scale(scene: bpy.types.Scene) -> dict[str, str]:
    """Every object with visibility keys: its scale keyed (zero where hidden), its visibility
    keys removed and the object shown; returns {object: what was done}. Read from the keys
    themselves, so the work is linear in the keys (and in the frames only for an object whose
    scale also moves)."""
    frames = list(range(scene.frame_start, scene.frame_end + 1))
    done: dict[str, str] = {}
    for obj in scene.objects:
        curves = _visibility_curves(obj)
        if not curves:
            continue
        hide = next((fc for fc in curves if fc.data_path == "hide_render"), curves[0])
        keys = _points(hide)
        scale_curves = {fc.array_index: fc for fc in action_api.fcurves_of(obj)
                        if fc.data_path == "scale"}
        if keys[:, 1].all():  # hidden throughout: stays hidden, unkeyed
            _drop_visibility(obj, hidden=True)
            continue
        _drop_visibility(obj, hidden=False)
        if scale_curves:
            _key_scale(obj, _moving_scale(obj, scale_curves, keys, frames), "LINEAR")
            done[obj.name] = f"visibility as scale on {len(frames)} frames"
        else:
            shown = (keys[:, 1] == 0)[:, None]
            _key_scale(obj, (keys[:, 0], np.array(obj.scale)[None, :] * shown), "CONSTANT")
            done[obj.name] = f"visibility as scale, {len(keys)} keys"
    return done


def _points(fcurve: bpy.types.FCurve) -> np.ndarray:
    """The (frame, value) of every key of ``fcurve``, as an (n, 2) array."""
    co = np.empty(len(fcurve.keyframe_points) * 2, dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return co.astype(float).reshape(-1, 2)


def _hidden_at(keys: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """What CONSTANT visibility keys say at ``frames`` (before the first key: its value)."""
    at = np.searchsorted(keys[:, 0], frames, side="right") - 1
    return keys[np.maximum(at, 0), 1] != 0


def _moving_scale(obj: bpy.types.Object, scale_curves: dict[int, bpy.types.FCurve],
                  keys: np.ndarray, frames: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(frames, scale × shown at each) for an object whose scale has keys of its own."""
    at = np.asarray(frames, dtype=float)
    values = np.empty((len(frames), 3))
    for axis in range(3):
        fc = scale_curves.get(axis)
        values[:, axis] = ([fc.evaluate(f) for f in frames] if fc is not None
                           else obj.scale[axis])
    return at, values * ~_hidden_at(keys, at)[:, None]


def _drop_visibility(obj: bpy.types.Object, hidden: bool) -> None:
    bag = action_api.channelbag_for(obj)
    for fc in _visibility_curves(obj):
        bag.fcurves.remove(fc)
    obj.hide_viewport = obj.hide_render = hidden


def _key_scale(obj: bpy.types.Object, keys: tuple[np.ndarray, np.ndarray],
               interpolation: str) -> None:
    """Scale keys (frames, (n, 3) values): CONSTANT where the object had no scale motion (it
    pops in and out as before), LINEAR on every frame where it had one (exact at every
    frame, which is where the exporters sample)."""
    at, values = keys
    for axis in range(3):
        co = np.column_stack([at, values[:, axis]])
        action_api.new_fcurve(obj, "scale", axis,
                              action_api.Keys(co, interpolation=interpolation), group_name=GROUP)
