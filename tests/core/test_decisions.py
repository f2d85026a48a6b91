"""One test per reading of docs/semantics.md (issue 2, "Show" (b)).

Each test is named after the reading it pins (``test_dNN_…``) and checks one rule, with the
expected values worked out by hand in the comments. Reading 7 (Y-up to Blender's Z-up) concerns
only the Blender importer and is tested there, not here.

Rotations are written out from first principles (right-handed, degrees): ``-rz 90`` takes +x to
+y, ``-rx 90`` takes +y to +z, ``-ry 90`` takes +z to +x.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from bump_blender.cli.bump import main as bump
from bump_blender.core.engine.colors import DEFAULT_RGBA, rgba
from bump_blender.core.engine.compiled_scene import CompiledScene, ExecNotAllowed
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.errors import UfoError
from bump_blender.core.limits import Limits
from bump_blender.core.ufo.model import Definition, Instance, MApply, MotionDef, Move, Template
from bump_blender.core.ufo.parser import parse_file, parse_text
from bump_blender.core.ufo.template import render, render_mapped

RUN = ExecPolicy.RUN  # mexecute allowed

CUBE = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]  # the library cube
TRI = "def tri;\n  v a 0 0 0;\n  v b 1 0 0;\n  v c 0 1 0;\n  f (a b c);\nend;\n"
PROTO = "def protocube;\n  include cube;\nend;\n"
H2 = math.sqrt(2) / 2


# --- helpers --------------------------------------------------------------------------------------
def assert_close(actual, expected, tol=1e-9):
    np.testing.assert_allclose(np.asarray(actual, float), np.asarray(expected, float), atol=tol,
                               rtol=0)


def ops(transforms):
    return [(t.op, *t.args) for t in transforms]


def assert_ops(transforms, expected, tol=1e-9):
    got = ops(transforms)
    assert [g[0] for g in got] == [e[0] for e in expected], (got, expected)
    for g, e in zip(got, expected, strict=True):
        assert_close(g[1:], e[1:], tol)


def anim_of(text: str, tmp_path: Path | None = None, **kw) -> CompiledScene:
    if tmp_path is None:
        return CompiledScene(parse_text(text, "scene.ug"), **kw)
    path = tmp_path / "scene.ug"
    path.write_text(text)
    return CompiledScene(parse_file(path), **kw)


def named(anim: CompiledScene, name: str) -> Instance:
    found = [i for i in anim.root.instances if i.name == name] or [
        i for i in anim.uses if i.name == name]
    assert len(found) == 1, name
    return found[0]


def tlist(anim, name, T):
    return anim.instance_state(named(anim, name), T).transforms


def pieces(frame, *names):
    return [p for p in frame.pieces if tuple(i.name or i.def_name for i in p.path) == names]


def piece(frame, *names):
    (p,) = pieces(frame, *names)
    return p


def vertex(p, name):
    return p.world_coords()[p.scope.vertex_index[name]]


def centre(p):
    return p.world_coords().mean(axis=0)


def newell(points) -> np.ndarray:
    """The normal of a polygon by Newell's method (right-hand rule on the vertex order)."""
    n = np.zeros(3)
    pts = np.asarray(points, float)
    for p, q in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        n += ((p[1] - q[1]) * (p[2] + q[2]), (p[2] - q[2]) * (p[0] + q[0]),
              (p[0] - q[0]) * (p[1] + q[1]))
    return n


def run_bump(capsys, *args):
    code = bump([str(a) for a in args])
    return code, capsys.readouterr().err


def frame_faces(path: Path):
    """A written frame parsed back: (colour statement, outline points) per face."""
    fr = CompiledScene(parse_file(path)).frame(0)
    return [(col, contours[0]) for col, contours, _ in fr.faces()]


# ================================================================================================
# Static language (1–6)
# ================================================================================================
def test_d01_comments_anywhere_including_bump_statements():
    text = """{ head {nested} }
def {a} tri {b} ; v a 0 0 0; v {c} b 1 0 0; v c 0 {d} 1 0; f ( a {e} b c ) ; end {f};
i {g} t ( {h} tri {i} -tx {j} 1 ) ;
( {k} move {l} t {m} 0 {n} 2 {o}
  ( {p} linear {q} -ty {r} ( 0 {s} 0 ) ( {t} 2 4 {u {v}} ) {w} ) {x} )
"""
    anim = anim_of(text)
    # the move still reads (linear -ty (0 0) (2 4)) over 0…2: at T=1 ty = 2
    assert_ops(tlist(anim, "t", 1), [("-tx", 1), ("-ty", 2)])


def test_d01_comments_nest():
    anim = anim_of("{ outer { inner } still a comment; v x 1 2 3; }\n" + TRI + "i (tri);\n")
    assert [p.scope.vertex_names for p in anim.frame(0).pieces] == [["a", "b", "c"]]
    with pytest.raises(UfoError) as e:
        parse_text("{ a { b }\n v x 0 0 0;\n", "open.ug")
    assert (e.value.line, e.value.column) == (1, 1)  # the comment that never closes


def test_d01_keyword_names_in_name_positions():
    text = ("c_rgb f 1 0 0;\nv i 0 0 0;\nv def 1 0 0;\nv end 0 1 0;\n"
            "f end (i def end) f;\n")
    ((col, (outline,), _),) = list(anim_of(text).frame(0).faces())
    assert col.name == "f" and rgba(col) == (1, 0, 0, 1)
    assert_close(outline, [(0, 0, 0), (1, 0, 0), (0, 1, 0)])


def test_d01_names_are_case_sensitive():
    text = ("c b 0.25;\nc B 0.75;\n" + TRI.replace("f (a b c);", "f (a b c) b;\n  f (a c b) B;")
            + "i (tri);\n")
    cols = [col for col, _, _ in anim_of(text).frame(0).faces()]
    assert [(c.name, rgba(c)) for c in cols] == [("b", (0.25, 0.25, 0.25, 1)),
                                                 ("B", (0.75, 0.75, 0.75, 1))]


def test_d01_face_first_contour_is_outline_rest_are_holes():
    text = ("v o1 0 0 0; v o2 4 0 0; v o3 4 4 0; v o4 0 4 0;\n"
            "v h1 1 1 0; v h2 1 3 0; v h3 3 3 0; v h4 3 1 0;\n"
            "f (o1 o2 o3 o4) (h1 h2 h3 h4);\n")
    ((_, contours, p),) = list(anim_of(text).frame(0).faces())
    assert len(contours) == 2
    assert_close(contours[0], [(0, 0, 0), (4, 0, 0), (4, 4, 0), (0, 4, 0)])
    assert_close(contours[1], [(1, 1, 0), (1, 3, 0), (3, 3, 0), (3, 1, 0)])
    assert p.scope.faces.face_count == 1


def test_d01_cpp_line_markers_set_error_positions():
    with pytest.raises(UfoError) as e:
        parse_text('v A 0 0 0;\n# 40 "orig.ug"\nv B 1 2;\n', "cpp.ug")
    # the line after the marker is line 40 of orig.ug; the ';' after "2" is column 8
    assert (e.value.filename, e.value.line, e.value.column) == ("orig.ug", 40, 8)


def test_d02_transforms_apply_left_to_right():
    # b = (1,0,0): "-tx 1 -rz 90": (2,0,0) then turned to (0,2,0);
    # "-rz 90 -tx 1": (0,1,0) then moved to (1,1,0)
    anim = anim_of(TRI + "i p (tri -tx 1 -rz 90);\ni q (tri -rz 90 -tx 1);\n")
    fr = anim.frame(0)
    assert_close(vertex(piece(fr, "p"), "b"), (0, 2, 0))
    assert_close(vertex(piece(fr, "q"), "b"), (1, 1, 0))


def test_d02_right_handed_degrees():
    anim = anim_of(TRI + "i z (tri -rz 90);\ni x (tri -rx 90);\ni y (tri -ry 90);\n"
                   "i y30 (tri -ry 30);\n")
    fr = anim.frame(0)
    assert_close(vertex(piece(fr, "z"), "b"), (0, 1, 0))  # +x → +y
    assert_close(vertex(piece(fr, "x"), "c"), (0, 0, 1))  # +y → +z
    assert_close(vertex(piece(fr, "y"), "b"), (0, 0, -1))  # +x → -z (and +z → +x)
    # degrees, not radians: (cos 30, 0, -sin 30)
    assert_close(vertex(piece(fr, "y30"), "b"), (math.sqrt(3) / 2, 0, -0.5))


def test_d02_M4_row_vector_translation_in_fourth_row():
    # row vector p' = [x y z 1]·M: a turn x→y in the upper 3×3 rows, then (5 6 7) in row 4
    text = TRI + "i m (tri -M4 0 1 0 0  -1 0 0 0  0 0 1 0  5 6 7 1);\n"
    p = piece(anim_of(text).frame(0), "m")
    assert_close(vertex(p, "a"), (5, 6, 7))
    # b = (1,0,0): [1 0 0 1]·M = row1 + row4 = (0,1,0) + (5,6,7)
    assert_close(vertex(p, "b"), (5, 7, 7))
    # c = (0,1,0): row2 + row4 = (-1,0,0) + (5,6,7)
    assert_close(vertex(p, "c"), (4, 6, 7))


def test_d02_M3_row_vector():
    # [x y z]·M with rows (0 1 0) (-1 0 0) (0 0 2): b=(1,0,0) → (0,1,0); c=(0,1,0) → (-1,0,0)
    text = TRI + "i m (tri -M3 0 1 0 -1 0 0 0 0 2);\n"
    p = piece(anim_of(text).frame(0), "m")
    assert_close(vertex(p, "b"), (0, 1, 0))
    assert_close(vertex(p, "c"), (-1, 0, 0))


def test_d02_mirror_flips_winding_negative_scale_does_not(tmp_path, capsys):
    text = TRI + "i plain (tri);\ni mirror (tri -mx);\ni negscale (tri -sx -1);\n"
    fr = anim_of(text).frame(0)
    faces = {p.path[-1].name: contours[0] for _, contours, p in fr.faces()}
    # the triangle (a b c) faces +z: normal (1,0,0)×(0,1,0) = +z
    assert np.sign(newell(faces["plain"])[2]) == 1
    # -mx moves b to (-1,0,0) and reverses the order: still facing +z (front kept)
    assert np.sign(newell(faces["mirror"])[2]) == 1
    assert_close(faces["mirror"], [(0, 1, 0), (-1, 0, 0), (0, 0, 0)])
    # -sx -1 moves b the same way but keeps the order: it now faces -z (inside out)
    assert np.sign(newell(faces["negscale"])[2]) == -1
    assert_close(faces["negscale"], [(0, 0, 0), (-1, 0, 0), (0, 1, 0)])
    # and the written frame keeps the same orders
    (tmp_path / "s.ug").write_text(text)
    assert run_bump(capsys, tmp_path / "s.ug", 0, 1, 1, "-p", tmp_path / "o")[0] == 0
    signs = sorted(np.sign(newell(pts)[2]) for _, pts in frame_faces(tmp_path / "o.0"))
    assert signs == [-1, 1, 1]


def test_d03_nested_instances_inner_list_first():
    # vertex b = (1,0,0) of tri inside i (A -tx 1) inside i (B -rz 90):
    # A's list first: (2,0,0); then B's: (0,2,0)
    text = TRI + "def A;\n  i inner (tri -tx 1);\nend;\ni outer (A -rz 90);\n"
    p = piece(anim_of(text).frame(0), "outer", "inner")
    assert_close(vertex(p, "b"), (0, 2, 0))


def test_d04_array_copy_k_gets_list_then_increment_k_times():
    # copy k: b = (1,0,0) → -rz 90 → (0,1,0) → (-tx 2 -ty 1) k times → (2k, 1+k, 0)
    text = TRI + "a row (tri -rz 90) 3 -tx 2 -ty 1;\n"
    ps = sorted(pieces(anim_of(text).frame(0), "row"), key=lambda p: p.copies)
    assert [p.copies for p in ps] == [(0,), (1,), (2,)]
    for k, p in enumerate(ps):
        assert_close(vertex(p, "b"), (2 * k, 1 + k, 0))
    assert_close(vertex(ps[0], "a"), (0, 0, 0))  # copy 0 carries no increment


def test_d04_array_increment_is_repeated_not_scaled():
    # increment -rz 90 applied k times: b lands on (1,0,0), (0,1,0), (-1,0,0), (0,-1,0)
    text = TRI + "a ring (tri) 4 -rz 90;\n"
    ps = sorted(pieces(anim_of(text).frame(0), "ring"), key=lambda p: p.copies)
    assert_close([vertex(p, "b") for p in ps], [(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0)])


def test_d05_colour_hsv():
    text = ("c red 1 0 1;\nc green 1 120 1;\nc blue 0.5 240 1;\nc grey 0.5;\n"
            "c pale 1 0 0.5;\nc glass 1 0 1 0.25;\nc_rgb teal 0 0.5 0.5;\nc orange 1 5 1;\n")
    cols = anim_of(text).root.colors
    assert rgba(cols["red"]) == (1, 0, 0, 1)
    assert rgba(cols["green"]) == (0, 1, 0, 1)
    assert rgba(cols["blue"]) == (0, 0, 0.5, 1)  # V = intensity 0.5
    assert rgba(cols["grey"]) == (0.5, 0.5, 0.5, 1)  # no hue, no saturation: a grey
    assert rgba(cols["pale"]) == (1, 0.5, 0.5, 1)  # S = 0.5: C = 0.5, m = 0.5
    assert rgba(cols["glass"]) == (1, 0, 0, 0.75)  # alpha = 1 - translucency
    assert rgba(cols["teal"]) == (0, 0.5, 0.5, 1)  # c_rgb as given
    # the box scene's orange: hue 5° is in the first sector: (1, 5/60, 0)
    assert rgba(cols["orange"]) == pytest.approx((1, 5 / 60, 0, 1))


def test_d05_colour_inheritance():
    text = ("c red 1 0 1;\nc green 1 120 1;\nc blue 1 240 1;\n"
            "def two;\n  v a 0 0 0; v b 1 0 0; v c 0 1 0;\n  f (a b c) red;\n  f (a c b);\nend;\n"
            "def holder;\n  i inner (two green);\n  i bare (two);\nend;\n"
            "i outer (holder blue);\ni plain (two);\n")
    fr = anim_of(text).frame(0)
    got = {tuple(i.name for i in p.path): [p.face_color(k) for k in range(2)]
           for p in fr.pieces}
    name = {k: [c.name if c else None for c in v] for k, v in got.items()}
    assert name[("outer", "inner")] == ["red", "green"]  # own colour wins; innermost next
    assert name[("outer", "bare")] == ["red", "blue"]  # then the outer instance's
    assert name[("plain",)] == ["red", None]  # otherwise a neutral default
    assert rgba(None) == DEFAULT_RGBA and DEFAULT_RGBA[0] == DEFAULT_RGBA[1] == DEFAULT_RGBA[2]


def test_d06_lights_ambient_and_directional_moving_with_instances():
    text = ("l amb 0.25;\nl sun 0.7 -1 1 -1;\n"
            "def lamp;\n  l spot 1 1 0 0;\nend;\ni (lamp -rz 90 -tx 5);\n")
    lights = {pl.light.name: pl for pl in anim_of(text).frame(0).lights}
    assert lights["amb"].is_ambient and lights["amb"].direction() is None
    assert lights["amb"].intensity == 0.25
    assert not lights["sun"].is_ambient
    assert_close(lights["sun"].direction(), (-1, 1, -1))  # toward the light, as written
    # inside a def: turned with the instance (x → y), not moved by its translation
    assert_close(lights["spot"].direction(), (0, 1, 0))


# ================================================================================================
# Motions (8–14)
# ================================================================================================
def test_d08_mapply_before_start_adds_nothing():
    text = (PROTO + "i o (protocube -sa 2);\n(mdef m 0 1 (linear -tx (0 5) (1 6)))\n"
            "(mapply o (m 10 1))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 9.999), [("-sa", 2)])  # only the instance's own list
    assert_ops(tlist(anim, "o", 10), [("-sa", 2), ("-tx", 5)])  # snaps to its first value


def test_d08_component_adds_nothing_before_first_key():
    # the -ry component's first key is at local 4: before that it appends no transform at all
    text = (PROTO + "i o (protocube);\n"
            "(mdef m 0 10 (linear -tx (0 1) (10 2)) (linear -ry (4 30) (6 90)))\n"
            "(mapply o (m 0 10))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 2), [("-tx", 1.2)])  # not [-tx 1.2, -ry 0]
    assert_ops(tlist(anim, "o", 4), [("-tx", 1.4), ("-ry", 30)])
    assert_ops(tlist(anim, "o", 5), [("-tx", 1.5), ("-ry", 60)])


def test_d08_component_holds_after_last_key():
    text = (PROTO + "i o (protocube);\n"
            "(mdef m 0 10 (linear -tx (0 1) (10 2)) (linear -ry (4 30) (6 90)))\n"
            "(mapply o (m 0 10))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 8), [("-tx", 1.8), ("-ry", 90)])  # -ry ended at local 6
    assert_ops(tlist(anim, "o", 50), [("-tx", 2), ("-ry", 90)])  # the whole motion ended


def test_d09_time_mapping_and_clamp():
    # mapply window [5, 9] onto the mdef's [10, 30]: local = 10 + (T - 5)/4·20
    text = (PROTO + "i o (protocube);\n(mdef m 10 20 (linear -tx (10 0) (30 100)))\n"
            "(mapply o (m 5 4))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 6), [("-tx", 25)])  # local 15: 100·5/20
    assert_ops(tlist(anim, "o", 8), [("-tx", 75)])  # local 25
    assert_ops(tlist(anim, "o", 100), [("-tx", 100)])  # clamped to local 30


def test_d09_clamp_hides_keys_beyond_the_window():
    # keys run to 2 but the window ends at local 1: the value never passes 100
    text = (PROTO + "i o (protocube);\n(mdef m 0 1 (linear -tx (0 0) (2 200)))\n"
            "(mapply o (m 0 1))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 0.5), [("-tx", 50)])
    assert_ops(tlist(anim, "o", 5), [("-tx", 100)])


def test_d09_move_times_are_global():
    text = PROTO + "i o (protocube);\n(move o 5 4 (linear -tx (5 0) (9 100)))\n"
    anim = anim_of(text)
    assert ops(tlist(anim, "o", 4)) == []
    assert_ops(tlist(anim, "o", 6), [("-tx", 25)])
    assert_ops(tlist(anim, "o", 20), [("-tx", 100)])


SQUARE_STEP = (PROTO + "i o (protocube);\n"
               "(mdef sq 0 1 (linear -tx (0 0) (1 1)) (linear -ry (0 0) (1 90)))\n"
               "(mapply o (sq 0 1 3))\n")


def test_d10_compound_motion_repeats_as_whole_lists():
    anim = anim_of(SQUARE_STEP)
    whole = [("-tx", 1), ("-ry", 90)]  # the motion's list at its end time
    assert_ops(tlist(anim, "o", 0.5), [("-tx", 0.5), ("-ry", 45)])
    # T=1: completed = min(⌊1/1⌋, 2) = 1: the end list, then the second repetition at local 0
    assert_ops(tlist(anim, "o", 1), [*whole, ("-tx", 0), ("-ry", 0)])
    # T=2.5: completed 2, current local 0.5
    assert_ops(tlist(anim, "o", 2.5), [*whole, *whole, ("-tx", 0.5), ("-ry", 45)])
    # T=3 and later: completed = min(3, R-1 = 2), the current one clamped to its end
    for T in (3, 10):
        assert_ops(tlist(anim, "o", T), whole * 3)


def test_d10_repetitions_of_a_quarter_turn_end_at_270():
    text = (PROTO + "i o (protocube -tx 1);\n(mdef q 0 1 (linear -ry (0 0) (1 90)))\n"
            "(mapply o (q 0 2 3))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 6), [("-tx", 1), ("-ry", 90), ("-ry", 90), ("-ry", 90)])
    # (1,0,0) turned 270° about y: (cos 270, 0, -sin 270) = (0, 0, 1)
    assert_close(centre(piece(anim.frame(6), "o")), (0, 0, 1))
    # T=3: one quarter done, the second half way: 135°: (cos 135, 0, -sin 135)
    assert_close(centre(piece(anim.frame(3), "o")), (-H2, 0, -H2))


def test_d10_repetition_boundary_is_exact_in_decimal():
    # (m 0 0.1 5): at T=0.3, (T-s)/d is 3 exactly on paper (2.9999999999999996 in floating
    # point): three repetitions are complete and the fourth starts at local 0
    text = (PROTO + "i o (protocube);\n(mdef m 0 1 (linear -tx (0 0) (1 1)))\n"
            "(mapply o (m 0 0.1 5))\n")
    anim = anim_of(text)
    assert_ops(tlist(anim, "o", 0.3), [("-tx", 1)] * 3 + [("-tx", 0)], 1e-6)


def style_scene(component: str) -> CompiledScene:
    return anim_of(PROTO + "i o (protocube);\n" + f"(move o 0 100 {component})\n")


def values(anim, T):
    st = tlist(anim, "o", T)
    return [t.args for t in st]


def test_d11_step_takes_the_left_value():
    anim = style_scene("(step -tx (0 1) (1 5) (2 3))")
    assert values(anim, 0.99) == [(1,)]
    assert values(anim, 1.5) == [(5,)]
    assert values(anim, 2) == [(3,)]
    assert values(anim, 9) == [(3,)]


def test_d11_time_on_a_key_belongs_to_the_interval_starting_there():
    # step: at exactly T=1 the value is the one of [1, 2), not of [0, 1)
    anim = style_scene("(step -tx (0 1) (1 5) (2 3))")
    assert values(anim, 1) == [(5,)]
    assert values(anim, 0) == [(1,)]


def test_d11_linear_and_several_numbers_per_key():
    anim = style_scene("(linear -tx (0 1) (4 9)) (linear -ta (0 0 0 0) (2 2 4 6))")
    # tx: 1 + (9-1)·1/4 = 3; ta at u = 1/2: (1, 2, 3)
    assert_ops(tlist(anim, "o", 1), [("-tx", 3), ("-ta", 1, 2, 3)])


def test_d11_cspline_zero_end_rule():
    # keys 10, 10, 10. T = 0.5 is in [0, 1] with v[-1] = 0 (outside the list):
    #   -1/16·0 + 9/16·10 + 9/16·10 - 1/16·10 = 17/16·10 = 10.625 (not 10)
    # T = 1.5 is in [1, 2] with v[3] = 0: -1/16·10 + 9/16·10 + 9/16·10 - 0 = 10.625
    anim = style_scene("(cspline -tx (0 10) (1 10) (2 10))")
    assert_close(values(anim, 0.5), [(10.625,)])
    assert_close(values(anim, 1.5), [(10.625,)])
    # on the keys Catmull–Rom interpolates: (f0..f3)(0) = (0, 1, 0, 0)
    for T in (0, 1, 2, 7):
        assert_close(values(anim, T), [(10,)])


def test_d11_bspline_zero_end_rule():
    # keys 6, 6, 6; uniform B-spline weights at u=0: (1/6, 4/6, 1/6, 0), at u=1/2:
    # (1/48, 23/48, 23/48, 1/48)
    anim = style_scene("(bspline -tx (0 6) (1 6) (2 6))")
    assert_close(values(anim, 0), [(5,)])  # (0 + 4·6 + 6)/6 = 30/6: v[-1] = 0 pulls it down
    assert_close(values(anim, 0.5), [(5.875,)])  # (0 + 23·6 + 23·6 + 6)/48 = 282/48
    assert_close(values(anim, 1), [(6,)])  # (6 + 24 + 6)/6
    assert_close(values(anim, 2), [(5,)])  # at the last key: (6 + 24 + 0)/6; then held
    assert_close(values(anim, 50), [(5,)])


def test_d11_cspline_general_weights():
    # keys 0, 4, 2, 8 at 0..3; T = 1.25 is in [1, 2], u = 1/4, v[i-2..i+1] = 0, 4, 2, 8
    # Catmull–Rom at 1/4: (-0.0703125, 0.8671875, 0.2265625, -0.0234375)
    #   = 0 + 3.46875 + 0.453125 - 0.1875 = 3.734375
    anim = style_scene("(cspline -tx (0 0) (1 4) (2 2) (3 8))")
    assert_close(values(anim, 1.25), [(3.734375,)])


def vis(anim, name, T):
    return anim.instance_state(named(anim, name), T).visible


def test_d12_disappear_window_is_half_open():
    anim = anim_of(PROTO + "i o (protocube);\n(mapply o (disappear 2 3))\n")
    assert [vis(anim, "o", T) for T in (1.99, 2, 4.99, 5)] == [True, False, False, True]


def test_d12_last_acting_pseudo_motion_wins():
    anim = anim_of(PROTO + "i o (protocube);\n(mdef v 0 10 (disappear 0 10) (appear 2 3))\n"
                   "(mapply o (v 0 10))\n")
    # appear is read after disappear: it wins while it acts (2 ≤ t < 5)
    assert [vis(anim, "o", T) for T in (1, 2, 4.9, 5, 9)] == [False, True, True, False, False]
    anim = anim_of(PROTO + "i o (protocube);\n(mdef v 0 10 (appear 2 3) (disappear 0 10))\n"
                   "(mapply o (v 0 10))\n")
    assert [vis(anim, "o", T) for T in (1, 3, 9)] == [False, False, False]


def test_d12_order_across_statements():
    anim = anim_of(PROTO + "i o (protocube);\n(mapply o (disappear 0 10))\n"
                   "(mapply o (appear 2 2))\n")
    assert [vis(anim, "o", T) for T in (1, 3, 5)] == [False, True, False]


def test_d12_only_the_current_repetition_counts():
    # (disappear 5 10) acts at local 5…15, so also at the end (local 10) of each repetition;
    # a completed repetition's pseudo-motions do not carry over
    anim = anim_of(PROTO + "i o (protocube);\n(mdef d 0 10 (disappear 5 10))\n"
                   "(mapply o (d 0 10 2))\n")
    assert [vis(anim, "o", T) for T in (2, 7, 12, 17)] == [True, False, True, False]


def test_d12_hidden_instance_hides_its_subtree():
    text = (PROTO + "def pair;\n  i left (protocube -tx -2);\n  i right (protocube -tx 2);\nend;\n"
            "i both (pair);\n(mapply both (disappear 0 1))\n")
    anim = anim_of(text)
    assert anim.frame(0.5).pieces == []
    assert len(anim.frame(1).pieces) == 2


def test_d13_components_in_written_order():
    # [-tx 1, -rz 90] takes the origin to (1,0,0) then (0,1,0); the other order keeps (1,0,0)
    anim = anim_of(PROTO + "i o (protocube);\n"
                   "(move o 0 1 (linear -tx (0 1) (1 1)) (linear -rz (0 90) (1 90)))\n")
    assert ops(tlist(anim, "o", 0)) == [("-tx", 1), ("-rz", 90)]
    assert_close(centre(piece(anim.frame(0), "o")), (0, 1, 0))


def test_d13_several_statements_in_file_order():
    text = (PROTO + "i o (protocube);\n(mdef shift 0 1 (linear -tx (0 3) (1 3)))\n"
            "(move o 0 1 (linear -rz (0 90) (1 90)))\n(mapply o (shift 0 1))\n"
            "(move o 0 1 (linear -sa (0 2) (1 2)))\n")
    anim = anim_of(text)
    assert ops(tlist(anim, "o", 0.5)) == [("-rz", 90), ("-tx", 3), ("-sa", 2)]
    assert_close(centre(piece(anim.frame(0.5), "o")), (6, 0, 0))  # (3,0,0)·2


def test_d13_nested_motion_expands_in_place():
    text = (PROTO + "i o (protocube);\n(mdef inner 0 1 (linear -rx (0 10) (1 10)) "
            "(linear -ry (0 20) (1 20)))\n"
            "(mdef outer 0 1 (linear -tx (0 1) (1 1)) (inner 0 1) (linear -ty (0 2) (1 2)))\n"
            "(mapply o (outer 0 1))\n")
    assert ops(tlist(anim_of(text), "o", 0.5)) == [("-tx", 1), ("-rx", 10), ("-ry", 20),
                                                    ("-ty", 2)]


def test_d14_array_motion_appends_to_increment():
    text = TRI + "a row (tri -rz 90) 3 -tx 2;\n(move row 0 1 (linear -ty (0 0) (1 1)))\n"
    anim = anim_of(text)
    st = anim.instance_state(named(anim, "row"), 1)
    assert ops(st.transforms) == [("-rz", 90)]  # the copies' own list is unchanged
    assert ops(st.increment) == [("-tx", 2), ("-ty", 1)]
    # copy k: b → rz 90 → (0,1,0), then (+2, +1) k times → (2k, 1+k, 0)
    ps = sorted(pieces(anim.frame(1), "row"), key=lambda p: p.copies)
    assert_close([vertex(p, "b") for p in ps], [(0, 1, 0), (2, 2, 0), (4, 3, 0)])


# ================================================================================================
# meval and mexecute (15–17)
# ================================================================================================
def meval_point(field: str, T: float = 2.0):
    """The three numbers a meval vertex gets from ``field`` (three $…$ fields) at T."""
    anim = anim_of(f"(meval\n  v P {field};\n  v Q 9 9 9;\n  v R 8 8 8;\n  f (P Q R);\n)\n")
    return tuple(float(x) for x in piece(anim.frame(T)).world_coords()[0])


def test_d15_c_integer_and_double_arithmetic():
    assert meval_point("$7/2$ $-7/2$ $7%3$") == (3, -3, 1)  # int division truncates to zero
    assert meval_point("$7.0/2$ $-7%3$ $7.5%2$") == (3.5, -1, 1.5)  # % takes the dividend's sign
    assert meval_point("$3 - -2$ $2*3+4$ $2*(3+4)$") == (5, 10, 14)
    assert meval_point("$T/4$ $T*T$ $1/T$") == (0.5, 4, 0.5)  # T is a double


def test_d15_c_comparisons_logic_and_conditional():
    assert meval_point("$1 ? 2 : 3.5$ $(T<5) && (T>1)$ $!T || 0$") == (2, 1, 0)
    assert meval_point("$(T == 2) + (T != 2)*10$ $T <= 2$ $T >= 3$") == (1, 1, 0)
    # ?: groups right to left: T < 1 ? 1 : (T < 3 ? 2 : 3)
    assert meval_point("$T < 1 ? 1 : T < 3 ? 2 : 3$ 0 0") == (2, 0, 0)


def test_d15_functions_in_radians():
    p = meval_point("$sin(pi/2)$ $sqrt(16)$ $atan2(1, 1)*4$")
    assert p == pytest.approx((1, 4, math.pi))
    assert meval_point("$pow(2, 10)$ $floor(-1.5)$ $abs(-3) + min(2, 5) + max(2, 5)$") == (
        1024, -2, 10)
    p = meval_point("$cos(0) + exp(0) + log(1)$ $tan(0) + asin(1)*2$ $acos(1) + atan(1)*4 + "
                    "ceil(0.2)$")
    assert p == pytest.approx((2, math.pi, math.pi + 1))


def test_d15_never_python_eval():
    for bad in ('__import__("os")', "T.real", "x", "[1]", "2**3"):
        with pytest.raises(UfoError) as e:
            parse_text(f"(meval v P ${bad}$ 0 0;)", "e.ug")
        assert (e.value.filename, e.value.line) == ("e.ug", 1), bad


def test_d15_runtime_error_names_the_time():
    anim = anim_of("(meval\n v P $1/(T-2)$ 0 0; v Q 0 1 0; v R 0 0 1; f (P Q R);\n)\n")
    assert anim.frame(0) is not None
    with pytest.raises(UfoError) as e:
        anim.frame(2)
    assert e.value.line == 2 and "T=2" in str(e.value)


def test_d16_meval_text_uses_names_outside_its_def():
    text = ("c red 1 0 1;\nv P 0 0 5;\n" + TRI + "def d;\n  v Q 1 0 5;\n  (meval\n"
            "    v A $T$ 1 5;\n    f (P Q A) red;\n    i (tri -tx $T$);\n  )\nend;\ni dd (d);\n")
    fr = anim_of(text).frame(2)
    # the face uses a top-level vertex, its def's vertex and the colour from the file
    face = [(c, cs[0]) for c, cs, p in fr.faces() if p.path[-1].name == "dd"]
    ((col, outline),) = face
    assert col.name == "red"
    assert_close(outline, [(0, 0, 5), (1, 0, 5), (2, 1, 5)])
    # and instances a def from outside: tri moved by T = 2
    assert_close(vertex(piece(fr, "dd", "tri"), "b"), (3, 0, 0))


def test_d16_free_standing_meval_at_top_level():
    text = "(meval\n  v A $T$ 0 0;\n  v B 0 1 0;\n  v C 0 0 1;\n  f (A B C);\n)\n"
    anim = anim_of(text)
    for T in (0.5, 3):
        ((_, (outline,), _),) = list(anim.frame(T).faces())
        assert_close(outline, [(T, 0, 0), (0, 1, 0), (0, 0, 1)])


GEN = "def g;\n  (mexecute {cmd})\nend;\ni gi (g);\n"


def test_d17_mexecute_needs_allow_exec(tmp_path):
    text = GEN.format(cmd="echo 'v A 0 0 0; v B 1 0 0; v C 0 1 0; f (A B C);'")
    with pytest.raises(ExecNotAllowed) as e:
        anim_of(text, tmp_path).frame(0)
    assert (e.value.filename, e.value.line) == (str(tmp_path / "scene.ug"), 2)
    assert len(anim_of(text, tmp_path, exec_policy=RUN).frame(0).pieces) == 1


def test_d17_bump_without_allow_exec_skips_with_a_warning(tmp_path, capsys):
    """One rule (ExecPolicy): without --allow-exec a mexecute gives nothing, the run goes on,
    and it is warned about once, at its file:line:col, as bump-render and the import do."""
    text = GEN.format(cmd="echo 'v A 0 0 0; v B 1 0 0; v C 0 1 0; f (A B C);'")
    (tmp_path / "scene.ug").write_text(text)
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0, 1, 2, "-p", tmp_path / "o")
    assert code == 0, err
    assert err.splitlines() == [
        f"{tmp_path / 'scene.ug'}:2:3: warning: mexecute not run, so it gives no geometry: "
        "shell commands run only when allowed (--allow-exec, or the import's Allow mexecute)"]
    assert sorted(p.name for p in tmp_path.glob("o.*")) == ["o.0", "o.1"]
    assert "f " not in (tmp_path / "o.0").read_text()
    code, err = run_bump(capsys, tmp_path / "scene.ug", 0, 1, 2, "-p", tmp_path / "o",
                         "--allow-exec")
    assert (code, err) == (0, "")
    assert "f " in (tmp_path / "o.0").read_text()


def test_d17_shell_expands_tilde_and_home(tmp_path, monkeypatch):
    home = tmp_path / "home"
    home.mkdir()
    (home / "gen.ug").write_text("v A 0 0 0; v B 1 0 0; v C 0 1 0; f (A B C);\n")
    monkeypatch.setenv("HOME", str(home))
    for cmd in ("cat ~/gen.ug", "cat $HOME/gen.ug"):
        fr = anim_of(GEN.format(cmd=cmd), tmp_path, exec_policy=RUN).frame(0)
        assert fr.face_count() == 1, cmd


def test_d17_command_runs_in_the_files_folder_with_time_fields(tmp_path):
    (tmp_path / "tri.ug").write_text("v A 0 0 0; v B 1 0 0; v C 0 1 0; f (A B C);\n")
    # sed puts the field's value (T·2 = 3 at T = 1.5) in place of B's x
    text = GEN.format(cmd="sed 's/B 1/B $T*2$/' tri.ug")
    fr = anim_of(text, tmp_path, exec_policy=RUN).frame(1.5)
    assert_close(vertex(piece(fr, "gi"), "B"), (3, 0, 0))


def exec_error(tmp_path, cmd, T=1.5, frame=3, **limits) -> UfoError:
    anim = anim_of(GEN.format(cmd=cmd), tmp_path, exec_policy=RUN, limits=Limits(**limits))
    with pytest.raises(UfoError) as e:
        anim.frame(T, frame)
    return e.value


def test_d17_failing_command_names_statement_frame_stderr(tmp_path):
    err = exec_error(tmp_path, "echo oops-on-'std'err >&2; exit 3")
    text = str(err)
    assert text.startswith(f"{tmp_path / 'scene.ug'}:2:")  # the statement
    assert "frame 3" in text and "T=1.5" in text  # the frame
    assert "oops-on-stderr" in text and "3" in text  # the stderr and the status


def test_d17_timeout_names_statement_and_frame(tmp_path):
    err = exec_error(tmp_path, "sleep 5", exec_timeout=0.3)
    text = str(err)
    assert text.startswith(f"{tmp_path / 'scene.ug'}:2:")
    assert "frame 3" in text and "timed out" in text


def test_d17_timeout_message_has_stderr(tmp_path):
    # the quotes keep the word out of the command text the message shows
    err = exec_error(tmp_path, "echo start'ed-on-std'err >&2; sleep 5", exec_timeout=0.5)
    assert "started-on-stderr" in str(err)


def test_d17_unparsable_output_names_statement_and_frame(tmp_path):
    err = exec_error(tmp_path, "echo 'v A 1 2;'")
    text = str(err)
    assert f"{tmp_path / 'scene.ug'}:2" in text  # the mexecute statement's file and line
    assert "frame 3" in text and "T=1.5" in text


def test_d17_unparsable_output_message_has_stderr(tmp_path):
    err = exec_error(tmp_path, "echo 'warning: half'' done' >&2; echo 'v A 1 2;'")
    assert "half done" in str(err)


# ================================================================================================
# The bump command (18)
# ================================================================================================
MOVING = (PROTO + "c red 1 0 1;\nc blue 1 240 1;\nl sun 0.5 0 1 0;\n"
          "i box (protocube red);\n(move box 0 1000 (linear -tx (0 0) (1000 1000)))\n")


def test_d18_prefix_names_and_times(tmp_path, capsys):
    (tmp_path / "s.ug").write_text(MOVING)
    code, err = run_bump(capsys, tmp_path / "s.ug", 2, 0.5, 4, "-p", tmp_path / "out")
    assert code == 0, err
    assert sorted(p.name for p in tmp_path.glob("out*")) == [f"out.{k}" for k in range(4)]
    for k in range(4):
        # frame k at T = 2 + 0.5·k; the box's centre is at x = T
        pts = np.concatenate([pts for _, pts in frame_faces(tmp_path / f"out.{k}")])
        assert_close(pts.mean(axis=0), (2 + 0.5 * k, 0, 0), 1e-7)


def test_d18_frame_is_flat_world_faces_with_colours_and_lights(tmp_path, capsys):
    text = (MOVING + "def lamp;\n  l spot 1 1 0 0;\nend;\ni (lamp -rz 90);\n"
            "i gone (protocube blue);\n(mapply gone (disappear 0 100))\n")
    (tmp_path / "s.ug").write_text(text)
    assert run_bump(capsys, tmp_path / "s.ug", 10, 1, 1, "-p", tmp_path / "o")[0] == 0
    out = tmp_path / "o.0"
    scene = parse_file(out)
    kinds = {type(s).__name__ for s in scene.block.statements}
    assert not kinds & {"Definition", "Instance", "MotionDef", "Move", "MApply", "Template"}
    faces = frame_faces(out)
    assert len(faces) == 6  # the visible box; the hidden one is left out
    for col, pts in faces:
        assert col.name == "red" and rgba(col) == (1, 0, 0, 1)  # its colour name, defined
        assert_close(np.abs(pts - (10, 0, 0)), np.ones_like(pts))  # world: centred at x = 10
    lights = {pl.light.name: pl for pl in CompiledScene(scene).frame(0).lights}
    assert set(lights) == {"sun", "spot"}
    assert_close(lights["spot"].direction(), (0, 1, 0))  # in world coordinates


def test_d18_renderfile_reread_every_frame(tmp_path, capsys, monkeypatch):
    """The report's tutorial way: a mexecute rewrites the renderfile for each frame."""
    monkeypatch.chdir(tmp_path)
    text = (MOVING + "def foo;\n  (mexecute echo \"cat > seen.$T$\" > renderfile)\nend;\n"
            "i (foo);\n")
    (tmp_path / "s.ug").write_text(text)
    (tmp_path / "renderfile").write_text("cat > first\n")
    code, err = run_bump(capsys, "s.ug", 0, 1, 3, "-r", "renderfile", "--allow-exec")
    assert code == 0, err
    assert not (tmp_path / "first").exists()  # frame 0 already used the rewritten line
    for k in range(3):
        pts = np.concatenate([pts for _, pts in frame_faces(tmp_path / f"seen.{k}")])
        assert_close(pts.mean(axis=0), (k, 0, 0), 1e-7)


def test_d18_renderfile_without_mexecute(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.ug").write_text(MOVING)
    (tmp_path / "renderfile").write_text("cat >> all.ufo\n")
    assert run_bump(capsys, "s.ug", 0, 1, 2, "-r", "renderfile")[0] == 0
    assert (tmp_path / "all.ufo").read_text().count("\nf ") == 12  # two frames of six faces


def test_d18_prefix_overrides_renderfile(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.ug").write_text(MOVING)
    (tmp_path / "renderfile").write_text("cat > rendered\n")
    code, err = run_bump(capsys, "s.ug", 0, 1, 2, "-r", "renderfile", "-p", "pre")
    assert code == 0, err
    assert not (tmp_path / "rendered").exists()
    assert (tmp_path / "pre.0").exists() and (tmp_path / "pre.1").exists()


def test_d18_debug_keeps_defs_and_instances(tmp_path, capsys):
    text = MOVING + "i gone (protocube blue);\n(mapply gone (disappear 0 100))\n"
    (tmp_path / "s.ug").write_text(text)
    code, err = run_bump(capsys, tmp_path / "s.ug", 5, 1, 1, "-p", tmp_path / "d", "-d")
    assert code == 0
    assert "frame 0" in err  # a running commentary
    scene = parse_file(tmp_path / "d.0")
    sts = scene.block.statements
    assert [d.name for d in sts if isinstance(d, Definition)] == ["protocube"]
    (inst,) = [s for s in sts if isinstance(s, Instance)]  # the hidden one is left out
    assert inst.name == "box"
    assert ops(inst.transforms) == [("-tx", 5)]  # its list extended by the motion at T = 5
    assert not [s for s in sts if isinstance(s, (MotionDef, Move, MApply))]
    # and it flattens to the same geometry as the plain frame
    assert run_bump(capsys, tmp_path / "s.ug", 5, 1, 1, "-p", tmp_path / "p")[0] == 0
    flat = np.concatenate([p for _, p in frame_faces(tmp_path / "p.0")])
    unflat = np.concatenate([p for _, p in frame_faces(tmp_path / "d.0")])
    assert_close(unflat, flat, 1e-7)


def test_d18_more_d_more_talk(tmp_path, capsys):
    (tmp_path / "s.ug").write_text(MOVING)
    _, one = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2, "-p", tmp_path / "a", "-d")
    _, two = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2, "-p", tmp_path / "b", "-d", "-d")
    _, none = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2, "-p", tmp_path / "c")
    assert none == "" and 0 < len(one.splitlines()) < len(two.splitlines())


def test_d18_zero_frames_write_nothing(tmp_path, capsys):
    (tmp_path / "s.ug").write_text(MOVING)
    assert run_bump(capsys, tmp_path / "s.ug", 0, 1, 0, "-p", tmp_path / "z")[0] == 0
    assert not list(tmp_path.glob("z*"))


def test_d18_no_output_and_no_blender_exits_2(tmp_path, capsys, monkeypatch):
    # without -p/-r bump renders with Blender (tests/blender/test_render.py renders for real);
    # when no Blender can be found it says how to get one, or to choose -p/-r
    import bump_blender.cli.bump

    monkeypatch.setattr(bump_blender.cli.bump, "find_blender", lambda: None)
    (tmp_path / "s.ug").write_text(MOVING)
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 1, 2)
    assert code == 2
    assert "-p" in err and "-r" in err and "bpy" in err


def test_d18_failed_run_leaves_no_half_written_frame(tmp_path, capsys):
    # a meval field that divides by zero at T = 2 (frame 2 of 0, 1, 2, 3)
    text = "(meval\n  v A $1/(T-2)$ 0 0;\n  v B 0 1 0;\n  v C 0 0 1;\n  f (A B C);\n)\n"
    (tmp_path / "s.ug").write_text(text)
    code, err = run_bump(capsys, tmp_path / "s.ug", 0, 1, 4, "-p", tmp_path / "o")
    assert code == 2
    assert f"{tmp_path / 's.ug'}:2:" in err and "T=2" in err
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "s.ug") == ["o.0", "o.1"]
    for k in range(2):  # the frames before are complete: A at 1/(T-2) = -0.5, -1
        ((_, pts),) = frame_faces(tmp_path / f"o.{k}")
        assert_close(pts[0], (1 / (k - 2), 0, 0))


def test_d18_failed_render_leaves_no_frame_and_exits_1(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.ug").write_text(MOVING)
    (tmp_path / "renderfile").write_text("echo render-broke >&2; exit 4\n")
    code, err = run_bump(capsys, "s.ug", 0, 1, 2, "-r", "renderfile")
    assert code == 1
    assert "frame 0" in err and "render-broke" in err
    assert sorted(os.listdir(tmp_path)) == ["renderfile", "s.ug"]


# --- 22: times keep double precision -------------------------------------------------------------
@pytest.mark.parametrize(("typed", "frames"), [
    (0.1, 11), (0.05, 21), (0.04, 26), (0.02, 51), (1 / 3, 4), (0.25, 5), (1.0, 2)])
def test_d22_single_precision_times_are_recovered(typed, frames):
    """A Blender FloatProperty hands over the single nearest to what was typed; the frame count
    of T = 0 … 1 is that of the double typed (0.05 → 21 frames, not 20)."""
    import struct

    from bump_blender.core.plan.framemap import intended_double

    single = struct.unpack("<f", struct.pack("<f", typed))[0]
    assert intended_double(single) == typed
    assert math.floor(1.0 / intended_double(single) + 1e-9) + 1 == frames


@pytest.mark.parametrize("value", [0.1234567, 23.976024627685547, 1e-6, -2.5, 1e30])
def test_d22_other_singles_keep_their_shortest_decimal(value):
    import struct

    from bump_blender.core.plan.framemap import intended_double

    single = struct.unpack("<f", struct.pack("<f", value))[0]
    got = intended_double(single)
    assert struct.unpack("<f", struct.pack("<f", got))[0] == single
    assert len(repr(got)) <= 12


# --- 19: a literal '$' in meval and mexecute text -----------------------------------------------
def raised(call, *args) -> UfoError:
    with pytest.raises(UfoError) as e:
        call(*args)
    return e.value


def template_of(text: str) -> Template:
    (tpl,) = list(parse_text(text, "scene.ug").block.definitions()[0].block.walk(Template))
    return tpl


def test_d19_double_dollar_reaches_the_shell_as_one_dollar(tmp_path, monkeypatch):
    """``$$HOME`` is ``$HOME`` for the shell, beside a ``$T$`` field: the command prints a
    vertex whose name comes from $HOME and whose x is the field's value."""
    monkeypatch.setenv("HOME", "corner")
    text = GEN.format(cmd="echo v $$HOME $T*2$ 0 0\\; v B 1 0 0\\; v C 0 1 0\\; "
                          "f \\($$HOME B C\\)\\;")
    tpl = template_of(text)
    assert render(tpl.parts, 1.5) == (" echo v $HOME 3 0 0\\; v B 1 0 0\\; v C 0 1 0\\; "
                                      "f \\($HOME B C\\)\\;")
    fr = anim_of(text, tmp_path, exec_policy=RUN).frame(1.5)
    assert_close(vertex(piece(fr, "gi"), "corner"), (3, 0, 0))


def test_d19_lone_dollar_stays_and_first_dollar_closes_a_field():
    # "raster.$TS": no field closes the '$' (report §5.1's renderfile); "$T $$HOME": the field
    # "T " is closed by the first '$' after it, and "$HOME" is then a lone '$' and text
    tpl = template_of("def g; (mexecute echo $T+1$ raster.$TS) end;")
    assert render(tpl.parts, 2) == " echo 3 raster.$TS"
    assert render(template_of("def g; (mexecute echo $T $$HOME) end;").parts, 2) == " echo 2$HOME"
    assert render(template_of("def g; (mexecute echo $$$$ $$T$) end;").parts, 2) == " echo $$ $T$"


def test_d19_meval_text_keeps_literal_dollars():
    """In meval text a literal '$' reaches the UFO parser, which cannot hold one: the error
    points at the '$$' (or the lone '$') in the file, after fields whose text changed length."""
    tpl = template_of("def d; (meval v a $T*100$ 0 0; c x$$ 1;) end;")
    assert render(tpl.parts, 1) == " v a 100 0 0; c x$ 1;"
    text = "def d;\n  (meval v a $T*100$ $$ 0;)\nend;\ni (d);"
    for T in (0.0, 1.0, 12.5):  # unmapped, the rendered '$' would be at column 16, 18, 19
        e = raised(anim_of(text).frame, T)
        assert (e.line, e.column) == (2, 22), T
        assert "literal '$'" in e.message and f"T={T:g}" in e.message
    e = raised(anim_of("def d;\n  (meval v a $T 0 0;)\nend;\ni (d);").frame, 0.0)
    assert (e.line, e.column) == (2, 14) and "literal '$'" in e.message


def test_d19_positions_after_a_double_dollar():
    """A field after '$$' is still located where it is written, at compile and at run time;
    the offset map takes every character of the rendered text back to the template's."""
    text = "def d;\n  (meval v a $$ $T +$ 0 0;)\nend;"
    e = raised(parse_text, text, "scene.ug")
    assert (e.line, e.column) == (2, 21)  # the end of "T +" (as without the '$$')
    e = raised(anim_of("def d;\n  (meval $$ v a $1/(T-2)$ 0 0;)\nend;\ni (d);").frame, 2.0)
    assert (e.line, e.column) == (2, 19) and "division by zero" in e.message  # the '/
    tpl = template_of("def g; (mexecute a$$b $T*10$ c$$ $$d$ e) end;")
    out, back = render_mapped(tpl.parts, tpl.spans, 2.5)
    assert out == " a$b 25 c$ $d$ e"
    for k, ch in enumerate(out):
        if ch != "2" and ch != "5":  # the field's value goes back to its '$'
            assert tpl.text[back(k)] == ch, (k, ch)
    assert [back(k) for k in range(len(out))] == [0, 1, 2, 4, 5, 6, 6, 12, 13, 14, 16, 17,
                                                  19, 20, 21, 22]


# --- the automatic time increment (issue 13: a watchable default) ---------------------------------
@pytest.mark.parametrize(("span", "step"), [
    (100, 1.0), (23, 1.0), (22.9, 0.5), (9, 0.25), (3, 0.1), (1, 0.04), (0.5, 0.02), (0, 1.0)])
def test_auto_increment_gives_round_steps_and_at_least_24_frames(span, step):
    from bump_blender.core.plan.framemap import AUTO_MIN_FRAMES, auto_increment

    got = auto_increment(span)
    assert got == step
    if span > 0:
        assert math.floor(span / got + 1e-9) + 1 >= AUTO_MIN_FRAMES
        bigger = [s for s in (1.0, 0.5, 0.4, 0.25, 0.2, 0.1, 0.05, 0.04, 0.025, 0.02) if s > got]
        assert all(math.floor(span / s + 1e-9) + 1 < AUTO_MIN_FRAMES for s in bigger)
