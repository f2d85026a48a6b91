"""Baking meval and mexecute geometry: the live objects of an import sampled over a frame range,
so the .blend plays and renders in stock Blender with the extension off (and no shell command
ever runs from it: semantics §21).

:func:`bake` samples every tagged object: constant topology becomes shape keys, one per frame,
keyed to 1 on its frame and 0 on the neighbours; changing topology becomes one mesh object per
frame, shown only on its frame by CONSTANT visibility keys. Either way the live tag is removed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import bpy
import numpy as np

from ..core.engine.compiled_scene import CompiledScene
from ..core.errors import UfoError
from ..core.plan.def_contents import contents_at, lights_at
from . import action_api, live, live_suns, meshes

__all__ = ["bake"]

T = TypeVar("T")


def bake(root: bpy.types.Object, frame_start: int, frame_end: int,
         anim: CompiledScene | None = None,
         progress: Callable[[int, int], None] | None = None) -> dict[str, str]:
    """Bake every live object of ``root`` over the frames; returns {object: how}.

    ``anim``: the compiled scene when the caller has it (the importer), else it is compiled
    from the text kept in the .blend. ``progress`` hears (frames sampled, frames to sample)
    after each frame of each object."""
    if anim is not None:
        options = live.stored_import(root).options
    else:
        found = live.animation_for(root)
        if found is None:
            return {}
        anim, options = found
    fmap = options.frame_map()
    done: dict[str, str] = {}
    objects = list(live.live_objects(anim, root))
    frames = list(range(frame_start, frame_end + 1))
    counter = _Counter(len(objects) * len(frames), progress)
    for obj, d in objects:
        flip = bool(obj.get(live.FLIP_PROP, False))
        inherited = obj.get(live.INHERIT_PROP, "")
        try:
            samples, lights = _sample(anim, d, [fmap.time(f) for f in frames], flip,
                                      options.merge_two_sided, counter)
        except UfoError as e:
            raise live.explain(e) from None
        live_suns.bake_suns(obj, frames, lights)
        first, first_slots = samples[0]
        constant = all(
            len(a.coords) == len(first.coords)
            and np.array_equal(a.corner_verts, first.corner_verts)
            and np.array_equal(a.face_starts, first.face_starts)
            and np.array_equal(a.face_slots, first.face_slots)
            and len(slots) == len(first_slots)  # the slots' colours too: shape keys hold one
            and all(c is d for c, d in zip(slots, first_slots, strict=True))
            for a, slots in samples)
        if constant:
            _bake_shape_keys(obj, frames, samples, inherited)
            done[obj.name] = f"{len(frames)} shape keys"
        else:
            _bake_sequence(obj, frames, samples, inherited)
            done[obj.name] = f"{len(frames)} meshes switched by visibility"
        for prop in (live.DEF_PROP, live.INHERIT_PROP, live.FLIP_PROP):
            if prop in obj:
                del obj[prop]
        obj["bump_baked"] = done[obj.name]
    return done


class _Counter:
    """Counts the frames sampled for ``progress``; :meth:`step` passes its argument through."""

    def __init__(self, total: int, progress: Callable[[int, int], None] | None) -> None:
        self.total, self.done, self.progress = total, 0, progress

    def step(self, sample: T) -> T:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total)
        return sample


def _sample(anim: CompiledScene, d, times: list[float], flip: bool, merge_two_sided: bool,
            counter: _Counter) -> tuple[list, list]:
    """The def's contents at each time (each counted for the progress), and the lights they
    make."""
    samples, lights = [], []
    for t in times:
        samples.append(counter.step(contents_at(anim, d, t, flip, meshes.tessellate,
                                                merge_two_sided)))
        lights.append(lights_at(anim, d, t))
    return samples, lights


def _bake_shape_keys(obj, frames, samples, inherited: str) -> None:
    arrays, slots = samples[0]
    meshes.write_mesh(obj.data, arrays, live.slot_materials(slots, inherited))
    obj.shape_key_add(name="Basis", from_mix=False)
    key = obj.data.shape_keys
    key.use_relative = True
    for f, (a, _) in zip(frames, samples, strict=True):
        sk = obj.shape_key_add(name=f"frame {f}", from_mix=False)
        sk.data.foreach_set("co", np.ascontiguousarray(a.coords, np.float32).ravel())
    action_api.ensure_action(key, f"{obj.name} baked")
    for j, f in enumerate(frames):
        co = [(f - 1, 0.0), (f, 1.0), (f + 1, 0.0)]
        if j == 0:
            co = [(f, 1.0), (f + 1, 0.0)]
        if j == len(frames) - 1:
            co = [(f - 1, 0.0), (f, 1.0)] if j else [(f, 1.0)]
        keys = action_api.Keys(np.array(co, dtype=float), interpolation="LINEAR")
        action_api.new_fcurve(key, f'key_blocks["frame {f}"].value', 0, keys,
                              group_name="baked meval/mexecute")


def _bake_sequence(obj, frames, samples, inherited: str) -> None:
    """One child mesh object per frame, each visible on its own frame only (and only where
    the object itself is visible)."""
    coll = obj.users_collection[0] if obj.users_collection else bpy.context.scene.collection
    hidden = live_suns.hidden_at(obj)
    for f, (arrays, slots) in zip(frames, samples, strict=True):
        me = meshes.new_mesh(f"{obj.data.name} {f}", arrays,
                             live.slot_materials(slots, inherited))
        child = bpy.data.objects.new(f"{obj.name} {f}", me)
        coll.objects.link(child)
        child.parent = obj
        action_api.ensure_action(child, f"{child.name} visibility")
        co = [(f - 1, 1.0), (f, float(hidden(f))), (f + 1, 1.0)]  # on its frame, as the object
        keys = action_api.Keys(np.array(co, dtype=float), interpolation="CONSTANT")
        for path in ("hide_viewport", "hide_render"):
            action_api.new_fcurve(child, path, 0, keys, group_name="baked meval/mexecute")
    obj.data.clear_geometry()  # the parent shows nothing; its children take turns
