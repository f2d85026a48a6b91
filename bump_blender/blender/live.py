"""meval and mexecute geometry in Blender, rebuilt live on every frame change.

**Live.** The importer stores the scene's text (includes spliced in) in a Text datablock and
its options on the root object, and tags every object that shows a meval/mexecute def
(``bump_def``). A ``@persistent`` frame-change handler turns the current frame into T, asks
the core for the def's contents at T (from the templates compiled once, per
:class:`~.core.engine.compiled_scene.CompiledScene`,
which is cached per scene text: no re-parse per frame)
and writes them into the object's mesh in place: coordinates only when the topology holds,
a rebuild when it changes. The mesh shows the def at the current frame whatever was done to
it (semantics §BL.3: a pure function of time): a user's edit of a live mesh (moved vertices,
other faces, smooth shading, another slot material) is replaced at the next frame change, the
same frame included; to keep an edit, bake the def first (:mod:`.bake`). A mesh in Edit Mode is
left alone until the user leaves it (:func:`.meshes.write_mesh`). A failing frame (a generator
that fails, a bad expression, a damaged scene text) leaves the previous mesh and says why once,
in the object's ``bump_error`` and on the console, never as a traceback per frame.
``mexecute`` runs only if the import allowed it and, in a .blend opened later, only if Blender
trusts the file (:mod:`.trust`, semantics §21); meval always runs.
The handler works when scrubbing, in headless ``render(animation=True)`` and, with Render ▸
Lock Interface set by a ``render_init`` handler, in the UI; and after the .blend is saved and
reopened with the extension enabled, since text and options travel inside the file.

The bake (:mod:`.bake`) turns the same contents into keyed shape keys or meshes.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Iterator
from typing import Literal

import bpy
from bpy.app.handlers import persistent

from ..core.engine.compiled_scene import CompiledScene
from ..core.engine.execute import ExecNotAllowed, ExecPolicy
from ..core.errors import UfoError
from ..core.plan.def_contents import contents_at, lights_at
from ..core.plan.options import ImportOptions, StoredImport
from ..core.plan.slots import SlotColor
from ..core.ufo import model as m
from ..core.ufo.parser import parse_text
from ..filters import inprocess  # noqa: F401 - mexecute runs the project's filters in process
from . import live_suns, meshes, trust
from .materials import MaterialCache

TEXT_PROP = "bump_scene_text"  # on the root: the name of the Text datablock
TEXT_PREFIX = "bump: "  # that Text's name starts so
OPTIONS_PROP = "bump_options"  # on the root: JSON of the import options
DEF_PROP = "bump_def"  # on a dynamic object: the def's path, outer/inner
INHERIT_PROP = "bump_inherited"  # its inherited colour's material name ('' for none)
FLIP_PROP = "bump_flip"  # whether its faces must be reversed (UG mirror parity vs Blender)
ERROR_PROP = "bump_error"  # on a dynamic object: why its last update failed
FILE_DEF = "*"  # bump_def of a root whose file itself is meval/mexecute (free-standing)

# (text, stored options, exec policy, include folder) -> its compiled scene
SceneKey = tuple[str, str, str, str | None]
_cache: dict[SceneKey, CompiledScene] = {}
_last: dict[str, tuple[SceneKey, CompiledScene]] = {}  # by Text name: its last scene
_stored: dict[tuple[str, str], StoredImport] = {}  # by (options JSON, root name)
_errors: dict[str, str] = {}


# --- what the importer stores -----------------------------------------------------------------
def store_scene(root: bpy.types.Object, text: str, name: str, options: ImportOptions,
                path) -> bpy.types.Text:
    """Keep the scene's text and the import options in the .blend, on ``root``."""
    txt = bpy.data.texts.new(TEXT_PREFIX + name)
    txt.from_string(text)
    root[TEXT_PROP] = txt.name
    root[OPTIONS_PROP] = options.stored(path)
    return txt


def tag_dynamic(obj: bpy.types.Object, def_path: str, inherited: str, flip: bool) -> None:
    obj[DEF_PROP] = def_path
    obj[INHERIT_PROP] = inherited
    obj[FLIP_PROP] = bool(flip)


def def_path(anim: CompiledScene, definition: m.Definition) -> str:
    """The def's name with the names of the defs around it: outer/inner."""
    names = [definition.name]
    scope = anim.def_scope(definition).parent
    while scope is not None and scope.name is not None:
        names.append(scope.name)
        scope = scope.parent
    return "/".join(reversed(names))


def _find_def(anim: CompiledScene, path: str) -> m.Definition | Literal[False] | None:
    """The def a ``bump_def`` names; None for the whole file; False if there is none."""
    if path == FILE_DEF:
        return None
    scope = anim.root
    d = None
    for name in path.split("/"):
        d = scope.defs.get(name)
        if d is None:
            return False
        scope = anim.def_scope(d)
    return d


# --- the live update ----------------------------------------------------------------------------
def animation_for(root: bpy.types.Object) -> tuple[CompiledScene, ImportOptions] | None:
    """The compiled scene of an imported root and its import options (the scene cached by
    the text's content, the options and whether its mexecute may run now)."""
    txt = bpy.data.texts.get(root.get(TEXT_PROP, ""))
    if txt is None:
        return None
    raw = str(root.get(OPTIONS_PROP, "{}"))
    stored = stored_import(root, raw)
    policy = exec_policy(root, stored.options)
    within = include_folder(root)
    text = txt.as_string()
    key = (text, raw, policy.value, within)
    anim = _scene_for(txt.name, key)
    if anim is None:
        base = stored.folder if within is None else within
        scene = parse_text(text, stored.filename or txt.name, base_dir=base, within=within)
        # REFUSE: a mexecute reached raises ExecNotAllowed, so its def keeps its mesh
        anim = CompiledScene(scene, exec_policy=policy, cwd=stored.folder, within=within)
        _cache[key] = anim
    _last[txt.name] = (key, anim)
    return anim, stored.options


def _scene_for(text_name: str, key: SceneKey) -> CompiledScene | None:
    """The scene compiled for ``key``: the text's last one when the key is the same (compared,
    not hashed: hashing a 1 MB text each frame cost ~1 ms), else any cached."""
    last = _last.get(text_name)
    if last is not None and last[0] == key:
        return last[1]
    return _cache.get(key)


def stored_import(root: bpy.types.Object, raw: str | None = None) -> StoredImport:
    """The import options kept on ``root`` (a damaged entry is a UfoError)."""
    if raw is None:
        raw = str(root.get(OPTIONS_PROP, "{}"))
    key = (raw, root.name)
    stored = _stored.get(key)
    if stored is None:
        stored = _stored[key] = StoredImport.from_json(raw, root.name)
    return stored


def exec_policy(root: bpy.types.Object, options: ImportOptions) -> ExecPolicy:
    """SKIP (the import did not allow mexecute), RUN, or REFUSE (Blender does not trust the
    file: semantics §21)."""
    if not options.allow_exec:
        return ExecPolicy.SKIP
    return ExecPolicy.RUN if trust.exec_allowed(root) else ExecPolicy.REFUSE


def include_folder(root: bpy.types.Object) -> str | None:
    """None (includes as imported) when the file is trusted or ``root`` was imported in this
    session; else the one folder its stored text may include from: the .blend's ("" when it
    was never saved: only the shape library)."""
    if trust.exec_allowed(root):
        return None
    return os.path.dirname(bpy.data.filepath) if bpy.data.filepath else ""


def explain(e: UfoError) -> UfoError:
    """The error to show: a mexecute refused for want of trust says so, where it is."""
    if isinstance(e, ExecNotAllowed):
        return UfoError(trust.REFUSED, e.filename, e.line, e.column)
    return e


def slot_materials(slots: list[SlotColor], inherited: str
                   ) -> list[bpy.types.Material | None]:
    """The materials of a rebuilt mesh's slots; None: the object's inherited colour, named
    ``inherited`` ('' for the neutral default)."""
    cache = MaterialCache()
    out = []
    for c in slots:
        if c is None:
            out.append(bpy.data.materials.get(inherited) if inherited else cache.get(None))
        else:
            out.append(cache.get(c))
    return out


def live_objects(anim: CompiledScene, root: bpy.types.Object
                 ) -> Iterator[tuple[bpy.types.Object, m.Definition | None]]:
    """(object, def) for the root and every object below it that shows a live def (the def is
    None for a root whose whole file is meval/mexecute)."""
    for obj in (root, *root.children_recursive):
        path = obj.get(DEF_PROP)
        if not path or obj.type != "MESH":
            continue
        d = _find_def(anim, path)
        if d is not False:
            yield obj, d


def update_root(root: bpy.types.Object, frame: float) -> int:
    """Rebuild every live meval/mexecute object below ``root`` for a (fractional) frame;
    returns how many were updated. Nothing raises: a failure is kept in ``bump_error``."""
    try:
        found = animation_for(root)
        if found is None:
            return 0
        anim, options = found
        T = options.frame_map().time(frame)
        live = list(live_objects(anim, root))
    except Exception as e:  # the whole scene fails: say so on the root and its live objects
        for obj in (root, *(o for o in root.children_recursive if o.get(DEF_PROP))):
            _failed(obj, e)
        return 0
    if not any(obj == root for obj, _d in live):
        _succeeded(root)
    n = 0
    for obj, d in live:
        try:
            arrays, slots = contents_at(anim, d, T, bool(obj.get(FLIP_PROP, False)),
                                        meshes.tessellate, options.merge_two_sided)
            meshes.write_mesh(obj.data, arrays, slot_materials(slots, obj.get(INHERIT_PROP, "")))
            live_suns.update_suns(obj, lights_at(anim, d, T), live_suns.hidden_at(obj)(frame))
        except Exception as e:  # keep the previous mesh
            _failed(obj, e)
            continue
        _succeeded(obj)
        n += 1
    return n


def _failed(obj: bpy.types.Object, e: Exception) -> None:
    """Keep why ``obj`` could not be updated, in its ``bump_error`` (shown in its custom
    properties) and on the console: once per message, not once per frame; an error that is
    not the input's (a bug) prints its traceback, once too."""
    msg = str(explain(e)) if isinstance(e, UfoError) else (
        f"internal error, please report it: {type(e).__name__}: {e}")
    if obj.get(ERROR_PROP) != msg:
        obj[ERROR_PROP] = msg
    if _errors.get(obj.name) == msg:
        return
    _errors[obj.name] = msg
    print(f"bump: {obj.name}: {msg}", file=sys.stderr)
    if not isinstance(e, UfoError):
        traceback.print_exception(e)


def _succeeded(obj: bpy.types.Object) -> None:
    _errors.pop(obj.name, None)
    if ERROR_PROP in obj:
        del obj[ERROR_PROP]


def update_scene(scene: bpy.types.Scene) -> int:
    if not any(t.name.startswith(TEXT_PREFIX) for t in bpy.data.texts):
        return 0  # no live scene in this file: a frame change costs no walk over its objects
    frame = scene.frame_current + scene.frame_subframe
    return sum(update_root(o, frame) for o in scene.objects if o.get(TEXT_PROP))


@persistent
def on_frame_change(scene, *_args) -> None:
    update_scene(scene)


@persistent
def on_render_init(scene, *_args) -> None:
    # the render thread reads meshes while this handler writes them (bpy.app.handlers docs)
    if any(o.get(DEF_PROP) for o in scene.objects):
        scene.render.use_lock_interface = True


@persistent
def on_load(*_args) -> None:
    _cache.clear()
    _last.clear()
    _stored.clear()
    meshes.forget_written()
    _errors.clear()
    trust.on_load()  # approvals of this session's imports end with the file


__all__ = ["animation_for", "live_objects", "on_frame_change", "on_load", "on_render_init",
           "store_scene", "tag_dynamic", "update_root", "update_scene"]
