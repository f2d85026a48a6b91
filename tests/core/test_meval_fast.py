"""The meval fast path (core/engine/meval_fast.py: fields that are whole vertex coordinates,
evaluated together by core/engine/vector_expr.py) against the ordinary path (render the text,
parse it, resolve the def): the same coordinates bit for bit, the same scope otherwise, and the
same error, at every time."""

from __future__ import annotations

import math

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


@FAST
@given(st.lists(EXPRS, min_size=1, max_size=20), st.floats(-1e6, 1e6))
def test_vectorised_values_are_the_closures(texts, T):
    exprs = [compile_expr(t) for t in texts]
    fs = vector_expr.FieldSet(exprs)
    try:
        want = [float(e(T)) for e in exprs]
    except UfoError as e:
        with pytest.raises(UfoError) as got:
            fs.values(T)
        assert str(got.value) == str(e)
        return
    got = fs.values(T)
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
