"""The plan of the Blender object tree for a scene (pure data: the Blender layer only builds it).

Every instance's transformation list — its own transformations, then each motion's, repetitions
and nested motions unrolled (semantics §10, §13) — becomes a fixed list of :class:`Slot`\\ s. A slot
is one transformation whose value is a function of global time: a constant, or a motion track
seen through a clamped affine time map, adding nothing (the identity) before it acts
(semantics §8, §9). Consecutive slots that one Blender object's scale, rotation and location can
carry — Blender applies scale, then rotation (an Euler order chosen to match), then location —
share a :class:`Segment`; where the order forbids it (translate, then rotate: the report's
planet2) the next segment goes on a parent object. Arrays become a chain of increment objects,
copy k hanging under the k-th (semantics §4, §14). A def holding meval or mexecute stays one mesh
object whose geometry is rebuilt per frame.

The world matrix of every object equals the engine's at every time: tests check exactly that in
real Blender against :mod:`.flatten`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np

from ..engine.motion import Motion, Track, Use, Visibility
from ..engine.scope import Scope
from ..engine.transforms import compose
from ..engine.transforms import matrix as transform_matrix
from ..ufo import model as m
from .array_instances import copy_groups, copy_matrices, instanceable
from .matrices import decompose, split_matrix

if TYPE_CHECKING:
    from ..engine.compiled_scene import CompiledScene

_AXIS = {"x": 0, "y": 1, "z": 2}
CHANNEL_OPS = frozenset("-sx -sy -sz -sa -mx -my -mz -ma -rx -ry -rz -ra -tx -ty -tz -ta".split())


@dataclass(frozen=True)
class Timing:
    """How global time t reaches a track: it acts from ``t_on`` on, at local time
    ``min(a + b·t, hi)`` (b ≥ 0). The identity timing is global time itself."""

    t_on: float = -math.inf
    a: float = 0.0
    b: float = 1.0
    hi: float = math.inf

    def local(self, t: float) -> float:
        return min(self.a + self.b * t, self.hi)

    def acts(self, t: float) -> bool:
        return t >= self.t_on

    def after(self, threshold: float) -> float | None:
        """The first global time at which local time reaches ``threshold`` (None: never)."""
        if self.hi < threshold:
            return None
        if self.b == 0:
            return self.t_on if self.a >= threshold else None
        return max(self.t_on, (threshold - self.a) / self.b)

    def through(self, use: Use, j: int) -> Timing | None:
        """The timing of repetition ``j`` of ``use`` written in this timeframe (None: never)."""
        start = use.start + j * use.duration
        on = self.after(start)
        if on is None:
            return None
        mo = use.motion
        if use.duration > 0:
            e = mo.duration / use.duration
            c = mo.start - start * e
            return Timing(on, c + e * self.a, e * self.b, min(c + e * self.hi, mo.end))
        return Timing(on, mo.end, 0.0, mo.end)  # a zero-length window: at once at its end


@dataclass(eq=False)
class Slot:
    """One transformation of an instance's list, as a function of global time."""

    op: str
    static: tuple[float, ...] | None = None  # a constant transformation
    track: Track | None = None  # or a motion track ...
    timing: Timing = field(default_factory=Timing)  # ... seen through this timing
    label: str = ""  # the statement it comes from, e.g. "move cube" or "mapply planet2: spin"
    node: m.Node | None = None

    @property
    def animated(self) -> bool:
        return self.track is not None

    def t_on(self) -> float:
        """When the slot starts to act (−inf for a constant)."""
        if self.track is None:
            return self.timing.t_on
        on = self.timing.after(float(self.track.times[0]))
        return math.inf if on is None else on

    def args_at(self, t: float) -> tuple[float, ...] | None:
        """The transformation's numbers at global time t (None: it adds nothing yet)."""
        if self.track is None:
            return self.static if self.timing.acts(t) else None
        if t < self.t_on():
            return None
        tr = self.track.at(self.local_at(t))
        return None if tr is None else tr.args

    def local_at(self, t: float) -> float:
        """The track's local time at a global time t at or after :meth:`t_on`: never before
        its first key (``t_on`` is that key's time mapped to global time, and mapping it back
        may round a hair below it: 1.1 → 0.99999… for a window 0.5…3.5 onto 0.5…3)."""
        assert self.track is not None, "only animated slots have a local time"
        return max(self.timing.local(t), float(self.track.times[0]))

    @property
    def channel_op(self) -> bool:
        """Whether location/rotation/scale channels carry it exactly (else it is a matrix)."""
        if self.op in CHANNEL_OPS:
            return True
        if self.op == "-rv":
            return True  # an object of its own in axis-angle mode
        return False


@dataclass(eq=False)
class Segment:
    """The slots one Blender object carries: scales, then rotations, then translations."""

    slots: list[Slot] = field(default_factory=list)
    rotation_mode: str = "XYZ"  # Blender's: 'XYZ' applies X first; or 'AXIS_ANGLE', 'QUATERNION'
    matrix_slot: bool = False  # a matrix transformation: decomposed per time (see matrix_at)

    @property
    def animated(self) -> bool:
        return any(s.animated for s in self.slots)

    def channels_at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """(location, rotation, scale) of the object at global time t.

        rotation is Euler angles in radians in ``rotation_mode`` order of axes x, y, z, or
        (angle, x, y, z) for AXIS_ANGLE, or a quaternion (w, x, y, z) for QUATERNION.
        """
        loc, rot, scale = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]
        for s in self.slots:
            args = s.args_at(t)
            if args is None:
                continue
            op, kind, axis = s.op, s.op[1], s.op[2:]
            if kind == "t":
                if axis == "a":
                    loc = list(args)
                else:
                    loc[_AXIS[axis]] = args[0]
            elif kind == "s":
                if axis == "a":
                    scale = [args[0]] * 3
                else:
                    scale[_AXIS[axis]] = args[0]
            elif kind == "m":
                if axis == "a":
                    scale = [-1.0, -1.0, -1.0]
                else:
                    scale[_AXIS[axis]] = -1.0
            elif op == "-rv":
                rot = [math.radians(args[3]), args[0], args[1], args[2]]
                if not any(rot[1:]):
                    rot[1:] = [0.0, 0.0, 1.0]
            elif axis == "a":
                vals = (args[0],) * 3 if len(args) == 1 else args
                rot = [math.radians(v) for v in vals]
            else:
                rot[_AXIS[axis]] = math.radians(args[0])
        if self.rotation_mode == "AXIS_ANGLE" and rot == [0.0, 0.0, 0.0]:
            rot = [0.0, 0.0, 0.0, 1.0]
        return loc, rot, scale

    def matrix_at(self, t: float) -> np.ndarray:
        """The column-vector matrix of the segment's slots at t (for tests and sampling)."""
        mtx = np.eye(4)
        for s in self.slots:
            args = s.args_at(t)
            if args is not None:
                mtx = transform_matrix(m.Transform(s.op, args)) @ mtx
        return mtx


@dataclass(eq=False)
class ObjectPlan:
    """One Blender object to create."""

    name: str
    parent: ObjectPlan | None
    segment: Segment | None = None  # what this object's own channels carry
    matrix_part: str | None = None  # for matrix slots: "inner" (rotation) or "outer" (S, R, T)
    scope: Scope | None = None  # the def (or file) whose own geometry this object shows
    definition: m.Definition | None = None
    dynamic: bool = False  # meval/mexecute def: geometry rebuilt per frame (flattened def)
    inherited: m.Color | None = None  # material for faces without a colour of their own
    path: tuple[m.Instance, ...] = ()  # instances leading here, outermost first
    copies: tuple[int, ...] = ()
    lights: list[m.Light] = field(default_factory=list)
    label: str = ""  # what it carries, for names and custom properties
    node: m.Node | None = None
    children: list[ObjectPlan] = field(default_factory=list)
    instances: np.ndarray | None = None  # (n, 4, 4): copies it instances (.array_instances)

    @property
    def has_geometry(self) -> bool:
        if self.dynamic:
            return True
        sc = self.scope
        return sc is not None and bool((sc.faces and sc.faces.face_count)
                                       or (sc.wires and sc.wires.face_count))

    def local_matrix(self, t: float) -> np.ndarray:
        """The object's local matrix at global time t (what its channels must evaluate to)."""
        if self.segment is None:
            return np.eye(4)
        mtx = self.segment.matrix_at(t)
        if self.matrix_part is None:
            return mtx
        inner, outer = split_matrix(mtx)
        return inner if self.matrix_part == "inner" else outer

    def channels_at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """(location, rotation, scale) for the object's channels at t, rotation as the
        segment's ``rotation_mode`` wants it (a quaternion w, x, y, z for matrix parts)."""
        if self.segment is None:
            return [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]
        if self.matrix_part is None:
            return self.segment.channels_at(t)
        return decompose(self.local_matrix(t))

    def walk(self) -> list[ObjectPlan]:
        """This plan and every plan below it, parents first, without recursion: an array's
        copies hang in a chain as deep as the array is long."""
        out: list[ObjectPlan] = []
        stack = [self]
        while stack:
            plan = stack.pop()
            out.append(plan)
            stack.extend(reversed(plan.children))
        return out


# --- slots from an instance's list ---
def static_slots(transforms: list[m.Transform], label: str, node: m.Node | None) -> list[Slot]:
    return [Slot(t.op, static=t.args, label=label, node=node) for t in transforms]


def motion_slots(entries: list[Use | Visibility], target: str, timing: Timing = Timing(),
                 depth: int = 0) -> list[Slot]:
    """The slots a list of applications contributes, repetitions unrolled, in order; labels
    name the statement (``move cube``, ``mapply planet2: spin``)."""
    out: list[Slot] = []
    for e in entries:
        if isinstance(e, Visibility):
            continue
        label = f"move {target}" if isinstance(e.node, m.Move) else f"mapply {target}"
        for j in range(e.repetitions):
            tj = timing.through(e, j)
            if tj is None:
                break  # later repetitions start later still
            what = label if isinstance(e.node, m.Move) else f"{label}: {e.motion.name}"
            if e.repetitions > 1:  # each repetition is its own slot: say which
                what += f" #{j + 1}"
            out.extend(_expand(e.motion, tj, what, depth + 1))
    return out


def _expand(motion: Motion, timing: Timing, label: str, depth: int) -> list[Slot]:
    out: list[Slot] = []
    for c in motion.components:
        if isinstance(c, Track):
            out.append(Slot(c.op, track=c, timing=timing, label=f"{label} {c.style} {c.op}",
                            node=c.node))
        elif isinstance(c, Use):
            for j in range(c.repetitions):
                tj = timing.through(c, j)
                if tj is None:
                    break
                rep = f" #{j + 1}" if c.repetitions > 1 else ""
                out.extend(_expand(c.motion, tj, f"{label}/{c.motion.name}{rep}", depth + 1))
    return out


# --- slots into segments ---
def segments(slots: list[Slot]) -> list[Segment]:
    """Group slots, in order, into as few objects as Blender's S, R, T channels allow, each
    channel carrying one slot (so every F-curve keeps its source's keys)."""
    out: list[Segment] = []
    cur: Segment | None = None
    phase = 0  # 0 scales so far, 1 rotations, 2 translations
    used: set[tuple[str, int]] = set()
    axes: list[int] = []

    def close() -> None:
        nonlocal cur, phase, used, axes
        if cur is not None and cur.slots:
            if cur.rotation_mode not in ("AXIS_ANGLE",) and not cur.matrix_slot:
                cur.rotation_mode = _euler_mode(axes)
            out.append(cur)
        cur, phase, used, axes = Segment(), 0, set(), []

    close()
    for s in slots:
        if not s.channel_op:  # a matrix transformation: an object pair of its own
            close()
            out.append(Segment([s], "QUATERNION", matrix_slot=True))
            continue
        if s.op == "-rv":
            close()
            out.append(Segment([s], "AXIS_ANGLE"))
            continue
        kind, axis = s.op[1], s.op[2:]
        idx = [0, 1, 2] if axis == "a" else [_AXIS[axis]]
        if kind in "sm":
            need, ph = {("s", i) for i in idx}, 0
        elif kind == "r":
            need, ph = {("r", i) for i in idx}, 1
        else:
            need, ph = {("t", i) for i in idx}, 2
        if ph < phase or need & used:
            close()
        assert cur is not None  # close() leaves a new segment
        cur.slots.append(s)
        used |= need
        phase = max(phase, ph)
        if kind == "r":
            axes.extend(i for i in idx if i not in axes)
    close()
    return out


def _euler_mode(axes: list[int]) -> str:
    order = [*axes, *(i for i in range(3) if i not in axes)]
    return "".join("XYZ"[i] for i in order)


# --- the object tree ---
class PlanBuilder:
    """Walks the resolved scene (``CompiledScene``) and plans its objects."""

    def __init__(self, anim: CompiledScene, name: str, array_instances: int = 0) -> None:
        self.anim = anim
        self.array_instances = array_instances  # arrays of this many copies: instances
        self.root = ObjectPlan(name, None, scope=anim.root, label="file", node=None)

    def build(self) -> ObjectPlan:
        sc = self.anim.root
        self.root.lights.extend(sc.lights)
        if sc.is_dynamic:
            self.root.dynamic = True
            return self.root
        self._place(sc, self.root, None, (), ())
        return self.root

    def _chain(self, parent: ObjectPlan, slots: list[Slot], name: str, node: m.Node | None,
               path: tuple[m.Instance, ...], copies: tuple[int, ...], label: str) -> ObjectPlan:
        """Objects for a list of slots under ``parent``; returns the innermost one."""
        segs = segments(slots)
        current = parent
        if not segs:
            obj = ObjectPlan(name, current, path=path, copies=copies, label=label, node=node)
            current.children.append(obj)
            return obj
        for k, seg in enumerate(reversed(segs)):  # the last-applied segment is outermost
            innermost = k == len(segs) - 1
            what = " ".join(dict.fromkeys(s.op for s in seg.slots))
            reps = [s.label.rsplit(" #", 1)[1].split()[0] for s in seg.slots if " #" in s.label]
            if reps:  # a repetition of a motion: name it, not Blender's ".001"
                what += f" #{reps[-1]}"
            parts = ["outer", "inner"] if seg.matrix_slot else [None]
            for part in parts:
                inner_obj = innermost and part in (None, "inner")
                obj_name = name if inner_obj else f"{name} {what}"
                obj = ObjectPlan(obj_name, current, segment=seg, matrix_part=part, path=path,
                                 copies=copies, label=", ".join(dict.fromkeys(
                                     s.label for s in seg.slots)), node=node)
                current.children.append(obj)
                current = obj
        return current

    def _place(self, sc: Scope, parent: ObjectPlan, color: m.Color | None,
               path: tuple[m.Instance, ...], copies: tuple[int, ...]) -> None:
        anim = self.anim
        for inst in sc.instances:
            d = sc.lookup("defs", inst.def_name)
            child = anim.def_scope(d)
            inner_color = sc.lookup("colors", inst.color) if inst.color else color
            name = inst.name or inst.def_name
            entries = anim.uses.get(inst, [])
            label = f"i {name}" if not inst.is_array else f"a {name}"
            moving = motion_slots(entries, name)
            p = (*path, inst)
            if not inst.is_array:
                slots = [*static_slots(inst.transforms, label, inst), *moving]
                obj = self._chain(parent, slots, name, inst, p, (*copies, 0), label)
                self._fill(obj, child, d, inner_color, p, (*copies, 0))
                continue
            base = static_slots(inst.transforms, label, inst)
            if not moving:  # a constant increment: each copy placed directly, no chain
                self._flat_array(inst, parent, base, child, d, inner_color, name, p, copies,
                                 label)
                continue
            inc = [*static_slots(inst.increment, f"{label} increment", inst), *moving]
            step_parent = parent
            for k in range(cast(int, inst.count)):  # an array's
                if k:
                    step_parent = self._chain(step_parent, inc, f"{name} step {k}", inst, p,
                                              (*copies, k), f"{label} increment")
                obj = self._chain(step_parent, base, f"{name} [{k}]", inst, p, (*copies, k),
                                  label)
                self._fill(obj, child, d, inner_color, p, (*copies, k))

    def _flat_array(self, inst: m.Instance, parent: ObjectPlan, base: list[Slot], child: Scope,
                    d: m.Definition, color: m.Color | None, name: str,
                    path: tuple[m.Instance, ...], copies: tuple[int, ...], label: str) -> None:
        """Copy k of an array whose increment never moves: the instance list, then the
        increment's matrix to the power k as one constant slot, so a long array is a flat list
        of siblings instead of a parent chain as deep as the array (which Blender evaluates
        slowly). A pure translation stays a ``-ta`` that shares the copy's channels."""
        if instanceable(inst, child, self.array_instances):
            self._instancers(inst, parent, child, d, color, name, path, copies, label)
            return
        inc, _flips = compose(inst.increment)  # the faces' side is the importer's business
        power = np.eye(4)
        for k in range(cast(int, inst.count)):  # an array's
            if k:
                power = inc @ power
            slots = list(base)
            if k:
                what = f"{label} increment ×{k}"
                if np.array_equal(power[:3, :3], np.eye(3)) and not power[3, :3].any() \
                        and power[3, 3] == 1.0:
                    slots.append(Slot("-ta", static=tuple(float(x) for x in power[:3, 3]),
                                      label=what, node=inst))
                else:  # -M4 numbers are row by row in the row-vector convention
                    slots.append(Slot("-M4", static=tuple(float(x) for x in power.T.ravel()),
                                      label=what, node=inst))
            obj = self._chain(parent, slots, f"{name} [{k}]", inst, path, (*copies, k), label)
            self._fill(obj, child, d, color, path, (*copies, k))

    def _instancers(self, inst: m.Instance, parent: ObjectPlan, child: Scope,
                    d: m.Definition, color: m.Color | None, name: str,
                    path: tuple[m.Instance, ...], copies: tuple[int, ...], label: str) -> None:
        """One object instancing the copies (two: the even and the odd, if sides alternate)."""
        matrices, groups = copy_matrices(inst), list(copy_groups(inst))
        for which, ks in zip(("", " odd"), groups, strict=False):
            obj = ObjectPlan(f"{name}{which} ×{len(ks)}", parent, path=path,
                             copies=(*copies, int(ks[0])),
                             label=f"{label} instances", node=inst, instances=matrices[ks])
            parent.children.append(obj)
            self._fill(obj, child, d, color, path, (*copies, int(ks[0])))

    def _fill(self, obj: ObjectPlan, sc: Scope, d: m.Definition, color: m.Color | None,
              path: tuple[m.Instance, ...], copies: tuple[int, ...]) -> None:
        obj.scope, obj.definition, obj.inherited = sc, d, color
        obj.lights.extend(sc.lights)
        if sc.is_dynamic:
            obj.dynamic = True  # its whole contents are flattened into one mesh per frame
            return
        self._place(sc, obj, color, path, copies)


def plan(anim: CompiledScene, name: str, array_instances: int = 0) -> ObjectPlan:
    """The object tree for a compiled scene; ``name`` names the root (the file); arrays of
    ``array_instances`` copies or more (0: none) instance their def (.array_instances)."""
    return PlanBuilder(anim, name, array_instances).build()
