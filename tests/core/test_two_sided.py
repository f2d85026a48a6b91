"""Two-sided faces (core/plan/two_sided.py): a face written twice, once each way round, is one
polygon of the imported mesh; ``ug_face`` / ``ug_back_face`` account for every UG face."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from bump_blender.core.plan.import_plan import prepare
from bump_blender.core.plan.options import ImportOptions
from bump_blender.core.plan.slots import TwoSided
from bump_blender.core.plan.two_sided import partners

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def fan(contours):
    n = sum(len(c) for c in contours)
    return [(0, k, k + 1) for k in range(1, n - 1)]


def _mesh(fp, name):
    return next(mp for mp in fp.meshes if mp.name == name)


def test_platonic_box_has_one_polygon_per_two_sided_face():
    """platonic.ufo's box writes each of its 5 faces twice (10 UG faces): 5 polygons, each
    showing one UG face in front and its reverse behind."""
    fp = prepare(EXAMPLES / "platonic.ufo", ImportOptions(), fan)
    box, lid = _mesh(fp, "box").arrays, _mesh(fp, "lid").arrays
    assert box.polygon_count == 5 and lid.polygon_count == 1
    assert box.ug_back_face is not None and (box.ug_back_face >= 0).all()
    assert sorted([*box.ug_face, *box.ug_back_face]) == list(range(10))
    raw = prepare(EXAMPLES / "platonic.ufo", ImportOptions(merge_two_sided=False), fan)
    assert _mesh(raw, "box").arrays.polygon_count == 10
    assert _mesh(raw, "box").arrays.ug_back_face is None


def _scene(tmp_path, faces: str):
    path = tmp_path / "s.ufo"
    path.write_text("c red 1 0 1; c blue 1 240 1;\n"
                    f"def d; v a 0 0 0; v b 1 0 0; v c 0 1 0; v e 1 1 0; {faces} end;\n"
                    "i (d);\n")
    return _mesh(prepare(path, ImportOptions(), fan), "d")


def test_two_colours_make_one_two_sided_slot(tmp_path):
    mp = _scene(tmp_path, "f (a b c) red; f (c b a) blue; f (b e c) red;")
    a = mp.arrays
    assert a.polygon_count == 2
    assert list(a.ug_face) == [0, 2] and list(a.ug_back_face) == [1, -1]
    front = mp.slots[a.face_slots[0]]
    assert isinstance(front, TwoSided) and (front.front.name, front.back.name) == ("red", "blue")
    assert front.name == "red|blue" and mp.slots[a.face_slots[1]].name == "red"
    # the corners keep the first face's winding
    assert list(a.corner_verts[:3]) == [0, 1, 2]


def test_a_face_with_an_inherited_side_gets_a_slot_each_object_links(tmp_path):
    """One face inherits its instance's colour, the other names one: one polygon whose slot
    the objects link to their own two-sided material (the plan lists it in object_slots)."""
    mp = _scene(tmp_path, "f (a b c) red; f (c b a);")
    a = mp.arrays
    assert a.polygon_count == 1 and list(a.ug_back_face) == [1]
    slot = mp.slots[a.face_slots[0]]
    assert isinstance(slot, TwoSided) and slot.front.name == "red" and slot.back is None
    assert mp.object_slots == [a.face_slots[0]] and slot.name == "red|UG default"


def test_a_live_mesh_keeps_a_pair_with_an_inherited_side_as_two_faces(tmp_path):
    """A meval def is rebuilt per frame, where no object links a two-sided slot: such a pair
    stays two polygons there (one colour each side)."""
    path = tmp_path / "m.ufo"
    path.write_text("c red 1 0 1;\ndef d; (meval v a $T$ 0 0; v b 1 0 0; v c 0 1 0;\n"
                    "f (a b c) red; f (c b a);) end;\ni (d);\n")
    fp = prepare(path, ImportOptions(), fan)
    (mp,) = fp.meshes
    assert mp.arrays.polygon_count == 2 and list(mp.arrays.ug_back_face) == [-1, -1]


def test_same_winding_and_third_copies_pair_in_file_order(tmp_path):
    a = _scene(tmp_path, "f (a b c); f (b c a); f (a c b); f (c b a);").arrays
    # 0 and 1 are one way round, 2 and 3 the other: 0 pairs with 2, 1 with 3
    assert list(a.ug_face) == [0, 1] and list(a.ug_back_face) == [2, 3]


def _reference(polys: list[tuple[int, ...]]) -> list[int]:
    """Pairs by brute force: in file order, each face takes the first free later face with
    the same vertices in the reverse cyclic order."""
    def rotations(p):
        return {p[k:] + p[:k] for k in range(len(p))}

    out = [-1] * len(polys)
    for i, p in enumerate(polys):
        if out[i] >= 0:
            continue
        wanted = rotations(tuple(reversed(p)))
        # the k-th face of p's order pairs with the k-th face of the reverse order
        same = [j for j in range(len(polys)) if polys[j] in rotations(p)]
        other = [j for j in range(len(polys)) if polys[j] in wanted]
        rank = same.index(i)
        if rank < len(other):
            out[i], out[other[rank]] = other[rank], i
    return out


POLYGON = st.integers(3, 5).flatmap(
    lambda n: st.permutations(range(6)).map(lambda p: tuple(p[:n])))


@given(st.lists(POLYGON, max_size=12))
def test_partners_match_the_brute_force_pairing(polys):
    """The numpy pairing (one sort per polygon length) equals the brute-force one."""
    corner_verts = np.array([v for p in polys for v in p], dtype=np.int64)
    starts = np.cumsum([0, *(len(p) for p in polys)])[:-1].astype(np.int64)
    assert partners(corner_verts, starts).tolist() == _reference(polys)


def _best_times(fns, repeat: int = 9) -> list[float]:
    """The best time of each function, their runs alternating (a load spike hits both)."""
    import time

    best = [float("inf")] * len(fns)
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - start)
    return best


def test_the_merge_scales_linearly():
    """Four times the faces (half of them two-sided pairs) take about four times as long, not
    sixteen: the scaling test of 1x against 4x of the same shape."""
    from bump_blender.core.plan.mesh_arrays import MeshArrays
    from bump_blender.core.plan.two_sided import merge_two_sided

    def quads(n: int) -> MeshArrays:
        rows = np.arange(n)[:, None] * 4 + np.arange(4)
        corners = np.concatenate([rows.ravel(), rows[: n // 2, ::-1].ravel()])
        count = n + n // 2
        return MeshArrays(np.zeros((4 * n, 3)), corners, np.arange(count) * 4,
                          np.zeros(count, dtype=np.int64), np.arange(count),
                          np.zeros((0, 2), dtype=np.int64))

    small, large = quads(40_000), quads(160_000)
    assert merge_two_sided(large, lambda a, b: None).polygon_count == 160_000
    t_large, t_small = _best_times([lambda: merge_two_sided(large, lambda a, b: None),
                                    lambda: merge_two_sided(small, lambda a, b: None)])
    # linear is 4 (3.6-3.7 measured at load 10), quadratic 16
    assert t_large / t_small < 12, (t_large, t_small)
