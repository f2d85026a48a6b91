"""Exact motion curves that stay editable (issue 13, D): handles ALIGNED wherever the two sides'
slopes agree, FREE only at real kinks, and no key that changes nothing.

A Graph Editor user who moves an ALIGNED key (its co and both handles by one offset) keeps the
curve smooth there, and the curve two keys away does not change.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from test_examples import CASES, EXAMPLES, frames_of  # noqa: E402

TRI = "def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;\ni x (tri);\n"


def all_fcurves():
    for action in bpy.data.actions:
        for layer in action.layers:
            for strip in layer.strips:
                for bag in strip.channelbags:
                    yield from bag.fcurves


def handle_counts() -> Counter:
    """(kind, handle type) -> number of handles, kind "exact" (keyed from the source's keys)
    or "sampled" (per frame, and visibility)."""
    counts: Counter = Counter()
    for fc in all_fcurves():
        group = fc.group.name if fc.group else ""
        kind = "sampled" if "sampled" in group or group == "appear/disappear" else "exact"
        for k in fc.keyframe_points:
            counts[(kind, k.handle_left_type)] += 1
            counts[(kind, k.handle_right_type)] += 1
    return counts


def slopes(k) -> tuple[float, float]:
    """The slopes of a key's left and right handles (frame, value)."""
    (x0, y0), (x, y), (x1, y1) = k.handle_left, k.co, k.handle_right
    return (y - y0) / (x - x0), (y1 - y) / (x1 - x)


def test_free_handles_over_all_examples(extension):
    """Every example imported as its header says: no FREE handle but at a real kink, and the
    count printed (it was 530 on the exact curves and 1752 on the visibility ones, every
    handle, before the handles were chosen)."""
    total: Counter = Counter()
    for name in CASES:
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        t0, dt, n, allow = frames_of(name)
        extension.module("blender.importer").import_ug(
            EXAMPLES / name, time_initial=t0, time_increment=dt, frame_count=n, frame_start=1,
            allow_exec=allow)
        total += handle_counts()
        for fc in all_fcurves():
            for k in fc.keyframe_points:
                assert k.handle_left_type == k.handle_right_type, (name, fc.data_path)
                left, right = slopes(k)
                kink = abs(left - right) > 1e-5 * max(abs(left), abs(right), 1e-3)
                assert kink == (k.handle_left_type == "FREE"), (name, fc.data_path, k.co[:])
    free = {kind: total[(kind, "FREE")] for kind in ("exact", "sampled")}
    aligned = {kind: total[(kind, "ALIGNED")] for kind in ("exact", "sampled")}
    print(f"\nhandles over all examples: exact curves {free['exact']} FREE, {aligned['exact']} "
          f"ALIGNED; visibility and sampled curves {free['sampled']} FREE, "
          f"{aligned['sampled']} ALIGNED")
    assert set(total) <= {(kind, t) for kind in ("exact", "sampled") for t in ("FREE", "ALIGNED")}
    assert free["sampled"] == 0


def import_text(extension, tmp_path: Path, text: str, frames: int):
    path = tmp_path / "edit.ufo"
    path.write_text(text)
    return extension.module("blender.importer").import_ug(path, time_initial=0, time_increment=1,
                                                  frame_count=frames, frame_start=1)


def location_curve(root):
    for obj in [root, *root.children_recursive]:
        anim = obj.animation_data
        if anim is not None and anim.action is not None:
            return next(fc for fc in all_fcurves() if fc.data_path == "location")
    raise AssertionError("no location curve")


def derivatives(fc, frame: float, h: float = 0.01) -> tuple[float, float]:
    """The curve's left and right derivative at ``frame`` (one-sided, second order)."""
    e = fc.evaluate
    left = (3 * e(frame) - 4 * e(frame - h) + e(frame - 2 * h)) / (2 * h)
    right = (-3 * e(frame) + 4 * e(frame + h) - e(frame + 2 * h)) / (2 * h)
    return left, right


def assert_smooth(fc, frame: float) -> None:
    left, right = derivatives(fc, frame)
    assert abs(left - right) <= 1e-3 * max(1.0, abs(left)), (frame, left, right)


def test_moving_an_aligned_key_keeps_the_curve_smooth(extension, tmp_path):
    """A cspline at uniform spacing: keys at frames 1, 11, 21, 31, 41, all ALIGNED. Moving the
    middle one as the Graph Editor does (the key and both handles by one offset) keeps the
    curve smooth at the key, and Blender's update (which re-aligns ALIGNED handles) keeps it
    so; outside the two segments next to it (two keys away and further) nothing changes."""
    root = import_text(extension, tmp_path, TRI + "(move x 0 40 (cspline -tx (0 0) (10 5) "
                       "(20 -3) (30 4) (40 1)))\n", 41)
    fc = location_curve(root)
    keys = fc.keyframe_points
    assert [k.co[0] for k in keys] == [1, 11, 21, 31, 41]
    assert {k.handle_left_type for k in keys} == {k.handle_right_type for k in keys} == {"ALIGNED"}
    far = [f for f in np.arange(0.0, 45.0, 0.25) if not 11 < f < 31]
    before = [fc.evaluate(f) for f in far]
    key = keys[2]
    assert_smooth(fc, 21.0)
    offset = np.array([2.0, 1.5])
    for attr in ("co", "handle_left", "handle_right"):
        getattr(key, attr)[:] = np.array(getattr(key, attr)) + offset
    fc.update()
    assert key.co[:] == pytest.approx([23.0, -1.5])
    assert {k.handle_left_type for k in keys} == {k.handle_right_type for k in keys} == {"ALIGNED"}
    left, right = slopes(key)
    assert left == pytest.approx(right, rel=1e-5)
    assert_smooth(fc, 23.0)
    assert [fc.evaluate(f) for f in far] == pytest.approx(before, abs=1e-6)


def test_sampled_curves_are_free_only_at_bends(extension, tmp_path):
    """Per-frame samples (an animated -M3, a camera circling, report Appendix C §8) are LINEAR
    keys with their handles on the chords: ALIGNED where the polyline runs straight on (the
    matrix's scale, the ends), FREE only where it bends (the eye's circle)."""
    import_text(extension, tmp_path, TRI + "cam -ep 0 0 10 -vc 0 0 0 -va 60;\n"
                "(move x 0 10 (linear -M3 (0 1 0 0 0 1 0 0 0 1) (10 3 0 0 0 1 0 0 0 1)))\n"
                "(move -ep 0 10 (step -tx (0 20)) (linear -ry (0 0) (10 360)))\n"
                "(move -va 0 10 (linear -sa (0 90) (10 30)))\n", 11)
    kinds: Counter = Counter()
    for fc in all_fcurves():
        assert "sampled" in (fc.group.name if fc.group else ""), fc.data_path
        for k in fc.keyframe_points:
            assert k.handle_left_type == k.handle_right_type
            left, right = slopes(k)
            kink = abs(left - right) > 1e-5 * max(abs(left), abs(right), 1e-3)
            assert kink == (k.handle_left_type == "FREE"), (fc.data_path, fc.array_index, k.co[:])
            kinds[(fc.data_path, k.handle_left_type)] += 1
    print(f"\nsampled handles: {dict(sorted(kinds.items()))}")
    assert kinds[("scale", "ALIGNED")] >= 3 * 11 and not kinds[("scale", "FREE")]  # straight
    assert kinds[("location", "FREE")] > 0 and kinds[("rotation_quaternion", "FREE")] > 0
