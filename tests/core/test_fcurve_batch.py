"""The batched F-curve keys of a file (core/plan/fcurve_batch.py, engine/styles_packed.py) equal
the per-slot reference (core/plan/fcurves.slot_keys, engine/styles) bit for bit: every number's
bytes, every interpolation and handle type, the same curves in the same order, and the same error
where the reference raises one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bump_blender.core.engine import styles, styles_packed
from bump_blender.core.engine.motion import Track
from bump_blender.core.plan import fcurves
from bump_blender.core.plan.fcurve_batch import file_keys
from bump_blender.core.plan.object_plan import Slot, Timing

OPS = {"-tx": 1, "-ty": 1, "-tz": 1, "-ta": 3, "-sx": 1, "-sa": 1, "-rx": 1, "-rz": 1,
       "-ra": 1, "-ra3": 3, "-rv": 4, "-mx": 0, "-ma": 0}
IDENTITY = {"s": 1.0, "t": 0.0, "r": 0.0}

coord = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def tracks(draw):
    name = draw(st.sampled_from(sorted(OPS)))
    op, k = name[:3], OPS[name]
    n = draw(st.integers(1, 7))
    gaps = draw(st.lists(st.one_of(st.just(0.0), st.floats(0.05, 5.0)), min_size=n - 1,
                         max_size=n - 1))
    times = draw(coord) + np.concatenate([[0.0], np.cumsum(gaps)])
    values = np.array(draw(st.lists(st.lists(st.floats(-1000.0, 1000.0), min_size=k,
                                             max_size=k), min_size=n, max_size=n)),
                      dtype=float).reshape(n, k)
    if k and draw(st.booleans()):  # a track that starts at the identity: no key for it
        values[0] = IDENTITY.get(op[1], 0.0)
    return Track(op, draw(st.sampled_from(styles.STYLES)), times, values, None)


@st.composite
def timings(draw):
    if draw(st.booleans()):
        return Timing()
    t_on = draw(st.one_of(st.just(-math.inf), coord))
    b = draw(st.one_of(st.just(0.0), st.just(1.0), st.floats(0.01, 20.0)))
    hi = draw(st.one_of(st.just(math.inf), coord))
    return Timing(t_on, draw(coord), b, hi)


@st.composite
def slots(draw):
    tr = draw(tracks())
    return Slot(tr.op, track=tr, timing=draw(timings()), label=f"move x {tr.style} {tr.op}")


framemaps = st.builds(fcurves.FrameMap, st.floats(-10.0, 10.0), st.floats(0.01, 3.0),
                      st.integers(-5, 100))


def _outcome(make):
    try:
        return make(), None
    except ValueError as e:
        return None, str(e)


def _bytes(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


def assert_same_keys(got: fcurves.ChannelKeys, want: fcurves.ChannelKeys) -> None:
    assert (got.data_path, got.index, got.group) == (want.data_path, want.index, want.group)
    assert got.interpolation == want.interpolation
    assert got.handle_type == want.handle_type
    for name in ("co", "handle_left", "handle_right", "source_keys"):
        assert _bytes(getattr(got, name)) == _bytes(getattr(want, name)), name


def check_file(slot_list: list[Slot], fmap: fcurves.FrameMap) -> None:
    want, want_err = _outcome(lambda: [ck for s in slot_list for ck in fcurves.slot_keys(s, fmap)])
    keys, got_err = _outcome(lambda: file_keys(slot_list, fmap))
    assert got_err == want_err
    if want is None:
        return
    assert keys is not None and len(keys.curves) == len(want)
    for c, ck in enumerate(want):
        assert_same_keys(keys.channel_keys(c), ck)


@settings(max_examples=400, deadline=None)
@given(st.lists(slots(), min_size=1, max_size=6), framemaps)
def test_file_keys_equal_slot_keys(slot_list, fmap):
    check_file(slot_list, fmap)


@pytest.mark.parametrize("seed", range(4))
def test_a_large_file_of_splines_equals_slot_keys(seed):
    """Hundreds of tracks in one pass, one- and many-segment curves of every style mixed (a
    one-segment spline goes through numpy's matrix-vector path in the reference)."""
    rng = np.random.default_rng(seed)
    slot_list = []
    for k in range(300):
        n = int(rng.integers(1, 12))
        times = np.cumsum(rng.uniform(0.0, 3.0, n)) * (rng.random() < 0.9)
        tr = Track("-ta", styles.STYLES[k % 4], times, rng.normal(size=(n, 3)) * 100, None)
        timing = Timing(float(rng.uniform(-5, 5)), float(rng.normal()), float(rng.uniform(0, 3)),
                        float(rng.uniform(0, 30)) if rng.random() < 0.5 else math.inf)
        slot_list.append(Slot("-ta", track=tr, timing=timing, label=f"s{k}"))
    check_file(slot_list, fcurves.FrameMap(0.0, 0.04, 1))


def test_no_slots_no_curves():
    keys = file_keys([], fcurves.FrameMap())
    assert keys.curves == [] and keys.co.shape == (0, 2) and list(keys.start) == [0]


@settings(max_examples=300, deadline=None)
@given(st.lists(tracks(), min_size=1, max_size=5), st.lists(coord, min_size=1, max_size=8))
def test_evaluate_packed_equals_evaluate_many(track_list, xs):
    """Every component at every time, before its first key (NaN) included."""
    ones = [(tr.style, tr.times, tr.values[:, 0]) for tr in track_list if tr.values.shape[1]]
    if not ones:
        return
    pack = styles_packed.pack_components([o[0] for o in ones], [o[1].size for o in ones],
                                         np.concatenate([o[1] for o in ones]),
                                         np.concatenate([o[2] for o in ones]))
    comp = np.repeat(np.arange(len(ones)), len(xs))
    x = np.tile(np.array(xs), len(ones))
    got = styles_packed.evaluate_packed(pack, comp, x)
    want = np.concatenate([styles.evaluate_many(s, t, v[:, None], np.array(xs))[1][:, 0]
                           for s, t, v in ones])
    assert _bytes(got) == _bytes(want)


def test_a_slot_listed_twice_gives_its_curves_twice():
    """Array steps share their slots: each place in the list has curves of its own."""
    tr = Track("-ta", "linear", np.array([0.0, 1.0]), np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]),
               None)
    slot = Slot("-ta", track=tr, label="move a")
    keys = file_keys([slot, slot], fcurves.FrameMap())
    assert [c.source for c in keys.curves] == [0, 0, 0, 1, 1, 1]
    assert [c.slot for c in keys.curves] == [slot] * 6
    check_file([slot, slot], fcurves.FrameMap())
