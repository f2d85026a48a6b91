"""Real and fixture files: exact counts, the bulk path against the ordinary path, and round trips.

- ``corpus/real-ug/csb5.macro.ug`` (Soda Hall floor 5, 1994; used unchanged from the shared
  corpus, skipped when absent): 93 colours, 2,783 vertices, 1,685 faces (its own comment says
  so), keyword-named colours and a face named ``end`` (semantics §1).
- ``tests/fixtures/all_statements.ufo``: every statement kind of extended UFO.
- The bulk lexer (runs of plain v/f statements read by regex) must give the same model, and the
  same statement positions, as the ordinary token-by-token path.
- parse → write_block → parse must give the same model.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.engine.frame_writer import write_block, write_frame
from bump_blender.core.ufo import lexer, patterns
from bump_blender.core.ufo import model as m
from bump_blender.core.ufo.parser import parse_file, parse_text

CSB5 = Path(__file__).resolve().parents[1] / "fixtures" / "real-ug" / "csb5.macro.ug"
FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
ALL = FIXTURES / "all_statements.ufo"

# --- a canonical dump of a model -----------------------------------------------------------------
def _nums(xs) -> tuple[float, ...]:
    return tuple(float(x) for x in xs)


def _tforms(ts: list[m.Transform]) -> tuple:
    return tuple((t.op, _nums(t.args)) for t in ts)


def _component(c: m.Component) -> tuple:
    if isinstance(c, m.TransformComponent):
        return ("track", c.style, c.op, tuple((k.time, _nums(k.params)) for k in c.keys))
    return ("ref", c.name, c.start, c.duration, c.repetitions)


def _vertex_positions(st: m.VertexChunk) -> list[int]:
    if st.offsets is not None:
        return st.offsets
    return patterns.bulk_statement_offsets(st.source.text, st.span, "v")


def _face_positions(st: m.FaceChunk) -> list[int]:
    if st.offsets is not None:
        return st.offsets
    return patterns.bulk_statement_offsets(st.source.text, st.span, st.kind)


def dump(block: m.Block, positions: bool = False) -> list[tuple]:
    """One tuple per statement (v and f chunks split into their statements, so that how the
    parser grouped them does not matter): kind, names, numbers, contours, colours, transforms,
    motions and template parts. With ``positions``, each entry ends with (file, line, column).

    Where v, f and w statements stand among the others means nothing (names are resolved per
    scope, after it is read), and the bulk path hands a run of mixed v and f statements over as
    one vertex chunk and one face chunk; so the dump lists the other statements in order, then
    the vertices, faces and wires, each in order."""
    out: list[tuple] = []

    def where(st: m.Node, offset: int | None = None) -> tuple:
        return (st.source.where(st.offset if offset is None else offset),) if positions else ()

    for st in block.statements:
        if isinstance(st, m.VertexChunk):
            assert st.coords.shape == (len(st.names), 3)
            offs = _vertex_positions(st) if positions else [None] * len(st.names)
            assert len(offs) == len(st.names)
            for name, xyz, off in zip(st.names, st.coords.tolist(), offs, strict=True):
                out.append(("v", name, *map(float, xyz), *where(st, off)))
        elif isinstance(st, m.FaceChunk):
            offs = _face_positions(st) if positions else [None] * len(st.names)
            assert len(offs) == len(st.names) == len(st.colors) == len(st.contours)
            for k, (name, color) in enumerate(zip(st.names, st.colors, strict=True)):
                contours = tuple(tuple(c) for c in st.contour_names(k))
                out.append((st.kind, name, contours, color, *where(st, offs[k])))
        elif isinstance(st, m.Color):
            out.append(("c_rgb" if st.rgb else "c", st.name, _nums(st.values), *where(st)))
        elif isinstance(st, m.Light):
            out.append(("l", st.name, _nums(st.values), st.color, *where(st)))
        elif isinstance(st, m.Instance):
            out.append(("a" if st.is_array else "i", st.name, st.def_name, st.color,
                        _tforms(st.transforms), st.count, _tforms(st.increment), *where(st)))
        elif isinstance(st, m.Definition):
            out.append(("def", st.name, tuple(dump(st.block, positions)), *where(st)))
        elif isinstance(st, m.Camera):
            out.append(("cam", st.name, _tforms(st.options), *where(st)))
        elif isinstance(st, m.Escape):
            out.append(("escape", st.text, *where(st)))
        elif isinstance(st, m.Execute):
            out.append(("execute", st.path, *where(st)))
        elif isinstance(st, m.Template):
            parts = tuple(p if isinstance(p, str) else ("$", p.text) for p in st.parts)
            out.append((st.kind, st.text, parts, *where(st)))
        elif isinstance(st, m.MotionDef):
            out.append(("mdef", st.name, st.start, st.duration,
                        tuple(map(_component, st.components)), *where(st)))
        elif isinstance(st, m.Move):
            out.append(("move", st.target, st.start, st.duration,
                        tuple(map(_component, st.components)), *where(st)))
        elif isinstance(st, m.MApply):
            out.append(("mapply", st.target, tuple(map(_component, st.components)),
                        *where(st)))
        else:  # pragma: no cover - a statement kind this dump does not know yet
            raise AssertionError(f"dump() does not know {type(st).__name__}")
    geometry = {"v": 1, "f": 2, "w": 3}
    return sorted(out, key=lambda e: geometry.get(e[0], 0))  # stable: order kept within each


def kinds(entries: list[tuple]) -> set[str]:
    out = set()
    for e in entries:
        out.add(e[0])
        if e[0] == "def":
            out |= kinds(list(e[2]))
    return out


def slow_parse(monkeypatch, parse, *args, **kw):
    """Parse with the bulk path switched off."""
    with monkeypatch.context() as mp:
        mp.setattr(lexer, "_BULK_MIN_STATEMENTS", 10**12)
        return parse(*args, **kw)


def chunk_kinds(scene: m.Scene) -> list[tuple[str, bool]]:
    """(chunk type, is bulk) for each v/f chunk at top level."""
    return [(type(st).__name__, st.offsets is None) for st in scene.block.statements
            if isinstance(st, (m.VertexChunk, m.FaceChunk))]


# --- csb5.macro.ug --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def csb5() -> m.Scene:
    return parse_file(CSB5)


def test_csb5_counts(csb5):
    st = csb5.block.statements
    colors = [s for s in st if isinstance(s, m.Color)]
    vertices = sum(len(s.names) for s in st if isinstance(s, m.VertexChunk))
    faces = sum(len(s.names) for s in st if isinstance(s, m.FaceChunk) and s.kind == "f")
    assert (len(colors), vertices, faces) == (93, 2783, 1685)
    assert all(c.rgb for c in colors)
    assert not any(isinstance(s, m.FaceChunk) and s.kind == "w" for s in st)
    assert not any(isinstance(s, (m.Definition, m.Instance, m.Light, m.Escape)) for s in st)


def test_csb5_uses_the_bulk_path(csb5):
    assert chunk_kinds(csb5) == [("VertexChunk", True), ("FaceChunk", True)]


def test_csb5_colour_b_and_case(csb5):
    colors = {c.name: c for c in csb5.block.walk(m.Color)}
    assert colors["b"].rgb and colors["b"].values == (0.115166, 0.373934, 0.354029)
    assert colors["B"].values == (0.533176, 0.46019, 0.427014)  # case-sensitive: b != B
    first = next(iter(csb5.block.walk(m.Color)))
    assert first.name == "b" and csb5.source.where(first.offset) == (str(CSB5), 49, 1)


def test_csb5_keyword_named_colours(csb5):
    colors = {c.name: c for c in csb5.block.walk(m.Color)}
    for name, line in (("c", 50), ("f", 53), ("i", 56), ("l", 59), ("v", 69), ("w", 70)):
        c = colors[name]
        assert c.values == (0.785308, 0.785308, 0.712322)
        assert csb5.source.where(c.offset)[1:] == (line, 1), name


def test_csb5_face_named_end(csb5):
    (faces,) = csb5.block.walk(m.FaceChunk)
    k = faces.names.index("end")
    assert faces.contour_names(k) == [["zCb", "jdb", "ACb", "BCb"]]
    assert faces.colors[k] == "nb"
    assert faces.names.count("end") == 1
    offs = patterns.bulk_statement_offsets(csb5.source.text, faces.span, "f")
    assert csb5.source.where(offs[k])[1:] == (3540, 1)
    # the first face and vertex, as written
    assert (faces.names[0], faces.contour_names(0), faces.colors[0]) == (
        "sd", [["Ec", "Fc", "ad", "bd"]], "Cc")
    (verts,) = csb5.block.walk(m.VertexChunk)
    assert verts.names[0] == "Ec" and verts.coords[0].tolist() == [2096.0, 2372.0, 990.0]


def test_csb5_resolves_and_flattens(csb5):
    frame = CompiledScene(csb5).frame(0)
    assert frame.face_count() == 1685
    (piece,) = frame.pieces
    geo = piece.scope.faces
    k = geo.names.index("end")
    assert [piece.scope.vertex_names[i] for i in geo.contours(k)[0]] == ["zCb", "jdb", "ACb",
                                                                        "BCb"]


def test_csb5_bulk_and_ordinary_paths_agree(csb5, monkeypatch):
    slow = slow_parse(monkeypatch, parse_file, CSB5)
    assert all(not bulk for _, bulk in chunk_kinds(slow))  # the switch did switch it off
    # the ordinary path joins consecutive faces into one chunk as well (issue 24: memory)
    assert chunk_kinds(slow) == [("VertexChunk", False), ("FaceChunk", False)]
    assert dump(slow.block, positions=True) == dump(csb5.block, positions=True)


def test_csb5_round_trip(csb5):
    text = write_block(csb5.block)
    again = parse_text(text, "rewritten.ug")
    assert dump(again.block) == dump(csb5.block)
    assert len(dump(csb5.block)) == 93 + 2783 + 1685


# --- the every-statement fixture ------------------------------------------------------------------
ALL_KINDS = {"c", "c_rgb", "l", "v", "f", "w", "def", "i", "a", "cam", "escape", "execute",
             "meval", "mexecute", "mdef", "mapply", "move"}


@pytest.fixture(scope="module")
def fixture_scene() -> m.Scene:
    return parse_file(ALL)


def test_fixture_has_every_statement_kind(fixture_scene):
    assert kinds(dump(fixture_scene.block)) == ALL_KINDS


def test_fixture_details(fixture_scene):
    d = dump(fixture_scene.block)
    by_name = {(e[0], e[1]): e for e in d}
    assert by_name["c_rgb", "v"][2] == (1.0, 1.0, 0.0)  # a comment between numbers
    assert by_name["c", "glass"][2] == (0.8, 200.0, 0.5, 0.3)
    assert by_name["l", "tinted"][2:4] == ((0.5, 0.0, 1.0, 0.0, 2.0), "red")
    assert by_name["f", "square"][2:4] == ((("a", "b", "c", "d"), ("h1", "h2", "h3", "h4")),
                                          "red")
    assert by_name["f", "end"][2:4] == ((("c", "d", "a"),), "v")
    assert ("f", None, (("a", "b", "c"),), "f") in d
    assert by_name["w", "edge"][2:4] == ((("a", "b", "c", "d", "a"),), "grey")
    assert ("w", None, (("a", "c"), ("b", "d")), None) in d
    row = by_name["a", "row"]
    assert row[2:4] == ("outer", "grey") and row[5] == 3
    assert row[4] == (("-M4", (1.0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1)),)
    assert row[6] == (("-tx", (2.5,)), ("-mx", ()))
    outer = dict(((e[0], e[1]), e) for e in by_name["def", "outer"][2])
    inner = dict(((e[0], e[1]), e) for e in outer["def", "inner"][2])
    assert inner["v", "s"][2:5] == (0.0, 0.0, 1e-3)
    assert outer["i", None][2:5] == ("inner", None, (("-tz", (1.0,)), ("-rx", (-90.0,))))
    tetra = by_name["def", "tetra"][2]  # include tetra; from the shape library
    assert [e[0] for e in tetra] == ["v"] * 4 + ["f"] * 4
    assert by_name["escape", "(some escape (nested) text { and a comment } kept verbatim)"]
    assert by_name["execute", "generator.sh"]
    wobble = by_name["mdef", "wobble"]
    assert wobble[2:4] == (0.0, 10.0)
    assert wobble[4] == (
        ("ref", "spin", 0.0, 5.0, 2),
        ("track", "cspline", "-tx", ((0.0, (0.0,)), (5.0, (1.0,)), (10.0, (0.0,)))),
        ("track", "step", "-sa", ((0.0, (1.0,)), (5.0, (2.0,)))),
        ("track", "bspline", "-rz", ((0, (0,)), (3, (30,)), (6, (60,)), (10, (90,)))),
        ("ref", "disappear", 4.0, 1.0, None),
    )
    assert by_name["mapply", "one"][2] == (("ref", "wobble", 0.0, 20.0, 3),
                                           ("ref", "disappear", 5.0, 2.0, None),
                                           ("ref", "appear", 6.0, 1.0, None))
    assert by_name["move", "-ep"][2:4] == (0.0, 10.0)
    assert by_name["move", "tet"][2:5] == (None, None, (("ref", "disappear", 50.0, 5.0, None),))
    pulse = by_name["def", "pulse"][2]
    (tpl,) = pulse
    assert tpl[0] == "meval"
    assert [p for p in tpl[2] if isinstance(p, tuple)] == [("$", "T / 10"), ("$", "1 + T")]
    assert "comment" not in tpl[1]  # comments in meval text are blanked


def test_fixture_positions_and_line_marker(fixture_scene):
    """Positions before the `# 100 "marked.ufo"` marker (line 39) are the file's own; after it,
    line 40 is marked.ufo line 100."""
    d = dump(fixture_scene.block, positions=True)
    where = {(e[0], e[1]): e[-1] for e in d}
    name = str(ALL)
    assert where["c", "red"] == (name, 4, 1)
    assert where["c_rgb", "f"] == (name, 7, 1)
    assert where["f", "square"] == (name, 14, 1)
    assert where["v", "c"] == (name, 12, 23)
    assert where["i", "one"] == (name, 29, 1)
    assert where["escape", "(some escape (nested) text { and a comment } kept verbatim)"] == (
        name, 37, 1)
    assert where["def", "pulse"] == ("marked.ufo", 100, 1)
    assert where["mdef", "wobble"] == ("marked.ufo", 111, 1)
    assert where["mapply", "one"] == ("marked.ufo", 117, 1)
    assert where["move", "tet"] == ("marked.ufo", 121, 1)
    pulse = next(s for s in fixture_scene.block.walk(m.Definition) if s.name == "pulse")
    (tpl,) = pulse.block.statements
    exprs = [(p.filename, p.line, p.column) for p in tpl.parts if not isinstance(p, str)]
    assert exprs == [("marked.ufo", 101, 28), ("marked.ufo", 102, 18)]


def test_fixture_round_trip(fixture_scene):
    text = write_block(fixture_scene.block)
    again = parse_text(text, "rewritten.ufo", base_dir=FIXTURES)
    assert dump(again.block) == dump(fixture_scene.block)
    # and the rewritten text is a fixed point
    assert write_block(again.block) == text


def test_fixture_animates(fixture_scene):
    """The fixture is a valid scene, not only valid syntax: it resolves and flattens, its
    motions act, and its flattened frame parses back."""
    anim = CompiledScene(fixture_scene, exec_policy=ExecPolicy.RUN)
    f0 = anim.frame(0, 0)
    assert f0.camera.eye == (0.0, 0.0, 10.0)
    assert anim.frame(10, 1).camera.eye == (0.0, 0.0, 15.0)
    # square, (a b c), end; outer: 1 own + 1 inner each, placed 1 + 3 + 2 times; tetra 4;
    # pulse 1; gen 1
    assert f0.face_count() == 3 + 2 * 6 + 4 + 1 + 1
    assert anim.frame(52, 2).face_count() == 3 + 2 * 6 + 1 + 1  # tet hidden 50..55
    again = parse_text(write_frame(f0), "frame.ufo")
    faces = sum(len(s.names) for s in again.block.walk(m.FaceChunk) if s.kind == "f")
    assert faces == f0.face_count()


def test_dump_sees_differences(fixture_scene):
    """The comparison is not vacuous: one changed digit changes the dump."""
    text = ALL.read_text()
    assert "v h3 3 3 0;" in text and "(10 90))" in text
    for old, new in (("v h3 3 3 0;", "v h3 3 3.5 0;"), ("(10 90))", "(10 91))"),
                     ("$T / 10$", "$T / 11$"), ("-tx 2.5 -mx", "-tx 2.5 -my"),
                     ("(spin 0 5 2)", "(spin 0 5 3)"), ("(h1 h2 h3 h4)", "(h1 h2 h4 h3)")):
        changed = parse_text(text.replace(old, new), str(ALL), base_dir=FIXTURES)
        assert dump(changed.block) != dump(fixture_scene.block), old


# --- bulk vs ordinary on generated text -----------------------------------------------------------
def _mesh_text(n: int, seed: int = 5) -> str:
    """A deterministic mesh written with the variety real files have: tabs, line breaks inside
    statements, signs, exponents, names with : # . -, named and coloured faces, several
    statements on one line."""
    rng = np.random.default_rng(seed)
    out = ["c_rgb red 1 0 0;\nc_rgb f 0 1 0;\n"]
    for k in range(n):
        x, y, z = rng.normal(size=3) * 10.0 ** rng.integers(-3, 4)
        fmt = ("v p{k} {x} {y} {z};\n", "v\tp{k}\t{x:.3e}  {y:+.4f}\n  {z:g} ;\n",
               "v p{k} {x:.0f}. .{k} -{z:.2E};  ")[k % 3]
        out.append(fmt.format(k=k, x=x, y=y, z=abs(z)))
        if k % 37 == 36:
            out.append(f"v p{k}c {{ a comment inside }} 1 2 3;\n")
        if k % 50 == 49:
            out.append("{ a comment between statements }\n")
    names = ["q:1", "q#2", "q.3", "q-4"]
    out.extend(f"v {nm} {i} {i} {i};\n" for i, nm in enumerate(names))
    for k in range(n - 2):
        a, b, c = f"p{k}", f"p{k + 1}", f"p{k + 2}"
        fmt = ("f ({a} {b} {c});\n", "f  F{k}({a}\t{b} {c} ) red ;\n", "f(\n{a} {b}\n{c})f;",
               "f end ( {a} {b} {c} {d} );\n")[k % 4]
        out.append(fmt.format(k=k, a=a, b=b, c=c, d=names[k % 4]))
    return "".join(out)


def test_generated_bulk_and_ordinary_agree(monkeypatch):
    text = _mesh_text(300)
    fast = parse_text(text, "mesh.ufo")
    slow = slow_parse(monkeypatch, parse_text, text, "mesh.ufo")
    assert ("VertexChunk", True) in chunk_kinds(fast) and ("FaceChunk", True) in chunk_kinds(fast)
    assert all(not bulk for _, bulk in chunk_kinds(slow))
    assert dump(fast.block, positions=True) == dump(slow.block, positions=True)
    assert len(dump(fast.block)) == 2 + 300 + 8 + 4 + 298
    a, b = CompiledScene(fast).frame(0), CompiledScene(slow).frame(0)
    assert write_frame(a) == write_frame(b)


def test_generated_round_trip():
    scene = parse_text(_mesh_text(200), "mesh.ufo")
    again = parse_text(write_block(scene.block), "rewritten.ufo")
    assert dump(again.block) == dump(scene.block)


def test_mixed_v_and_f_run_keeps_each_order(monkeypatch):
    """A run mixing v and f statements comes out of the bulk path as one vertex chunk and one
    face chunk: vertices and faces each keep their order (which is all that matters)."""
    text = "".join(f"v p{k} {k} 0 0;\nf (p0 p{k} p{k});\n" for k in range(1, 20))
    fast = parse_text("v p0 0 0 0;\n" + text)
    slow = slow_parse(monkeypatch, parse_text, "v p0 0 0 0;\n" + text)
    assert chunk_kinds(fast) == [("VertexChunk", True), ("FaceChunk", True)]
    assert dump(fast.block, positions=True) == dump(slow.block, positions=True)
    assert CompiledScene(fast).frame(0).face_count() == 19


def test_execute_name_with_a_quote_round_trips():
    scene = parse_text('execute a"b;')
    again = parse_text(write_block(scene.block))
    assert dump(again.block) == dump(scene.block)


class _Kinds(dict):
    """The lexer's table of literal token kinds, for lexing without the parser: any kind."""

    def __missing__(self, key: str) -> str:
        return key


def _time_lex(text: str) -> float:
    """Seconds to lex ``text`` (the bug was in the lexer; the parser after it is linear and
    would only dilute the measure)."""
    import time

    t0 = time.perf_counter()
    for _ in lexer._Scanner(lexer.LexInput(m.Source(text)), _Kinds()).tokens():
        pass
    return time.perf_counter() - t0


@pytest.mark.slow
def test_comments_inside_statements_parse_in_linear_time():
    n = 8000
    # the same statements without comments, kept off the bulk path by a colour every 10 lines
    plain = "".join(f"v a{k} 0 0 0;\n" + ("c x 1;\n" if k % 10 == 9 else "") for k in range(n))
    commented = "".join(f"v a{k} 0 0 {{ z }} 0;\n" for k in range(n))
    reference = _time_lex(plain)
    assert _time_lex(commented) < 3 * reference + 0.1
