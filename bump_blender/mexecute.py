"""meval and mexecute geometry in Blender: rebuilt live on every frame change, or baked.

**Live.** The importer stores the scene's text (includes spliced in) in a Text datablock and
its options on the root object, and tags every object that shows a meval/mexecute def
(``bump_def``). A ``@persistent`` frame-change handler turns the current frame into T, asks
the core for the def's contents at T (from the templates compiled once, per
:class:`~.core.engine.compiled_scene.CompiledScene`,
which is cached per scene text: no re-parse per frame)
and writes them into the object's mesh in place: coordinates only when the topology holds,
a rebuild when it changes. A failing frame (a generator that fails, a bad expression, a
damaged scene text) leaves the previous mesh and says why once, in the object's ``bump_error``
and on the console, never as a traceback per frame. ``mexecute`` runs only if the import
allowed it and, in a .blend opened later, only if Blender trusts the file (:mod:`.trust`,
semantics §21); meval always runs.
The handler works when scrubbing, in headless ``render(animation=True)`` and, with Render ▸
Lock Interface set by a ``render_init`` handler, in the UI; and after the .blend is saved and
reopened with the extension enabled, since text and options travel inside the file.

**Bake.** :func:`bake` samples every tagged object over a frame range: constant topology
becomes shape keys, one per frame, keyed to 1 on its frame and 0 on the neighbours; changing
topology becomes one mesh object per frame, shown only on its frame by CONSTANT visibility
keys. Either way the tag is removed, so a baked .blend plays and renders in stock Blender,
extension off.
"""

from __future__ import annotations

import hashlib
import json
import sys
import traceback

import bmesh
import bpy
import numpy as np
from bpy.app.handlers import persistent

from . import action_api, meshes, trust
from .core.engine.compiled_scene import CompiledScene
from .core.engine.execute import ExecNotAllowed
from .core.errors import UfoError
from .core.plan.framemap import FrameMap
from .core.ufo import model as m
from .core.ufo.parser import parse_text

TEXT_PROP = "bump_scene_text"  # on the root: the name of the Text datablock
TEXT_PREFIX = "bump: "  # that Text's name starts so
OPTIONS_PROP = "bump_options"  # on the root: JSON of the import options
DEF_PROP = "bump_def"  # on a dynamic object: the def's path, outer/inner
INHERIT_PROP = "bump_inherited"  # its inherited colour's material name ('' for none)
FLIP_PROP = "bump_flip"  # whether its faces must be reversed (UG mirror parity vs Blender)
ERROR_PROP = "bump_error"  # on a dynamic object: why its last update failed
FILE_DEF = "*"  # bump_def of a root whose file itself is meval/mexecute (free-standing)

_cache: dict[str, CompiledScene] = {}
_errors: dict[str, str] = {}


# --- what the importer stores -----------------------------------------------------------------
def store_scene(root: bpy.types.Object, text: str, name: str, options: dict) -> bpy.types.Text:
    """Keep the scene's text and the import options in the .blend, on ``root``."""
    txt = bpy.data.texts.new(TEXT_PREFIX + name)
    txt.from_string(text)
    root[TEXT_PROP] = txt.name
    root[OPTIONS_PROP] = json.dumps(options, sort_keys=True)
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


def _find_def(anim: CompiledScene, path: str) -> m.Definition | bool | None:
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
def animation_for(root: bpy.types.Object) -> tuple[CompiledScene, dict] | None:
    """The compiled scene of an imported root (cached by the text's content and by whether
    its mexecute may run now)."""
    txt = bpy.data.texts.get(root.get(TEXT_PROP, ""))
    if txt is None:
        return None
    options = _options(root)
    mode = _exec_mode(root, options)
    text = txt.as_string()
    key = hashlib.sha1((text + json.dumps(options, sort_keys=True) + mode).encode()).hexdigest()
    anim = _cache.get(key)
    if anim is None:
        scene = parse_text(text, options.get("filename", txt.name),
                           base_dir=options.get("folder") or None)
        # "refuse": a mexecute reached raises ExecNotAllowed, so its def keeps its mesh
        anim = CompiledScene(scene, allow_exec=mode == "run", skip_exec=mode == "skip",
                         cwd=options.get("folder") or None)
        _cache[key] = anim
    return anim, options


def _options(root: bpy.types.Object) -> dict:
    raw = root.get(OPTIONS_PROP, "{}")
    try:
        options = json.loads(raw)
    except (TypeError, ValueError) as e:
        raise UfoError(f"the import options kept on {root.name!r} are damaged ({e})") from None
    if not isinstance(options, dict):
        raise UfoError(f"the import options kept on {root.name!r} are damaged (not a table)")
    return options


def _exec_mode(root: bpy.types.Object, options: dict) -> str:
    """'skip' (the import did not allow mexecute), 'run', or 'refuse' (Blender does not trust
    the file: semantics §21)."""
    if not options.get("allow_exec"):
        return "skip"
    return "run" if trust.exec_allowed(root) else "refuse"


def explain(e: UfoError) -> UfoError:
    """The error to show: a mexecute refused for want of trust says so, where it is."""
    if isinstance(e, ExecNotAllowed):
        return UfoError(trust.REFUSED, e.filename, e.line, e.column)
    return e


def frame_map(options: dict) -> FrameMap:
    try:
        return FrameMap(float(options.get("time_initial", 0.0)),
                        float(options.get("time_increment", 1.0)),
                        int(options.get("frame_start", 1)))
    except (TypeError, ValueError) as e:
        raise UfoError(f"the import options kept in the .blend are damaged ({e})") from None


def contents_at(anim: CompiledScene, definition: m.Definition | None, T: float,
                flip: bool) -> tuple[meshes.MeshArrays, list[m.Color | None]]:
    """The def's contents at T as one mesh's arrays, in the def's own frame, and the colour of
    each material slot (None: the object's inherited colour)."""
    frame = anim.frame(T, definition=definition)
    parts: list[meshes.MeshArrays] = []
    slots: list[m.Color | None] = []
    index: dict[int, int] = {}
    for piece in frame.pieces:
        sc = piece.scope
        faces = sc.faces if sc.faces is not None and sc.faces.face_count else None
        face_slots = None
        if faces is not None:
            # one lookup per distinct colour name, not per face
            slot_of_name: dict[str | None, int] = {}
            for name in dict.fromkeys(faces.colors):
                c = piece.inherited if name is None else sc.lookup("colors", name)
                key = id(c) if c is not None else 0
                j = index.get(key)
                if j is None:
                    j = index[key] = len(slots)
                    slots.append(c)
                slot_of_name[name] = j
            face_slots = np.fromiter(map(slot_of_name.__getitem__, faces.colors),
                                     dtype=np.int64, count=faces.face_count)
        wires = sc.wires if sc.wires is not None and sc.wires.face_count else None
        parts.append(meshes.mesh_arrays(piece.world_coords(), faces, wires, face_slots,
                                        piece.flip != flip))
    if not parts:
        parts.append(meshes.mesh_arrays(np.zeros((0, 3)), None, None))
    return meshes.concat(parts), slots


def _materials(slots: list[m.Color | None], inherited: str) -> list[bpy.types.Material | None]:
    from .materials import MaterialCache

    cache = MaterialCache()
    out = []
    for c in slots:
        if c is None:
            out.append(bpy.data.materials.get(inherited) if inherited else cache.get(None))
        else:
            out.append(cache.get(c))
    return out


def write_mesh(me: bpy.types.Mesh, arrays: meshes.MeshArrays,
               materials: list[bpy.types.Material | None]) -> bool:
    """Put ``arrays`` into ``me``: in place when the topology is the same (returns False),
    rebuilt otherwise (returns True)."""
    same = (len(me.vertices) == len(arrays.coords) and len(me.polygons) == arrays.polygon_count
            and len(me.loops) == len(arrays.corner_verts))
    if same and len(me.loops):
        loops = np.empty(len(me.loops), dtype=np.int32)
        me.loops.foreach_get("vertex_index", loops)
        same = bool(np.array_equal(loops, arrays.corner_verts))
    if same and len(me.polygons):  # the faces' materials too
        slots = np.empty(len(me.polygons), dtype=np.int32)
        me.polygons.foreach_get("material_index", slots)
        same = bool(np.array_equal(slots, arrays.face_slots))
    if same:
        me.vertices.foreach_set("co", np.ascontiguousarray(arrays.coords, np.float32).ravel())
        me.update()
        return False
    fresh = meshes.new_mesh("bump tmp", arrays, materials)
    try:
        # a mesh cannot be swapped under the objects that use it: copy the fresh one over, all
        # of its attributes (flat shading, ug_face, …) at once, through BMesh in C
        bm = bmesh.new()
        try:
            bm.from_mesh(fresh)
            bm.to_mesh(me)
        finally:
            bm.free()
        me.materials.clear()
        for mat in materials:
            me.materials.append(mat)
        me.update()
    finally:
        bpy.data.meshes.remove(fresh)
    return True


def _live_objects(anim: CompiledScene, root: bpy.types.Object):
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
        T = frame_map(options).time(frame)
        live = list(_live_objects(anim, root))
    except Exception as e:  # the whole scene fails: say so on the root and its live objects
        for obj in (root, *(o for o in root.children_recursive if o.get(DEF_PROP))):
            _failed(obj, e)
        return 0
    if not any(obj == root for obj, _d in live):
        _succeeded(root)
    n = 0
    for obj, d in live:
        try:
            arrays, slots = contents_at(anim, d, T, bool(obj.get(FLIP_PROP, False)))
            write_mesh(obj.data, arrays, _materials(slots, obj.get(INHERIT_PROP, "")))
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
def _on_frame_change(scene, *_args) -> None:
    update_scene(scene)


@persistent
def _on_render_init(scene, *_args) -> None:
    # the render thread reads meshes while this handler writes them (bpy.app.handlers docs)
    if any(o.get(DEF_PROP) for o in scene.objects):
        scene.render.use_lock_interface = True


@persistent
def _on_load(*_args) -> None:
    _cache.clear()
    _errors.clear()
    trust.on_load()  # approvals of this session's imports end with the file


def register_handlers() -> None:
    """Add the handlers once (safe to call again). The package's register() calls this and
    unregisters it at exit in the bpy module (see bump_blender/__init__.py)."""
    for lst, fn in ((bpy.app.handlers.frame_change_pre, _on_frame_change),
                    (bpy.app.handlers.render_init, _on_render_init),
                    (bpy.app.handlers.load_post, _on_load)):
        for h in [h for h in lst if getattr(h, "__name__", "") == fn.__name__
                  and getattr(h, "__module__", "").endswith("mexecute")]:
            lst.remove(h)
        lst.append(fn)


def unregister_handlers() -> None:
    for lst in (bpy.app.handlers.frame_change_pre, bpy.app.handlers.render_init,
                bpy.app.handlers.load_post):
        for h in [h for h in lst if getattr(h, "__module__", "").endswith("mexecute")]:
            lst.remove(h)


# --- bake --------------------------------------------------------------------------------------
def bake(root: bpy.types.Object, frame_start: int, frame_end: int,
         anim: CompiledScene | None = None) -> dict[str, str]:
    """Bake every live object of ``root`` over the frames; returns {object: how}.

    ``anim``: the compiled scene when the caller has it (the importer), else it is compiled
    from the text kept in the .blend."""
    if anim is not None:
        options = json.loads(root.get(OPTIONS_PROP, "{}"))
    else:
        found = animation_for(root)
        if found is None:
            return {}
        anim, options = found
    fmap = frame_map(options)
    done: dict[str, str] = {}
    for obj, d in list(_live_objects(anim, root)):
        flip = bool(obj.get(FLIP_PROP, False))
        inherited = obj.get(INHERIT_PROP, "")
        frames = list(range(frame_start, frame_end + 1))
        try:
            samples = [contents_at(anim, d, fmap.time(f), flip) for f in frames]
        except UfoError as e:
            raise explain(e) from None
        first = samples[0][0]
        constant = all(
            len(a.coords) == len(first.coords)
            and np.array_equal(a.corner_verts, first.corner_verts)
            and np.array_equal(a.face_starts, first.face_starts)
            and np.array_equal(a.face_slots, first.face_slots)
            for a, _ in samples)
        if constant:
            _bake_shape_keys(obj, frames, samples, inherited)
            done[obj.name] = f"{len(frames)} shape keys"
        else:
            _bake_sequence(obj, frames, samples, inherited)
            done[obj.name] = f"{len(frames)} meshes switched by visibility"
        for prop in (DEF_PROP, INHERIT_PROP, FLIP_PROP):
            if prop in obj:
                del obj[prop]
        obj["bump_baked"] = done[obj.name]
    return done


def _bake_shape_keys(obj, frames, samples, inherited: str) -> None:
    arrays, slots = samples[0]
    write_mesh(obj.data, arrays, _materials(slots, inherited))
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
    """One child mesh object per frame, each visible on its own frame only."""
    coll = obj.users_collection[0] if obj.users_collection else bpy.context.scene.collection
    for f, (arrays, slots) in zip(frames, samples, strict=True):
        me = meshes.new_mesh(f"{obj.data.name} {f}", arrays, _materials(slots, inherited))
        child = bpy.data.objects.new(f"{obj.name} {f}", me)
        coll.objects.link(child)
        child.parent = obj
        action_api.ensure_action(child, f"{child.name} visibility")
        co = [(f - 1, 1.0), (f, 0.0), (f + 1, 1.0)]
        keys = action_api.Keys(np.array(co, dtype=float), interpolation="CONSTANT")
        for path in ("hide_viewport", "hide_render"):
            action_api.new_fcurve(child, path, 0, keys, group_name="baked meval/mexecute")
    obj.data.clear_geometry()  # the parent shows nothing; its children take turns


__all__ = ["bake", "register_handlers", "store_scene", "tag_dynamic", "unregister_handlers",
           "update_scene"]
