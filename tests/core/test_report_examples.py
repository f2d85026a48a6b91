"""Every example of the bump report, run end to end (issue 2, "Show" (a)).

Each complete scene of the report (§3.2, §3.3, §3.4, §4.1.2, §4.1.3, Appendix A, the tutorial of
Appendix C and the man page of Appendix D) is parsed, compiled into a
:class:`CompiledScene` and asked
for its state and flattened frames; most are also run through the ``bump`` command
(``bump_blender.cli.bump.main``), and a written frame is parsed back. Fragments are completed in the
smallest way (a def for an instance that the report leaves out) and said so; where the report's
text itself is wrong (an unbalanced parenthesis, a flag without its number) the verbatim text must
give a located error and a corrected copy must run.

Every expected value is worked out by hand from the report's words, in the comments next to it.
Rotations are written out from first principles (right-handed, degrees: ``-rz 90`` takes +x to +y,
so ``-ry 90`` takes +z to +x and +x to -z; semantics §2), never taken from the core.

The files the scenes include, and stand-ins for the 1987 generators they call (ugtrunc, ugstar,
mkrobot, ugplot: small Python scripts), are in tests/fixtures/report/.
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from rotations import rx, ry, rz

from bump_blender.cli.bump import main as bump
from bump_blender.core.engine import execute
from bump_blender.core.engine.compiled_scene import CompiledScene, ExecNotAllowed
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.errors import UfoError
from bump_blender.core.ufo.model import Template
from bump_blender.core.ufo.parser import parse_file, parse_text
from bump_blender.core.ufo.template import render

RUN = ExecPolicy.RUN  # mexecute allowed

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures" / "report"
SCRIPTS = ("ugtrunc", "ugrunc", "ugstar", "mkrobot", "ugplot")
R2 = math.sqrt(2.0)
H = R2 / 2  # cos 45° = sin 45°

CUBE = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]  # the library cube
PLANET = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, -1, -1)]  # fixtures/report/planetfile


# --- hand-made geometry ---------------------------------------------------------------------------
def add(p, q):
    return tuple(a + b for a, b in zip(p, q, strict=True))


def scale(p, k):
    return tuple(k * a for a in p)


def assert_close(actual, expected, tol=1e-9):
    np.testing.assert_allclose(np.asarray(actual, float), np.asarray(expected, float), atol=tol,
                               rtol=0)


def assert_same_points(actual, expected, tol=1e-6):
    """The two point sets are equal (each point of one is within tol of a point of the other)."""
    a = np.asarray(actual, float).reshape(-1, 3)
    e = np.asarray(expected, float).reshape(-1, 3)
    assert len(a) and len(e), (a, e)
    d = np.linalg.norm(a[:, None, :] - e[None, :, :], axis=2)
    assert d.min(axis=1).max() < tol, f"unexpected points:\n{a[d.min(axis=1) >= tol]}"
    assert d.min(axis=0).max() < tol, f"missing points:\n{e[d.min(axis=0) >= tol]}"


def ops(transforms):
    """A transformation list as plain (op, value) pairs, for exact comparison."""
    return [(t.op, *t.args) for t in transforms]


def assert_ops(transforms, expected, tol=1e-9):
    got = ops(transforms)
    assert [g[0] for g in got] == [e[0] for e in expected], (got, expected)
    for g, e in zip(got, expected, strict=True):
        assert_close(g[1:], e[1:], tol)


# --- running scenes -------------------------------------------------------------------------------
def stage(tmp_path: Path, text: str, *fixtures: str, name: str = "scene.ug") -> Path:
    """Write a scene into tmp_path next to copies of the fixture files it needs. The stand-in
    generators are made executable and run by this Python (no dependence on a system one)."""
    for f in fixtures:
        data = (FIXTURES / f).read_text()
        if data.startswith("#!/usr/bin/env python3"):
            data = f"#!{sys.executable}" + data[len("#!/usr/bin/env python3"):]
        (tmp_path / f).write_text(data)
        if f in SCRIPTS:
            (tmp_path / f).chmod(0o755)
    path = tmp_path / name
    path.write_text(text)
    return path


def animate(tmp_path: Path, text: str, *fixtures: str, **kw) -> CompiledScene:
    return CompiledScene(parse_file(stage(tmp_path, text, *fixtures)), **kw)


@pytest.fixture
def on_path(tmp_path, monkeypatch):
    """The staged generators can be called by name from a mexecute or a renderfile, before
    the project's own filters of the same names (whose launchers mexecute puts first)."""
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ.get('PATH', '')}")
    real = execute.command_env

    def staged_first(base=None):
        env = real(base)
        env["PATH"] = f"{tmp_path}{os.pathsep}{env['PATH']}"
        return env

    monkeypatch.setattr(execute, "command_env", staged_first)
    return tmp_path


def named(anim: CompiledScene, name: str):
    found = [i for i in anim.uses if i.name == name]
    assert len(found) == 1, f"no single moving instance named {name}"
    return found[0]


def pieces(frame, *names):
    """The placed defs reached through instances with these names, outermost first (an unnamed
    instance is matched by its def's name)."""
    return [p for p in frame.pieces
            if tuple(i.name or i.def_name for i in p.path) == names]


def piece(frame, *names):
    found = pieces(frame, *names)
    assert len(found) == 1, f"{len(found)} pieces at {names}"
    return found[0]


def vertex(p, name):
    return p.world_coords()[p.scope.vertex_index[name]]


def centre(p):
    return p.world_coords().mean(axis=0)


def visible(frame, *names) -> bool:
    return bool(pieces(frame, *names))


def run_bump(capsys, *args) -> tuple[int, str]:
    code = bump([str(a) for a in args])
    return code, capsys.readouterr().err


def read_frame(path: Path):
    """A written frame, parsed back and flattened (it must be plain, static UFO)."""
    return CompiledScene(parse_file(path)).frame(0.0)


def frame_points(path: Path) -> np.ndarray:
    pts = [c for _, contours, _ in read_frame(path).faces() for c in contours]
    return np.concatenate(pts) if pts else np.zeros((0, 3))


def face_statements(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln.startswith("f ")]


def clean(text: str) -> str:
    """The report's listings as extracted carry trailing blanks; UFO ignores them."""
    return "\n".join(line.rstrip() for line in text.splitlines()) + "\n"


# ================================================================================================
# §3.2 The move statement
# ================================================================================================
S3_2_CUBEINSTANCE = """\
def cubedef;
  include cube;
end;
i cubeinstance (cubedef -ry -45);
(move cubeinstance 0 1
  (linear -ry (0 -90) (1 90))
  (linear -tx (0 0) (1 100)))
"""


def test_s3_2_cubeinstance_lists_before_during_after(tmp_path):
    anim = animate(tmp_path, S3_2_CUBEINSTANCE)
    inst = named(anim, "cubeinstance")
    # "Before global time 0, the motion will have no effect": only the instance's own -ry -45.
    assert_ops(anim.instance_state(inst, -0.5).transforms, [("-ry", -45)])
    # "At time 0 ... immediately adding a rotation of -90° about y and a translation of 0 in x"
    assert_ops(anim.instance_state(inst, 0).transforms, [("-ry", -45), ("-ry", -90), ("-tx", 0)])
    # halfway: -90 + 180·0.5 = 0, 100·0.5 = 50
    assert_ops(anim.instance_state(inst, 0.5).transforms, [("-ry", -45), ("-ry", 0), ("-tx", 50)])
    # "completed at time 1 and will not change thereafter"
    for T in (1, 3):
        assert_ops(anim.instance_state(inst, T).transforms,
                   [("-ry", -45), ("-ry", 90), ("-tx", 100)])


def test_s3_2_cubeinstance_total_turn_minus135_to_plus45(tmp_path, capsys):
    """"-135° at time 0 and a rotation of +45° at time 1", moving from x=0 to x=100; checked
    in the frames the bump command writes (T = 0, 0.5, 1)."""
    path = stage(tmp_path, S3_2_CUBEINSTANCE)
    code, err = run_bump(capsys, path, 0, 0.5, 3, "-p", tmp_path / "f")
    assert code == 0, err
    for k, (angle, x) in enumerate([(-135, 0), (-45, 50), (45, 100)]):
        # total angle = -45 (instance) + (-90 + 180 T) (motion); then the slide in x
        expected = [add(ry(p, angle), (x, 0, 0)) for p in CUBE]
        assert_same_points(frame_points(tmp_path / f"f.{k}"), expected, 1e-6)
    # p7 = (1,1,1) at -135°: (cos(-135) + sin(-135), 1, -sin(-135) + cos(-135)) = (-√2, 1, 0)
    assert_close(ry((1, 1, 1), -135), (-R2, 1, 0))


S3_2_WINDOW = """\
def cubedef;
  include cube;
end;
i cubeinstance (cubedef);
(move cubeinstance 5 5
  (cspline -tx (0 3) (5 3) (10 -3) (15 -3))
  (cspline -ty (0 0) (5 3) (10 6) (15 9)))
"""


def test_s3_2_windowed_cspline_move(tmp_path):
    anim = animate(tmp_path, S3_2_WINDOW)
    inst = named(anim, "cubeinstance")

    def at(T):
        return ops(anim.instance_state(inst, T).transforms)

    # before the window (T=2 > first key 0, but the move starts at 5): nothing at all
    assert at(2) == []
    # on the window's start the values are the keys at 5: (3, 3)
    assert at(5) == [("-tx", 3.0), ("-ty", 3.0)]
    # T = 7.5: interval [5, 10], u = 1/2; Catmull–Rom weights at 1/2:
    #   f0 = (-1/8 + 2/4 - 1/2)/2 = -1/16, f1 = (3/8 - 5/4 + 2)/2 = 9/16, f2 = 9/16, f3 = -1/16
    #   x = -1/16·3 + 9/16·3 + 9/16·(-3) - 1/16·(-3) = 0
    #   y = -1/16·0 + 9/16·3 + 9/16·6 - 1/16·9 = (27 + 54 - 9)/16 = 4.5
    assert_ops(anim.instance_state(inst, 7.5).transforms, [("-tx", 0.0), ("-ty", 4.5)])
    # T = 6.25: u = 1/4; f0 = (-1/64 + 2/16 - 1/4)/2 = -0.0703125, f1 = (3/64 - 5/16 + 2)/2 =
    #   0.8671875, f2 = (-3/64 + 4/16 + 1/4)/2 = 0.2265625, f3 = (1/64 - 1/16)/2 = -0.0234375
    #   x = 3·(f0 + f1) - 3·(f2 + f3) = 3·0.796875 - 3·0.203125 = 1.78125 (linear would be 1.8)
    #   y = 3·f1 + 6·f2 + 9·f3 = 2.6015625 + 1.359375 - 0.2109375 = 3.75
    assert_ops(anim.instance_state(inst, 6.25).transforms, [("-tx", 1.78125), ("-ty", 3.75)])
    # end of the window: the keys at 10; afterwards it holds there and never reaches the 15 keys
    for T in (10, 12.5, 100):
        assert at(T) == [("-tx", -3.0), ("-ty", 6.0)]


def test_s3_2_window_end_keys_still_shape_the_curve(tmp_path):
    """"The values at times 0 and 15 will fall outside of the window, but will still be active
    in shaping the curve": change the key at 0 from 3 to 30 and x at 6.25 moves by f0·27."""
    text = S3_2_WINDOW.replace("(0 3) (5 3)", "(0 30) (5 3)")
    anim = animate(tmp_path, text)
    inst = named(anim, "cubeinstance")
    # 1.78125 + (-0.0703125)·27 = 1.78125 - 1.8984375 = -0.1171875
    assert_ops(anim.instance_state(inst, 6.25).transforms[:1], [("-tx", -0.1171875)])
    # the window's ends are still exactly the keys at 5 and 10
    assert_ops(anim.instance_state(inst, 5).transforms[:1], [("-tx", 3)])
    assert_ops(anim.instance_state(inst, 10).transforms[:1], [("-tx", -3)])


def test_s3_2_windowed_move_frames(tmp_path, capsys):
    path = stage(tmp_path, S3_2_WINDOW)
    code, err = run_bump(capsys, path, 2.5, 2.5, 4, "-p", tmp_path / "w")  # T = 2.5 5 7.5 10
    assert code == 0, err
    for k, shift in enumerate([(0, 0, 0), (3, 3, 0), (0, 4.5, 0), (-3, 6, 0)]):
        assert_same_points(frame_points(tmp_path / f"w.{k}"), [add(p, shift) for p in CUBE])


# ================================================================================================
# §3.3 The mdef and mapply statements
# ================================================================================================
PLANETS_1 = """\
def protoplanet;
  include planetfile;
end;
i planet1 (protoplanet);
i planet2 (protoplanet -tx 5);
(mdef spin 0 1
  (linear -ry (0 -90) (1 90) ))
(mapply planet1
  (spin 0 1));
(mapply planet2
  (spin 0 1));
"""

PLANETS_2 = """\
def protoplanet;
  include planetfile;
end;
i planet1 (protoplanet);
i planet2 (protoplanet -tx 5);
(mdef spin 0 1
  (linear -ry (0 -90) (1 90) ))
(mapply planet1
  (spin 5 10));
(mapply planet2
  (spin 10 20));
"""

PLANETS_3 = """\
def protoplanet;
  include planetfile;
end;
i planet1 (protoplanet);
i planet2 (protoplanet -tx 5);
(mdef spin 0 100
  (linear -ry (0 -90) (100 90)))
(mapply planet1
  (spin 5 10));
(mapply planet2
  (spin 10 20));
"""


def test_s3_3_planet2_circles_at_radius_5(tmp_path):
    anim = animate(tmp_path, PLANETS_1, "planetfile")
    for T in (0, 0.25, 0.5, 0.75, 1, 2):
        angle = -90 + 180 * min(T, 1)  # linear -90 → 90 over 0…1, then held
        frame = anim.frame(T)
        c2 = centre(piece(frame, "planet2"))
        # planet2 was moved 5 along x before the spin: its centre is ry((5,0,0), angle)
        assert_close(c2, ry((5, 0, 0), angle))
        assert math.isclose(float(np.linalg.norm(c2)), 5.0, rel_tol=1e-12)
        # planet1 turns about its own centre, which stays at the origin
        p1 = piece(frame, "planet1")
        assert_close(centre(p1), (0, 0, 0))
        assert_close(p1.world_coords(), [ry(p, angle) for p in PLANET])
    # the first three positions by hand: T=0 → angle -90: (5cos(-90), 0, -5sin(-90)) = (0,0,5);
    # T=0.5 → 0: (5,0,0); T=1 → 90: (0,0,-5)
    assert_close(centre(piece(anim.frame(0), "planet2")), (0, 0, 5))
    assert_close(centre(piece(anim.frame(0.5), "planet2")), (5, 0, 0))
    assert_close(centre(piece(anim.frame(1), "planet2")), (0, 0, -5))
    # before the motion starts: no effect at all (planet2 at x=5, unturned)
    assert_close(piece(anim.frame(-1), "planet2").world_coords(),
                 [add(p, (5, 0, 0)) for p in PLANET])


def test_s3_3_planets_through_bump(tmp_path, capsys):
    path = stage(tmp_path, PLANETS_1, "planetfile")
    code, err = run_bump(capsys, path, 0, 0.25, 5, "-p", tmp_path / "planets")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.glob("planets*")) == [f"planets.{k}" for k in range(5)]
    for k in range(5):
        angle = -90 + 180 * 0.25 * k
        expected = ([ry(p, angle) for p in PLANET]
                    + [ry(add(p, (5, 0, 0)), angle) for p in PLANET])
        assert_same_points(frame_points(tmp_path / f"planets.{k}"), expected)
        assert len(face_statements(tmp_path / f"planets.{k}")) == 8  # 4 faces per planet


def planets_2_angles(T):
    """planet1: spin 5 10 → local (T-5)/10, planet2: spin 10 20 → local (T-10)/20; angle
    -90 + 180·local, clamped at local 1; None before the mapply's start (no effect)."""
    def one(start, dur):
        if T < start:
            return None
        return -90 + 180 * min((T - start) / dur, 1.0)
    return one(5, 10), one(10, 20)


@pytest.mark.parametrize("text", [PLANETS_2, PLANETS_3], ids=["spin_0_1", "spin_0_100"])
def test_s3_3_planets_stretched_durations(tmp_path, text):
    anim = animate(tmp_path, text, "planetfile")
    for T in (0, 4.9, 5, 7.5, 10, 12.5, 15, 20, 25, 30, 40):
        a1, a2 = planets_2_angles(T)
        frame = anim.frame(T)
        w1 = piece(frame, "planet1").world_coords()
        w2 = piece(frame, "planet2").world_coords()
        assert_close(w1, [ry(p, a1) if a1 is not None else p for p in PLANET])
        assert_close(w2, [ry(add(p, (5, 0, 0)), a2) if a2 is not None else add(p, (5, 0, 0))
                          for p in PLANET])
    # hand values: at T=10 planet1 is halfway (0°), planet2 snaps to its first value -90°
    assert planets_2_angles(10) == (0, -90)
    # at T=20 planet1 has finished (90°) and planet2 is halfway (0°): centre (5,0,0)
    assert planets_2_angles(20) == (90, 0)
    assert_close(centre(piece(anim.frame(20), "planet2")), (5, 0, 0))
    # at T=25 planet2 is at 45°: (5cos45, 0, -5sin45)
    assert_close(centre(piece(anim.frame(25), "planet2")), (5 * H, 0, -5 * H))


def test_s3_3_mdef_0_100_gives_exactly_the_same_frames(tmp_path, capsys):
    """"It will have exactly the same effect as its predecessor": the bump command writes the
    same frames for both (T = 0, 2.5, …, 40)."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    pa, pb = stage(a, PLANETS_2, "planetfile"), stage(b, PLANETS_3, "planetfile")
    assert run_bump(capsys, pa, 0, 2.5, 17, "-p", a / "f")[0] == 0
    assert run_bump(capsys, pb, 0, 2.5, 17, "-p", b / "f")[0] == 0
    for k in range(17):
        assert (a / f"f.{k}").read_text() == (b / f"f.{k}").read_text(), f"frame {k}"


S3_3_DISAPPEAR = """\
def protocube;
  include cube;
end;
i cubel (protocube);
(mapply cubel
  (disappear 5 5))
"""


def test_s3_3_disappear_5_5(tmp_path, capsys):
    anim = animate(tmp_path, S3_3_DISAPPEAR)
    inst = named(anim, "cubel")
    # "invisible from time 5 to time 10": hidden for 5 ≤ T < 10
    for T, seen in [(0, True), (4.999, True), (5, False), (7, False), (9.999, False),
                    (10, True), (20, True)]:
        assert anim.instance_state(inst, T).visible is seen, T
        assert visible(anim.frame(T), "cubel") is seen, T
    path = tmp_path / "scene.ug"
    code, err = run_bump(capsys, path, 0, 2.5, 6, "-p", tmp_path / "d")  # T = 0 … 12.5
    assert code == 0, err
    counts = [len(face_statements(tmp_path / f"d.{k}")) for k in range(6)]
    assert counts == [6, 6, 0, 0, 6, 6]  # T = 0, 2.5 | 5, 7.5 hidden | 10, 12.5


# ================================================================================================
# §3.4 meval and mexecute
# ================================================================================================
S3_4_QUADRILATERAL = """\
def quadrilateral;
  (meval
    v A $1-T$ 1 0;
    v B 1 -1 0;
    v C -1 -1 0;
    v D $T-1$ 1 0;
    f (A B C D);
  )
end;
"""


def test_s3_4_1_quadrilateral_fragment_parses():
    scene = parse_text(S3_4_QUADRILATERAL, "quad.ug")
    (d,) = scene.block.definitions()
    (tpl,) = list(d.block.walk(Template))
    assert tpl.kind == "meval"
    # the text at T=0.25 reads as plain UFO: A at 1-T = 0.75, D at T-1 = -0.75
    text = render(tpl.parts, 0.25)
    assert "v A 0.75 1 0;" in text and "v D -0.75 1 0;" in text


def test_s3_4_1_quadrilateral_top_vertices_move_together(tmp_path, capsys):
    # completed with one instance of the def (the report shows only the def)
    anim = animate(tmp_path, S3_4_QUADRILATERAL + "i quad (quadrilateral);\n")
    for T in (0, 0.5, 1):
        p = piece(anim.frame(T), "quad")
        # A = (1-T, 1, 0), D = (T-1, 1, 0); B and C stay
        assert_close(vertex(p, "A"), (1 - T, 1, 0))
        assert_close(vertex(p, "D"), (T - 1, 1, 0))
        assert_close(vertex(p, "B"), (1, -1, 0))
        assert_close(vertex(p, "C"), (-1, -1, 0))
        (_, (contour,), _) = next(iter(anim.frame(T).faces()))
        assert_close(contour, [(1 - T, 1, 0), (1, -1, 0), (-1, -1, 0), (T - 1, 1, 0)])
    # at T=1 A and D meet at (0, 1, 0): the square has become a triangle
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0, 0.5, 3, "-p", tmp_path / "q")
    assert code == 0, err
    assert_same_points(frame_points(tmp_path / "q.2"), [(0, 1, 0), (1, -1, 0), (-1, -1, 0)])
    assert_same_points(frame_points(tmp_path / "q.1"),
                       [(0.5, 1, 0), (1, -1, 0), (-1, -1, 0), (-0.5, 1, 0)])


S3_4_UGTRUNC = """\
def shape;
  (mexecute
    cat cube | \\
      ugtrunc -t $(T < 50) ? (T/50) : (2-(T/50))$
  )
end;
"""


def trunc_point(v, w, t):
    """ugtrunc's cut on the edge from v to w: v + (t/2)(w - v) (fixtures/report/ugtrunc)."""
    return tuple(a + t / 2 * (b - a) for a, b in zip(v, w, strict=True))


def test_s3_4_2_ugtrunc_cube_to_cube_octahedron_and_back(tmp_path, on_path):
    text = S3_4_UGTRUNC + "i shape (shape);\n"  # completed with an instance
    anim = animate(tmp_path, text, "cube", "ugtrunc", exec_policy=RUN)
    # t = T/50 before 50, 2 - T/50 after: T=25 → 0.5, T=50 → 2-1 = 1, T=75 → 2-1.5 = 0.5
    for T, t in [(25, 0.5), (50, 1.0), (75, 0.5)]:
        p = piece(anim.frame(T), "shape")
        # the cube's 8 corners each cut on 3 edges: 24 vertices; 6 old faces + 8 corner faces
        assert len(p.scope.vertex_names) == 24
        assert p.scope.faces.face_count == 14
        # the cut on the edge from p7 = (1,1,1) toward p6 = (1,1,-1)
        assert_close(vertex(p, "p7_p6"), trunc_point((1, 1, 1), (1, 1, -1), t))
    # t = 1 puts the cut at the edge midpoint: (1, 1, 0)
    assert_close(vertex(piece(anim.frame(50), "shape"), "p7_p6"), (1, 1, 0))


def test_s3_4_2_mexecute_needs_permission(tmp_path):
    anim = animate(tmp_path, S3_4_UGTRUNC + "i shape (shape);\n", "cube", "ugtrunc")
    with pytest.raises(ExecNotAllowed) as e:
        anim.frame(25)
    assert e.value.line == 2  # the (mexecute line


# ================================================================================================
# §4.1.2 move → mdef/mapply, §4.1.3 the internal representation
# ================================================================================================
S4_1_2_MOVE = """\
(move cube 10 10
      (linear -ry (10 0) (20 90))
"""

S4_1_2_PAIR = """\
(mdef Internalmdefxxx 10 10
      (linear -ry (10 0) (20 90))

(mapply cube (Internalmdefxxx 10 10))
"""


def test_s4_1_2_verbatim_listings_lack_a_parenthesis():
    """Both listings close one parenthesis fewer than they open: a located error, not a crash."""
    with pytest.raises(UfoError) as e:
        parse_text(S4_1_2_MOVE, "move.ug")
    assert e.value.filename == "move.ug" and e.value.line is not None
    with pytest.raises(UfoError) as e:
        parse_text(S4_1_2_PAIR, "pair.ug")
    # the unclosed mdef swallows the mapply, which is then not a motion component: line 4
    assert (e.value.filename, e.value.line) == ("pair.ug", 4)


def test_s4_1_2_move_is_an_mdef_and_mapply(tmp_path):
    head = "def protocube;\n  include cube;\nend;\ni cube (protocube);\n"
    move = animate(tmp_path, head + S4_1_2_MOVE.rstrip() + ")\n")
    (tmp_path / "b").mkdir()
    pair = animate(tmp_path / "b", head + S4_1_2_PAIR.replace("(20 90))\n", "(20 90)))\n"))
    a, b = named(move, "cube"), named(pair, "cube")
    for T in (0, 9.99, 10, 12.5, 15, 20, 30):
        # global 10…20 is the mdef's 10…20 (window to the same window): ry = 9·(T-10)
        expected = [] if T < 10 else [("-ry", 90 * (min(T, 20) - 10) / 10)]
        assert_ops(move.instance_state(a, T).transforms, expected)
        assert_ops(pair.instance_state(b, T).transforms, expected)


S4_1_3_SLIDE = """\
(mdef slide-and-spin 0 10
  (linear -tx (0 0) (10 100))
  (spin 0 5 2))
"""


def test_s4_1_3_slide_and_spin(tmp_path):
    """"sliding in x from 0 at time 0 to 100 at time 10, while spinning twice with a duration of
    5 for each spin" (spin: the tutorial's one turn, -ry 0 → 360 over 0…1)."""
    text = ("def protocube;\n  include cube;\nend;\ni box (protocube);\n"
            "(mdef spin 0 1\n (linear -ry (0 0) (1 360)))\n"
            + S4_1_3_SLIDE + "(mapply box (slide-and-spin 0 10))\n")
    anim = animate(tmp_path, text)
    box = named(anim, "box")

    def at(T):
        return anim.instance_state(box, T).transforms

    assert_ops(at(2.5), [("-tx", 25), ("-ry", 180)])  # half of the first spin
    # the nested spin's first repetition is complete at 5: its end list, then the second's start
    assert_ops(at(5), [("-tx", 50), ("-ry", 360), ("-ry", 0)])
    assert_ops(at(7.5), [("-tx", 75), ("-ry", 360), ("-ry", 180)])
    for T in (10, 20):
        assert_ops(at(T), [("-tx", 100), ("-ry", 360), ("-ry", 360)])


# ================================================================================================
# Appendix A, the box that produces the platonic solids
# ================================================================================================
def box_scene(tmp_path) -> CompiledScene:
    return animate(tmp_path, (FIXTURES / "box.ug").read_text())


def open_lid(p, angle):
    """The lid's motion "open": -tx -1, -ty 1, -rz angle, -ty -1, -tx 1 (a turn about the
    hinge line x=1, y=-1)."""
    p = add(p, (-1, 1, 0))
    p = rz(p, angle)
    return add(p, (1, -1, 0))


def container_world(p, T):
    """-sa 1.5 (instance), then containerturn (0 20) = ry 180 → 0 over global 0…20, then
    -tx through (0 -12) (20 6) (70 -24)."""
    turn = 180 * (1 - min(T, 20) / 20)
    if T <= 20:
        x = -12 + 18 * T / 20
    else:
        x = 6 - 30 * (min(T, 70) - 20) / 50
    return add(ry(scale(p, 1.5), turn), (x, 0, 0))


def test_appA_box_parses_verbatim():
    scene = parse_file(FIXTURES / "box.ug")
    names = [d.name for d in scene.block.definitions()]
    assert names == ["box", "lid", "container", "tetra", "cube", "octa", "icos", "dodeca"]


def test_appA_box_lid_opens_and_container_turns(tmp_path):
    anim = box_scene(tmp_path)
    for T in (0, 5, 10, 20, 45, 59):
        frame = anim.frame(T)
        angle = -90 * min(T, 20) / 20  # (open 0 20): rz 0 → -90 over global 0…20
        lid = piece(frame, "container", "lid")
        box = piece(frame, "container", "box")
        for name, p in [("XY", (1, 1, -1)), ("XYZ", (1, 1, 1)), ("X", (1, -1, -1))]:
            assert_close(vertex(lid, name), container_world(open_lid(p, angle), T))
        assert_close(vertex(box, "XYZ"), container_world((1, 1, 1), T))
    # by hand at T=10: the lid is at -45°: XY (1,1,-1) → (0,2,-1) → rz -45 → (√2, √2, -1) →
    # (1+√2, √2-1, -1); × 1.5; ry 90 takes (x,y,z) to (z, y, -x); tx -12 + 18/2 = -3
    assert_close(vertex(piece(anim.frame(10), "container", "lid"), "XY"),
                 (-1.5 - 3, 1.5 * (R2 - 1), -1.5 * (1 + R2)))
    # at T=20 the lid lies open in the plane y = -1: XY at (3, -1, -1) → ×1.5 → tx 6
    assert_close(vertex(piece(anim.frame(20), "container", "lid"), "XY"), (10.5, -1.5, -1.5))
    # the hinge vertex X never moves relative to the box
    assert_close(open_lid((1, -1, -1), -63), (1, -1, -1))
    # container at T=0: XYZ → (1.5, 1.5, 1.5) → ry 180 → (-1.5, 1.5, -1.5) → tx -12
    assert_close(vertex(piece(anim.frame(0), "container", "box"), "XYZ"), (-13.5, 1.5, -1.5))
    # and at T=45: tx = 6 + (-30)·25/50 = -9, turn finished
    assert_close(vertex(piece(anim.frame(45), "container", "box"), "XYZ"), (-7.5, 1.5, 1.5))


def test_appA_box_disappears_at_60(tmp_path):
    anim = box_scene(tmp_path)
    # (disappear 60 50): hidden for 60 ≤ T < 110, which is to the end of the 100 frames
    for T, seen in [(0, True), (59.9, True), (60, False), (80, False), (100, False)]:
        assert visible(anim.frame(T), "container", "box") is seen, T
        assert visible(anim.frame(T), "container", "lid") is seen, T


@pytest.mark.parametrize("name,start", [("tetra", 20), ("cube", 25), ("octa", 30),
                                        ("dodeca", 35), ("icos", 40)])
def test_appA_platonics_appear_in_turn(tmp_path, name, start):
    anim = box_scene(tmp_path)
    inst = named(anim, name)
    # (disappear 0 start): hidden for 0 ≤ T < start, visible from start on
    assert anim.instance_state(inst, 0).visible is False
    assert anim.instance_state(inst, start - 0.01).visible is False
    assert anim.instance_state(inst, start).visible is True
    assert anim.instance_state(inst, 100).visible is True


def test_appA_platonic_paths(tmp_path):
    anim = box_scene(tmp_path)
    # tetra at T=30: turn ry 180·30/100 = 54 about its centre, tx 6, the splines not yet
    # active (their first keys are at 60): centre (6, 0, 0)
    assert_close(centre(piece(anim.frame(30), "tetra")), (6, 0, 0))
    tetra = named(anim, "tetra")
    assert_ops(anim.instance_state(tetra, 30).transforms, [("-ry", 54), ("-tx", 6)])
    # T=80: two-key cspline (60 0) (100 v) at u = 1/2 is f2(1/2)·v = 9/16·v (the zero end
    # rule makes the neighbours 0): tz -20·9/16 = -11.25, tx 5·9/16 = 2.8125, ty 15·9/16
    assert_ops(anim.instance_state(tetra, 80).transforms,
               [("-ry", 144), ("-tx", 6), ("-tz", -11.25), ("-tx", 2.8125), ("-ty", 8.4375)])
    assert_close(centre(piece(anim.frame(80), "tetra")), (8.8125, 8.4375, -11.25))
    # at T=100 the splines reach their last keys: centre (6+5, 15, -20)
    assert_close(centre(piece(anim.frame(100), "tetra")), (11, 15, -20))
    # the octahedron only turns: it stays at the origin; its vertex (√3,0,0) turned 180·T/100
    octa = piece(anim.frame(50), "octa")
    assert_close(centre(octa), (0, 0, 0))
    assert_close(vertex(octa, "p0"), ry((1.73205081, 0, 0), 90))  # the library's √3


def test_appA_box_through_bump(tmp_path, capsys):
    stage(tmp_path, (FIXTURES / "box.ug").read_text())
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0, 20, 6, "-p", tmp_path / "box")
    assert code == 0, err
    # faces: container = box 10 + lid 2; tetra 4, cube 6, octa 8, dodeca 12, icos 20
    # T=0: container only; 20: + tetra; 40: all five; 60, 80, 100: the container is gone
    expected = [12, 12 + 4, 12 + 4 + 6 + 8 + 12 + 20, 50, 50, 50]
    frames = [tmp_path / f"box.{k}" for k in range(6)]
    assert [len(face_statements(f)) for f in frames] == expected
    text = frames[2].read_text()
    assert re.search(r"^c orange 1 5 1;$", text, re.M)
    assert re.search(r"^c yellow 1 55 1;$", text, re.M)
    for light in ("l sun 0.7 -1 1 -1;", "l hlightsun 0.2 -1 0 -1;", "l glow 0.1;"):
        assert light in text.splitlines()
    colours = {f.rsplit(")", 1)[1].strip(" ;") for f in face_statements(frames[2])}
    assert colours == {"orange", "yellow"}  # every face keeps its (inherited) colour name
    # frame 1 (T=20): the lid lies open; its vertex XY is at (10.5, -1.5, -1.5) (see above)
    pts = frame_points(frames[1])
    assert np.linalg.norm(pts - (10.5, -1.5, -1.5), axis=1).min() < 1e-6


# ================================================================================================
# Appendix A, the ugstar scene
# ================================================================================================
def ugstar_corrected() -> str:
    """The listing with its two faults mended: the stray "-ty" with no number in def filters is
    dropped, and the blanks after the line-continuing backslashes (an artefact of the
    transcription: "\\  " ends the shell command there) are removed."""
    text = (FIXTURES / "ugstar.ug").read_text()
    assert text.count("-sa 3 -ty);") == 1
    return clean(text.replace("-sa 3 -ty);", "-sa 3);"))


def test_appA_ugstar_verbatim_flag_without_number(tmp_path):
    text = (FIXTURES / "ugstar.ug").read_text()
    path = stage(tmp_path, text, "filter", "octa")
    with pytest.raises(UfoError) as e:
        parse_file(path)
    lines = text.splitlines()
    row = next(k for k, ln in enumerate(lines) if "-sa 3 -ty" in ln)
    assert (e.value.line, e.value.column) == (row + 1, lines[row].index("-ty") + 1)
    assert "-ty" in e.value.message
    assert str(e.value).startswith(f"{path}:{row + 1}:")


def test_appA_ugstar_transcribed_blanks_break_the_shell_line(tmp_path, on_path):
    """With only "-ty" mended, the blanks after "\\" make the shell end the command there and
    run the field's value as a command of its own: the run stops with a message naming the
    mexecute, the frame and the shell's complaint (semantics §17)."""
    text = (FIXTURES / "ugstar.ug").read_text().replace("-sa 3 -ty);", "-sa 3);")
    anim = animate(tmp_path, text, "filter", "octa", "ugstar", exec_policy=RUN)
    row = text.splitlines().index("def larger;  ") + 2  # the (mexecute line
    with pytest.raises(UfoError) as e:
        anim.frame(25, 7)
    assert (e.value.filename, e.value.line) == (str(tmp_path / "scene.ug"), row)
    msg = str(e.value)
    assert "frame 7" in msg and "exit status 127" in msg  # the shell: command not found
    assert "stderr:" in msg and "1.25" in msg.split("stderr:", 1)[1]  # "1.25: not found"


def star_h_larger(T):
    # $(T <= 12.5) ? 0 : ((T >= 37.5) ? 2.5 : (2.5 * (T-12.5) / 25))$
    return 0 if T <= 12.5 else (2.5 if T >= 37.5 else 2.5 * (T - 12.5) / 25)


def star_h_smaller(T):
    # $(T <= 62.5) ? 2.5 : ((T >= 87.5) ? 0 : (2.5 - (T - 62.5) / (25/2.5)))$
    return 2.5 if T <= 62.5 else (0 if T >= 87.5 else 2.5 - (T - 62.5) / 10)


def test_appA_ugstar_visibility_windows(tmp_path, on_path):
    anim = animate(tmp_path, ugstar_corrected(), "filter", "octa", "ugstar", exec_policy=RUN)
    # octa: (disappear 12.5 75): hidden 12.5 ≤ T < 87.5
    # larger: (disappear 0 12.5) (disappear 50 1000): visible 12.5 ≤ T < 50
    # smaller: (disappear 0 50) (disappear 87.5 1000): visible 50 ≤ T < 87.5
    table = [(0, (True, False, False)), (12.4, (True, False, False)),
             (12.5, (False, True, False)), (25, (False, True, False)),
             (49.9, (False, True, False)), (50, (False, False, True)),
             (75, (False, False, True)), (87.4, (False, False, True)),
             (87.5, (True, False, False)), (125, (True, False, False))]
    for T, expect in table:
        frame = anim.frame(T)
        got = tuple(visible(frame, n) for n in ("octa", "larger", "smaller"))
        assert got == expect, T
        assert visible(frame, "filters", "filter")  # the filter frame is always there


def test_appA_ugstar_stellation_heights(tmp_path, on_path):
    anim = animate(tmp_path, ugstar_corrected(), "filter", "octa", "ugstar", exec_policy=RUN)
    # hand values of the two -h fields
    assert star_h_larger(25) == 1.25 and star_h_larger(37.5) == 2.5
    assert star_h_smaller(75) == 1.25 and star_h_smaller(55) == 2.5
    # an octahedron face (p4 p0 p2) has its centroid at distance 1 from the centre and its
    # corners at √3, so the furthest point is max(√3, 1 + h)
    for name, T, h in [("larger", 12.5, 0.0), ("larger", 25, 1.25), ("larger", 40, 2.5),
                       ("smaller", 55, 2.5), ("smaller", 75, 1.25)]:
        p = piece(anim.frame(T), name)
        # backandforth moves the whole star: ty 1, tz -3, tx on a cspline; measure from there
        c = (vertex(p, "p0") + vertex(p, "p1")) / 2  # opposite corners: the star's centre
        dist = np.linalg.norm(p.world_coords() - c, axis=1).max()
        assert math.isclose(dist, max(math.sqrt(3), 1 + h), rel_tol=1e-7), (name, T)
    # backandforth at T=50: ry 45 + 90·50/125 = 81, ty 1, tz -3, tx on the key at 50: 6
    octa_T = 50
    inst = named(anim, "octa")
    assert_ops(anim.instance_state(inst, octa_T).transforms,
               [("-ry", 81), ("-ty", 1), ("-tz", -3), ("-tx", 6)])


# ================================================================================================
# Appendix A, the robot scene
# ================================================================================================
ROBOT_STRAY = "(180 + 90 * (6 - T))))))$"


def robot_corrected() -> str:
    """The -r field closes one parenthesis more than it opens: drop one."""
    text = (FIXTURES / "robot.ug").read_text()
    assert text.count(ROBOT_STRAY) == 1
    return text.replace(ROBOT_STRAY, "(180 + 90 * (6 - T)))))$")


def test_appA_robot_verbatim_gives_located_error(tmp_path):
    text = (FIXTURES / "robot.ug").read_text()
    path = stage(tmp_path, text)
    with pytest.raises(UfoError) as e:
        parse_file(path)
    lines = text.splitlines()
    row = next(k for k, ln in enumerate(lines) if ROBOT_STRAY in ln)
    # the unmatched ')' is the last one before the closing '$'
    col = lines[row].index(")$") + 1
    assert (e.value.filename, e.value.line, e.value.column) == (str(path), row + 1, col)
    assert "')'" in e.value.message
    assert str(e.value).startswith(f"{path}:{row + 1}:{col}: ")


def robot_params(T):
    """The six fields of the corrected listing, evaluated by hand."""
    h = 65 + T * 15 if T < 2 else (95 if T < 5 else (95 + (T - 5) * 10 if T < 6 else 105))
    r = 0 if T < 1 else (60 * (T - 1) if T < 4 else (180 if T < 6 else 180 + 90 * (6 - T)))
    d = 35 - 70 * T if T < 1 else (35 * (T - 2) if T < 2 else 0)
    e = 5 if T < 1 else (5 + 55 * (T - 1) if T < 2 else 60)
    t = 0 if T < 1 else (90 * (T - 1) if T < 2 else 90)
    a = 30 if T < 4 else (5 + 25 * (5 - T) if T < 5 else (5 + 25 * (T - 7) if T > 7 else 5))
    return {"h": h, "r": r, "d": d, "e": e, "t": t, "a": a}


def test_appA_robot_corrected_runs(tmp_path, on_path):
    anim = animate(tmp_path, robot_corrected(), "plane.shrunk", "mkrobot", exec_policy=RUN)
    # the hand table, for a few times: T=0.5: h 65+7.5, d 35-35; T=1.5: h 87.5, r 30, d -17.5,
    # e 32.5, t 45; T=3: h 95, r 120; T=4.5: a 5+12.5; T=7.5: h 105, r 180-135 = 45, a 17.5
    assert robot_params(0.5) == {"h": 72.5, "r": 0, "d": 0, "e": 5, "t": 0, "a": 30}
    assert robot_params(1.5) == {"h": 87.5, "r": 30, "d": -17.5, "e": 32.5, "t": 45, "a": 30}
    assert robot_params(3) == {"h": 95, "r": 120, "d": 0, "e": 60, "t": 90, "a": 30}
    assert robot_params(4.5) == {"h": 95, "r": 180, "d": 0, "e": 60, "t": 90, "a": 17.5}
    assert robot_params(7.5) == {"h": 105, "r": 45, "d": 0, "e": 60, "t": 90, "a": 17.5}
    for T in (0.5, 1.5, 3, 4.5, 7.5):
        robot = piece(anim.frame(T), "robot")
        for k, v in robot_params(T).items():
            assert math.isclose(vertex(robot, f"p{k}")[0], v, abs_tol=1e-9), (T, k)


def test_appA_robot_plane_flight(tmp_path, on_path):
    anim = animate(tmp_path, robot_corrected(), "plane.shrunk", "mkrobot", exec_policy=RUN)
    plane = named(anim, "plane")
    # at T=8: ry holds its last key 90 (from 7 on), tx on (7 0) (9 392): 196, ty holds 10
    assert_ops(anim.instance_state(plane, 8).transforms,
               [("-sa", 3), ("-rx", 90), ("-tx", 140), ("-ty", 91), ("-tz", 8),
                ("-ry", 90), ("-tx", 196), ("-ty", 10)])
    # the plane's centre (origin of plane.shrunk): (140, 91, 8) → ry 90 → (8, 91, -140) →
    # + (196, 10, 0) = (204, 101, -140)
    p = piece(anim.frame(8), "plane")
    nose = vertex(p, "nose")  # (0,0,1) → ×3 → rx 90 → (0,-3,0) → … → (8, 88, -140) + …
    assert_close(nose, add(ry(add(rx((0, 0, 3), 90), (140, 91, 8)), 90), (196, 10, 0)))
    assert_close(add(ry((140, 91, 8), 90), (196, 10, 0)), (204, 101, -140))
    # (disappear 9 1000)
    assert visible(anim.frame(8.99), "plane")
    assert not visible(anim.frame(9), "plane")
    # the platform: the unit cube scaled 5, 45, 5 and raised 45: it stands on the floor y = 0
    platform = piece(anim.frame(0), "platform")
    ys = platform.world_coords()[:, 1]
    assert (ys.min(), ys.max()) == pytest.approx((0, 90))


def test_appA_robot_through_bump(tmp_path, capsys, on_path):
    stage(tmp_path, robot_corrected(), "plane.shrunk", "mkrobot")
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0.5, 1, 2, "-p", tmp_path / "r",
                         "--allow-exec")
    assert code == 0, err
    for k in range(2):
        text = (tmp_path / f"r.{k}").read_text()
        # floor (1) + platform (6) + plane (2) + robot (2) faces
        assert len(face_statements(tmp_path / f"r.{k}")) == 11
        assert "c colfloor 0.8 40 0.75;" in text.splitlines()
    # without --allow-exec the mexecute is skipped with a warning naming its file and line
    # (semantics §17: the robot is left out, the rest is written)
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0, 1, 1, "-p", tmp_path / "x")
    assert code == 0, err
    row = robot_corrected().splitlines().index("  (mexecute mkrobot \\") + 1
    assert f"{tmp_path / 'scene.ug'}:{row}:" in err and "--allow-exec" in err
    assert len(face_statements(tmp_path / "x.0")) == 9


# ================================================================================================
# Appendix C, the tutorial
# ================================================================================================
C1_PAGE = """\
i page (protopage -ry -45);
...
(move page 0 1
 (linear -ry (0 -90) (1 90) ))
"""

PROTOPAGE = ("def protopage;\n v a 0 0 0;\n v b 1 0 0;\n v c 1 1 0;\n v d 0 1 0;\n"
             " f (a b c d);\nend;\n")


def test_c1_turning_page(tmp_path):
    with pytest.raises(UfoError):  # "..." stands for the rest of a file: not UFO
        parse_text(C1_PAGE, "page.ug")
    anim = animate(tmp_path, C1_PAGE.replace("...\n", PROTOPAGE))
    # "swings at a constant rate from an angle of -135 degrees to an angle of +45 degrees":
    # the page's edge point b = (1,0,0) at T: ry(b, -45 + (-90 + 180 T))
    for T, angle in [(0, -135), (0.25, -90), (0.5, -45), (1, 45), (2, 45)]:
        assert_close(vertex(piece(anim.frame(T), "page"), "b"), ry((1, 0, 0), angle))
    # by hand: ry((1,0,0), -135) = (cos -135, 0, -sin -135) = (-√2/2, 0, √2/2)
    assert_close(vertex(piece(anim.frame(0), "page"), "b"), (-H, 0, H))


C2_SPIN = """\
(mdef spin 0 1
 (linear -ry (0 0) (1 360)))
"""

ROLL_C = """\
(mdef roll 1 1
  (linear -rz (1 0) (2 360))
  (cspline -tx (0 0) (1 50) (2 100) (3 150))
  (cspline -ty (0 0) (1 -50) (2 50) (3 0)))
"""

ROLL_D = ROLL_C  # Appendix D prints the same definition, word for word


@pytest.mark.parametrize("form", [
    "( move object_name start_time duration\n  ( motion_type transformation { (time "
    "param_values) } ) )\n",  # App. C §1
    "(mapply object_name\n  (motion_name starttime duration [optional number of applications] "
    "))\n",  # App. C §3
])
def test_c_general_forms_are_not_ufo(form):
    """The tutorial's general forms are templates, not scenes: a located error, not a crash."""
    with pytest.raises(UfoError) as e:
        CompiledScene(parse_text(form, "form.ug"))
    assert e.value.filename == "form.ug" and e.value.line is not None


def test_c2_spin_parses():
    scene = parse_text(C2_SPIN, "spin.ug")
    (mdef,) = scene.block.statements
    assert (mdef.name, mdef.start, mdef.duration) == ("spin", 0, 1)
    assert [(k.time, k.params) for k in mdef.components[0].keys] == [(0, (0,)), (1, (360,))]


@pytest.mark.parametrize("roll", [ROLL_C, ROLL_D], ids=["tutorial", "manpage"])
def test_c2_roll_window_hides_times_0_and_3(tmp_path, roll):
    text = ("def protocube;\n  include cube;\nend;\ni ball (protocube);\n" + roll
            + "(mapply ball (roll 0 10))\n")
    anim = animate(tmp_path, text)
    ball = named(anim, "ball")

    def at(T):
        return anim.instance_state(ball, T).transforms

    # global 0…10 is local 1…2 (the "visible" interval): local = 1 + T/10
    assert at(-1) == []  # not started: nothing, not the values at local 0
    # local 1: the keys at 1: rz 0, tx 50, ty -50 (not the never-reached keys at 0)
    assert_ops(at(0), [("-rz", 0), ("-tx", 50), ("-ty", -50)])
    # local 1.5: Catmull–Rom at u = 1/2 (weights -1/16, 9/16, 9/16, -1/16):
    #   tx = -0 + 9/16·50 + 9/16·100 - 1/16·150 = (450 + 900 - 150)/16 = 75
    #   ty = -0 + 9/16·(-50) + 9/16·50 - 1/16·0 = 0
    assert_ops(at(5), [("-rz", 180), ("-tx", 75), ("-ty", 0)])
    # local 2: the keys at 2: rz 360, tx 100, ty 50; after: held (never the keys at 3)
    for T in (10, 15, 100):
        assert_ops(at(T), [("-rz", 360), ("-tx", 100), ("-ty", 50)])
    # "they will still be active in shaping the curve": with (0 -100) in place of (0 0), tx at
    # local 1.5 gains f0·(-100) = -1/16·(-100) = 6.25
    (tmp_path / "b").mkdir()
    anim2 = animate(tmp_path / "b", text.replace("-tx (0 0)", "-tx (0 -100)"))
    assert_ops(anim2.instance_state(named(anim2, "ball"), 5).transforms[1:2], [("-tx", 81.25)])


COPYCUBE = """\
def protocube;
  include cube;
end;
(mdef spin 0 1
 (linear -ry (0 0) (1 360)))
i copycube (protocube -tx 10);
(mapply copycube
  (spin 0 45 3))
"""


def test_c3_copycube_three_spins_at_distance_10(tmp_path):
    anim = animate(tmp_path, COPYCUBE)
    inst = named(anim, "copycube")
    # each spin: 360° over 45 units; they start at 0, 45, 90 and the third ends at 135
    assert_ops(anim.instance_state(inst, 22.5).transforms, [("-tx", 10), ("-ry", 180)])
    assert_ops(anim.instance_state(inst, 50).transforms,
               [("-tx", 10), ("-ry", 360), ("-ry", 40)])  # 5/45 of a turn = 40°
    assert_ops(anim.instance_state(inst, 100).transforms,
               [("-tx", 10), ("-ry", 360), ("-ry", 360), ("-ry", 80)])
    for T in (135, 200):
        assert_ops(anim.instance_state(inst, T).transforms,
                   [("-tx", 10), ("-ry", 360), ("-ry", 360), ("-ry", 360)])
    for T in (0, 10, 22.5, 44.99, 45, 60, 90, 112.5, 134.99, 135, 200):
        c = centre(piece(anim.frame(T), "copycube"))
        assert math.isclose(float(np.linalg.norm(c)), 10, rel_tol=1e-12)  # "at a distance of 10"
        assert_close(c, ry((10, 0, 0), 8 * min(T, 135)))  # 360/45 = 8° per time unit
    # "Each spin will begin where the prior one left off": no jump at 45 or 90
    for T in (45, 90):
        before = centre(piece(anim.frame(T - 1e-7), "copycube"))
        assert_close(before, centre(piece(anim.frame(T), "copycube")), 1e-4)


def test_c3_three_quarter_turns_end_at_270(tmp_path):
    """§2.5: "three repetitions of a 90° rotation would result in the object rotating from 0° to
    270°, instead of from 0° to 90° three times in succession"."""
    anim = animate(tmp_path, COPYCUBE.replace("(1 360)", "(1 90)"))
    inst = named(anim, "copycube")
    assert_ops(anim.instance_state(inst, 135).transforms,
               [("-tx", 10), ("-ry", 90), ("-ry", 90), ("-ry", 90)])
    # ry((10,0,0), 270) = (10cos270, 0, -10sin270) = (0, 0, 10)
    assert_close(centre(piece(anim.frame(135), "copycube")), (0, 0, 10))
    assert_close(centre(piece(anim.frame(90), "copycube")), (-10, 0, 0))  # 180° after two


CUBEARRAY = """\
a cubearray (protocube) 10 -tx 1 ;
(move cubearray 0 1
  (linear -tx (0 0) (1 9))
"""


def test_c3_cubearray_spacing_1_then_10(tmp_path):
    with pytest.raises(UfoError):  # the listing leaves the move unclosed
        parse_text(CUBEARRAY, "arr.ug")
    text = "def protocube;\n  include cube;\nend;\n" + CUBEARRAY.rstrip() + ")\n"
    anim = animate(tmp_path, text)
    arr = named(anim, "cubearray")
    # the motion is appended to the increment: -tx 1, then -tx 9T
    st = anim.instance_state(arr, 0.5)
    assert ops(st.transforms) == [] and ops(st.increment) == [("-tx", 1), ("-tx", 4.5)]
    for T, gap in [(0, 1), (0.5, 5.5), (1, 10), (3, 10)]:
        centres = sorted(centre(p)[0] for p in pieces(anim.frame(T), "cubearray"))
        assert_close(centres, [k * gap for k in range(10)])  # copy 0 stays at the origin


def test_c3_moving_the_whole_array(tmp_path):
    text = """\
def protocube;
  include cube;
end;
(mdef spin 0 1
 (linear -ry (0 0) (1 360)))
def cubearray_def;
  a cubearray (protocube) 10 -tx 1 ;
end;
i cubearray_instance (cubearray_def);
(mapply cubearray_instance
  (spin 0 45 3))
"""
    anim = animate(tmp_path, text)
    for T in (0, 11.25, 50):
        got = sorted(tuple(np.round(centre(p), 9)) for p in
                      pieces(anim.frame(T), "cubearray_instance", "cubearray"))
        # the whole row turns about the origin: copy k at ry((k,0,0), 8T)
        want = sorted(tuple(np.round(ry((k, 0, 0), 8 * T), 9)) for k in range(10))
        assert_close(got, want)
    # at T = 11.25 (90°) the row lies along -z
    ends = [centre(p) for p in pieces(anim.frame(11.25), "cubearray_instance", "cubearray")]
    assert min(c[2] for c in ends) == pytest.approx(-9)


def test_c3_array_of_spinning_cubes(tmp_path):
    text = """\
def protocube;
  include cube;
end;
(mdef spin 0 1
 (linear -ry (0 0) (1 360)))
def spinning_cube;
  i temp_cube (protocube);
  (mapply temp_cube (spin 0 45 3))
end;
a cubearray (spinning_cube) 10 -tx 3;
"""
    anim = animate(tmp_path, text)
    # at T = 11.25 every cube has turned 90° about its own centre, which stays at (3k, 0, 0)
    ps = pieces(anim.frame(11.25), "cubearray", "temp_cube")
    assert len(ps) == 10
    for p in ps:
        k = p.copies[0]
        assert_close(centre(p), (3 * k, 0, 0))
        assert_close(vertex(p, "p7"), add(ry((1, 1, 1), 90), (3 * k, 0, 0)))  # (1,1,-1)+3k


BALL = """\
(mapply ball
  (bounce 0 50 4)
  (pop 200 10))
"""


def test_c3_ball_bounces_then_pops(tmp_path):
    parse_text(BALL, "ball.ug")  # the fragment parses (its names are resolved later)
    # completed with a ball and two motions of our own: a bounce hops 1 along x, 2 high;
    # a pop swells the ball from 1 to 3 times its size
    text = ("def protocube;\n  include cube;\nend;\ni ball (protocube);\n"
            "(mdef bounce 0 1 (linear -tx (0 0) (1 1)) (linear -ty (0 0) (0.5 2) (1 0)))\n"
            "(mdef pop 0 1 (linear -sa (0 1) (1 3)))\n" + BALL)
    anim = animate(tmp_path, text)
    ball = named(anim, "ball")

    def at(T):
        return anim.instance_state(ball, T).transforms

    one = [("-tx", 1), ("-ty", 0)]  # a finished bounce
    assert_ops(at(25), [("-tx", 0.5), ("-ty", 2)])
    # "Each of the four bounces will start from the final position of the previous one"
    assert_ops(at(75), [*one, ("-tx", 0.5), ("-ty", 2)])
    assert_ops(at(175), [*one * 3, ("-tx", 0.5), ("-ty", 2)])
    assert_ops(at(199), [*one * 3, ("-tx", 0.98), ("-ty", 0.08)])  # local 49/50
    # "At time 200, the ball will pop once, taking ten units to do so"
    assert_ops(at(200), [*one * 4, ("-sa", 1)])
    assert_ops(at(205), [*one * 4, ("-sa", 2)])
    assert_ops(at(300), [*one * 4, ("-sa", 3)])
    assert_close(centre(piece(anim.frame(75), "ball")), (1.5, 2, 0))


LEAP = """\
(mdef leap_and_spin 0 25
  (step -tx (0 0) (5 10) (10 20) (15 30))
  (step -ty (0 0) (5 10) (10 20) (15 30))
  (spin 15 10 1))
"""


def test_c4_leap_and_spin(tmp_path):
    text = ("def protocube;\n  include cube;\nend;\ni hopper (protocube);\n" + C2_SPIN + LEAP
            + "(mapply hopper (leap_and_spin 0 25))\n")
    anim = animate(tmp_path, text)
    hop = named(anim, "hopper")

    def at(T):
        return anim.instance_state(hop, T).transforms

    # steps every 5 units along the diagonal; no spin before local 15
    assert_ops(at(0), [("-tx", 0), ("-ty", 0)])
    assert_ops(at(4.99), [("-tx", 0), ("-ty", 0)])
    assert_ops(at(5), [("-tx", 10), ("-ty", 10)])
    assert_ops(at(10), [("-tx", 20), ("-ty", 20)])
    assert_ops(at(14.99), [("-tx", 20), ("-ty", 20)])
    # from the third step (at 15) the nested spin runs for 10: 36° per unit
    assert_ops(at(15), [("-tx", 30), ("-ty", 30), ("-ry", 0)])
    assert_ops(at(20), [("-tx", 30), ("-ty", 30), ("-ry", 180)])
    for T in (25, 40):
        assert_ops(at(T), [("-tx", 30), ("-ty", 30), ("-ry", 360)])
    assert_close(centre(piece(anim.frame(12), "hopper")), (20, 20, 0))


TWINKLE = """\
(mdef twinkle 0 10
  (disappear 0 5)
  (appear 5 5))

(mapply object_name
  (twinkle 0 10 50))
"""


def test_c4_twinkle(tmp_path):
    text = "def protocube;\n  include cube;\nend;\ni object_name (protocube);\n" + TWINKLE
    anim = animate(tmp_path, text)
    obj = named(anim, "object_name")

    def seen(T):
        return anim.instance_state(obj, T).visible

    # "disappearing for five time units every ten time units, with a total of 50 such twinkles"
    for k in range(50):
        assert not seen(10 * k) and not seen(10 * k + 2.5) and not seen(10 * k + 4.99), k
        assert seen(10 * k + 5) and seen(10 * k + 7.5) and seen(10 * k + 9.99), k
    # after the fiftieth (which ends at 500) the object stays visible; before 0 too
    for T in (-1, 500, 503, 1000):
        assert seen(T), T
    # and the frames agree
    assert not visible(anim.frame(492.5), "object_name")
    assert visible(anim.frame(502.5), "object_name")


def test_c4_twinkle_without_appear_is_the_same(tmp_path):
    """"The appear in the mdef above is not really necessary, as the object will appear anyway
    when the disappear expires.\""""
    text = ("def protocube;\n  include cube;\nend;\ni object_name (protocube);\n"
            + TWINKLE.replace("\n  (appear 5 5))", ")"))
    anim = animate(tmp_path, text)
    obj = named(anim, "object_name")
    for T in np.arange(-5, 520, 1.25):
        assert anim.instance_state(obj, T).visible is not (0 <= T < 500 and T % 10 < 5), T


def test_c4_move_disappear_without_window(tmp_path):
    text = ("def protocube;\n  include cube;\nend;\ni object_name (protocube);\n"
            "(move object_name  \n  (disappear 0 5))\n")
    anim = animate(tmp_path, text)
    obj = named(anim, "object_name")
    # "makes the object disappear from time 0 to time 5"
    for T, s in [(-1, True), (0, False), (4.99, False), (5, True), (50, True)]:
        assert anim.instance_state(obj, T).visible is s, T


SQUID = """\
def body;
  include body_file;
end;
def tentacle;
  include tentacle_file;
end;
def squid;
  i (body);
  (meval
    i (tentacle -rx $360*T + 120$);
    i (tentacle -ry $360*T + 240$);
    i (tentacle -rz $360*T + 360$);
  )
end;
"""


def test_c5_squid_tentacles(tmp_path):
    parse_text(SQUID, "squid.ug", base_dir=FIXTURES)  # the listing alone parses
    anim = animate(tmp_path, SQUID + "i squid (squid);\n", "body_file", "tentacle_file")
    tip = (1, 2, 3)  # the tentacle's tip in tentacle_file
    for T in (0, 0.25, 0.5):
        tips = sorted(tuple(vertex(p, "tip")) for p in pieces(anim.frame(T), "squid",
                                                                   "tentacle"))
        a = 360 * T
        want = sorted([rx(tip, a + 120), ry(tip, a + 240), rz(tip, a + 360)])
        assert_close(tips, want)
        # the body does not move
        assert_close(vertex(piece(anim.frame(T), "squid", "body"), "top"), (0, 2, 0))
    # T = 0.25: rx 210 takes (1,2,3) to (1, 2cos210 - 3sin210, 2sin210 + 3cos210)
    #         = (1, -√3 + 1.5, -1 - 1.5√3)
    s3 = math.sqrt(3)
    assert_close(rx(tip, 210), (1, -s3 + 1.5, -1 - 1.5 * s3))


C6_SHAPE = """\
def shape;
  (mexecute
    ugrunc -t $T/100$ < cube)
end;
"""


def test_c6_truncation_grows_with_time(tmp_path, on_path):
    # "ugrunc" is the tutorial's spelling; the fixture passes it on to ugtrunc
    anim = animate(tmp_path, C6_SHAPE + "i shape (shape);\n", "cube", "ugtrunc", "ugrunc",
                   exec_policy=RUN)
    for T in (0, 50, 100):
        t = T / 100
        p = piece(anim.frame(T), "shape")
        assert_close(vertex(p, "p0_p4"), trunc_point((-1, -1, -1), (1, -1, -1), t))
    # T=50: t=0.5: p0 + 0.25·(2,0,0) = (-0.5, -1, -1)
    assert_close(vertex(piece(anim.frame(50), "shape"), "p0_p4"), (-0.5, -1, -1))


C7_FOO = """\
def foo;
  (mexecute echo "ugplot -ep 10 20 -30 -va $T*5+5$" > renderfile)
end;
"""

C7_FOO_TS = """\
def foo;
(mexecute echo "ugplot -di -sf -ep 10 20 -30 -va $T*5+5$; mv rast.iv /usr/tmp/raster.$TS" > renderfile)
end;
"""  # noqa: E501 (verbatim)

C7_INPUT = "def protocube;\n  include cube;\nend;\ni cube (protocube);\n"


@pytest.mark.parametrize("line", ["ugplot -ep 10 20 -30",  # App. C §7
                                  "ugplot -sa -ep 10 20 -30 -va 40"])  # §4.2
def test_c7_renderfile_is_read_for_each_frame(tmp_path, capsys, on_path, monkeypatch, line):
    """`bump inputfile 0 1 5 -r renderfile`: every frame is cat through the command line the
    renderfile holds ("cat bumpout.xxx | ugplot -sa -ep 10 20 -30 -va 40", §4.2)."""
    monkeypatch.chdir(tmp_path)
    stage(tmp_path, C7_INPUT, "ugplot", name="inputfile")
    (tmp_path / "renderfile").write_text(line + "\n")
    code, err = run_bump(capsys, "inputfile", 0, 1, 5, "-r", "renderfile")
    assert code == 0, err
    args = line.removeprefix("ugplot ")
    assert (tmp_path / "ugplot.log").read_text().splitlines() == [f"{args} faces=6"] * 5
    assert not list(tmp_path.glob("inputfile.*"))  # nothing written: the frames were rendered


def run_c7_camera(tmp_path, capsys, monkeypatch, scene):
    monkeypatch.chdir(tmp_path)
    stage(tmp_path, C7_INPUT + scene, "ugplot", name="inputfile")
    (tmp_path / "renderfile").write_text("ugplot -ep 10 20 -30 -va 0\n")  # before frame 0
    code, err = run_bump(capsys, "inputfile", 0, 1, 5, "-r", "renderfile", "--allow-exec")
    assert code == 0, err
    # "frame number 0 would be rendered with view angle 5, frame number 1 with view angle 10,
    # and so forth": T*5+5 at T = 0…4
    return (tmp_path / "ugplot.log").read_text().splitlines()


def test_c7_mexecute_rewrites_the_renderfile_instanced(tmp_path, capsys, on_path, monkeypatch):
    log = run_c7_camera(tmp_path, capsys, monkeypatch, C7_FOO + "i (foo);\n")
    assert log == [f"-ep 10 20 -30 -va {5 * k + 5} faces=6" for k in range(5)]


def test_c7_mexecute_rewrites_the_renderfile_verbatim(tmp_path, capsys, on_path, monkeypatch):
    """The report's def foo is not instanced (it holds no geometry; it is there for its side
    effect), and bump evaluated every meval/mexecute def for each frame (§4.2.6)."""
    log = run_c7_camera(tmp_path, capsys, monkeypatch, C7_FOO)
    assert log == [f"-ep 10 20 -30 -va {5 * k + 5} faces=6" for k in range(5)]


def test_c7_unpaired_dollar_is_left_to_the_shell():
    scene = parse_text(C7_FOO_TS, "foo.ug")
    (tpl,) = list(scene.block.definitions()[0].block.walk(Template))
    # $T*5+5$ is a field; the lone $ of $TS is shell text
    assert render(tpl.parts, 1) == (' echo "ugplot -di -sf -ep 10 20 -30 -va 10; mv rast.iv '
                                    '/usr/tmp/raster.$TS" > renderfile')


def test_c7_multiline_renderfile(tmp_path, capsys, on_path, monkeypatch):
    """The default sequence of §7 as a renderfile, with stand-ins for the Ikonas display
    (iv) and the VAS-IV record signal (a file in place of /dev/ttyh4)."""
    monkeypatch.chdir(tmp_path)
    stage(tmp_path, C7_INPUT, "ugplot", name="inputfile")
    (tmp_path / "renderfile").write_text(
        "ugplot -di -sf; \\\ntrue rast.iv; \\\necho \\' >> ttyh4; \\\nsleep 0;\n")
    code, err = run_bump(capsys, "inputfile", 0, 1, 3, "-r", "renderfile")
    assert code == 0, err
    assert (tmp_path / "ugplot.log").read_text().splitlines() == ["-di -sf faces=6"] * 3
    assert (tmp_path / "ttyh4").read_text() == "'\n" * 3  # one record signal per frame


def test_c7_prefix_writes_files_and_overrides_renderfile(tmp_path, capsys, on_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    stage(tmp_path, C7_INPUT, "ugplot", name="inputfile")
    (tmp_path / "renderfile").write_text("ugplot -ep 10 20 -30\n")
    code, err = run_bump(capsys, "inputfile", 0, 1, 5, "-p", "foo", "-r", "renderfile")
    assert code == 0, err
    # "five ... UFO-format output files named "foo.0" through "foo.4""
    assert sorted(p.name for p in tmp_path.glob("foo*")) == [f"foo.{k}" for k in range(5)]
    assert not (tmp_path / "ugplot.log").exists()  # "-p will override the -r option"
    for k in range(5):
        assert_same_points(frame_points(tmp_path / f"foo.{k}"), CUBE)


CAMERA_TRACK = """\
(mdef track_right 0 100
  (linear -tx (0 -5) (100 5)))
(mapply -ep
  (track_right 0 100))
(mapply -vc
  (track_right 0 100))
"""

CAMERA_CIRCLE = """\
(move -ep 0 100
  (step -tx (0 50))
  (linear -ry (0 0) (100 360)))
(move -va 0 100
  (linear -sa (0 90) (100 30)))
"""


def test_c8_camera_tracks_right(tmp_path):
    # the camera the motions start from: eye on the z axis looking at the origin
    anim = animate(tmp_path, C7_INPUT + "cam -ep 0 0 20 -vc 0 0 0;\n" + CAMERA_TRACK)
    # "slide the camera right from -5 on the x-axis to +5 over one hundred time units", eye and
    # view centre together
    for T, x in [(0, -5), (25, -2.5), (50, 0), (100, 5), (150, 5)]:
        cs = anim.camera_state(T)
        assert_close(cs.eye, (x, 0, 20))
        assert_close(cs.center, (x, 0, 0))
    assert_close(anim.camera_state(-1).eye, (0, 0, 20))  # not started: as the file says


def test_c8_camera_circles_at_50_and_zooms(tmp_path):
    anim = animate(tmp_path, C7_INPUT + CAMERA_CIRCLE)
    for T in (0, 12.5, 25, 50, 75, 100):
        cs = anim.camera_state(T)
        # the eye point (the origin, no cam statement) moved 50 along x, then turned 3.6·T
        assert_close(cs.eye, ry((50, 0, 0), 3.6 * T))
        assert math.isclose(float(np.linalg.norm(cs.eye)), 50, rel_tol=1e-12)
        # "zooming in from va=90 to va=30", -va assumed 1 at first and scaled
        assert cs.view_angle[0] == pytest.approx(90 - 60 * T / 100)
    # by hand: T=25 → 90°: (50cos90, 0, -50sin90) = (0, 0, -50); T=50 → (-50, 0, 0)
    assert_close(anim.camera_state(25).eye, (0, 0, -50))
    assert_close(anim.camera_state(50).eye, (-50, 0, 0))
    assert anim.camera_state(-1).view_angle[0] == pytest.approx(1)  # before: the initial 1


def test_c8_camera_in_written_frames(tmp_path, capsys):
    path = stage(tmp_path, C7_INPUT + "cam -ep 0 0 20 -vc 0 0 0;\n" + CAMERA_TRACK)
    code, err = run_bump(capsys, path, 0, 50, 3, "-p", tmp_path / "cam")
    assert code == 0, err
    for k, x in enumerate((-5, 0, 5)):
        cams = [ln for ln in (tmp_path / f"cam.{k}").read_text().splitlines()
                if ln.startswith("cam")]
        assert len(cams) == 1
        scene = parse_text(cams[0], "cam")
        (cam,) = scene.block.statements
        opts = {o.op: o.args for o in cam.options}
        assert_close(opts["-ep"], (x, 0, 20))
        assert_close(opts["-vc"], (x, 0, 0))


# ================================================================================================
# Appendix D, the manual page
# ================================================================================================
D_MAPPLY = """\
i cube (protocube);
(mdef spin 0 1
  (linear -ry (0 0) (1 360)))
(mapply cube (spin 50 100))
"""

D_MOVE = """\
i cube (protocube);
(move cube 50 100
  (linear -ry (50 0) (150 360)))
"""

# protocube is not shown; a 4×2×2 box (the library cube stretched in x) makes every turn visible
D_PROTOCUBE = "def protocube;\n  def unit;\n    include cube;\n  end;\n  i (unit -sx 2);\nend;\n"


def box_extent(points):
    pts = np.asarray(points)
    return pts[:, 0].max(), pts[:, 2].max()


def test_d_spin_mapply_and_move_give_identical_frames(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    pa, pb = stage(a, D_PROTOCUBE + D_MAPPLY), stage(b, D_PROTOCUBE + D_MOVE)
    assert run_bump(capsys, pa, 0, 12.5, 15, "-p", a / "f")[0] == 0  # T = 0 … 175
    assert run_bump(capsys, pb, 0, 12.5, 15, "-p", b / "f")[0] == 0
    for k in range(15):
        fa, fb = frame_points(a / f"f.{k}"), frame_points(b / f"f.{k}")
        assert_close(fa, fb, 1e-6)  # same points, in the same order
        assert (a / f"f.{k}").read_text() == (b / f"f.{k}").read_text(), f"frame {k}"
        T = 12.5 * k
        # "spins from 0 to 360 degrees in the time from 50 to 150"
        angle = 0 if T < 50 else 360 * (min(T, 150) - 50) / 100
        c, s = abs(math.cos(math.radians(angle))), abs(math.sin(math.radians(angle)))
        # the box's half-extents 2, 1 (x, z) turned by angle: x 2|cos|+|sin|, z 2|sin|+|cos|
        assert_close(box_extent(fa), (2 * c + s, 2 * s + c), 1e-6)


def test_d_samplefile_five_frames(tmp_path, capsys):
    path = stage(tmp_path, D_PROTOCUBE + D_MAPPLY, name="samplefile")
    prefix = tmp_path / "usr" / "tmp" / "foo"
    code, err = run_bump(capsys, path, 0, 25, 5, "-p", prefix)
    assert code == 0, err
    assert sorted(p.name for p in prefix.parent.iterdir()) == [f"foo.{k}" for k in range(5)]
    # T = 0, 25, 50, 75, 100: only at 75 (90°) is the box turned side on (x 1, z 2); at 100
    # it has turned 180° and looks as before
    ext = [box_extent(frame_points(prefix.parent / f"foo.{k}")) for k in range(5)]
    assert_close(ext, [(2, 1), (2, 1), (2, 1), (1, 2), (2, 1)], 1e-6)


def test_d_fragments_parse():
    """The man page's general forms are templates (italic words), not UFO; the examples are."""
    for text in (D_MAPPLY, D_MOVE, ROLL_D):
        parse_text(text, "d.ug")
    head = parse_text(D_MAPPLY, "d.ug").block.statements
    assert [type(s).__name__ for s in head] == ["Instance", "MotionDef", "MApply"]
    assert head[2].components[0].name == "spin"
    assert (head[2].components[0].start, head[2].components[0].duration) == (50, 100)


def test_report_transform_ops_in_bnf_parse():
    """Appendix B's t_form list: every flag is accepted in a motion component."""
    flags = {"-sx": 1, "-sy": 1, "-sz": 1, "-sa": 1, "-sv": 4, "-tx": 1, "-ty": 1, "-tz": 1,
             "-ta": 3, "-tv": 4, "-rx": 1, "-ry": 1, "-rz": 1, "-ra": 1, "-rv": 4,
             "-M3": 9, "-M4": 16}
    for flag, n in flags.items():
        vals = " ".join(["1"] * n)
        scene = parse_text(f"(mdef m 0 1 (linear {flag} (0 {vals}) (1 {vals})))", "b.ug")
        comp = scene.block.statements[0].components[0]
        assert comp.op == flag and len(comp.keys[0].params) == n
