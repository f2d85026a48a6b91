"""Import UNIGRAFIX / extended UFO files into Blender: the whole scene, built in bulk, atomically.

Two phases:

1. **The plan** (:func:`~..core.plan.import_plan.prepare_all`, bpy-free): parse and compile each
   file, plan its object tree and give every object its matrix, mesh, colour slots, visibility
   and face side. Nothing in bpy is touched, so a bad file stops here.
2. **The builders**, one per concept, over that tree: meshes (:mod:`.meshes`, one datablock per
   def's geometry, shared by its instances), materials (:mod:`.materials`, one per UG colour),
   objects (:mod:`.objects`), lights and camera (:mod:`.lights_camera`), the live meval/mexecute
   objects (:mod:`.live`), F-curves (:mod:`.fcurves`) and the bake (:mod:`.bake`), then the
   scene's own settings (:mod:`.scene_settings`).

The import is atomic: on any exception every datablock it created is removed and every scene
or world setting it changed is put back, then the exception propagates (a
:class:`~..core.errors.UfoError` prints as ``file:line:col: message``).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import bpy

from ..core.plan.import_plan import FilePlan, prepare_all, time_summary
from ..core.plan.object_plan import ObjectPlan
from ..core.plan.options import ImportOptions
from ..core.ufo import model as m
from ..filters import inprocess  # noqa: F401 - mexecute runs the project's filters in process
from . import bake, fcurves, lights_camera, live, meshes, objects, scene_settings, trust
from .materials import MaterialCache

__all__ = ["ImportOptions", "blender_frame_range", "import_files", "import_ug"]


def blender_frame_range() -> tuple[int, int]:
    """The frames a scene can start and end at (0 … 1,048,574 in Blender 4.5 and 5.2)."""
    prop = bpy.types.Scene.bl_rna.properties["frame_start"]
    return int(prop.hard_min), int(prop.hard_max)


# --- phase 2: Blender ----------------------------------------------------------------------------
def id_collections() -> list[str]:
    """The names of bpy.data's ID collections (meshes, objects, materials, …)."""
    out = []
    for prop in bpy.data.bl_rna.properties:
        if prop.type != "COLLECTION" or prop.identifier in ("window_managers", "workspaces",
                                                            "screens"):
            continue
        fixed = getattr(bpy.types, prop.fixed_type.identifier, None)
        if isinstance(fixed, type) and issubclass(fixed, bpy.types.ID):
            out.append(prop.identifier)
    return out


def _snapshot_value(v: Any) -> Any:
    if isinstance(v, str | int | float | bool) or v is None or isinstance(v, bpy.types.ID):
        return v
    try:
        return tuple(v)
    except TypeError:
        return v


class _Transaction:
    """Remembers what the import changes, to undo it all on failure."""

    def __init__(self) -> None:
        self._collections = id_collections()
        self._before = {
            name: {idb.as_pointer() for idb in getattr(bpy.data, name)}
            for name in self._collections
        }
        self._changes: list[tuple[Any, str, Any]] = []

    def set(self, owner: Any, attr: str, value: Any) -> None:
        """``setattr(owner, attr, value)``, remembering the old value."""
        self._changes.append((owner, attr, _snapshot_value(getattr(owner, attr))))
        setattr(owner, attr, value)

    def new_ids(self) -> list[bpy.types.ID]:
        out: list[bpy.types.ID] = []
        for name in self._collections:
            before = self._before[name]
            out.extend(idb for idb in getattr(bpy.data, name) if idb.as_pointer() not in before)
        return out

    def rollback(self) -> None:
        new = self.new_ids()
        new_ptrs = {idb.as_pointer() for idb in new}
        for owner, attr, old in reversed(self._changes):
            try:
                if isinstance(owner, bpy.types.ID) and owner.as_pointer() in new_ptrs:
                    continue
                setattr(owner, attr, old)
            except (ReferenceError, AttributeError, TypeError, ValueError):
                pass
        if new:
            bpy.data.batch_remove(new)


class _Progress:
    def __init__(self, context: bpy.types.Context | None, total: int) -> None:
        self.wm = getattr(context, "window_manager", None) if context is not None else None
        self.total = max(total, 1)
        self.done = 0
        if self.wm is not None:
            self.wm.progress_begin(0, self.total)

    def step(self, n: int = 1) -> None:
        self.done += n
        if self.wm is not None and (self.done % 256 == 0 or self.done >= self.total):
            self.wm.progress_update(min(self.done, self.total))

    def end(self) -> None:
        if self.wm is not None:
            self.wm.progress_end()


def _all_colors(fp: FilePlan) -> list[m.Color]:
    """Every colour statement of the file and its defs (includes spliced in), in file order."""
    return [c for sc in fp.anim.scopes() for c in sc.colors.values()]


class _Builders:
    """The Blender phase of one import call (several files): the builders, in order."""

    def __init__(self, context: bpy.types.Context, options: ImportOptions) -> None:
        self.context = context
        self.scene = context.scene
        self.options = options
        self.materials = MaterialCache()
        self.cameras = scene_settings.CameraChoice()

    def _parent_collection(self) -> bpy.types.Collection:
        col = getattr(self.context, "collection", None)
        if col is None or col.library is not None:
            col = self.scene.collection
        return col

    def build_file(self, fp: FilePlan, progress: _Progress) -> bpy.types.Object:
        opts = self.options
        collection = bpy.data.collections.new(fp.name)
        self._parent_collection().children.link(collection)
        for color in _all_colors(fp):  # every UG colour is a material, used or not
            self.materials.get(color)
        mesh_of = {id(mp): meshes.new_mesh(mp.name, mp.arrays, [self.materials.get(c)
                                                                for c in mp.slots])
                   for mp in fp.meshes}
        objs = objects.build_objects(fp, opts, mesh_of, self.materials, collection,
                                     progress.step)
        root = objs[fp.root]
        if fp.text:
            self._live(fp, objs)
        suns = lights_camera.build_lights(fp, objs, collection)
        camera = lights_camera.build_camera(fp, root, opts, self.scene, collection)
        self.cameras.offer(camera, fp.frame.camera is not None)
        self._animate(fp, objs, camera, suns)
        return root

    def _live(self, fp: FilePlan, objs: dict[ObjectPlan, bpy.types.Object]) -> None:
        """Keep the scene text and options in the .blend and tag the meval/mexecute objects,
        for the frame-change handler (:mod:`.live`)."""
        opts = self.options
        root = objs[fp.root]
        live.store_scene(root, fp.text, fp.name, opts, fp.path)
        if opts.allow_exec:  # runs in this session; in a later one, if Blender trusts the file
            trust.approve(root)
            if fp.has_mexecute:
                trust.ensure_text()
        for plan, obj in objs.items():
            if not plan.dynamic or obj.type != "MESH":
                continue
            path = (live.def_path(fp.anim, plan.definition) if plan.definition is not None
                    else live.FILE_DEF)
            inherited = self.materials.get(plan.inherited).name if plan.inherited else ""
            live.tag_dynamic(obj, path, inherited, fp.objects[plan].flipped)

    def _animate(self, fp: FilePlan, objs: dict[ObjectPlan, bpy.types.Object],
                 camera: bpy.types.Object | None,
                 suns: dict[ObjectPlan, list[bpy.types.Object]]) -> None:
        """Motions as F-curves (:mod:`.fcurves`), the Suns' visibility with their objects';
        meval/mexecute geometry baked when the import asks for it."""
        opts = self.options
        frame_map = opts.frame_map()
        frame_range = fp.frame_range(opts)
        fcurves.animate(fp.anim, fp.root, objs, frame_map, frame_range=frame_range,
                        lights=suns)
        if fp.anim.camera_uses:
            fcurves.animate_camera(fp.anim, camera, frame_map, frame_range, opts.up)
        if opts.bake_geometry and fp.text:
            bake.bake(objs[fp.root], *frame_range, anim=fp.anim)


def _print_warning(message: str) -> None:
    print(message, file=sys.stderr)


def import_files(
    context: bpy.types.Context,
    filepaths: Iterable[str | os.PathLike[str]],
    options: ImportOptions | Mapping[str, Any] | None = None,
    warn: Callable[[str], None] = _print_warning,
    on_summary: Callable[[bool, str], None] | None = None,
) -> list[bpy.types.Object]:
    """Import every file (atomically: all or nothing); returns the root object of each.
    ``on_summary`` hears, file by file, what time range the import shows
    (:func:`~..core.plan.import_plan.time_summary`: whether the user should act, the text).

    Raises :class:`~..core.errors.UfoError` for errors in a file, an
    :class:`~..core.plan.options.OptionError` (a ``ValueError``) naming a bad option; bpy.data
    and the scene are then exactly as before. What a good import has to say (``file:line:col:
    warning: …``, e.g. an escape that looks like a misspelled bump statement, semantics §25)
    goes to ``warn``, by default the console (stderr).
    """
    opts = ImportOptions.from_any(options)
    # pure: errors leave bpy untouched
    plans, opts = prepare_all(list(filepaths), opts, meshes.tessellate, blender_frame_range())
    tx = _Transaction()
    progress = _Progress(context, sum(len(fp.objects) for fp in plans))
    try:
        builder = _Builders(context, opts)
        roots = [builder.build_file(fp, progress) for fp in plans]
        if opts.set_world:
            scene_settings.set_world(tx, builder.scene, plans)
        if opts.set_camera and builder.cameras.camera is not None:
            tx.set(builder.scene, "camera", builder.cameras.camera)
        if opts.set_frame_range:
            scene_settings.set_timing(tx, builder.scene, opts, plans)
        scene_settings.set_frame_rate(tx, builder.scene, opts)
    except BaseException:
        tx.rollback()
        raise
    finally:
        progress.end()
    _select(context, roots)
    for fp in plans:
        for message in fp.warnings:
            warn(message)
        if on_summary is not None:
            on_summary(*time_summary(fp, opts))
    return roots


def _select(context: bpy.types.Context, roots: Sequence[bpy.types.Object]) -> None:
    view_layer = getattr(context, "view_layer", None)
    if view_layer is None or not roots:
        return
    try:
        for obj in context.selected_objects:
            obj.select_set(False)
        for obj in roots:
            obj.select_set(True)
        view_layer.objects.active = roots[0]
    except (RuntimeError, AttributeError):  # not in this view layer: selection is cosmetic
        pass


def import_ug(filepath: str | os.PathLike, **options: Any) -> bpy.types.Object:
    """Import one file into the current scene (for scripts); returns its root object.

    The keywords are :class:`~..core.plan.options.ImportOptions`' fields, the operator's
    properties, with the same defaults: ``import_ug(path)`` imports what File ▸ Import ▸
    UNIGRAFIX does with the dialog untouched (Auto increment, the motions' time range). A
    ``time_increment``, ``time_end`` or ``frame_count`` given without ``increment_mode`` /
    ``range_mode`` selects its mode (FIXED, TIME_END, FRAMES)."""
    return import_files(bpy.context, [filepath], options)[0]
