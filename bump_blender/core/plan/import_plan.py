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

import functools
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..engine import frame_writer
from ..engine.compiled_scene import CompiledScene
from ..engine.execute import skipped_warning
from ..engine.flatten import Frame, mirror_parity
from ..engine.scope import Scope
from ..engine.states import InstanceState
from ..errors import UfoError
from ..ufo import model as m
from ..ufo import parser
from ..ufo.typos import typo_warnings
from . import object_plan
from .def_contents import contents_at
from .framemap import auto_increment, frame_count
from .mesh_arrays import MeshArrays, Tessellate, mesh_arrays
from .object_plan import ObjectPlan
from .options import ImportOptions, option_error
from .slots import SlotColor, SlotTable, TwoSided
from .two_sided import merge_two_sided
from .visibility_times import visibility_chain

__all__ = ["FilePlan", "MeshPlan", "ObjectInfo", "prepare", "prepare_all", "time_summary"]


@dataclass
class MeshPlan:
    """One mesh datablock to make: arrays and what each material slot shows."""

    name: str
    arrays: MeshArrays
    slots: list[SlotColor]  # a colour (or two), or None for the object-linked inherited slot
    inherited_slot: int | None  # index of that slot (None: every face has its own colour)
    # two-sided slots with an inherited side, linked per object too (:class:`.slots.TwoSided`)
    object_slots: list[int] = field(default_factory=list)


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
    def warnings(self) -> list[str]:
        """What the import says about the file without failing, ``file:line:col: warning:
        …``: mexecute statements skipped (commands not allowed: ExecPolicy) and escapes that
        look like misspelled bump statements (semantics §25)."""
        return [*map(skipped_warning, self.anim.skipped_exec), *typo_warnings(self.anim.scene)]

    @property
    def dynamic(self) -> bool:
        return any(p.dynamic for p in self.root.walk())

    @property
    def has_motions(self) -> bool:
        """Whether a motion statement (of an instance or the camera) is applied."""
        return any(self.anim.uses.values()) or any(self.anim.camera_uses.values())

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
            info.mesh = _dynamic_mesh(anim, plan, t0, info.flipped, tessellate,
                                      options.merge_two_sided)
            fp.meshes.append(info.mesh)
            continue
        key = (id(plan.scope), info.flipped)
        if key not in static_meshes:
            static_meshes[key] = _static_mesh(plan, info.flipped, name, tessellate,
                                              options.merge_two_sided)
            fp.meshes.append(static_meshes[key])
        info.mesh = static_meshes[key]
    fp.skipped_faces = sum(mp.arrays.skipped for mp in fp.meshes)
    fp.bounds = bounds(fp.frame, {k[0]: mp.arrays.coords for k, mp in static_meshes.items()})
    fp.frame_count = 0 if options.auto_increment else _frame_count(anim, options)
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
    info.visible = all(state_of(inst).visible for inst in visibility_chain(plan))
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
                 tessellate: Tessellate, merge: bool) -> MeshPlan:
    """A def's own faces and wires; faces without a colour go to a last, inherited slot;
    ``merge``: a face written twice, once each way round, is one polygon (:mod:`.two_sided`)."""
    sc = plan.scope
    assert sc is not None
    faces = sc.faces if sc.faces is not None and sc.faces.face_count else None
    table = SlotTable()
    face_slots = table.face_slots(sc, faces, inherited_last=True) if faces is not None else None
    wires = sc.wires if sc.wires is not None and sc.wires.face_count else None
    arrays = mesh_arrays(sc.coords, faces, wires, face_slots, flipped, tessellate)
    if merge:
        arrays = merge_two_sided(arrays, functools.partial(table.pair, inherited_sides=True))
    name = sc.name or file_name
    inheriting = [k for k, c in enumerate(table.colors) if isinstance(c, TwoSided) and c.inherits]
    return MeshPlan(name + (" reversed" if flipped else ""), arrays, table.colors,
                    table.inherited_slot, inheriting)


def _dynamic_mesh(anim: CompiledScene, plan: ObjectPlan, t0: float, flipped: bool,
                  tessellate: Tessellate, merge: bool) -> MeshPlan:
    """The contents of a meval/mexecute def at T0, in the def's own frame, exactly as the
    frame-change handler rebuilds them (:func:`.def_contents.contents_at`); faces without a
    colour show the instance's inherited one (or the neutral default)."""
    arrays, slots = contents_at(anim, plan.definition, t0, flipped, tessellate, merge)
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
    """An automatic increment made concrete (FIXED) from the time range of all the files
    imported together (their motions', or up to Time End), and their frame counts with it;
    an explicit one is kept exactly."""
    if not opts.auto_increment:
        return opts
    if opts.range_mode == "TIME_END":
        span = opts.time_end - opts.time_initial
    else:
        extents = [e for fp in plans if (e := fp.anim.time_extent()) is not None]
        span = max((hi - opts.time_initial for _lo, hi in extents), default=0.0)
    resolved = replace(opts, increment_mode="FIXED", time_increment=auto_increment(span))
    for fp in plans:
        fp.frame_count = _frame_count(fp.anim, resolved)
    return resolved


def _frame_count(anim: CompiledScene, options: ImportOptions) -> int:
    requested = options.frame_count if options.range_mode == "FRAMES" else 0
    time_end = options.time_end if options.range_mode == "TIME_END" else None
    return frame_count(anim, options.time_initial, options.time_increment, requested, time_end)


def time_summary(fp: FilePlan, options: ImportOptions) -> tuple[bool, str]:
    """What an import shows of a file's time, for the user: (whether they should act on it,
    the sentence). A scene whose only change is meval/mexecute text that depends on T has no
    motion to say how long it runs: it shows T = 0 … 1 unless told otherwise, and says so."""
    if fp.frame_count <= 0:
        return False, f"{fp.name}: nothing moves (the scene's frame range is kept)"
    first, last = fp.frame_range(options)
    t_last = options.frame_map().time(last)
    text = (f"{fp.name}: T = {options.time_initial:g} … {t_last:g} in {fp.frame_count} frames "
            f"({first}–{last}, {options.time_increment:g} a frame)")
    if options.range_mode != "MOTIONS" or fp.has_motions:
        return False, text
    return True, (text + "; no motion statement says how long it runs (its meval/mexecute "
                  "text changes with T): for more, set Time Range to Time End (the file's "
                  "header may say how far)")


def _check_frames(opts: ImportOptions, plans: Sequence[FilePlan], last_frame: int) -> None:
    """The frames the time range needs fit in Blender's range (Blender would clamp silently):
    else an OptionError naming Start Frame (the options, not a place in the file, are wrong)."""
    for fp in plans:
        last = fp.frame_range(opts)[1]
        if last > last_frame:
            raise option_error("frame_start", f"{opts.frame_start}: {fp.path.name}'s "
                              f"{fp.frame_count} frames would end at {last}, past Blender's "
                              f"last frame {last_frame} (lower Start Frame, or shorten the "
                              "Time Range, or raise Time Increment)")
