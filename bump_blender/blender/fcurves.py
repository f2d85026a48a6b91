"""bump motions as keyframed F-curves on the objects the importer made from the plan.

The keys come from :mod:`.core.plan.fcurve_batch` (exact, the source's keys, as
:mod:`.core.plan.fcurves` defines them, for the whole file in one pass); this module only
writes them through :mod:`.action_api`, in bulk. A file's objects share one action, each with
its own slot; each slot's curves are grouped under the statement and component they come from
(``mapply planet2: spin linear -ry``), so the Graph Editor shows where every curve was written.
Matrix transformations that no F-curve form carries (an animated ``-M3``/``-M4``/``-sv``/
``-mv``/``-tv``) are sampled once per frame instead, which is exact on frames only. Visibility
is CONSTANT keys on ``hide_viewport`` and ``hide_render`` of every object that shows geometry,
since Blender does not hide children with their parent.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import bpy
import numpy as np

from ..core.plan import object_plan as rig
from ..core.plan.fcurve_batch import INTERPOLATIONS, FileKeys, file_keys
from ..core.plan.fcurves import FrameMap, handle_types
from ..core.plan.visibility_times import visibility_times
from ..core.ufo import model as m
from . import action_api

SAMPLED_PATHS = ("location", "rotation_quaternion", "scale")


def animate(
    anim,
    root: rig.ObjectPlan,
    objects: dict[rig.ObjectPlan, bpy.types.Object],
    fmap: FrameMap,
    frame_range: tuple[int, int] | None = None,
    lights: Mapping[rig.ObjectPlan, list[bpy.types.Object]] | None = None,
) -> int:
    """Key every moving object and every object whose visibility changes; return the number of
    F-curves written. ``frame_range`` bounds the per-frame samples of matrix motions;
    ``lights``: the Suns below each object, which show and hide with its geometry.

    The keys of every channel motion of the file are computed in one pass
    (:func:`.core.plan.fcurve_batch.file_keys`) and written per object in bulk
    (:func:`.action_api.new_fcurves`, which makes each object's slot with its first curve)."""
    moving = {p: p.segment for p in objects if p.segment is not None and p.segment.animated}
    visible = _Visible(anim)
    lit = {p: suns for p, suns in (lights or {}).items() if suns}
    shown = {p: co for p in objects if (p.has_geometry or p in lit)
             and (co := _visibility_points(anim, visible, p, fmap)) is not None}
    suns = [(sun, shown[p]) for p, group in lit.items() if p in shown for sun in group]
    action_api.share_action([o for p, o in objects.items() if p in moving or p in shown]
                            + [sun for sun, _co in suns], f"{root.name} motion")
    keys = file_keys([s for p, seg in moving.items() if p.matrix_part is None
                      for s in seg.slots if s.animated], fmap)
    block = action_api.KeyBlock.of(keys.co, keys.handle_left, keys.handle_right,
                                   keys.interpolation, INTERPOLATIONS, keys.free)
    writer = action_api.CurveWriter(block)
    runs = _runs(keys)
    count, curve, slots_seen = 0, 0, 0
    for plan_obj, obj in objects.items():
        seg = moving.get(plan_obj)
        written = 0
        if seg is not None:
            if plan_obj.matrix_part is not None:
                action_api.ensure_slot(obj)
                count += _sampled(plan_obj, obj, fmap, frame_range)
            else:
                slots_seen += sum(s.animated for s in seg.slots)
                specs, curve = runs(curve, slots_seen)
                written = writer.write(obj, specs)
            obj["bump_motion"] = plan_obj.label
        if plan_obj in shown and plan_obj.has_geometry:
            written += _visibility(obj, shown[plan_obj])
        elif seg is not None and not written:
            action_api.ensure_slot(obj)  # one whose motions never act: a slot, no curve
        count += written
    return count + sum(_visibility(sun, co) for sun, co in suns)


def _runs(keys: FileKeys) -> Callable[[int, int], tuple[list[action_api.CurveSpec], int]]:
    """``runs(first, stop)``: the curves of ``keys`` from ``first`` on whose slots came before
    ``stop`` in the list given to ``file_keys`` (an object's: the list is in object order;
    array steps share their slots, so it is the place that tells), and the curve after them."""
    starts = keys.start.tolist()
    sources = [cv.source for cv in keys.curves]
    groups: dict[rig.Slot, str] = {}

    def runs(first: int, stop: int) -> tuple[list[action_api.CurveSpec], int]:
        specs = []
        c = first
        while c < len(sources) and sources[c] < stop:
            cv = keys.curves[c]
            group = groups.get(cv.slot)
            if group is None:
                group = groups[cv.slot] = _group(cv.slot)
            specs.append(action_api.CurveSpec(cv.data_path, cv.array_index, group,
                                              (starts[c], starts[c + 1])))
            c += 1
        return specs, c

    return runs


def _group(slot: rig.Slot) -> str:
    """The channel group of a slot's curves: its statement and component, and its line."""
    line = slot.node.source.where(slot.node.offset)[1] if slot.node is not None else 0
    return f"{slot.label} (line {line})" if line else slot.label


def _sampled(plan_obj: rig.ObjectPlan, obj: bpy.types.Object, fmap: FrameMap,
             frame_range: tuple[int, int] | None) -> int:
    start, end = frame_range or (fmap.frame_start, fmap.frame_start + 250)
    frames = np.arange(start, end + 1, dtype=float)
    samples = [plan_obj.channels_at(fmap.time(f)) for f in frames]
    n = 0
    group = f"{plan_obj.label} (sampled per frame)"
    for which, path in enumerate(SAMPLED_PATHS):
        values = np.array([s[which] for s in samples], dtype=float)
        if path == "rotation_quaternion":  # keep neighbouring quaternions on one side
            for k in range(1, len(values)):
                if values[k] @ values[k - 1] < 0:
                    values[k] = -values[k]
        for index in range(values.shape[1]):
            co = np.column_stack([frames, values[:, index]])
            keys = _polyline(co)
            action_api.new_fcurve(obj, path, index, keys, group_name=group)
            n += 1
    return n


def _polyline(co: np.ndarray) -> action_api.Keys:
    """LINEAR keys through per-frame samples ``co``, the handles on the chords (the end keys'
    outer ones continuing the end chords): ALIGNED where the polyline runs straight on, FREE at
    its bends."""
    left, right = action_api.chord_handles(co)
    kinds = handle_types(co, left, right)
    return action_api.Keys(co, left, right, interpolation="LINEAR", handle_left_type=kinds,
                           handle_right_type=kinds)


class _Visible:
    """Whether an instance is visible at a time, each instance and time looked up once: the
    objects inside a def all ask about the instances above them, at the same times."""

    def __init__(self, anim) -> None:
        self.anim = anim
        self.known: dict[tuple[m.Instance, float], bool] = {}

    def __call__(self, inst: m.Instance, t: float) -> bool:
        seen = self.known.get((inst, t))
        if seen is None:
            seen = self.known[(inst, t)] = self.anim.instance_state(inst, t).visible
        return seen


def _visibility_points(anim, visible: _Visible, plan_obj: rig.ObjectPlan, fmap: FrameMap
                       ) -> np.ndarray | None:
    """(frame, hidden) where an object's visibility changes (None: visible throughout)."""
    times = visibility_times(anim, plan_obj.path)
    if not times:
        return None

    def hidden(t: float) -> float:
        return 0.0 if all(visible(i, t) for i in plan_obj.path) else 1.0

    points = [(times[0] - fmap.time_increment, hidden(times[0] - fmap.time_increment))]
    for t, probe in zip(times, _probes(times, fmap.time_increment), strict=True):
        h = hidden(probe)
        if h != points[-1][1]:
            points.append((t, h))
    if len(points) == 1 and points[0][1] == 0.0:
        return None  # visible throughout
    return np.array([(fmap.frame(t), h) for t, h in points], dtype=float)


def _probes(times: list[float], step: float) -> list[float]:
    """A time inside each interval that starts at one of ``times`` (sorted), where the
    visibility holds the value it takes from that time on: not the time itself, which is a
    window's edge mapped from local time and may round a hair to either side of it (T =
    2.2857142857142856 is local 0.49999… of a window whose disappear starts at 0.5)."""
    ends = [*times[1:], times[-1] + 2.0 * step]
    return [(a + b) / 2.0 for a, b in zip(times, ends, strict=True)]


def _visibility(obj: bpy.types.Object, co: np.ndarray) -> int:
    """CONSTANT keys ``co`` on hide_viewport and hide_render (the object's action assigned)."""
    # a step curve: flat handles (nothing reads them), so ALIGNED, never a kink
    reach = np.array([1.0 / 3.0, 0.0])
    n = len(co)
    block = action_api.KeyBlock.of(co, co - reach, co + reach, np.zeros(n, dtype=np.intp),
                                   ("CONSTANT",), np.zeros(n, dtype=bool))
    specs = [action_api.CurveSpec(path, 0, "appear/disappear", (0, n))
             for path in ("hide_viewport", "hide_render")]
    action_api.new_fcurves(obj, specs, block)
    obj.hide_viewport = obj.hide_render = bool(co[0, 1])
    return 2


def animate_camera(anim, cam: bpy.types.Object, fmap: FrameMap,
                   frame_range: tuple[int, int], up_default=(0.0, 1.0, 0.0)) -> int:
    """Key the camera that ``(move -ep …)``, ``(mapply -vc …)`` or ``(move -va …)`` animate
    (the report's proposal, Appendix C §8): its eye point, view centre and up direction become
    the object's location and rotation, its view angle the lens angle, sampled once per frame
    (the look-at rotation has no F-curve form). Returns the number of F-curves written."""
    if not anim.camera_uses:
        return 0
    from .lights_camera import camera_matrix  # the same look-at the importer used

    start, end = frame_range
    frames = np.arange(start, end + 1, dtype=float)
    locs: list[tuple[float, ...]] = []
    quats: list[np.ndarray] = []
    angles: list[float | None] = []
    for f in frames:
        cs = anim.camera_state(fmap.time(f))
        eye = cs.eye or (0.0, 0.0, 0.0)
        center = cs.center or (0.0, 0.0, 0.0)
        mtx = camera_matrix(eye, center, cs.up or up_default)
        loc, rot, _ = mtx.decompose()
        q = np.array(rot)
        if quats and q @ quats[-1] < 0:  # stay on one side: no flips between keys
            q = -q
        locs.append(tuple(loc))
        quats.append(q)
        va = cs.view_angle
        angles.append(np.radians(va[0]) if va else None)
    cam.rotation_mode = "QUATERNION"
    action_api.ensure_action(cam, f"{cam.name} motion")
    n = 0
    group = "camera (sampled per frame)"
    for path, values in (("location", np.array(locs)), ("rotation_quaternion", np.array(quats))):
        for index in range(values.shape[1]):
            keys = _polyline(np.column_stack([frames, values[:, index]]))
            action_api.new_fcurve(cam, path, index, keys, group_name=group)
            n += 1
    if "-va" in anim.camera_uses and all(a is not None for a in angles):
        data = cam.data
        data.lens_unit = "FOV"
        action_api.ensure_action(data, f"{data.name} view angle")
        # angle is derived from lens (angle = 2·atan(sensor / (2·lens)) for the fitted side)
        clipped = np.clip(np.array(angles, dtype=float), np.radians(0.5), np.radians(175.0))
        lens = data.sensor_width / (2.0 * np.tan(clipped / 2.0))
        keys = _polyline(np.column_stack([frames, lens]))
        action_api.new_fcurve(data, "lens", 0, keys, group_name="-va (sampled per frame)")
        n += 1
    cam["bump_motion"] = ", ".join(sorted(anim.camera_uses))
    return n
