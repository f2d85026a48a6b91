"""Import UNIGRAFIX / extended UFO files into Blender: the whole static scene, built in bulk.

Two phases:

1. **Pure** (:func:`prepare`): parse and compile each file with the core, plan its object tree
   (:func:`.core.plan.object_plan.plan`), flatten the frame at T0 = ``time_initial``, and turn
   every def's own
   faces into mesh arrays. Nothing in bpy is touched, so a bad file stops here.
2. **Blender** (:func:`import_files`): one mesh datablock per def's geometry, shared by all its
   instances; one material per UG colour (:mod:`.materials`); one object per
   :class:`~.core.plan.object_plan.ObjectPlan`, parented as the plan says, with its channels at
   T0; lights,
   world colour and camera (:mod:`.lights_camera`); then ``motion_to_fcurves.animate`` when it
   is there, and the scene's frame range and rate.

The root object of each file is named after it and carries the axis conversion (UG is Y-up:
+90° about X for ``up_axis='Y'``) and ``scale``; everything below it is in UG coordinates.

Faces without a colour of their own use a last material slot that each object links
(``link='OBJECT'``) to its inherited colour's material, or the neutral default (semantics §5).
Blender shows a face mirrored by a negative-determinant matrix from the other side; UG flips
faces only for ``-m*`` (semantics §2). Where the two disagree (a negative ``-s*``, a
negative-determinant ``-M3``) the object gets a reversed copy of the def's mesh, so every face
keeps the side the file gives it.

The import is atomic: on any exception every datablock it created is removed and every scene
or world setting it changed is put back, then the exception propagates (a
:class:`~.core.errors.UfoError` prints as ``file:line:col: message``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import lights_camera, materials, meshes, mexecute, motion_to_fcurves, trust
from .core.engine import frame_writer as writer
from .core.engine.compiled_scene import CompiledScene
from .core.engine.flatten import Frame
from .core.engine.scope import Scope
from .core.engine.transforms import compose
from .core.errors import UfoError
from .core.plan import object_plan as rig
from .core.plan.framemap import FrameMap, auto_increment, frame_count
from .core.ufo import model as m
from .core.ufo import parser

__all__ = ["ImportOptions", "import_files", "import_ug", "prepare"]

UP_AXES = ("Y", "Z")


@dataclass
class ImportOptions:
    """The import options (the operator's properties, or keyword arguments of import_ug)."""

    time_initial: float = 0.0  # T at frame_start
    time_increment: float = 1.0  # T step per frame; 0: automatic (framemap.auto_increment)
    frame_count: int = 0  # 0: from the motions' extent
    frame_start: int = 1
    fps: float = 30.0
    up_axis: str = "Y"  # the file's up axis: 'Y' (UG) or 'Z'
    scale: float = 1.0
    allow_exec: bool = False  # run mexecute commands (shell)
    bake_geometry: bool = False  # bake meval/mexecute geometry (no handler, no extension needed)
    # the scene's own settings change only through these (semantics §23)
    set_frame_range: bool = True  # frame range, current frame and fps from the motions
    set_camera: bool = True  # the file's cam (or a camera fitted to the scene) becomes active
    set_world: bool = True  # ambient light sets the World colour

    @classmethod
    def from_any(cls, options: ImportOptions | Mapping[str, Any] | None) -> ImportOptions:
        if options is None:
            return cls()
        if isinstance(options, ImportOptions):
            return options
        known = {f.name for f in fields(cls)}
        unknown = set(options) - known
        if unknown:
            raise TypeError(f"unknown import option(s): {', '.join(sorted(unknown))}")
        return cls(**dict(options))

    def check(self) -> None:
        if self.up_axis not in UP_AXES:
            raise ValueError(f"up_axis must be one of {UP_AXES}, not {self.up_axis!r}")
        if not (self.time_increment >= 0 and math.isfinite(self.time_increment)):
            raise ValueError("time_increment must be 0 (automatic) or a positive number")
        if self.fps <= 0:
            raise ValueError("fps must be positive")
        low, high = blender_frame_range()
        if not low <= self.frame_start <= high:
            raise ValueError(f"frame_start {self.frame_start} is outside Blender's frame range "
                             f"({low} to {high})")
        if self.frame_count < 0:
            raise ValueError("frame_count must be 0 (from the motions) or positive")
        if not self.scale or not math.isfinite(self.scale):
            raise ValueError("scale must be a non-zero number")

    def axis_matrix(self) -> Matrix:
        """The root's matrix: UG coordinates → Blender's (Z-up) world, scaled."""
        rot = Matrix.Rotation(math.pi / 2.0, 4, "X") if self.up_axis == "Y" else Matrix()
        return rot @ Matrix.Scale(self.scale, 4)


def blender_frame_range() -> tuple[int, int]:
    """The frames a scene can start and end at (0 … 1,048,574 in Blender 4.5 and 5.2)."""
    prop = bpy.types.Scene.bl_rna.properties["frame_start"]
    return int(prop.hard_min), int(prop.hard_max)


def _check_frames(opts: ImportOptions, plans: Sequence[FilePlan]) -> None:
    """The frames the motions need fit in Blender's range (Blender would clamp silently)."""
    _low, high = blender_frame_range()
    for fp in plans:
        last = opts.frame_start + max(fp.frame_count, 1) - 1
        if last > high:
            raise UfoError(f"its {fp.frame_count} frames from frame {opts.frame_start} end at "
                           f"{last}, past Blender's last frame {high} (lower Start Frame or "
                           f"Frames, or raise Time Increment)", str(fp.path), 1, 1)


def _prepare_located(path: str | os.PathLike, options: ImportOptions) -> FilePlan:
    """:func:`prepare`, with an error about the file as a whole located at its start."""
    try:
        return prepare(path, options)
    except UfoError as e:
        raise e.located(str(path), 1, 1) from None


# --- phase 1: pure -------------------------------------------------------------------------------
@dataclass
class MeshPlan:
    """One mesh datablock to make: arrays and what each material slot shows."""

    name: str
    arrays: meshes.MeshArrays
    slots: list[m.Color | None]  # a colour, or None for the object-linked inherited slot
    inherited_slot: int | None  # index of that slot (None: every face has its own colour)


@dataclass
class ObjectInfo:
    """What the Blender phase needs per planned object, besides the plan itself."""

    world: np.ndarray  # world matrix at T0, UG coordinates (column vectors)
    mesh: MeshPlan | None = None
    visible: bool = True
    flipped: bool = False  # its mesh's faces are reversed (Blender's side vs the file's)


@dataclass
class FilePlan:
    """Everything about one file that can be computed without Blender."""

    path: Path
    name: str
    anim: CompiledScene
    root: rig.ObjectPlan
    frame: Frame
    objects: dict[rig.ObjectPlan, ObjectInfo] = field(default_factory=dict)
    meshes: list[MeshPlan] = field(default_factory=list)
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    frame_count: int = 0  # 0: a static scene (the scene's frame range is left alone)
    skipped_faces: int = 0
    text: str = ""  # the scene as UFO text, kept in the .blend for the live meval handler

    @property
    def skipped_exec(self) -> list[str]:
        """``file:line`` of every mexecute not run because the import did not allow it."""
        out = []
        for tpl in self.anim.skipped_exec:
            filename, line, _col = tpl.source.where(tpl.offset)
            out.append(f"{filename}:{line}")
        return out

    @property
    def dynamic(self) -> bool:
        return any(p.dynamic for p in _walk(self.root))


def _walk(root: rig.ObjectPlan) -> list[rig.ObjectPlan]:
    """``root`` and every plan below it, parents first (what ``ObjectPlan.walk`` yields), without
    recursion: an array's copies hang in a chain as deep as the array is long."""
    out: list[rig.ObjectPlan] = []
    stack = [root]
    while stack:
        plan = stack.pop()
        out.append(plan)
        stack.extend(reversed(plan.children))
    return out


def _file_name(path: Path) -> str:
    name = path.name
    for suffix in (".ug", ".ufo", ".UG", ".UFO"):
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def prepare(path: str | os.PathLike, options: ImportOptions) -> FilePlan:
    """Parse, compile and plan one file; everything but Blender (raises UfoError)."""
    path = Path(path)
    t0 = options.time_initial
    scene = parser.parse_file(path)
    anim = CompiledScene(scene, allow_exec=options.allow_exec, skip_exec=not options.allow_exec)
    name = _file_name(path)
    root = rig.plan(anim, name)
    frame = anim.frame(t0)
    fp = FilePlan(path, name, anim, root, frame)
    if any(p.dynamic for p in _walk(root)):
        fp.text = _scene_text(scene)
    states: dict[m.Instance, Any] = {}

    def state(inst: m.Instance):
        st = states.get(inst)
        if st is None:
            st = states[inst] = anim.instance_state(inst, t0)
        return st

    static_meshes: dict[tuple[int, bool], MeshPlan] = {}
    for plan in _walk(root):
        parent = fp.objects[plan.parent].world if plan.parent is not None else np.eye(4)
        world = parent @ plan.local_matrix(t0)
        info = fp.objects[plan] = ObjectInfo(world)
        info.visible = all(state(inst).visible for inst in rig.visibility_chain(plan))
        if not plan.has_geometry:
            continue
        parity = _mirror_parity(plan, state)
        flipped = info.flipped = (np.linalg.det(world[:3, :3]) < 0.0) != parity
        if plan.dynamic:
            info.mesh = _dynamic_mesh(anim, plan, t0, flipped)
            fp.meshes.append(info.mesh)
            continue
        key = (id(plan.scope), flipped)
        mp = static_meshes.get(key)
        if mp is None:
            mp = static_meshes[key] = _static_mesh(plan, flipped, name)
            fp.meshes.append(mp)
        info.mesh = mp
    fp.skipped_faces = sum(mp.arrays.skipped for mp in fp.meshes)
    fp.bounds = _bounds(frame, {k[0]: mp.arrays.coords for k, mp in static_meshes.items()})
    fp.frame_count = _frame_count(anim, options) if options.time_increment > 0 else 0
    return fp


def _scene_text(scene: m.Scene) -> str:
    """The scene as one text: the file itself when it includes nothing (so messages keep its
    line numbers), else the whole scene written out with its includes spliced in."""
    if len(scene.sources) <= 1:
        return scene.source.text
    return writer.write_block(scene.block)


def _has_mexecute(anim: CompiledScene) -> bool:
    """Whether any scope of the scene holds mexecute text."""
    stack = [anim.root]
    while stack:
        sc = stack.pop()
        if any(t.kind == "mexecute" for t in sc.templates):
            return True
        stack.extend(anim.def_scope(d) for d in sc.defs.values())
    return False


def _mirror_parity(plan: rig.ObjectPlan, state) -> bool:
    """Whether UG reverses the faces of this object's geometry: an odd number of ``-m*`` on
    the way from the file (what flatten does)."""
    flip = False
    for inst, k in zip(plan.path, plan.copies, strict=False):
        st = state(inst)
        flip ^= compose(st.transforms)[1]
        if inst.is_array and k % 2 == 1:
            flip ^= compose(st.increment)[1]
    return flip


def _static_mesh(plan: rig.ObjectPlan, flipped: bool, file_name: str) -> MeshPlan:
    """A def's own faces and wires; faces without a colour go to a last, inherited slot."""
    sc = plan.scope
    assert sc is not None
    faces = sc.faces if sc.faces is not None and sc.faces.face_count else None
    slots: list[m.Color | None] = []
    index: dict[int, int] = {}
    inherited_slot = None
    face_slots = None
    if faces is not None:
        # slots in first-use order, the inherited one last; per name, not per face
        slot_of: dict[str | None, int] = {}
        inherit: list[str | None] = []
        for name in dict.fromkeys(faces.colors):
            c = sc.lookup("colors", name) if name is not None else None
            if c is None:
                inherit.append(name)
                continue
            if id(c) not in index:
                index[id(c)] = len(slots)
                slots.append(c)
            slot_of[name] = index[id(c)]
        if inherit:  # some faces name no colour
            inherited_slot = len(slots)
            slots.append(None)
            slot_of.update(dict.fromkeys(inherit, inherited_slot))
        face_slots = np.fromiter(map(slot_of.__getitem__, faces.colors), dtype=np.int64,
                                 count=len(faces.colors))
    wires = sc.wires if sc.wires is not None and sc.wires.face_count else None
    arrays = meshes.mesh_arrays(sc.coords, faces, wires, face_slots, flipped)
    name = sc.name or file_name
    return MeshPlan(name + (" reversed" if flipped else ""), arrays, slots, inherited_slot)


def _dynamic_mesh(anim: CompiledScene, plan: rig.ObjectPlan, t0: float, flipped: bool) -> MeshPlan:
    """The contents of a meval/mexecute def at T0, in the def's own frame, exactly as the
    frame-change handler rebuilds them (:func:`.mexecute.contents_at`); faces without a colour
    show the instance's inherited one (or the neutral default)."""
    arrays, slots = mexecute.contents_at(anim, plan.definition, t0, flipped)
    return MeshPlan(plan.name, arrays, [c if c is not None else plan.inherited for c in slots],
                    None)


def _bounds(frame: Frame, known: Mapping[int, np.ndarray] | None = None,
            ) -> tuple[np.ndarray, np.ndarray] | None:
    """The bounding box of the flattened frame (UG world coordinates). ``known``: the used
    vertices of a def's scope by ``id``, where a mesh plan already has them."""
    boxes: dict[int, np.ndarray] = {}
    known = known or {}
    los, his = [], []
    for piece in frame.pieces:
        sc = piece.scope
        box = boxes.get(id(sc))
        if box is None:
            pts = known.get(id(sc))
            if pts is None:
                used = [g.loops for g in (sc.faces, sc.wires) if g is not None and len(g.loops)]
                in_use = np.zeros(len(sc.coords), dtype=bool)
                for loops in used:
                    in_use[loops] = True
                pts = sc.coords[in_use]
            if not len(pts):
                continue
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            box = boxes[id(sc)] = np.array([[x, y, z] for x in (lo[0], hi[0])
                                            for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        corners = box @ piece.matrix[:3, :3].T + piece.matrix[:3, 3]
        los.append(corners.min(axis=0))
        his.append(corners.max(axis=0))
    if not los:
        return None
    return np.min(los, axis=0), np.max(his, axis=0)


def _resolve_increment(opts: ImportOptions, plans: Sequence[FilePlan]) -> ImportOptions:
    """An automatic increment (0) made concrete from the motions of all the files imported
    together, and their frame counts with it; an explicit one is kept exactly."""
    if opts.time_increment > 0:
        return opts
    extents = [e for fp in plans if (e := fp.anim.time_extent()) is not None]
    span = max((hi - opts.time_initial for _lo, hi in extents), default=0.0)
    resolved = replace(opts, time_increment=auto_increment(span))
    for fp in plans:
        fp.frame_count = _frame_count(fp.anim, resolved)
    return resolved


def _frame_count(anim: CompiledScene, options: ImportOptions) -> int:
    return frame_count(anim, options.time_initial, options.time_increment, options.frame_count)


# --- phase 2: Blender ----------------------------------------------------------------------------
def _id_collections() -> list[str]:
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
        self._collections = _id_collections()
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
        out = []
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


def _set_channels(obj: bpy.types.Object, plan: rig.ObjectPlan, t0: float) -> None:
    loc, rot, scale = plan.channels_at(t0)
    mode = plan.segment.rotation_mode if plan.segment is not None else "XYZ"
    if plan.matrix_part is not None:
        mode = "QUATERNION"
    obj.rotation_mode = mode
    obj.location = loc
    obj.scale = scale
    if mode == "QUATERNION":
        obj.rotation_quaternion = rot
    elif mode == "AXIS_ANGLE":
        obj.rotation_axis_angle = rot
    else:
        obj.rotation_euler = rot


def _where(node: m.Node | None) -> tuple[str, int] | None:
    if node is None:
        return None
    filename, line, _col = node.source.where(node.offset)
    return filename, line


def _all_colors(anim: CompiledScene) -> list[m.Color]:
    """Every colour statement of the file and its defs (includes spliced in), in file order."""
    out: list[m.Color] = []

    def walk(sc: Scope) -> None:
        out.extend(sc.colors.values())
        for d in sc.defs.values():
            walk(anim.def_scope(d))

    walk(anim.root)
    return out


def _tag(idb: bpy.types.ID, node: m.Node | None, fallback: str, label: str) -> None:
    where = _where(node)
    idb["ug_source"] = where[0] if where else fallback
    idb["ug_line"] = where[1] if where else 0
    if label:
        idb["ug_label"] = label


class _Builder:
    """The Blender phase of one import call (several files)."""

    def __init__(self, context: bpy.types.Context, options: ImportOptions,
                 tx: _Transaction) -> None:
        self.context = context
        self.scene = context.scene
        self.options = options
        self.tx = tx
        self.materials = materials.MaterialCache()

    def _parent_collection(self) -> bpy.types.Collection:
        col = getattr(self.context, "collection", None)
        if col is None or col.library is not None:
            col = self.scene.collection
        return col

    def mesh(self, mp: MeshPlan) -> bpy.types.Mesh:
        mats = []
        for c in mp.slots:
            mats.append(self.materials.get(c))
        return meshes.new_mesh(mp.name, mp.arrays, mats)

    def build_file(self, fp: FilePlan, progress: _Progress) -> bpy.types.Object:
        opts = self.options
        t0 = opts.time_initial
        collection = bpy.data.collections.new(fp.name)
        self._parent_collection().children.link(collection)
        for color in _all_colors(fp.anim):  # every UG colour is a material, used or not
            self.materials.get(color)
        mesh_of = {id(mp): self.mesh(mp) for mp in fp.meshes}
        objects: dict[rig.ObjectPlan, bpy.types.Object] = {}
        link = collection.objects.link
        source = str(fp.path)
        for plan in _walk(fp.root):
            info = fp.objects[plan]
            data = mesh_of[id(info.mesh)] if info.mesh is not None else None
            obj = bpy.data.objects.new(plan.name, data)
            link(obj)
            objects[plan] = obj
            if plan.parent is None:
                obj.matrix_basis = opts.axis_matrix()
            else:
                obj.parent = objects[plan.parent]
                _set_channels(obj, plan, t0)
            if data is None:
                obj.empty_display_size = 0.25
            elif info.mesh is not None and info.mesh.inherited_slot is not None:
                slot = obj.material_slots[info.mesh.inherited_slot]
                slot.link = "OBJECT"
                slot.material = self.materials.get(plan.inherited)
            if not info.visible:
                obj.hide_viewport = obj.hide_render = True
            _tag(obj, plan.node, source, plan.label)
            progress.step()
        root = objects[fp.root]
        root["ug_source"] = source
        root["ug_time_initial"] = t0
        root["ug_time_increment"] = opts.time_increment
        root["ug_frame_start"] = opts.frame_start
        if fp.skipped_faces:
            root["ug_skipped_faces"] = fp.skipped_faces
        if fp.skipped_exec:
            root["bump_skipped_exec"] = fp.skipped_exec
        if fp.text:
            self._live(fp, objects)
        self._lights(fp, objects, link)
        camera = self._camera(fp, root, link)
        self._animate(fp, objects, camera)
        return root

    def _live(self, fp: FilePlan, objects: dict[rig.ObjectPlan, bpy.types.Object]) -> None:
        """Keep the scene text and options in the .blend and tag the meval/mexecute objects,
        for the frame-change handler (:mod:`.mexecute`)."""
        opts = self.options
        root = objects[fp.root]
        mexecute.store_scene(root, fp.text, fp.name, {
            "filename": str(fp.path), "folder": str(fp.path.parent),
            "time_initial": opts.time_initial, "time_increment": opts.time_increment,
            "frame_start": opts.frame_start, "allow_exec": opts.allow_exec})
        if opts.allow_exec:  # runs in this session; in a later one, if Blender trusts the file
            trust.approve(root)
            if _has_mexecute(fp.anim):
                trust.ensure_text()
        for plan, obj in objects.items():
            if not plan.dynamic or obj.type != "MESH":
                continue
            path = (mexecute.def_path(fp.anim, plan.definition) if plan.definition is not None
                    else mexecute.FILE_DEF)
            inherited = self.materials.get(plan.inherited).name if plan.inherited else ""
            mexecute.tag_dynamic(obj, path, inherited, fp.objects[plan].flipped)

    def _lights(self, fp: FilePlan, objects, link) -> None:
        datas: dict[int, bpy.types.Light] = {}
        for plan, obj in objects.items():
            for light in plan.lights:
                if len(light.values) < 4:
                    continue  # ambient: the world colour
                sc = plan.scope or fp.anim.root
                color = sc.lookup("colors", light.color) if light.color else None
                data = datas.get(id(light))
                if data is None:
                    data = datas[id(light)] = lights_camera.new_sun(light, color)
                    _tag(data, light, str(fp.path), "")
                lo = bpy.data.objects.new(light.name or "light", data)
                link(lo)
                lo.parent = obj
                lo.rotation_mode = "QUATERNION"
                lo.rotation_quaternion = lights_camera.sun_rotation(light.values[1:4])
                if not fp.objects[plan].visible:
                    lo.hide_viewport = lo.hide_render = True
                _tag(lo, light, str(fp.path), f"l {light.name or ''}".strip())

    def _camera(self, fp: FilePlan, root: bpy.types.Object, link) -> bpy.types.Object | None:
        """The file's ``cam``, or a camera fitted to the scene; none of the latter when the
        import is not to set the scene's camera (it would only be clutter)."""
        opts = self.options
        state = fp.frame.camera
        if state is None and not opts.set_camera:
            return None
        up = (0.0, 1.0, 0.0) if opts.up_axis == "Y" else (0.0, 0.0, 1.0)
        fit = opts.axis_matrix().to_3x3().inverted() @ Vector(
            lights_camera.FIT_DIRECTION_BLENDER)
        name = (state.name if state is not None and state.name else fp.name + " camera")
        data, mtx = lights_camera.new_camera(state, fp.bounds, up, fit, self.scene,
                                             abs(opts.scale), name)
        cam = bpy.data.objects.new(name, data)
        link(cam)
        cam.parent = root
        cam.matrix_basis = mtx
        _tag(cam, state.node if state is not None else None, str(fp.path),
             "cam" if state is not None else "fitted camera")
        if self.camera is None or (state is not None and not self.camera_from_file):
            self.camera, self.camera_from_file = cam, state is not None
        return cam

    camera: bpy.types.Object | None = None
    camera_from_file = False

    def _animate(self, fp: FilePlan, objects, camera: bpy.types.Object) -> None:
        """Motions as F-curves (:mod:`.motion_to_fcurves`); meval/mexecute geometry baked
        when the import asks for it."""
        opts = self.options
        frame_map = FrameMap(opts.time_initial, opts.time_increment, opts.frame_start)
        frame_range = (opts.frame_start, opts.frame_start + max(fp.frame_count, 1) - 1)
        motion_to_fcurves.animate(fp.anim, fp.root, objects, frame_map, frame_range=frame_range)
        if fp.anim.camera_uses:
            up = (0.0, 1.0, 0.0) if opts.up_axis == "Y" else (0.0, 0.0, 1.0)
            motion_to_fcurves.animate_camera(fp.anim, camera, frame_map, frame_range, up)
        if opts.bake_geometry and fp.text:
            mexecute.bake(objects[fp.root], *frame_range, anim=fp.anim)

    def world(self, plans: Sequence[FilePlan]) -> None:
        total = None
        for fp in plans:
            rgb = lights_camera.ambient_rgb(fp.frame.lights)
            if rgb is not None:
                total = rgb if total is None else tuple(a + b for a, b in zip(total, rgb,
                                                                              strict=True))
        if total is None:
            return
        tx, scene = self.tx, self.scene
        world = scene.world
        if world is None or world.library is not None:
            world = bpy.data.worlds.new("UG world")
            tx.set(scene, "world", world)
        tx.set(world, "color", total)
        if world.node_tree is None:
            tx.set(world, "use_nodes", True)
        bg = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
        if bg is not None:
            tx.set(bg.inputs["Color"], "default_value", (*total, 1.0))
            tx.set(bg.inputs["Strength"], "default_value", 1.0)

    def timing(self, plans: Sequence[FilePlan]) -> None:
        opts, tx, scene = self.options, self.tx, self.scene
        count = max((fp.frame_count for fp in plans), default=0)
        if count <= 0:
            return
        tx.set(scene, "frame_start", opts.frame_start)
        tx.set(scene, "frame_end", opts.frame_start + count - 1)
        tx.set(scene, "frame_current", opts.frame_start)
        fps = max(1, round(opts.fps))
        tx.set(scene.render, "fps", fps)
        tx.set(scene.render, "fps_base", fps / opts.fps)


def import_files(
    context: bpy.types.Context,
    filepaths: Iterable[str | os.PathLike],
    options: ImportOptions | Mapping[str, Any] | None = None,
) -> list[bpy.types.Object]:
    """Import every file (atomically: all or nothing); returns the root object of each.

    Raises :class:`~.core.errors.UfoError` for errors in a file, ``ValueError`` for bad
    options; bpy.data and the scene are then exactly as before.
    """
    opts = ImportOptions.from_any(options)
    opts.check()
    plans = [_prepare_located(p, opts) for p in filepaths]  # pure: errors leave bpy untouched
    opts = _resolve_increment(opts, plans)
    _check_frames(opts, plans)
    tx = _Transaction()
    total = sum(len(fp.objects) for fp in plans)
    progress = _Progress(context, total)
    try:
        builder = _Builder(context, opts, tx)
        roots = [builder.build_file(fp, progress) for fp in plans]
        if opts.set_world:
            builder.world(plans)
        if opts.set_camera and builder.camera is not None:
            tx.set(builder.scene, "camera", builder.camera)
        if opts.set_frame_range:
            builder.timing(plans)
    except BaseException:
        tx.rollback()
        raise
    finally:
        progress.end()
    _select(context, roots)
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
    """Import one file into the current scene (for scripts); returns its root object."""
    return import_files(bpy.context, [filepath], options)[0]
