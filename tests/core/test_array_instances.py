"""Big arrays as instances in the plan (core/plan/array_instances.py, issue 21 item 3), without
Blender: which arrays qualify, and that every copy an instancer holds sits exactly where the
objects' import puts that copy, its face side included (the Blender test,
tests/blender/test_array_instances.py, holds the evaluated scene against ``bump -p``)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bump_blender.core.plan.array_instances import regular
from bump_blender.core.plan.import_plan import FilePlan, prepare
from bump_blender.core.plan.options import ImportOptions

ROOT = Path(__file__).resolve().parents[2]
ARRAYS = ROOT / "tests" / "fixtures" / "instances" / "arrays.ufo"
TRI = "def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;\n"


def fan(contours):
    outline = contours[0]
    return [(0, k, k + 1) for k in range(1, len(outline) - 1)]


def plan_of(path: Path, threshold: int, t0: float = 0.0) -> FilePlan:
    return prepare(path, ImportOptions(array_instances=threshold, time_initial=t0), fan)


def copies_shown(fp: FilePlan) -> dict[tuple[str, int], tuple[np.ndarray, bool]]:
    """(array name, copy k) → (world matrix, reversed mesh) of every copy the plan shows,
    whether an object of its own or a point of an instancer."""
    out = {}
    for plan, info in fp.objects.items():
        if not plan.has_geometry or not plan.copies:
            continue
        inst = plan.path[-1]
        if plan.instances is None:
            out[inst.name, plan.copies[-1]] = (info.world, info.flipped)
            continue
        every = len(plan.instances) == inst.count  # else the even or the odd copies
        ks = range(inst.count) if every else range(plan.copies[-1], inst.count, 2)
        for k, local in zip(ks, plan.instances, strict=True):
            out[inst.name, k] = (info.world @ local, info.flipped)
    return out


@pytest.mark.parametrize("t0", [0.0, 2.5])
def test_instancers_put_every_copy_where_objects_put_it(t0):
    objects, instances = plan_of(ARRAYS, 0, t0), plan_of(ARRAYS, 1, t0)
    assert not any(p.instances is not None for p in objects.objects)
    assert sorted(p.name for p in instances.objects if p.instances is not None) == [
        "mirrored ×4", "plain ×6", "scaled odd ×2", "scaled ×3", "sheared ×5"]
    want, got = copies_shown(objects), copies_shown(instances)
    assert sorted(want) == sorted(got) and len(want) == 20
    for key, (world, flipped) in want.items():
        assert np.allclose(got[key][0], world, rtol=0, atol=1e-12), key
        assert got[key][1] == flipped, key
    # the -sx -1 copies alternate sides; each half is an instancer of its own
    assert {want["scaled", k][1] for k in range(5)} == {True, False}


def test_the_threshold_and_what_qualifies(tmp_path):
    path = tmp_path / "a.ufo"
    path.write_text(TRI + "def lit; l sun 1 0 0 1; i (tri); end;\n"
                    "def nested; i (tri -tx 1); end;\n"
                    "a small (tri) 3 -tx 1;\na big (tri) 4 -tx 1;\n"
                    "a moving (tri) 4 -tx 1;\n(move moving 0 1 (linear -ty (0 0) (1 1)))\n"
                    "a lights (lit) 4 -tx 1;\na nest (nested) 4 -tx 1;\n"
                    "a persp (tri) 4 -M4 1 0 0 0  0 1 0 0  0 0 1 0.1  0 0 0 1;\n")
    fp = plan_of(path, 4)
    assert [p.name for p in fp.objects if p.instances is not None] == ["big ×4"]
    assert [len(p.instances) for p in fp.objects if p.instances is not None] == [4]
    assert not any(p.instances is not None for p in plan_of(path, 0).objects)


NUMBER = st.sampled_from([-2.5, -1.0, -0.5, 0.0, 0.25, 1.0, 3.0])
SCALE = st.sampled_from([-2.0, -1.0, -0.5, 0.5, 1.0, 1.5])
TRANSFORM = st.one_of(
    st.builds("-{}{} {}".format, st.just("t"), st.sampled_from("xyz"), NUMBER),
    st.builds("-r{} {}".format, st.sampled_from("xyz"), st.sampled_from([-90, 30, 45, 120])),
    st.builds("-s{} {}".format, st.sampled_from("xyza"), SCALE),
    st.builds("-m{}".format, st.sampled_from("xyz")),
    st.builds(lambda a, b, c: f"-M4 1 {a} 0 0  0 1 {b} 0  {c} 0 1 0  0.5 -1 0.25 1",
              NUMBER, NUMBER, NUMBER))
TRANSFORMS = st.lists(TRANSFORM, max_size=3).map(" ".join)


@given(base=TRANSFORMS, step=TRANSFORMS.filter(bool), outer=TRANSFORMS,
       count=st.integers(1, 6))
def test_instancers_equal_objects_on_generated_arrays(base, step, outer, count):
    """The differential test: any array of translations, rotations, scales (negative ones
    among them), mirrors and -M4 shears, in a def placed by an instance of its own, puts
    every copy at the same matrix and face side as instances as it does as objects."""
    text = (TRI + f"def rows; a row (tri {base}) {count} {step}; end;\n"
            f"i all (rows {outer});\n")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "row.ufo"
        path.write_text(text)
        objects, instances = plan_of(path, 0), plan_of(path, 1)
    want, got = copies_shown(objects), copies_shown(instances)
    assert sorted(want) == sorted(got) == [("row", k) for k in range(count)]
    if not any(p.instances is not None for p in instances.objects):
        # only an array with a singular instance list or increment stays objects
        assert any(not regular(world) for world, _ in want.values()), text
    for key, (world, flipped) in want.items():
        scale = max(1.0, float(np.abs(world).max()))
        assert np.allclose(got[key][0], world, rtol=0, atol=1e-12 * scale), (key, text)
        if regular(world):  # a copy flattened to a plane has no face side to compare
            assert got[key][1] == flipped, (key, text)


def test_an_array_flattened_by_a_singular_matrix_stays_objects(tmp_path):
    """Found by the differential test: a -M4 whose 3x3 part is singular flattens every copy
    (its face side is rounding: objects said reversed, the instancer not); it stays objects."""
    path = tmp_path / "flat.ufo"
    shear = "-M4 1 -1.0 0 0  0 1 {} 0  -1.0 0 1 0  0.5 -1 0.25 1 -rx -90"
    for b, instanced in (("-1.0", False), ("-0.5", True)):
        path.write_text(TRI + f"def rows; a row (tri {shear.format(b)}) 3 -mx; end;\n"
                        "i all (rows);\n")
        made = any(p.instances is not None for p in plan_of(path, 1).objects)
        assert made == instanced, b


def test_a_bad_threshold_names_the_option():
    with pytest.raises(ValueError, match="array_instances"):
        ImportOptions(array_instances=-1).check((0, 100))
    assert ImportOptions().array_instances == 1000
