"""The UG filters ``ugtrunc`` and ``ugstar`` and the ``mkrobot`` generator (issue 7, item 2).

Every expected count is worked out by hand from the solids of the shape library (V, E, F):
cube (8, 12, 6), tetra (4, 6, 4), octa (6, 12, 8), icos (12, 30, 20), dodeca (20, 30, 12).

* Truncating at 0 < t < 1 (the report's scale, semantics §20: each cut t/2 of the way along its
  edge) gives 2 new vertices per edge and one new face per vertex: V' = 2E, F' = F + V. At t = 1
  the two points of an edge are its midpoint: V' = E.
* ugstar adds one apex per face, and each face of n sides becomes n triangles: V' = V + F,
  F' = sum of the face sizes = 2E.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.engine.scope import declare, resolve
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo.files import SHAPES_DIR
from bump_blender.core.ufo.parser import parse_file, parse_text
from bump_blender.filters import mkrobot, ugstar, ugtrunc
from bump_blender.filters.polyhedra import (
    Polyhedron,
    PolyhedronError,
    from_faces,
    newell_normal,
    planarity,
    read_ufo,
    stellate,
    truncate,
    write_ufo,
)

ROOT = Path(__file__).resolve().parents[2]
SHAPES = ("cube", "tetra", "octa", "icos", "dodeca")
VEF = {"cube": (8, 12, 6), "tetra": (4, 6, 4), "octa": (6, 12, 8), "icos": (12, 30, 20),
       "dodeca": (20, 30, 12)}

# (shape, amount) -> (vertices, faces), by hand (module docstring)
TRUNCATED = {
    ("cube", 0.5): (24, 14),  # 8 triangles + 6 octagons
    ("cube", 1): (12, 14),  # cuboctahedron
    ("tetra", 0.5): (12, 8),  # truncated tetrahedron
    ("tetra", 1): (6, 8),  # octahedron
    ("octa", 0.5): (24, 14),  # truncated octahedron
    ("octa", 1): (12, 14),  # cuboctahedron
    ("icos", 0.5): (60, 32),  # truncated icosahedron
    ("icos", 1): (30, 32),  # icosidodecahedron
    ("dodeca", 0.5): (60, 32),  # truncated dodecahedron
    ("dodeca", 1): (30, 32),  # icosidodecahedron
}
# face sizes (sides -> how many), by hand
TRUNCATED_FACES = {
    ("cube", 0.5): {3: 8, 8: 6},
    ("cube", 1): {3: 8, 4: 6},
    ("tetra", 0.5): {3: 4, 6: 4},
    ("tetra", 1): {3: 8},
    ("octa", 0.5): {4: 6, 6: 8},
    ("octa", 1): {3: 8, 4: 6},
    ("icos", 0.5): {5: 12, 6: 20},
    ("icos", 1): {3: 20, 5: 12},
    ("dodeca", 0.5): {3: 20, 10: 12},
    ("dodeca", 1): {3: 20, 5: 12},
}
STARRED = {"cube": (14, 24), "tetra": (8, 12), "octa": (14, 24), "icos": (32, 60),
           "dodeca": (32, 60)}


def shape_text(name: str) -> str:
    return (SHAPES_DIR / f"{name}.ug").read_text()


def shape(name: str) -> Polyhedron:
    return read_ufo(shape_text(name), f"{name}.ug")


def assert_sound(p: Polyhedron, *, convex_centre: bool = True) -> None:
    """Closed (Euler 2, each edge in two faces), every face planar and facing outward."""
    assert p.euler_characteristic == 2
    directed = Counter((a, b) for f in p.faces for a, b in zip(f, (*f[1:], f[0]), strict=True))
    assert all(n == 1 for n in directed.values())
    assert all((b, a) in directed for a, b in directed)  # every edge once each way
    centre = p.vertices.mean(axis=0)
    for f in p.faces:
        pts = p.vertices[list(f)]
        assert len(set(f)) == len(f) >= 3
        assert planarity(pts) <= 1e-9, f
        if convex_centre:
            assert newell_normal(pts) @ (pts.mean(axis=0) - centre) > 0, f


def reparse(text: str) -> Polyhedron:
    """The text through the core parser and resolver (it must be valid UFO), then read back."""
    scene = parse_text(text, "out.ug")
    sc = resolve(declare(scene.block, None))
    assert sc.faces is not None and sc.faces.face_count > 0
    return read_ufo(text, "out.ug")


def assert_same(p: Polyhedron, q: Polyhedron) -> None:
    assert np.array_equal(p.vertices, q.vertices)
    assert p.faces == q.faces
    assert p.colors == q.colors
    assert p.color_defs == q.color_defs


def edge_lengths(p: Polyhedron) -> np.ndarray:
    return np.array([np.linalg.norm(p.vertices[a] - p.vertices[b]) for a, b in p.edges])


# --- the shape library itself ---------------------------------------------------------------
@pytest.mark.parametrize("name", SHAPES)
def test_shape_library_reads_as_sound_solids(name):
    p = shape(name)
    v, e, f = VEF[name]
    assert (len(p.vertices), len(p.edges), len(p.faces)) == (v, e, f)
    assert_sound(p)
    # read as written: no face was turned round
    sc = resolve(declare(parse_text(shape_text(name)).block, None))
    assert [tuple(int(i) for i in sc.faces.contours(k)[0]) for k in range(f)] == list(p.faces)


# --- ugtrunc --------------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "amount"), sorted(TRUNCATED))
def test_truncate_counts_and_soundness(name, amount):
    q = truncate(shape(name), amount)
    assert (len(q.vertices), len(q.faces)) == TRUNCATED[(name, amount)]
    # the formulas of the module docstring agree with the table
    v, e, f = VEF[name]
    assert len(q.vertices) == (e if amount == 1 else 2 * e) and len(q.faces) == f + v
    assert dict(Counter(len(f) for f in q.faces)) == TRUNCATED_FACES[(name, amount)]
    assert_sound(q)


@pytest.mark.parametrize("name", SHAPES)
def test_truncate_one_is_the_rectified_solid(name):
    """At 1 every vertex is an edge midpoint: all on one sphere, all edges equal (the
    octahedron, cuboctahedron and icosidodecahedron are uniform)."""
    p = shape(name)
    q = truncate(p, 1)
    mids = {tuple(np.round((p.vertices[a] + p.vertices[b]) / 2, 9)) for a, b in p.edges}
    assert {tuple(np.round(x, 9)) for x in q.vertices} == mids
    radius = np.linalg.norm(q.vertices, axis=1)
    assert np.ptp(radius) < 1e-8
    lengths = edge_lengths(q)
    assert np.ptp(lengths) < 1e-8


def test_truncate_cube_half_by_hand():
    """Cube ±1, edges of length 2: at 0.5 the cut points are a quarter of the way along each
    edge, 0.5 from each corner. The octagon on x = 1
    has corners (1, ±1, ±0.5) and (1, ±0.5, ±1); the triangle at (1, 1, 1) has corners
    (0.5, 1, 1), (1, 0.5, 1), (1, 1, 0.5)."""
    q = truncate(shape("cube"), 0.5)
    pts = {tuple(x) for x in q.vertices.tolist()}
    expected = {tuple(c) for c in
                [(sx * a, sy * b, sz * c) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)
                 for a, b, c in ((0.5, 1, 1), (1, 0.5, 1), (1, 1, 0.5))]}
    assert pts == expected
    corner = [f for f in q.faces if len(f) == 3 and
              all(q.vertices[i].sum() > 2 for i in f)]
    assert len(corner) == 1
    assert {tuple(q.vertices[i]) for i in corner[0]} == {(0.5, 1, 1), (1, 0.5, 1), (1, 1, 0.5)}
    octagon = [f for f in q.faces if len(f) == 8 and all(q.vertices[i][0] == 1 for i in f)]
    assert len(octagon) == 1
    assert newell_normal(q.vertices[list(octagon[0])])[0] > 0  # faces +x, outward


@pytest.mark.parametrize("name", SHAPES)
def test_truncate_zero_is_the_solid_unchanged(name):
    p = shape(name)
    assert_same(truncate(p, 0.0), p)


@pytest.mark.parametrize("amount", [-0.1, 1.01, 1.5, math.nan])
def test_truncate_rejects_amounts_out_of_range(amount):
    with pytest.raises(ValueError):
        truncate(shape("cube"), amount)


def test_truncate_keeps_colours():
    """Faces keep their colour; a corner cap takes its faces' colour if they all agree."""
    text = ("c red 1 0 1;\nc blue 1 240 1;\n"
            + shape_text("cube").replace("f (p5 p4 p6 p7);", "f (p5 p4 p6 p7) blue;")
            .replace(");", ") red;").replace("blue red", "blue"))
    p = read_ufo(text)
    assert p.colors.count("blue") == 1 and p.colors.count("red") == 5
    q = truncate(p, 0.5)
    assert q.colors[:6] == p.colors
    caps = q.colors[6:]
    # the +x face (p4 p5 p6 p7) is blue: the 4 corners with x = 1 touch it, the other 4 do not
    assert sorted(caps, key=str) == [None] * 4 + ["red"] * 4
    for f, c in zip(q.faces[6:], caps, strict=True):
        assert (c is None) == all(q.vertices[i][0] > 0 for i in f)
    out = write_ufo(q)
    assert out.startswith("c red 1 0 1;\nc blue 1 240 1;\n")
    assert_same(reparse(out), q)


def test_truncate_non_planar_corner_becomes_a_fan():
    """After ugstar a cube corner has 3 cube edges (length 2) and 3 edges to apexes (√3): the
    points a quarter along them (-t 0.5) are not on one plane, so the cap is a fan of 6 triangles
    round their mean; the apexes' caps (4 equal edges) stay single squares."""
    starred = stellate(shape("cube"), 1.0)
    q = truncate(starred, 0.5)
    # 24 edges × 2 points + 8 fan centres; 24 triangles + 6 apex squares + 8 × 6 fan triangles
    assert (len(q.vertices), len(q.faces)) == (2 * 36 + 8, 24 + 6 + 8 * 6)
    assert Counter(len(f) for f in q.faces) == {6: 24, 4: 6, 3: 48}
    assert_sound(q, convex_centre=False)


# --- ugstar ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", SHAPES)
def test_stellate_counts_and_soundness(name):
    p = shape(name)
    q = stellate(p, 1.0)
    assert (len(q.vertices), len(q.faces)) == STARRED[name]
    v, e, f = VEF[name]
    assert (len(q.vertices), len(q.faces)) == (v + f, 2 * e)
    assert all(len(f) == 3 for f in q.faces)
    assert_sound(q)
    # each apex is 1 above its face's centre, along the outward normal
    for k, face in enumerate(p.faces):
        pts = p.vertices[list(face)]
        n = newell_normal(pts)
        apex = q.vertices[len(p.vertices) + k]
        assert np.allclose(apex, pts.mean(axis=0) + n / np.linalg.norm(n), atol=1e-12)


@pytest.mark.parametrize("name", SHAPES)
def test_stellate_zero_is_the_solid_unchanged(name):
    p = shape(name)
    assert_same(stellate(p, 0.0), p)


def test_stellate_cube_by_hand_and_colours():
    """ugstar -h 1 on the cube ±1: apexes at (±2, 0, 0), (0, ±2, 0), (0, 0, ±2); each of the
    four triangles on a face keeps that face's colour."""
    text = "c gold 1 50 1;\n" + shape_text("cube").replace(");", ") gold;")
    q = stellate(read_ufo(text), 1.0)
    apexes = {tuple(x) for x in q.vertices[8:].tolist()}
    assert apexes == {(2, 0, 0), (-2, 0, 0), (0, 2, 0), (0, -2, 0), (0, 0, 2), (0, 0, -2)}
    assert q.colors == ("gold",) * 24
    assert_same(reparse(write_ufo(q)), q)


def test_stellate_negative_height_dents():
    q = stellate(shape("cube"), -0.5)
    assert {tuple(x) for x in q.vertices[8:].tolist()} == {
        (0.5, 0, 0), (-0.5, 0, 0), (0, 0.5, 0), (0, -0.5, 0), (0, 0, 0.5), (0, 0, -0.5)}
    assert q.euler_characteristic == 2


# --- reading and writing --------------------------------------------------------------------
@pytest.mark.parametrize("name", SHAPES)
def test_output_parses_and_round_trips(name):
    for q in (truncate(shape(name), 0.5), truncate(shape(name), 1), stellate(shape(name), 2)):
        text = write_ufo(q, "a header")
        assert text.startswith("{ a header }\n")
        back = reparse(text)
        assert_same(back, q)  # numbers read back exactly, faces as written
        assert write_ufo(back, "a header") == text


def test_read_turns_inward_faces_round_and_merges_duplicates():
    p = shape("cube")
    inward = from_faces(p.vertices, [f[::-1] for f in p.faces])
    assert inward.faces == p.faces
    # one face flipped on its own: made consistent with its neighbours
    mixed = from_faces(p.vertices, [p.faces[0][::-1], *p.faces[1:]])
    assert mixed.faces == p.faces
    # a duplicate vertex at the same place, and an unused one, are merged and dropped
    verts = np.concatenate([p.vertices, p.vertices[:1], [[9.0, 9.0, 9.0]]])
    faces = [tuple(8 if i == 0 and k == 0 else i for i in f) for k, f in enumerate(p.faces)]
    q = from_faces(verts, faces)
    assert len(q.vertices) == 8 and q.faces == p.faces


def test_read_follows_includes_and_ignores_the_rest(tmp_path):
    (tmp_path / "solid.ug").write_text(shape_text("tetra"))
    text = "include solid;\ndef x; v a 0 0 0; end;\ni (x);\nl 0.5;\n"
    p = read_ufo(text, "in.ug", str(tmp_path))
    assert len(p.vertices) == 4 and len(p.faces) == 4


def test_read_keeps_colour_names_defined_elsewhere():
    """A shape file may use colour names its scene defines: they pass through as written."""
    p = read_ufo(shape_text("tetra").replace(");", ") yellow;"))
    assert p.colors == ("yellow",) * 4 and p.color_defs == ()
    assert truncate(p, 0.6).colors == ("yellow",) * 8


@pytest.mark.parametrize(("text", "message"), [
    ("v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c);", "only one face"),
    ("v a 0 0 0; f (a b c);", "unknown vertex 'b'"),
    ("v a 0 0 0 f", "<stdin>:1:"),
    ("", "no faces"),
    ("def s; v a 0 0 0; end;", "no faces"),
    ("v o1 -1 -1 0; v o2 1 -1 0; v o3 1 1 0; v i1 -0.5 -0.5 0; v i2 0.5 -0.5 0; "
     "v i3 0.5 0.5 0; f (o1 o2 o3) (i3 i2 i1);", "holes"),
    ("v a 0 0 0; v b 1 0 0; f (a b a);", "fewer than 3"),
])
def test_read_rejects_what_is_not_a_polyhedron(text, message):
    with pytest.raises((UfoError, PolyhedronError)) as e:
        read_ufo(text)
    assert message in str(e.value)


def test_read_rejects_two_solids_touching_at_a_vertex():
    """Two tetrahedra sharing one vertex: the faces round it make two fans, not one."""
    t = shape("tetra")
    verts = np.concatenate([t.vertices, 2 * t.vertices[0] - t.vertices[1:]])
    # second tetra: point reflection of the first through vertex 0 (keeps it outward)
    faces = list(t.faces) + [tuple(0 if i == 0 else i + 3 for i in f) for f in t.faces]
    with pytest.raises(PolyhedronError, match="single fan"):
        from_faces(verts, faces)


# --- the commands, in process ----------------------------------------------------------------
def run_main(main, argv, stdin_text, monkeypatch, capsys) -> tuple[int, str, str]:
    import io

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(stdin_text.encode())))
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_ugtrunc_main(monkeypatch, capsys):
    code, out, err = run_main(ugtrunc.main, ["-t", "0.5"], shape_text("cube"), monkeypatch,
                              capsys)
    assert (code, err) == (0, "")
    assert out.startswith("{ ugtrunc -t 0.5: 24 vertices, 14 faces }\n")
    q = reparse(out)
    assert (len(q.vertices), len(q.faces)) == (24, 14)


def test_ugtrunc_one_is_the_cuboctahedron(monkeypatch, capsys):
    """The report's scale (semantics §20): its §3.4.2 scene passes -t from 0 to 1 to go from a
    cube into a cube octahedron; -t 1 cuts every edge at its midpoint, the two cuts merged."""
    code, out, err = run_main(ugtrunc.main, ["-t", "1"], shape_text("cube"), monkeypatch, capsys)
    assert (code, err) == (0, "")
    assert out.startswith("{ ugtrunc -t 1: 12 vertices, 14 faces }")
    q = reparse(out)
    assert Counter(len(f) for f in q.faces) == {3: 8, 4: 6}
    assert np.allclose(np.linalg.norm(q.vertices, axis=1), math.sqrt(2))  # the edge midpoints


def test_ugtrunc_zero_prints_the_solid(monkeypatch, capsys):
    code, out, _ = run_main(ugtrunc.main, ["-t", "0"], shape_text("icos"), monkeypatch, capsys)
    assert code == 0
    assert_same(reparse(out), shape("icos"))


def test_ugstar_main_and_file_argument(monkeypatch, capsys):
    code, out, err = run_main(ugstar.main, ["-h", "1", str(SHAPES_DIR / "cube.ug")], "",
                              monkeypatch, capsys)
    assert (code, err) == (0, "")
    assert out.startswith("{ ugstar -h 1: 14 vertices, 24 faces }\n")
    code, out0, _ = run_main(ugstar.main, ["-h", "0"], shape_text("octa"), monkeypatch, capsys)
    assert code == 0
    assert_same(reparse(out0), shape("octa"))


def test_negative_numbers_in_exponent_form(monkeypatch, capsys):
    """bump's $…$ fields print tiny values as -1e-05, which argparse would take for an option."""
    code, out, err = run_main(ugstar.main, ["-h", "-1e-05"], shape_text("cube"), monkeypatch,
                              capsys)
    assert (code, err) == (0, "")
    assert out.startswith("{ ugstar -h -1e-05: 14 vertices, 24 faces }")
    code, out, err = run_main(mkrobot.main, ["-d", "-2.5e-07", "-r", "-30"], "", monkeypatch,
                              capsys)
    assert (code, err) == (0, "")


@pytest.mark.parametrize(("main", "prog", "argv", "stdin", "message"), [
    (ugtrunc.main, "ugtrunc", ["-t", "0.2", "-x"], "", "unrecognized arguments"),
    (ugtrunc.main, "ugtrunc", [], "", "required: -t"),
    (ugtrunc.main, "ugtrunc", ["-t", "half"], "", "not a number: 'half'"),
    (ugtrunc.main, "ugtrunc", ["-t", "inf"], "", "not a finite number"),
    (ugtrunc.main, "ugtrunc", ["-t", "-0.1"], "", "-t must be from 0 to 1, not -0.1"),
    (ugtrunc.main, "ugtrunc", ["-t", "1.5"], "", "-t must be from 0 to 1, not 1.5"),
    (ugtrunc.main, "ugtrunc", ["-t", "1.0000001"], "", "-t must be from 0 to 1"),
    (ugtrunc.main, "ugtrunc", ["-t", "0.2"], "v a 1 2;", "<stdin>:1:"),
    (ugtrunc.main, "ugtrunc", ["-t", "0.2"], "this is not ufo", "<stdin>:1:"),
    (ugtrunc.main, "ugtrunc", ["-t", "0.2", "/nonexistent/x.ug"], "", "cannot read"),
    (ugtrunc.main, "ugtrunc", ["-t", "0.2"], "v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c);",
     "not a closed manifold polyhedron"),
    (ugstar.main, "ugstar", ["-h"], "", "expected one argument"),
    (ugstar.main, "ugstar", ["-h", "1", "a", "b"], "", "unrecognized arguments"),
    (ugstar.main, "ugstar", ["-h", "1"], "", "no faces"),
    (ugstar.main, "ugstar", ["-h", "nan"], "", "not a finite number"),
    (mkrobot.main, "mkrobot", ["-h", "3"], "", "-h must be at least 16"),
    (mkrobot.main, "mkrobot", ["-a", "-1"], "", "-a must be 0 or more"),
    (mkrobot.main, "mkrobot", ["-e", "-1"], "", "-e must be 0 or more"),
    (mkrobot.main, "mkrobot", ["-q"], "", "unrecognized arguments"),
])
def test_errors_are_one_line_exit_2(main, prog, argv, stdin, message, monkeypatch, capsys):
    code, out, err = run_main(main, argv, stdin, monkeypatch, capsys)
    assert code == 2
    assert out == ""
    assert err.startswith(f"{prog}: ") and message in err, err
    assert "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize("main", [ugtrunc.main, ugstar.main, mkrobot.main])
def test_help(main, monkeypatch, capsys):
    code, out, _ = run_main(main, ["--help"], "", monkeypatch, capsys)
    assert code == 0 and "usage:" in out


# --- the commands, as programs in shell pipelines -------------------------------------------
def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def sh(command: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["/bin/sh", "-c", command], cwd=cwd, env=env(), capture_output=True,
                          text=True, timeout=60)


def cmd(name: str) -> str:
    return f'"{sys.executable}" -m bump_blender.filters.{name}'


def test_pipeline_trunc_then_star(tmp_path):
    (tmp_path / "cube.ug").write_text(shape_text("cube"))
    r = sh(f"cat cube.ug | {cmd('ugtrunc')} -t 1 | {cmd('ugstar')} -h 1", tmp_path)
    assert r.returncode == 0, r.stderr
    q = reparse(r.stdout)
    # cuboctahedron (12, 14 faces of 8 triangles + 6 squares, 48 sides) starred: 26 v, 48 f
    assert (len(q.vertices), len(q.faces)) == (26, 48)
    assert_sound(q)


def test_pipeline_chains_and_file_argument(tmp_path):
    r = sh(f"{cmd('ugstar')} -h 0.5 {SHAPES_DIR / 'dodeca.ug'} | {cmd('ugtrunc')} -t 1 "
           f"| {cmd('ugtrunc')} -t 0", tmp_path)
    assert r.returncode == 0, r.stderr
    q = reparse(r.stdout)
    # dodeca starred: 32 v, 60 triangles, 90 edges; at 1 the 90 midpoints plus a fan centre
    # at each of the 20 old corners (3 edges of one length, 3 of another: not on one plane);
    # faces: 60 + 12 apex caps (pentagons) + 20 × 6 fan triangles
    assert (len(q.vertices), len(q.faces)) == (90 + 20, 60 + 12 + 20 * 6)
    assert_sound(q, convex_centre=False)


def test_pipeline_errors(tmp_path):
    r = sh(f"echo 'v a 0 0 0; f (a' | {cmd('ugtrunc')} -t 0.3", tmp_path)
    assert r.returncode == 2
    assert r.stderr.startswith("ugtrunc: <stdin>:2:1: unexpected end of file")
    assert "Traceback" not in r.stderr
    assert r.stdout == ""
    r = sh(f"{cmd('ugstar')} -z 1 < /dev/null", tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("ugstar: ")
    assert "Traceback" not in r.stderr
    r = sh(f"{cmd('mkrobot')} -h 1e400", tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("mkrobot: ")


# --- mkrobot --------------------------------------------------------------------------------
POSES = [mkrobot.Pose(), mkrobot.Pose(95, 180, 0, 60, 90, 5), mkrobot.Pose(72.5, 0, 0, 5, 0, 30),
         mkrobot.Pose(87.5, 30, -17.5, 32.5, 45, 30), mkrobot.Pose(105, 45, 0, 60, 90, 17.5),
         mkrobot.Pose(16, -33, 80, 0, 200, 0)]


@pytest.mark.parametrize("pose", POSES)
def test_mkrobot_pieces_are_sound(pose):
    parts = mkrobot.build(pose)
    assert [p.name for p in parts] == ["base", "column", "shoulder", "upper_arm", "forearm",
                                       "wrist", "jaw_a", "jaw_b"]
    for part in parts:
        assert_sound(part.solid)  # each piece is convex: outward from its own centre
    text = mkrobot.write_robot(parts)
    scene = parse_text(text, "robot.ug")
    sc = resolve(declare(scene.block, None))
    assert sc.faces.face_count == sum(len(p.solid.faces) for p in parts)
    assert set(sc.colors) == set(mkrobot.COLORS)


def test_mkrobot_pose_by_hand():
    """The scene's grasp (T = 4.5): shoulder 95 high, turned 180° to face the platform at
    x = -140, forearm out 60: the grip (10 + 60 + 60 + 3 + 12/2 = 139 from the axis) is at
    (-139, 95, 0); the jaws are 5 apart."""
    pose = mkrobot.Pose(95, 180, 0, 60, 90, 5)
    assert np.allclose(mkrobot.grip_point(pose), (-139, 95, 0), atol=1e-12)
    parts = {p.name: p.solid for p in mkrobot.build(pose)}
    assert math.isclose(parts["shoulder"].vertices[:, 1].mean(), 95)
    assert math.isclose(parts["column"].vertices[:, 1].max(), 95 - 7)
    assert math.isclose(parts["base"].vertices[:, 1].min(), 0, abs_tol=1e-12)
    # twisted 90° about the arm (along -x): the jaws are side by side horizontally (along z),
    # 5 apart, each 2 thick; untwisted they are one above the other
    a, b = parts["jaw_a"].vertices, parts["jaw_b"].vertices
    assert np.allclose(sorted([*np.ptp(a, axis=0)]), [2, 6, 12])
    gap = max(a[:, 2].min() - b[:, 2].max(), b[:, 2].min() - a[:, 2].max())
    assert math.isclose(gap, 5, abs_tol=1e-9)
    flat = {p.name: p.solid for p in mkrobot.build(mkrobot.Pose(95, 180, 0, 60, 0, 5))}
    a, b = flat["jaw_a"].vertices, flat["jaw_b"].vertices
    gap = max(a[:, 1].min() - b[:, 1].max(), b[:, 1].min() - a[:, 1].max())
    assert math.isclose(gap, 5, abs_tol=1e-9)
    # untwisted, right-handed about y: -r 90 points the arm along -z
    g = mkrobot.grip_point(mkrobot.Pose(95, 90, 0, 60, 0, 5))
    assert np.allclose(g, (0, 95, -139), atol=1e-12)
    # elevated 35°: the grip rises by 79 sin 35° (extension 0)
    g = mkrobot.grip_point(mkrobot.Pose(65, 0, 35, 0, 0, 30))
    assert np.allclose(g, (79 * math.cos(math.radians(35)), 65 + 79 * math.sin(math.radians(35)),
                           0), atol=1e-12)


def test_mkrobot_main_and_no_colours(monkeypatch, capsys):
    code, out, err = run_main(mkrobot.main, ["-h", "95", "-r", "180", "-e", "60", "-a", "5"], "",
                              monkeypatch, capsys)
    assert (code, err) == (0, "")
    assert out.startswith("{ mkrobot -h 95 -r 180 -d 0 -e 60 -t 0 -a 5 (bump_blender's "
                          "reconstruction) }\n")
    assert "c mkrobot_steel" in out
    code, plain, _ = run_main(mkrobot.main, ["--no-colors"], "", monkeypatch, capsys)
    assert code == 0
    assert "c mkrobot" not in plain and "mkrobot_" not in plain.split("}", 1)[1]
    sc = resolve(declare(parse_text(plain).block, None))
    assert set(sc.faces.colors) == {None}


# --- through bump's mexecute (the report's scenes, corrected, calling our programs) -----------
def animate(tmp_path: Path, text: str, monkeypatch) -> CompiledScene:
    monkeypatch.setenv("PYTHONPATH", env()["PYTHONPATH"])
    (tmp_path / "cube").write_text(shape_text("cube"))
    (tmp_path / "octa").write_text(shape_text("octa"))
    path = tmp_path / "scene.ug"
    path.write_text(text)
    return CompiledScene(parse_file(path), exec_policy=ExecPolicy.RUN)


def face_count(frame) -> int:
    return sum(1 for _ in frame.faces())


def points(frame) -> set[tuple[float, ...]]:
    """The distinct corners of a frame's faces."""
    return {tuple(np.round(p, 9)) for _, contours, _ in frame.faces() for p in contours[0]}


def test_mexecute_ugtrunc_scene(tmp_path, monkeypatch):
    """§3.4.2: a cube truncated to the cuboctahedron at T = 50 (-t 1) and back."""
    text = (f"def shape;\n  (mexecute\n    cat cube | \\\n      {cmd('ugtrunc')} "
            "-t $(T < 50) ? (T/50) : (2-(T/50))$\n  )\nend;\ni (shape);\n")
    anim = animate(tmp_path, text, monkeypatch)
    assert face_count(anim.frame(0)) == 6  # -t 0: the cube
    assert face_count(anim.frame(12.5)) == 14  # -t 0.25
    assert len(points(anim.frame(25))) == 24  # -t 0.5: two points on every edge
    assert len(points(anim.frame(50))) == 12  # -t 1: the cuboctahedron
    assert face_count(anim.frame(100)) == 6  # -t 0 again


def test_mexecute_ugstar_scene(tmp_path, monkeypatch):
    """Appendix A: an octahedron's pyramids grow from 0 to 2.5 (T 12.5 … 37.5)."""
    text = ("c yellow 1 55 1;\ndef larger;\n  (mexecute\n   (cat octa | "
            f"{cmd('ugstar')} -h $(T <= 12.5) ? 0 : ((T >= 37.5) ? 2.5 : "
            "(2.5 * (T-12.5) / 25))$))\nend;\ni larger (larger yellow);\n")
    anim = animate(tmp_path, text, monkeypatch)
    assert face_count(anim.frame(0)) == 8  # -h 0: the octahedron itself
    assert face_count(anim.frame(25)) == 24
    frame = anim.frame(40)
    pts = np.concatenate([c[0] for _, c, _ in frame.faces()])
    # apex of a face of the octahedron of circumradius √3: inradius 1, + 2.5 = 3.5 out
    assert math.isclose(np.linalg.norm(pts, axis=1).max(), 3.5, rel_tol=1e-9)


def test_mexecute_robot_scene(tmp_path, monkeypatch):
    """Appendix A's robot def (stray parenthesis of -r removed) calling our mkrobot."""
    text = ("def robot;\n  (mexecute " + cmd("mkrobot") + " \\\n"
            "    -h $(T < 2) ? (65 + T * 15) : ((T < 5) ? 95 : \\\n"
            "      ((T < 6) ? (95 + (T-5) * 10) : 105))$ \\\n"
            "    -r $((T<1) ? 0 : ( (T<4) ? (60*(T-1)) : ( (T<6) ? 180 : \\\n"
            "      (180 + 90 * (6 - T)))))$ \\\n"
            "    -d $(T < 1) ? (35 - 70 * T) : ( (T < 2) ? (35 * (T-2)) : 0)$ \\\n"
            "    -e $(T < 1) ? 5 : ( (T < 2) ? (5 + 55 * (T-1)) : 60)$ \\\n"
            "    -t $(T < 1) ? 0 : ( (T < 2) ? (90 * (T-1)) : 90)$ \\\n"
            "    -a $(T < 4) ? 30 : ((T < 5) ? (5 + 25 * (5-T)) : \\\n"
            "      (T>7) ? (5 + 25 * (T-7)) : 5)$\n  )\nend;\ni (robot);\n")
    anim = animate(tmp_path, text, monkeypatch)
    faces = 2 * (8 + 2) + 6 * 6  # two octagonal prisms, six boxes
    for T in (0, 1.5, 4.5, 7.5):
        frame = anim.frame(T)
        assert face_count(frame) == faces
    # T = 4.5: the grip is at (-139, 95, 0), between the jaws (5 apart, one above the other)
    pts = np.concatenate([c[0] for _, c, _ in anim.frame(4.5).faces()])
    assert math.isclose(pts[:, 0].min(), -(10 + 60 + 60 + 3 + 12), rel_tol=1e-12)
