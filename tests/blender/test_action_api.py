"""action_api on real Blender (run under bpy 4.5 and 5.2): exact cubic segments with FREE
handles at h/3, CONSTANT and LINEAR keys, extrapolation, slots and channelbags."""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

TOL = 1e-5

# A piecewise cubic Hermite curve on unequal spans, with a kink at t=4 (two slopes there).
T = np.array([1.0, 4.0, 10.0, 12.5])
Y = np.array([0.5, 2.0, -1.0, 1.5])
SLOPE_IN = np.array([0.8, -0.4, 0.3, 1.2])  # dy/dt arriving at each key (left side)
SLOPE_OUT = np.array([0.8, 0.9, 0.3, 1.2])  # dy/dt leaving each key (right side)


def hermite(t: np.ndarray) -> np.ndarray:
    """The analytic curve (CONSTANT outside [T[0], T[-1]])."""
    t = np.clip(np.asarray(t, float), T[0], T[-1])
    i = np.clip(np.searchsorted(T, t, side="right") - 1, 0, len(T) - 2)
    h = T[i + 1] - T[i]
    s = (t - T[i]) / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * Y[i] + h10 * h * SLOPE_OUT[i] + h01 * Y[i + 1] + h11 * h * SLOPE_IN[i + 1]


def hermite_keys(action_api, extrapolation="CONSTANT"):
    """Keys with FREE handles at exactly h/3 from each key, on the key's tangent."""
    h_left = np.r_[T[1] - T[0], np.diff(T)] / 3.0  # outer handles mirror the end spans
    h_right = np.r_[np.diff(T), T[-1] - T[-2]] / 3.0
    co = np.c_[T, Y]
    hl = np.c_[T - h_left, Y - SLOPE_IN * h_left]
    hr = np.c_[T + h_right, Y + SLOPE_OUT * h_right]
    return action_api.Keys(
        co=co, handle_left=hl, handle_right=hr, interpolation="BEZIER", extrapolation=extrapolation
    )


def samples(step: float = 0.01) -> np.ndarray:
    return np.arange(T[0] - 2, T[-1] + 2 + step / 2, step)


def evaluate(fcurve, times) -> np.ndarray:
    return np.array([fcurve.evaluate(float(t)) for t in times])


def new_object(name="Thing"):
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def read_keys(fcurve, attr, width=2):
    buf = np.zeros(len(fcurve.keyframe_points) * width, dtype=np.float32 if width == 2 else int)
    fcurve.keyframe_points.foreach_get(attr, buf)
    return buf.reshape(-1, width) if width == 2 else buf


def test_bezier_free_handles_reproduce_hermite_cubic(action_api):
    obj = new_object()
    action_api.ensure_action(obj, "bump motion")
    fc = action_api.new_fcurve(obj, "location", 1, hermite_keys(action_api), "Object Transforms")
    t = samples()
    err = np.abs(evaluate(fc, t) - hermite(t)).max()
    assert err < TOL, err
    # FREE handles survived update() untouched
    assert set(read_keys(fc, "handle_left_type", 1)) == {0}
    assert set(read_keys(fc, "handle_right_type", 1)) == {0}
    np.testing.assert_allclose(
        read_keys(fc, "handle_left"), hermite_keys(action_api).handle_left, atol=1e-6
    )
    assert fc.group.name == "Object Transforms"


def test_frame_set_drives_object_location(action_api):
    obj = new_object()
    action_api.ensure_action(obj, "bump motion")
    action_api.new_fcurve(obj, "location", 2, hermite_keys(action_api))
    scene = bpy.context.scene
    errs = []
    for frame in range(int(T[0]) - 2, int(T[-1]) + 3):
        for sub in (0.0, 0.25, 0.5, 0.75):
            scene.frame_set(frame, subframe=sub)
            errs.append(abs(obj.location[2] - hermite(frame + sub)))
            assert obj.location[0] == 0.0 and obj.location[1] == 0.0
    assert max(errs) < TOL, max(errs)


def test_linear_extrapolation_follows_outer_handles(action_api):
    obj = new_object()
    action_api.ensure_action(obj, "a")
    fc = action_api.new_fcurve(obj, "location", 0, hermite_keys(action_api, "LINEAR"))
    before = np.array([T[0] - 3, T[0] - 0.5])
    after = np.array([T[-1] + 0.5, T[-1] + 4])
    np.testing.assert_allclose(evaluate(fc, before), Y[0] + SLOPE_IN[0] * (before - T[0]), atol=TOL)
    np.testing.assert_allclose(
        evaluate(fc, after), Y[-1] + SLOPE_OUT[-1] * (after - T[-1]), atol=TOL
    )


def test_constant_keys_step_at_each_key(action_api):
    obj = new_object()
    action_api.ensure_action(obj, "a")
    co = np.c_[[1.0, 5.0, 9.0], [0.0, 3.0, -2.0]]
    fc = action_api.new_fcurve(obj, "location", 0, action_api.Keys(co, interpolation="CONSTANT"))
    t = np.array([-3, 1, 4.999, 5.0, 5.00005, 8.9, 9.0, 20.0])
    expect = np.array([0, 0, 0, 3, 3, 3, -2, -2])
    np.testing.assert_allclose(evaluate(fc, t), expect, atol=TOL)
    scene = bpy.context.scene
    got = []
    for f in (1, 4, 5, 8, 9, 10):
        scene.frame_set(f)
        got.append(obj.location[0])
    np.testing.assert_allclose(got, [0, 0, 3, 3, -2, -2], atol=TOL)


@pytest.mark.parametrize("extrapolation", ["CONSTANT", "LINEAR"])
def test_linear_keys(action_api, extrapolation):
    obj = new_object()
    action_api.ensure_action(obj, "a")
    co = np.c_[[0.0, 2.0, 7.0], [1.0, 5.0, 0.0]]
    keys = action_api.Keys(co, interpolation="LINEAR", extrapolation=extrapolation)
    fc = action_api.new_fcurve(obj, "location", 0, keys)
    t = np.linspace(-3, 10, 131)
    expect = np.interp(t, co[:, 0], co[:, 1])
    if extrapolation == "LINEAR":
        expect = np.where(t < 0, 1 + 2 * t, expect)
        expect = np.where(t > 7, -(t - 7), expect)
    err = np.abs(evaluate(fc, t) - expect).max()
    assert err < TOL, err


def test_per_key_interpolation_governs_the_segment_it_starts(action_api):
    """Key 0 CONSTANT, key 1 LINEAR, key 2 BEZIER (chord handles: straight), as enum ints."""
    obj = new_object()
    action_api.ensure_action(obj, "a")
    co = np.c_[[0.0, 3.0, 6.0, 9.0], [0.0, 3.0, 0.0, 6.0]]
    enum = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items
    ipo = np.array([enum[k].value for k in ("CONSTANT", "LINEAR", "BEZIER", "BEZIER")])
    fc = action_api.new_fcurve(obj, "location", 0, action_api.Keys(co, interpolation=ipo))
    np.testing.assert_allclose(evaluate(fc, [1.5, 4.5, 7.5]), [0.0, 1.5, 3.0], atol=TOL)
    assert [k.interpolation for k in fc.keyframe_points] == [
        "CONSTANT",
        "LINEAR",
        "BEZIER",
        "BEZIER",
    ]


def test_keys_written_exactly(action_api):
    obj = new_object()
    action_api.ensure_action(obj, "a")
    keys = hermite_keys(action_api)
    fc = action_api.new_fcurve(obj, "rotation_euler", 2, keys)
    for attr in ("co", "handle_left", "handle_right"):
        np.testing.assert_allclose(read_keys(fc, attr), getattr(keys, attr), rtol=1e-6)
    assert (fc.data_path, fc.array_index, fc.extrapolation) == ("rotation_euler", 2, "CONSTANT")


def test_ensure_action_slot_and_reuse(action_api):
    obj = new_object()
    action = action_api.ensure_action(obj, "bump motion")
    assert action_api.ensure_action(obj, "ignored") == action
    assert len(bpy.data.actions) == 1
    slot = obj.animation_data.action_slot
    assert slot is not None and slot.target_id_type == "OBJECT"
    assert action_api.fcurves_of(obj) == []
    action_api.new_fcurve(obj, "location", 0, action_api.Keys(np.c_[[1.0, 2.0], [0.0, 1.0]]))
    action_api.new_fcurve(obj, "location", 0, action_api.Keys(np.c_[[1.0, 3.0], [0.0, 1.0]]))
    curves = action_api.fcurves_of(obj)
    assert len(curves) == 1, "new_fcurve replaces an existing curve"
    assert curves[0].keyframe_points[1].co[0] == 3.0
    assert action_api.channelbag_for(obj).fcurves[0] == curves[0]


def test_one_action_shared_by_two_objects_has_a_slot_each(action_api):
    a, b = new_object("A"), new_object("B")
    action = action_api.ensure_action(a, "shared")
    assert action_api.ensure_action(b, "unused", action=action) == action
    assert len(action.slots) == 2
    assert a.animation_data.action_slot != b.animation_data.action_slot
    action_api.new_fcurve(
        a, "location", 0, action_api.Keys(np.c_[[0.0, 10.0], [0.0, 10.0]], interpolation="LINEAR")
    )
    action_api.new_fcurve(
        b, "location", 0, action_api.Keys(np.c_[[0.0, 10.0], [0.0, -10.0]], interpolation="LINEAR")
    )
    assert len(action_api.fcurves_of(a)) == len(action_api.fcurves_of(b)) == 1
    bpy.context.scene.frame_set(5)
    assert abs(a.location[0] - 5.0) < TOL and abs(b.location[0] + 5.0) < TOL


def test_errors(action_api):
    obj = new_object()
    with pytest.raises(ValueError, match="ensure_action"):
        action_api.channelbag_for(obj)
    with pytest.raises(ValueError, match="shape"):
        action_api.Keys(np.zeros((3, 2)), handle_left=np.zeros((2, 2)))
    action_api.ensure_action(obj, "a")
    with pytest.raises(ValueError, match="values for"):
        action_api.new_fcurve(
            obj, "location", 0, action_api.Keys(np.zeros((3, 2)), interpolation=["LINEAR"] * 2)
        )


def bulk_block(action_api):
    """Two curves in one block: the Hermite keys (BEZIER, FREE), then three LINEAR keys."""
    keys = hermite_keys(action_api)
    line = np.c_[[0.0, 5.0, 10.0], [1.0, 2.0, 4.0]]
    left, right = action_api.chord_handles(line)
    co = np.vstack([keys.co, line])
    interp = np.array([2, 2, 2, 0, 1, 1, 0])  # codes into the names below
    free = np.array([True] * 4 + [False, True, False])
    block = action_api.KeyBlock.of(co, np.vstack([keys.handle_left, left]),
                                   np.vstack([keys.handle_right, right]), interp,
                                   ("CONSTANT", "LINEAR", "BEZIER"), free)
    return keys, line, block


def test_new_fcurves_write_a_block_and_make_the_slot(action_api):
    obj, other = new_object("A"), new_object("B")
    action = action_api.share_action([obj, other], "shared")
    assert obj.animation_data.action == other.animation_data.action == action
    assert obj.animation_data.action_slot is None  # the slot comes with the first curve
    keys, _, block = bulk_block(action_api)
    specs = [action_api.CurveSpec("location", 0, "move A (line 1)", (0, 4)),
             action_api.CurveSpec("rotation_euler", 2, None, (4, 7))]
    assert action_api.new_fcurves(obj, specs, block) == 2
    slot = obj.animation_data.action_slot
    assert slot is not None and slot.name_display == "A" and len(action.slots) == 1
    loc, rot = action_api.fcurves_of(obj)
    assert (loc.data_path, loc.array_index, rot.data_path, rot.array_index) == (
        "location", 0, "rotation_euler", 2)
    assert loc.group.name == "move A (line 1)" and rot.group is None
    np.testing.assert_allclose(evaluate(loc, samples()), hermite(samples()), atol=TOL)
    for attr in ("co", "handle_left", "handle_right"):
        np.testing.assert_array_equal(read_keys(loc, attr), getattr(keys, attr).astype(np.float32))
    assert [k.interpolation for k in rot.keyframe_points] == ["LINEAR", "LINEAR", "CONSTANT"]
    assert [k.handle_left_type for k in rot.keyframe_points] == ["ALIGNED", "FREE", "ALIGNED"]
    assert [k.handle_right_type for k in loc.keyframe_points] == ["FREE"] * 4
    assert (loc.extrapolation, rot.extrapolation) == ("CONSTANT", "CONSTANT")
    # a second object of the action: a slot of its own; a curve written again is replaced
    action_api.new_fcurves(other, specs[1:], block)
    action_api.new_fcurves(other, [action_api.CurveSpec("rotation_euler", 2, "g", (4, 6))],
                           block)
    (again,) = action_api.fcurves_of(other)
    assert len(action.slots) == 2 and len(again.keyframe_points) == 2
    assert again.group.name == "g"


def test_share_action_keeps_an_assigned_slot_and_ensure_slot_makes_one(action_api):
    keeps, bare = new_object("K"), new_object("N")
    mine = action_api.ensure_action(keeps, "mine")
    shared = action_api.share_action([keeps, bare], "shared")
    assert keeps.animation_data.action == mine and bare.animation_data.action == shared
    assert action_api.share_action([keeps], "none") is None
    action_api.ensure_slot(bare)  # an object whose motions never act: a slot, no curve
    assert bare.animation_data.action_slot.name_display == "N"
    assert action_api.fcurves_of(bare) == []
