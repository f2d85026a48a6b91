"""Motions as F-curves: the Blender scene, evaluated by real Blender at every frame and at the
sub-frames .25 and .5, shows exactly the core engine's frame (issue 4's contract).

Each case is a scene from the report, or a case of one reading of semantics §8–14, imported
through the installed extension. :mod:`contract` compares every visible face's world vertices.
Also: the F-curves carry the source's keys and interpolation modes, and moving a key changes
the evaluated animation (nothing is driven by a handler).
"""

from __future__ import annotations

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from contract import check_frames  # noqa: E402

TRI = "def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; v d 0 0 1; f (a b c); f (a c d); end;\n"
CUBE = "def cubedef; include cube; end;\n"

CASES: dict[str, tuple[str, float, float, int]] = {
    # name: (scene text, time_initial, time_increment, frames)
    "planets §3.3": (CUBE + """i planet1 (cubedef);
i planet2 (cubedef -tx 5);
(mdef spin 0 1 (linear -ry (0 -90) (1 90) ))
(mapply planet1 (spin 0 1));
(mapply planet2 (spin 0 1));""", -0.2, 0.1, 15),
    "planets scaled §3.3": (CUBE + """i planet1 (cubedef);
i planet2 (cubedef -tx 5);
(mdef spin 0 100 (linear -ry (0 -90) (100 90)))
(mapply planet1 (spin 5 10));
(mapply planet2 (spin 10 20));""", 0, 2, 18),
    "cubeinstance §3.2": (CUBE + """i cubeinstance (cubedef -ry -45);
(move cubeinstance 0 1
  (linear -ry (0 -90) (1 90))
  (linear -tx (0 0) (1 100)))""", -0.25, 0.125, 12),
    "windowed cspline §3.2": (CUBE + """i cubeinstance (cubedef);
(move cubeinstance 5 5
  (cspline -tx (0 3) (5 3) (10 -3) (15 -3))
  (cspline -ty (0 0) (5 3) (10 6) (15 9)))""", 3, 0.5, 18),
    "copycube spin 0 45 3": (CUBE + """i copycube (cubedef -tx 10);
(mdef spin 0 1 (linear -ry (0 0) (1 360)))
(mapply copycube (spin 0 45 3))""", -5, 10, 16),
    "three 90 degree turns": (TRI + """i x (tri -tx 2);
(mdef turn 0 1 (linear -ry (0 0) (1 90)))
(mapply x (turn 1 1 3))""", 0, 0.25, 20),
    "twinkle": (TRI + """i star (tri);
(mdef twinkle 0 10 (disappear 0 5) (appear 5 5))
(mapply star (twinkle 0 10 3))""", -2, 1.5, 25),
    "cubearray": (CUBE + """a cubearray (cubedef) 4 -tx 1 ;
(move cubearray 0 1 (linear -tx (0 0) (1 9)))""", -0.2, 0.1, 14),
    "spinning cube array": (CUBE + """(mdef spin 0 1 (linear -ry (0 0) (1 360)))
def spinning_cube; i temp_cube (cubedef); (mapply temp_cube (spin 0 45 3)) end;
a cubearray (spinning_cube) 3 -tx 3;""", 0, 9, 17),
    "roll S-curve": (TRI + """i roller (tri);
(mdef roll 1 1
  (linear -rz (1 0) (2 360))
  (cspline -tx (0 0) (1 50) (2 100) (3 150))
  (cspline -ty (0 0) (1 -50) (2 50) (3 0)))
(mapply roller (roll 0 10))""", -1, 1, 14),
    "leap_and_spin": (TRI + """i hopper (tri);
(mdef spin 0 1 (linear -ry (0 0) (1 360)))
(mdef leap_and_spin 0 25
  (step -tx (0 0) (5 10) (10 20) (15 30))
  (step -ty (0 0) (5 10) (10 20) (15 30))
  (spin 15 10 1))
(mapply hopper (leap_and_spin 0 25))""", -1, 1.5, 20),
    "appendix D spin 50 100": (CUBE + """i cube (cubedef -tx 2);
(mdef spin 0 1 (linear -ry (0 0) (1 360)))
(mapply cube (spin 50 100))""", 40, 8, 16),
    "bspline and step": (TRI + """i b (tri);
(move b 0 10
  (bspline -tx (0 0) (2 8) (5 -2) (9 4))
  (step -rz (1 30) (4 -60) (6 90))
  (linear -sy (2 1) (8 3)))""", -1, 0.5, 26),
    "d08 activation": (TRI + """i x (tri -tx 1);
(move x 3 4 (linear -sx (5 2) (6 3)) (cspline -ty (4 2) (6 5) (7 1)))""", 0, 0.5, 20),
    "d09 window clamp": (TRI + """i x (tri);
(mdef m 0 10 (linear -tz (-5 0) (20 25)))
(mapply x (m 2 4))""", 0, 0.5, 18),
    "d10 compound repetitions": (TRI + """i x (tri);
(mdef m 0 2 (linear -tx (0 0) (2 3)) (linear -rz (0 0) (2 45)))
(mapply x (m 1 2 3))""", 0, 0.5, 18),
    "d12 visibility order": (TRI + """i x (tri);
(mapply x (disappear 1 4))
(move x 0 10 (appear 2 1) (disappear 6 2))""", 0, 0.5, 22),
    "d13 several motions in order": (TRI + """i x (tri -rz 10);
(move x 0 2 (linear -tx (0 0) (2 4)))
(mdef r 0 1 (linear -ry (0 0) (1 90)))
(mapply x (r 1 2))
(move x 2 2 (linear -ty (2 0) (4 -3)))""", 0, 0.25, 22),
    "d14 nested array in moving instance": (TRI + """def row; a r (tri) 3 -tx 2; end;
i grid (row);
(move grid 0 4 (linear -rx (0 0) (4 180)))""", 0, 0.5, 10),
    "mirror and matrix": (TRI + """i m (tri -mx -M3 1 0.3 0 0 1 0 0 0 1 -tz 1);
(move m 0 2 (linear -ry (0 0) (2 90)))""", 0, 0.25, 10),
}


@pytest.fixture(scope="module")
def core(extension):
    return extension.module("core.ufo.parser"), extension.module("core.engine.compiled_scene")


@pytest.mark.parametrize("name", list(CASES))
def test_blender_matches_the_engine_at_every_frame_and_subframe(name, extension, core,
                                                                 tmp_path):
    text, t0, dt, frames = CASES[name]
    path = tmp_path / "case.ufo"
    path.write_text(text)
    importer = extension.module("blender.importer")
    root = importer.import_ug(path, time_initial=t0, time_increment=dt, frame_count=frames,
                              frame_start=1)
    parser, animation = core
    anim = animation.CompiledScene(parser.parse_file(path))
    worst = check_frames(bpy, anim, root, t0, dt, range(1, frames + 1), (0.0, 0.25, 0.5), name)
    print(f"{name}: worst deviation {worst:.2e} over {3 * frames} samples")


def _fcurves(obj):
    anim = obj.animation_data
    if anim is None or anim.action is None:
        return []
    for layer in anim.action.layers:
        for strip in layer.strips:
            bag = strip.channelbag(anim.action_slot)
            if bag is not None:
                return list(bag.fcurves)
    return []


def test_keys_are_the_source_keys(extension, tmp_path):
    path = tmp_path / "keys.ufo"
    path.write_text(TRI + """i x (tri);
(move x 0 30 (linear -tx (0 0) (10 5) (30 -5)) (step -ty (0 1) (15 2))
  (cspline -rz (0 0) (10 90) (20 45) (30 0)))""")
    root = extension.module("blender.importer").import_ug(path, time_initial=0, time_increment=1,
                                                  frame_count=31, frame_start=1)
    curves = {}
    for obj in [root, *root.children_recursive]:
        for fc in _fcurves(obj):
            curves[(fc.data_path, fc.array_index)] = fc
    tx = curves[("location", 0)]
    # the source keys at frames 1, 11, 31; no identity key before them, since the track starts
    # at the identity (0) and constant extrapolation holds it
    assert [tuple(k.co) for k in tx.keyframe_points] == [(1, 0), (11, 5), (31, -5)]
    assert [k.interpolation for k in tx.keyframe_points] == ["LINEAR", "LINEAR", "CONSTANT"]
    # the bend at frame 11 is a real kink; the ends' outer handles continue the inner ones
    assert [k.handle_left_type for k in tx.keyframe_points] == ["ALIGNED", "FREE", "ALIGNED"]
    assert [k.handle_right_type for k in tx.keyframe_points] == ["ALIGNED", "FREE", "ALIGNED"]
    ty = curves[("location", 1)]
    # step from 1: the identity (0) a frame before, then the keys
    assert [tuple(k.co) for k in ty.keyframe_points] == [(0, 0), (1, 1), (16, 2)]
    assert [k.interpolation for k in ty.keyframe_points] == ["CONSTANT"] * 3
    assert {k.handle_left_type for k in ty.keyframe_points} == {"ALIGNED"}
    rz = curves[("rotation_euler", 2)]
    assert [k.co[0] for k in rz.keyframe_points] == [1, 11, 21, 31]
    assert rz.keyframe_points[1].co[1] == pytest.approx(np.pi / 2, abs=1e-6)
    assert {k.interpolation for k in list(rz.keyframe_points)[:-1]} == {"BEZIER"}
    # keys at uniform spacing: the slopes on both sides agree at every key
    assert {k.handle_left_type for k in rz.keyframe_points} == {"ALIGNED"}
    assert {k.handle_right_type for k in rz.keyframe_points} == {"ALIGNED"}
    assert tx.group is not None and "move x" in tx.group.name


def test_moving_a_key_changes_the_animation(extension, tmp_path):
    path = tmp_path / "edit.ufo"
    path.write_text(TRI + "i x (tri);\n(move x 0 10 (linear -tx (0 0) (10 10)))\n")
    root = extension.module("blender.importer").import_ug(path, time_initial=0, time_increment=1,
                                                  frame_count=11, frame_start=1)
    obj = next(o for o in [root, *root.children_recursive] if _fcurves(o))
    fc = next(f for f in _fcurves(obj) if f.data_path == "location")
    scene = bpy.context.scene
    scene.frame_set(6)
    before = obj.matrix_world.translation.copy()
    fc.keyframe_points[-1].co[1] = 20.0  # drag the last key up, as in the Graph Editor
    fc.update()
    scene.frame_set(5)
    scene.frame_set(6)
    after = obj.matrix_world.translation
    assert (after - before).length == pytest.approx(5.0, abs=1e-4)
    assert not bpy.app.handlers.frame_change_pre or all(
        "bump" not in getattr(h, "__module__", "") or h.__module__.endswith(".blender.live")
        for h in bpy.app.handlers.frame_change_pre)


def test_one_action_per_file_with_a_slot_per_animated_object(extension, tmp_path):
    path = tmp_path / "slots.ufo"
    path.write_text(TRI + """i x (tri);
i y (tri -tx 3);
i z (tri -tx 6);
(move x 0 10 (linear -tx (0 0) (10 5)))
(mdef spin 0 1 (linear -ry (0 0) (1 360)))
(mapply y (spin 0 10))
(mapply z (disappear 2 3))
""")
    root = extension.module("blender.importer").import_ug(path, frame_count=11)
    animated = [o for o in root.children_recursive if o.animation_data
                and o.animation_data.action is not None]
    # y turns after its -tx: the turn is a parent empty of its own (rotate after translate)
    assert sorted(o.name for o in animated) == ["x", "y -ry", "z"]
    actions = {o.animation_data.action for o in animated}
    assert len(actions) == 1
    (action,) = actions
    assert action.name.startswith("slots motion")
    slots = {o.animation_data.action_slot.name_display for o in animated}
    assert slots == {"x", "y -ry", "z"} and len(action.slots) == 3
    # each object sees only its own curves
    paths = {o.name: sorted(fc.data_path for fc in _fcurves(o)) for o in animated}
    assert paths == {"x": ["location"], "y -ry": ["rotation_euler"],
                     "z": ["hide_render", "hide_viewport"]}
