"""The meval fast path (core/engine/meval_fast.py: fields that are whole vertex coordinates,
evaluated together by core/engine/vector_expr.py) against the ordinary path (render the text,
parse it, resolve the def): the same coordinates bit for bit, the same scope otherwise, and the
same error, at every time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz import FAST

from bump_blender.core.engine import meval_fast, vector_expr
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo.expr import compile_expr
from bump_blender.core.ufo.parser import parse_text

TIMES = (0.0, 0.25, 1.0, -3.5, 7.0, 1e300)


def outcome(text: str, fast: bool, times=TIMES):
    saved = meval_fast.FAST_MEVAL
    meval_fast.FAST_MEVAL = fast
    try:
        anim = CompiledScene(parse_text(text, "m.ufo", search_path=[]))
        d = anim.root.defs["d"]
        sc = anim.def_scope(d)
        out = []
        for T in times:
            try:
                live = anim.scope_at(sc, d, T)
                out.append(("ok", live.coords.tobytes(), live.vertex_names,
                            live.faces.loops.tolist(), live.faces.colors))
            except UfoError as e:
                out.append(("error", str(e)))
        return out, anim._fast.get(d) is not None
    except UfoError as e:
        return [("error", str(e))], False
    finally:
        meval_fast.FAST_MEVAL = saved


def scene(fields: list[str], where: list[int]) -> str:
    coords = [["0", "1", "2"], ["3", "4", "5"], ["6", "7", "8"], ["9", "10", "11"]]
    for e, k in zip(fields, where, strict=False):
        coords[k // 3 % 4][k % 3] = f"${e}$"
    verts = "".join(f"    v a{j} {' '.join(c)};\n" for j, c in enumerate(coords))
    return (f"c red 1;\ndef d;\n  (meval\n{verts}    f (a0 a1 a2) red;\n    f (a1 a2 a3);\n  )\n"
            "end;\ni (d);\n")


ATOMS = st.sampled_from(["T", "1", "2", "0", "3.5", ".5", "pi", "1e308", "-2", "7", "1e-300"])
FUNCS1 = st.sampled_from(["sin", "cos", "tan", "sqrt", "log", "exp", "abs", "floor", "ceil",
                          "asin", "atan"])
FUNCS2 = st.sampled_from(["pow", "atan2", "min", "max"])
OPS = st.sampled_from(["+", "-", "*", "/", "%", "<", "==", "&&"])
EXPRS = st.recursive(
    ATOMS,
    lambda inner: st.one_of(
        st.tuples(inner, OPS, inner).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(FUNCS1, inner).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(FUNCS2, inner, inner).map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        inner.map(lambda e: f"-{e}"),
        st.tuples(inner, inner, inner).map(lambda t: f"({t[0]} ? {t[1]} : {t[2]})"),
    ),
    max_leaves=6,
)


@FAST
@given(st.lists(EXPRS, min_size=1, max_size=8),
       st.lists(st.integers(0, 11), min_size=8, max_size=8, unique=True))
def test_fast_and_ordinary_paths_agree(fields, where):
    text = scene(fields, where)
    assert outcome(text, True)[0] == outcome(text, False)[0]


def test_the_grid_takes_the_fast_path():
    fields = [f"sin(0.3*{i} + 6.283*T) * cos(0.2*{j})" for i in range(3) for j in range(3)]
    text = scene([*fields, "T / 2", "3"], list(range(11)))
    fast, taken = outcome(text, True)
    assert taken and fast == outcome(text, False)[0]
    assert len({r[1] for r in fast}) == len(TIMES)  # the coordinates do move


@pytest.mark.parametrize("fields", [
    ["1 / (T - 1)"], ["sqrt(T - 0.5)"], ["log(T)"], ["exp(T * 1000)"], ["1e308 * (T + 2)"],
    ["T", "2 / (T - 7)", "1 % 0"], ["(T > 0.5) ? 1 / 0 : 2"], ["9223372036854775807 + (T > 9)"],
])
def test_errors_are_the_ordinary_ones(fields):
    text = scene(fields, list(range(len(fields))))
    fast, taken = outcome(text, True)
    assert taken
    assert fast == outcome(text, False)[0]
    assert any(r[0] == "error" for r in fast)


@pytest.mark.parametrize("text", [
    scene(["T"], [0]).replace("c red 1;", "c red 1;\n").replace("f (a1 a2 a3);", "c q $T$;"),
    scene(["T"], [0]).replace("$T$", "1$T$"),
    scene(["T"], [0]).replace("$T$", "-$T$"),
    scene(["T"], [0]).replace("f (a1 a2 a3);", "i (red -tx $T$);"),
    scene(["T"], [0]).replace("v a3 9 10 11;", "v a$2$ 9 10 11;"),
])
def test_fields_that_are_not_coordinates_take_the_ordinary_path(text):
    fast, taken = outcome(text, True)
    assert not taken
    assert fast == outcome(text, False)[0]


def values_and_closures(exprs, T):
    """The FieldSet's values of ``exprs`` at T and the closures' (a list), or None when the
    closures raise: then the FieldSet raises the same message."""
    fs = vector_expr.FieldSet(exprs)
    try:
        want = [float(e(T)) for e in exprs]
    except UfoError as e:
        with pytest.raises(UfoError) as got:
            fs.values(T)
        assert str(got.value) == str(e)
        return None
    return fs.values(T), want


@FAST
@given(st.lists(EXPRS, min_size=1, max_size=20), st.floats(-1e6, 1e6))
def test_vectorised_values_are_the_closures(texts, T):
    exprs = [compile_expr(t) for t in texts]
    values = values_and_closures(exprs, T)
    if values is not None:
        got, want = values
        assert [math.copysign(1, v) for v in got] == [math.copysign(1, v) for v in want]
        assert got.tolist() == want


def fan(contours):
    """A tessellator for the tests: a fan over the outline's corners (holes ignored)."""
    n = len(contours[0])
    return [(0, k, k + 1) for k in range(1, n - 1)]


@pytest.mark.parametrize("holes", [False, True])
def test_contents_are_the_same_with_and_without_the_topology_cache(holes):
    from bump_blender.core.plan import def_contents

    hole = "v h1 0.1 0.1 0; v h2 0.2 0.1 0; v h3 0.1 0.2 0;" if holes else ""
    face = "f (a0 a1 a2 a3) (h1 h2 h3);" if holes else "f (a0 a1 a2) red;\n    f (a1 a2 a3);"
    text = (f"c red 1;\ndef d;\n  (meval\n    v a0 $T$ 0 0; v a1 1 $2*T$ 0; v a2 0 1 $sin(T)$;\n"
            f"    v a3 1 1 1; {hole}\n    {face}\n  )\nend;\ni (d -mx);\n")
    results = {}
    for use in (True, False):
        def_contents.USE_CACHE = use
        try:
            anim = CompiledScene(parse_text(text, "m.ufo"))
            d = anim.root.defs["d"]
            out = []
            for T in (0.0, 0.5, 0.5, 1.0, 0.0, 2.5):
                for flip in (False, True):
                    arrays, colors = def_contents.contents_at(anim, d, T, flip, fan)
                    out.append(([getattr(arrays, f).tolist() for f in (
                        "coords", "corner_verts", "face_starts", "face_slots", "ug_face",
                        "edges")], arrays.skipped,
                        [c and (c.name, c.values) for c in colors]))
            results[use] = out
        finally:
            def_contents.USE_CACHE = True
    assert results[True] == results[False]
    assert results[True][0] != results[True][2]  # the def does move


PIECES = """c red 1;
c ink 0.6 270 0.5;
def tentacle; v p 0 0 0; v q 2 0 0.2; v r 2 0 -0.2; f (p q r) red; f (p r q); w (p q); end;
def d;
  (meval
    i (tentacle -rx 30);
    i (tentacle ink -my -tz 2);
    v a $T$ 0 0; v b 1 $-T$ 0; v c 0 1 0; v unused 5 5 5; f (a b c) ink; f (c b a);
  )
end;
i (d -mx);
"""


NOTHING_SHOWN = "def d;\n  (meval\n    v a $T$ 0 0;\n  )\nend;\ni (d);\n"
WIRES_ONLY = "def d;\n  (meval\n    v a $T$ 0 0; v b 1 $T$ 0; w (a b);\n  )\nend;\ni (d -sx -1);\n"


@pytest.mark.parametrize("text", [PIECES, NOTHING_SHOWN, WIRES_ONLY],
                         ids=["pieces", "nothing shown", "wires only"])
def test_contents_of_several_pieces_are_the_same_with_and_without_the_cache(text):
    """A fast meval def that also instances a static def (three pieces, their own colours,
    an inherited one, a mirror, wires, a vertex no face uses), one that shows nothing, one of
    wires only: the kept mesh with the new coordinates is the mesh made again."""
    from bump_blender.core.plan import def_contents

    results = {}
    for use in (True, False):
        def_contents.USE_CACHE = use
        try:
            anim = CompiledScene(parse_text(text, "m.ufo"))
            d = anim.root.defs["d"]
            out = []
            for T in (0.0, 0.5, 0.5, -0.0, 1.0, 0.0):
                for flip in (False, True):
                    arrays, colors = def_contents.contents_at(anim, d, T, flip, fan)
                    out.append(([getattr(arrays, f).tobytes() for f in (
                        "coords", "corner_verts", "face_starts", "face_slots", "ug_face",
                        "edges")], [c and c.name for c in colors]))
            results[use] = out
            taken = anim._fast.get(d) is not None
        finally:
            def_contents.USE_CACHE = True
    assert taken  # (the fast path: the same face arrays from frame to frame)
    assert results[True] == results[False]
    assert text == NOTHING_SHOWN or results[True][0] != results[True][2]


FINITE = st.floats(allow_nan=False, allow_infinity=False)
ODD = st.sampled_from([0.0, -0.0, 5e-324, -5e-324, 1e308, -1e308, math.inf, -math.inf,
                       math.nan, 1.0, -2.5])


@FAST
@given(st.lists(st.tuples(st.one_of(FINITE, ODD), st.one_of(FINITE, ODD),
                          st.one_of(FINITE, ODD)), min_size=1, max_size=30),
       st.lists(st.sampled_from([0.0, -0.0]), min_size=9, max_size=9),
       st.sampled_from([None, (0, 3, 0.5), (3, 3, 2.0), (1, 1, -1.0), (3, 0, 1e-9)]))
def test_world_coordinates_skip_only_the_identity_exactly(points, zeros, change):
    """def_contents.world_coords is transforms.apply bit for bit: for the identity with any
    signed zeros off the diagonal and in the translation, and for matrices that are not it."""
    import numpy as np

    from bump_blender.core.engine.transforms import apply
    from bump_blender.core.plan.def_contents import world_coords

    m = np.eye(4)
    spots = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1), (0, 3), (1, 3), (2, 3)]
    for (i, j), z in zip(spots, zeros, strict=True):
        m[i, j] = z
    if change is not None:
        m[change[0], change[1]] = change[2]
    coords = np.array(points, dtype=np.float64)
    with np.errstate(all="ignore"):
        assert world_coords(m, coords).tobytes() == apply(m, coords).tobytes()


SHARED = st.sampled_from([
    "sin(0.3*{i} + 6.283*T) * cos(0.2*{j})", "sin({i}*T) + {j}", "sqrt(1 + sin({i}*T)*sin({j}))",
    "atan2({i}, T + {j})", "pow(T, {i}) - {j}", "log({i} - T) * {j}", "sin(0.0*T + {i}) * {j}",
    "sin(-0.0*T) * {j}", "sin(0.0*T) * {j}", "exp(sin({i} + T) * 700 * {j})", "cos(T)",
])


@FAST
@given(st.lists(st.tuples(SHARED, st.integers(-3, 3), st.integers(-2, 2)), min_size=1,
                max_size=60),
       st.sampled_from([0.0, -0.0, 0.5, 1.0, 2.0, 3.0, -7.25, 1e-300, 1e300]))
def test_math_once_per_distinct_argument_is_the_closures(fields, T):
    """Fields sharing their arguments' constants (a grid's wave) call each math function once
    per distinct argument (-0.0 and 0.0 apart): the values and the first error are the
    closures'."""
    exprs = [compile_expr(f.format(i=i, j=j)) for f, i, j in fields]
    values = values_and_closures(exprs, T)
    if values is not None:
        got, want = values
        assert got.tobytes() == np.array(want, dtype=np.float64).tobytes()


@pytest.mark.parametrize("texts", [["sin(min(T, T))"], ["cos(max(T, 1)) * 2", "T"],
                                   ["sqrt(abs(-T))", "atan2(min(T, 2), max(T, T))"],
                                   ["pow(-min(T, T), 0.5)"]])
@pytest.mark.parametrize("T", [0.0, 0.5, -2.0])
def test_functions_of_numbers_only(texts, T):
    """A call whose arguments are all numbers at T (min and max of numbers give 0-d arrays)."""
    exprs = [compile_expr(t) for t in texts]
    values = values_and_closures(exprs, T)
    if values is not None:
        got, want = values
        assert got.tobytes() == np.array(want, dtype=np.float64).tobytes()


def test_a_grid_calls_sin_once_per_column(monkeypatch):
    """(What makes the bench's wave cheap: 100 sin calls a frame for 10,000 vertices.)"""
    calls = []
    monkeypatch.setitem(vector_expr._MATH, "sin", lambda x: calls.append(x) or math.sin(x))
    exprs = [compile_expr(f"sin(0.3*{i} + 6.283*T) * cos(0.2*{j})")
             for j in range(20) for i in range(30)]
    fs = vector_expr.FieldSet(exprs)
    assert fs.values(0.25).tolist() == [float(e(0.25)) for e in exprs]
    assert len(calls) == 30
