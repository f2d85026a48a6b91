"""The object-tree plan (rig) and its F-curve keys reproduce the engine exactly.

These are the pure halves of the Blender contract: the plan's chained local matrices equal the
flattened frame's matrices, and each animated slot's keys, evaluated as Blender evaluates a
Bézier F-curve, equal the slot's value (identity before it acts) at every sampled time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.styles import BezierKeys, bezier_eval
from bump_blender.core.plan import fcurves
from bump_blender.core.plan import object_plan as rig
from bump_blender.core.ufo.parser import parse_text

SCENE = """
def p; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;
i planet1 (p);
i planet2 (p -tx 5);
(mdef spin 0 1 (linear -ry (0 -90) (1 90)))
(mapply planet1 (spin 0 1))
(mapply planet2 (spin 0 1))
a arr (p) 3 -tx 3;
(move arr 0 1 (linear -tx (0 0) (1 9)))
i c3 (p -sx 2 -rz 30 -tx 1 -ry 20 -M3 1 0.5 0 0 1 0 0 0 1 -rv 1 1 0 30 -mx);
(mdef spin90 0 1 (linear -ry (0 0) (1 90)))
(mdef roll 1 1
  (linear -rz (1 0) (2 360))
  (cspline -tx (0 0) (1 50) (2 100) (3 150))
  (bspline -ty (0 0) (1 -50) (2 50) (3 0))
  (step -tz (1 5) (1.5 7) (2 9)))
(mdef nest 0 10 (spin90 2 3 2) (linear -sa (0 1) (10 2)))
(mapply c3 (spin90 0.5 1 3) (roll 0.25 2) (nest 1 4))
"""


@pytest.fixture(scope="module")
def anim() -> CompiledScene:
    return CompiledScene(parse_text(SCENE, "rig.ufo"))


def _world(obj: rig.ObjectPlan, t: float) -> np.ndarray:
    mtx = np.eye(4)
    while obj is not None:
        mtx = obj.local_matrix(t) @ mtx
        obj = obj.parent
    return mtx


def test_plan_world_matrices_equal_the_flattened_frame(anim: CompiledScene) -> None:
    root = rig.plan(anim, "rig")
    meshes = [o for o in root.walk() if o.has_geometry]
    worst = 0.0
    for t in np.linspace(-0.5, 6.0, 53):
        frame = anim.frame(float(t))
        assert len(meshes) == len(frame.pieces)
        for obj, piece in zip(meshes, frame.pieces, strict=True):
            assert (obj.path, obj.copies) == (piece.path, piece.copies)
            worst = max(worst, float(np.abs(_world(obj, float(t)) - piece.matrix).max()))
    assert worst < 1e-9


def test_channels_rebuild_each_object_matrix(anim: CompiledScene) -> None:
    """What an object's Blender channels hold gives back its local matrix (Euler order,
    axis-angle and quaternion modes included)."""
    root = rig.plan(anim, "rig")
    for obj in root.walk():
        if obj.segment is None:
            continue
        for t in (-1.0, 0.3, 0.75, 1.6, 2.2, 5.0):
            loc, rot, scale = obj.channels_at(t)
            mode = obj.segment.rotation_mode
            if mode == "QUATERNION":
                w, x, y, z = rot
                r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                              [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                              [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
            elif mode == "AXIS_ANGLE":
                from bump_blender.core.engine.transforms import rotation

                ax = np.array(rot[1:]) / np.linalg.norm(rot[1:])
                r = rotation(ax, math.degrees(rot[0]))[:3, :3]
            else:
                from bump_blender.core.engine.transforms import rotation

                r = np.eye(3)
                for ch in mode:  # Blender's Euler 'XYZ' applies X first
                    i = "XYZ".index(ch)
                    e = [0.0, 0.0, 0.0]
                    e[i] = 1.0
                    r = rotation(e, math.degrees(rot[i]))[:3, :3] @ r
            mtx = np.eye(4)
            mtx[:3, :3] = r @ np.diag(scale)
            mtx[:3, 3] = loc
            assert np.allclose(mtx, obj.local_matrix(t), atol=1e-9), (obj.name, t)


def test_planet2_needs_two_objects_planet1_one(anim: CompiledScene) -> None:
    root = rig.plan(anim, "rig")
    names = [o.name for o in root.walk()]
    assert names.count("planet1") == 1 and "planet2 -ry" in names
    p2 = next(o for o in root.walk() if o.name == "planet2")
    assert p2.parent.name == "planet2 -ry"  # translate first (inner), then rotate (outer)
    assert [s.op for s in p2.segment.slots] == ["-tx"]


def test_slot_keys_reproduce_every_slot(anim: CompiledScene) -> None:
    fmap = fcurves.FrameMap(0.0, 0.1, 1)
    root = rig.plan(anim, "rig")
    checked = 0
    for obj in root.walk():
        if obj.segment is None or obj.matrix_part:
            continue
        for slot in obj.segment.slots:
            if not slot.animated:
                continue
            for ck in fcurves.slot_keys(slot, fmap):
                keys = BezierKeys(ck.co, ck.handle_left, ck.handle_right, tuple(ck.interpolation))
                chans = fcurves._channels(slot.op, slot.track.values.shape[1])
                _, _, param, factor, identity = next(
                    c for c in chans if (c[0], c[1]) == (ck.data_path, ck.index))
                for t in np.linspace(-1.0, 6.0, 701):
                    args = slot.args_at(float(t))
                    want = identity if args is None else args[param] * factor
                    if want is None:  # axis channels of -rv before they act: anything
                        continue
                    got = bezier_eval(keys, fmap.frame(float(t)))
                    assert got == pytest.approx(want, abs=1e-9), (slot.label, ck.data_path, t)
                checked += 1
    assert checked >= 10


def test_cspline_keys_sit_on_the_source_keys_inside_the_window(anim: CompiledScene) -> None:
    """roll's window is local 1..2: keys at frames of local 1 and 2 with values 50 and 100."""
    fmap = fcurves.FrameMap(0.0, 1.0, 1)
    slots = rig.motion_slots(anim.uses[next(i for i in anim.uses if i.name == "c3")], "c3")
    tx = next(s for s in slots if s.op == "-tx" and s.track.style == "cspline")
    (ck,) = fcurves.slot_keys(tx, fmap)
    # roll applied at 0.25 for 2: local 1 at t=0.25 (frame 1.25), local 2 at t=2.25 (frame 3.25)
    assert ck.co[1:].tolist() == [[1.25, 50.0], [3.25, 100.0]]
    assert ck.co[0].tolist() == [0.25, 0.0]  # the identity, a frame before it acts
    assert ck.interpolation == ["CONSTANT", "BEZIER", "CONSTANT"]


def test_rotation_quaternion_of_half_turns_and_others():
    """Shepperd's method: 180° turns about skew axes (w = 0) keep the signs of x, y, z."""
    from bump_blender.core.plan.matrices import rotation_quaternion

    def matrix_of(q):
        w, x, y, z = q
        return np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ])

    rng = np.random.default_rng(3)
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, 0, -1), (0.3, -0.7, 0.2),
            *rng.normal(size=(20, 3))]
    for axis in axes:
        a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        for angle in (0.0, 0.3, 2.0, np.pi - 1e-9, np.pi, 4.0):
            q = np.array([np.cos(angle / 2), *(np.sin(angle / 2) * a)])
            r = matrix_of(q)
            got = rotation_quaternion(r)
            assert np.allclose(matrix_of(got), r, atol=1e-9), (axis, angle)
            assert abs(np.linalg.norm(got) - 1.0) < 1e-9


def test_repetitions_name_their_objects():
    text = ("def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;\ni b (tri);\n"
            "(mdef spin 0 1 (linear -ry (0 0) (1 360)))\n(mapply b (spin 5 10 2))\n")
    root = rig.plan(CompiledScene(parse_text(text, "t.ufo")), "t")
    names = sorted(p.name for p in root.walk())
    # the innermost object (the mesh, carrying repetition 1) keeps the instance's name
    assert names == ["b", "b -ry #2", "t"]
    labels = sorted(s.label for p in root.walk() if p.segment for s in p.segment.slots)
    assert labels == ["mapply b: spin #1 linear -ry", "mapply b: spin #2 linear -ry"]
    assert len(set(names)) == len(names)


# --- editable curves: handle types and no key that changes nothing -------------------------------
EDIT = """
def p; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;
i u (p); i w (p); i l (p); i s (p); i late (p); i jump (p);
(move u 0 30 (cspline -tx (0 1) (10 5) (20 -3) (30 4)))
(move w 0 30 (bspline -ty (0 0) (10 5) (15 -3) (30 4)))
(move l 0 30 (linear -tz (0 0) (10 5) (20 10) (30 0)))
(move s 0 30 (step -rz (0 0) (10 45) (30 90)))
(move late 60 10 (linear -tx (60 0) (70 5)))
(move jump 60 10 (linear -tx (60 2) (70 5)))
"""


def edit_keys(name: str) -> fcurves.ChannelKeys:
    anim = CompiledScene(parse_text(EDIT, "edit.ufo"))
    (slot,) = rig.motion_slots(anim.uses[next(i for i in anim.uses if i.name == name)], name)
    (ck,) = fcurves.slot_keys(slot, fcurves.FrameMap(0.0, 1.0, 1))
    return ck


def test_handles_aligned_where_the_slopes_agree_free_at_kinks() -> None:
    """A spline's keys at uniform spacing and a straight run of linear keys are smooth
    (ALIGNED); a spline knot between unequal intervals (bspline at 10 and 15) and a bend of a
    linear polyline (at 20) are real kinks (FREE); step keys and every end key are ALIGNED."""
    assert edit_keys("u").handle_type == ["ALIGNED"] * 5  # the identity key, then 0 10 20 30
    assert edit_keys("w").handle_type == ["ALIGNED", "ALIGNED", "FREE", "FREE", "ALIGNED"]
    assert edit_keys("l").handle_type == ["ALIGNED", "ALIGNED", "FREE", "ALIGNED"]
    assert edit_keys("s").handle_type == ["ALIGNED"] * 3
    for name in "uwls":
        ck = edit_keys(name)
        assert fcurves.handle_types(ck.co, ck.handle_left, ck.handle_right) == ck.handle_type


def test_no_key_that_changes_nothing() -> None:
    """A motion that starts at the identity needs no identity key before it (constant
    extrapolation holds the first key's value): (60, 0), (61, 0) was one key too many."""
    late = edit_keys("late")
    assert late.co.tolist() == [[61.0, 0.0], [71.0, 5.0]]
    assert late.interpolation == ["LINEAR", "CONSTANT"]
    jump = edit_keys("jump")  # starts at 2: the identity a frame before, then the jump
    assert jump.co.tolist() == [[60.0, 0.0], [61.0, 2.0], [71.0, 5.0]]
    assert jump.interpolation == ["CONSTANT", "LINEAR", "CONSTANT"]
    # the first real key's left handle (nothing reads it) stays clear of the identity key
    assert jump.handle_left[1, 0] >= 60.0 + 2.0 / 3.0 - 1e-12


def _realigned(ck: fcurves.ChannelKeys) -> BezierKeys:
    """The keys after Blender re-aligns every ALIGNED key (each handle turned onto the line of
    the other, keeping its length), as switching a key to ALIGNED in the Graph Editor does."""
    left, right = ck.handle_left.copy(), ck.handle_right.copy()
    for k, kind in enumerate(ck.handle_type):
        if kind != "ALIGNED":
            continue
        a, b = ck.co[k] - ck.handle_left[k], ck.handle_right[k] - ck.co[k]
        right[k] = ck.co[k] + a * (np.linalg.norm(b) / np.linalg.norm(a))
        left[k] = ck.co[k] - b * (np.linalg.norm(a) / np.linalg.norm(b))
    return BezierKeys(ck.co, left, right, tuple(ck.interpolation))


def test_switching_to_aligned_changes_nothing(anim: CompiledScene) -> None:
    """Every key written ALIGNED (end keys included) already has collinear handles, so
    re-aligning them leaves the curve as it is at every sampled time."""
    fmap = fcurves.FrameMap(0.0, 0.1, 1)
    edit = CompiledScene(parse_text(EDIT, "edit.ufo"))
    checked = 0
    for obj in (o for a in (anim, edit) for o in rig.plan(a, "rig").walk()):
        if obj.segment is None or obj.matrix_part:
            continue
        for slot in (s for s in obj.segment.slots if s.animated):
            for ck in fcurves.slot_keys(slot, fmap):
                keys = BezierKeys(ck.co, ck.handle_left, ck.handle_right, tuple(ck.interpolation))
                again = _realigned(ck)
                assert ck.handle_type[0] == ck.handle_type[-1] == "ALIGNED"
                for f in np.linspace(ck.co[0, 0] - 2, ck.co[-1, 0] + 2, 301):
                    assert bezier_eval(again, float(f)) == pytest.approx(
                        bezier_eval(keys, float(f)), abs=1e-9), (slot.label, f)
                checked += 1
    assert checked >= 15
