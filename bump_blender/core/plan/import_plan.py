"""The import's plan: one tree per file, everything the Blender layer builds, made without it.

:func:`prepare` parses and compiles a file with the engine, plans its object tree
(:func:`.object_plan.plan`), flattens the frame at T0 = ``time_initial`` and gives every planned
object its world matrix, visibility, face side and mesh (arrays and colour slots). Nothing in
bpy is touched, so a bad file stops here, and the whole plan is tested without Blender.

Faces without a colour of their own use a last material slot that each object links to its
inherited colour's material, or the neutral default (semantics §5). Blender shows a face
mirrored by a negative-determinant matrix from the other side; UG flips faces only for ``-m*``
(semantics §2). Where the two disagree (a negative ``-s*``, a negative-determinant ``-M3``) the
object gets a reversed copy of the def's mesh, so every face keeps the side the file gives it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..engine import frame_writer
from ..engine.compiled_scene import CompiledScene
from ..engine.flatten import Frame, mirror_parity
from ..engine.scope import Scope
from ..engine.states import InstanceState
from ..errors import UfoError
from ..ufo import model as m
from ..ufo import parser
from . import object_plan
from .def_contents import contents_at
from .framemap import auto_increment, frame_count
from .mesh_arrays import MeshArrays, Tessellate, mesh_arrays
from .object_plan import ObjectPlan
from .options import ImportOptions
from .slots import SlotTable

__all__ = ["FilePlan", "MeshPlan", "ObjectInfo", "prepare", "prepare_all"]


@dataclass
class MeshPlan:
    """One mesh datablock to make: arrays and what each material slot shows."""

    name: str
    arrays: MeshArrays
    slots: list[m.Color | None]  # a colour, or None for the object-linked inherited slot
    inherited_slot: int | None  # index of that slot (None: every face has its own colour)


@dataclass
class ObjectInfo:
    """What the Blender phase needs per planned object, besides the object plan itself."""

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
    root: ObjectPlan
    frame: Frame
    objects: dict[ObjectPlan, ObjectInfo] = field(default_factory=dict)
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
        return any(p.dynamic for p in self.root.walk())

    @property
    def has_mexecute(self) -> bool:
        """Whether any scope of the scene holds mexecute text."""
        return any(t.kind == "mexecute" for sc in self.anim.scopes() for t in sc.templates)

    def frame_range(self, options: ImportOptions) -> tuple[int, int]:
        return options.frame_start, options.frame_start + max(self.frame_count, 1) - 1


def prepare_all(paths: Sequence[str | os.PathLike[str]], options: ImportOptions,
                tessellate: Tessellate, frame_range: tuple[int, int]
                ) -> tuple[list[FilePlan], ImportOptions]:
    """The plans of files imported together and the options made concrete (an automatic time
    increment from the motions of them all); ``frame_range``: the frames a Blender scene can
    have. An error about a file as a whole is located at its start."""
    options.check(frame_range)
    plans = [_prepare_located(p, options, tessellate) for p in paths]
    options = _resolve_increment(options, plans)
    _check_frames(options, plans, frame_range[1])
    return plans, options


def _prepare_located(path: str | os.PathLike[str], options: ImportOptions,
                     tessellate: Tessellate) -> FilePlan:
    try:
        return prepare(path, options, tessellate)
    except UfoError as e:
        raise e.located(str(path), 1, 1) from None


def prepare(path: str | os.PathLike[str], options: ImportOptions,
            tessellate: Tessellate) -> FilePlan:
    """Parse, compile and plan one file; everything but Blender (raises UfoError)."""
    path = Path(path)
    t0 = options.time_initial
    scene = parser.parse_file(path)
    anim = CompiledScene(scene, exec_policy=options.exec_policy)
    name = file_name(path)
    root = object_plan.plan(anim, name, options.array_instances)
    fp = FilePlan(path, name, anim, root, anim.frame(t0))
    if fp.dynamic:
        fp.text = _scene_text(scene)
    state_of = _state_cache(fp, t0)
    static_meshes: dict[tuple[int, bool], MeshPlan] = {}
    for plan in root.walk():
        info = fp.objects[plan] = _object_info(fp, plan, t0, state_of)
        if not plan.has_geometry:
            continue
        if plan.dynamic:
            info.mesh = _dynamic_mesh(anim, plan, t0, info.flipped, tessellate)
            fp.meshes.append(info.mesh)
            continue
        key = (id(plan.scope), info.flipped)
        if key not in static_meshes:
            static_meshes[key] = _static_mesh(plan, info.flipped, name, tessellate)
            fp.meshes.append(static_meshes[key])
        info.mesh = static_meshes[key]
    fp.skipped_faces = sum(mp.arrays.skipped for mp in fp.meshes)
    fp.bounds = bounds(fp.frame, {k[0]: mp.arrays.coords for k, mp in static_meshes.items()})
    fp.frame_count = _frame_count(anim, options) if options.time_increment > 0 else 0
    return fp


def _state_cache(fp: FilePlan, t0: float) -> Callable[[m.Instance], InstanceState]:
    """Each instance's state at T0: the flattened frame's (it holds those it reached), else
    asked of the compiled scene once (a hidden instance's, say)."""
    states = fp.frame.states

    def state_of(inst: m.Instance) -> InstanceState:
        st = states.get(inst)
        if st is None:
            st = states[inst] = fp.anim.instance_state(inst, t0)
        return st

    return state_of


def _object_info(fp: FilePlan, plan: ObjectPlan, t0: float,
                 state_of: Callable[[m.Instance], InstanceState]) -> ObjectInfo:
    parent = fp.objects[plan.parent].world if plan.parent is not None else np.eye(4)
    world = parent @ plan.local_matrix(t0)
    info = ObjectInfo(world)
    info.visible = all(state_of(inst).visible for inst in object_plan.visibility_chain(plan))
    if plan.has_geometry:
        parity = mirror_parity(state_of, plan.path, plan.copies)
        shown = world if plan.instances is None else world @ plan.instances[0]  # its 1st copy
        info.flipped = bool((np.linalg.det(shown[:3, :3]) < 0.0) != parity)
    return info


def file_name(path: Path) -> str:
    """The name a file's objects take: its name without a .ug/.ufo suffix."""
    name = path.name
    for suffix in (".ug", ".ufo", ".UG", ".UFO"):
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def _scene_text(scene: m.Scene) -> str:
    """The scene as one text: the file itself when it includes nothing (so messages keep its
    line numbers), else the whole scene written out with its includes spliced in."""
    if len(scene.sources) <= 1:
        return scene.source.text
    return frame_writer.write_block(scene.block)


def _static_mesh(plan: ObjectPlan, flipped: bool, file_name: str,
                 tessellate: Tessellate) -> MeshPlan:
    """A def's own faces and wires; faces without a colour go to a last, inherited slot."""
    sc = plan.scope
    assert sc is not None
    faces = sc.faces if sc.faces is not None and sc.faces.face_count else None
    table = SlotTable()
    face_slots = table.face_slots(sc, faces, inherited_last=True) if faces is not None else None
    wires = sc.wires if sc.wires is not None and sc.wires.face_count else None
    arrays = mesh_arrays(sc.coords, faces, wires, face_slots, flipped, tessellate)
    name = sc.name or file_name
    return MeshPlan(name + (" reversed" if flipped else ""), arrays, table.colors,
                    table.inherited_slot)


def _dynamic_mesh(anim: CompiledScene, plan: ObjectPlan, t0: float, flipped: bool,
                  tessellate: Tessellate) -> MeshPlan:
    """The contents of a meval/mexecute def at T0, in the def's own frame, exactly as the
    frame-change handler rebuilds them (:func:`.def_contents.contents_at`); faces without a
    colour show the instance's inherited one (or the neutral default)."""
    arrays, slots = contents_at(anim, plan.definition, t0, flipped, tessellate)
    return MeshPlan(plan.name, arrays, [c if c is not None else plan.inherited for c in slots],
                    None)


def bounds(frame: Frame, known: Mapping[int, np.ndarray] | None = None,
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
                pts = _used_coords(piece.scope)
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


def _used_coords(sc: Scope) -> np.ndarray:
    in_use = np.zeros(len(sc.coords), dtype=bool)
    for g in (sc.faces, sc.wires):
        if g is not None and len(g.loops):
            in_use[g.loops] = True
    used: np.ndarray = sc.coords[in_use]
    return used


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


def _check_frames(opts: ImportOptions, plans: Sequence[FilePlan], last_frame: int) -> None:
    """The frames the motions need fit in Blender's range (Blender would clamp silently)."""
    for fp in plans:
        last = fp.frame_range(opts)[1]
        if last > last_frame:
            raise UfoError(f"its {fp.frame_count} frames from frame {opts.frame_start} end at "
                           f"{last}, past Blender's last frame {last_frame} (lower Start Frame "
                           "or Frames, or raise Time Increment)", str(fp.path), 1, 1)
