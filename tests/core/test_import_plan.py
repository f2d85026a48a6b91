"""The import's plan without Blender (core/plan/import_plan.py, options.py, slots.py): one tree per
file whose objects carry the matrix, mesh, colour slots, visibility and face side the Blender
builders then only copy; and the one options object, from the operator's keywords to the JSON a
.blend keeps and back."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecNotAllowed, ExecPolicy
from bump_blender.core.errors import UfoError
from bump_blender.core.plan.import_plan import prepare, prepare_all, time_summary
from bump_blender.core.plan.options import ImportOptions, OptionError, StoredImport
from bump_blender.core.ufo.parser import parse_text

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "import"
BLENDER_RANGE = (0, 1_048_574)


def fan(contours):
    """A tessellator for tests: the outline as a fan (holes ignored; enough for counting)."""
    n = len(contours[0])
    return [(0, k, k + 1) for k in range(1, n - 1)]


def test_every_object_carries_its_world_matrix_and_mesh():
    fp = prepare(FIXTURES / "hierarchy.ufo", ImportOptions(), fan)
    frame = fp.frame
    with_mesh = [(p, i) for p, i in fp.objects.items() if i.mesh is not None]
    # one planned object with geometry per flattened piece, in the same world place
    assert len(with_mesh) == len(frame.pieces)
    placed = sorted(np.round(p.matrix, 9).tobytes() for p in frame.pieces)
    assert sorted(np.round(i.world, 9).tobytes() for _p, i in with_mesh) == placed
    # instances of one def share one mesh plan per face side
    by_scope: dict[tuple[int, bool], set[int]] = {}
    for plan, info in with_mesh:
        by_scope.setdefault((id(plan.scope), info.flipped), set()).add(id(info.mesh))
    assert all(len(ids) == 1 for ids in by_scope.values())
    assert len(fp.meshes) == len(by_scope)


def test_face_side_follows_the_file_not_the_determinant():
    """A -m* flips the faces (UG) and a negative -s* does not, while both make the matrix's
    determinant negative: the plan reverses the mesh exactly where the two disagree."""
    fp = prepare(FIXTURES / "hierarchy.ufo", ImportOptions(), fan)
    pieces = {(p.path, p.copies): p for p in fp.frame.pieces}
    checked = 0
    for plan, info in fp.objects.items():
        if info.mesh is None:
            continue
        piece = pieces[(plan.path, plan.copies)]
        negative = np.linalg.det(info.world[:3, :3]) < 0
        assert info.flipped == (negative != piece.flip)
        assert info.mesh.name.endswith(" reversed") == info.flipped
        checked += info.flipped
    assert checked >= 1  # the fixture has a negative scale without a mirror


def test_faces_without_a_colour_use_the_last_slot():
    text = ("c red 1 0 1;\nv a 0 0 0; v b 1 0 0; v c 0 1 0;\n"
            "f (a b c);\nf (a c b) red;\nf (b a c) red;\n")
    path = Path("mem.ufo")
    anim = CompiledScene(parse_text(text, str(path)))
    from bump_blender.core.plan.slots import SlotTable

    sc = anim.root
    table = SlotTable()
    slots = table.face_slots(sc, sc.faces, inherited_last=True)
    assert [c.name if c else None for c in table.colors] == ["red", None]
    assert table.inherited_slot == 1
    assert slots.tolist() == [1, 0, 0]
    first_use = SlotTable()
    assert first_use.face_slots(sc, sc.faces).tolist() == [0, 1, 1]
    assert first_use.inherited_slot == 0


def test_a_skipped_mexecute_is_listed_and_a_refused_one_is_an_error(tmp_path):
    path = tmp_path / "gen.ufo"
    path.write_text('def g;\n(mexecute "echo v a 0 0 0;");\nend;\ni (g);\n')
    fp = prepare(path, ImportOptions(allow_exec=False), fan)
    assert fp.skipped_exec == [f"{path}:2"]
    assert fp.has_mexecute and fp.dynamic
    with pytest.raises(ExecNotAllowed, match=r"allow it with --allow-exec"):
        CompiledScene(parse_text(path.read_text(), str(path)),
                      exec_policy=ExecPolicy.REFUSE).frame(0.0)


def test_the_automatic_increment_and_the_frame_range(tmp_path):
    path = tmp_path / "m.ufo"
    path.write_text("v a 0 0 0; v b 1 0 0; v c 0 1 0;\ndef t; f (a b c); end;\n"
                    "i o (t);\n(move o 0 2 (linear -tx (0 0) (2 4)));\n")
    plans, opts = prepare_all([path], ImportOptions(), fan, BLENDER_RANGE)
    assert opts.time_increment > 0 and opts.increment_mode == "FIXED"
    assert plans[0].frame_count >= 24
    assert plans[0].frame_range(opts) == (1, plans[0].frame_count)
    with pytest.raises(OptionError,
                       match=r"Start Frame \(frame_start\) 10: m.ufo's .* Blender's last frame 40"):
        prepare_all([path], ImportOptions.from_any({"time_increment": 0.01, "frame_start": 10}),
                    fan, (0, 40))


@pytest.mark.parametrize("options, message", [
    ({"up_axis": "X", "forward_axis": "X"}, r"Forward Axis \(forward_axis\) must be at right"),
    ({"up_axis": "W"}, r"Up Axis \(up_axis\) must be one of X, Y, Z, -X, -Y, -Z, not 'W'"),
    ({"increment_mode": "SOMETIMES"}, r"Increment \(increment_mode\) must be one of AUTO"),
    ({"time_increment": -1.0}, r"Time Increment \(time_increment\) must be a number from"),
    ({"time_increment": 0.0, "increment_mode": "FIXED"}, r"Time Increment \(time_increment\)"),
    ({"time_initial": math.inf}, r"Initial Time \(time_initial\) must be a number between"),
    ({"time_initial": 3.4e38}, r"Initial Time \(time_initial\) must be a number between"),
    ({"time_end": math.nan}, r"Time End \(time_end\) must be a number between"),
    ({"time_end": -1.0}, r"Time End \(time_end\) \(-1\) must not be before"),
    ({"fps": 0.0}, r"FPS \(fps\) must be a positive number"),
    ({"frame_start": -1}, r"Start Frame \(frame_start\) must lie in Blender's frame range"),
    ({"frame_count": -2}, r"Frames \(frame_count\) must be from 1 to"),
    ({"scale": 0.0}, r"Scale \(scale\) must lie in"),
    ({"scale": -1.0}, r"Scale \(scale\) must lie in .* \(a mirror is a Forward or Up axis\)"),
])
def test_bad_options_are_named(options, message):
    with pytest.raises(OptionError, match=message):
        ImportOptions.from_any(options).check(BLENDER_RANGE)


def test_a_value_given_without_its_mode_selects_it():
    assert ImportOptions.from_any({"time_increment": 0.5}).increment_mode == "FIXED"
    assert ImportOptions.from_any({"time_end": 9.0}).range_mode == "TIME_END"
    assert ImportOptions.from_any({"frame_count": 3}).range_mode == "FRAMES"
    given = ImportOptions.from_any({"time_increment": 0.5, "increment_mode": "AUTO"})
    assert given.increment_mode == "AUTO"  # an explicit mode is kept
    assert ImportOptions.from_any({"up_axis": "Z"}).forward_axis == "Y"  # no turn, as before
    assert ImportOptions.from_any({}) == ImportOptions()
    ImportOptions.from_any({"up_axis": "X"}).check(BLENDER_RANGE)  # a forward axis that fits


@pytest.mark.parametrize(("options", "range_mode", "frames", "step"), [
    ({}, "MOTIONS", 25, 0.25),  # T = 0 … 6: Auto takes 0.25
    ({"time_end": 2.0}, "TIME_END", 41, 0.05),  # Auto from the range 0 … 2
    ({"time_end": 100.0}, "TIME_END", 101, 1.0),
    ({"time_end": 2.0, "time_increment": 0.5}, "TIME_END", 5, 0.5),
    ({"frame_count": 7}, "FRAMES", 7, 0.25),
])
def test_the_time_range_modes(tmp_path, options, range_mode, frames, step):
    path = tmp_path / "m.ufo"
    path.write_text("v a 0 0 0; v b 1 0 0; v c 0 1 0;\ndef t; f (a b c); end;\n"
                    "i o (t);\n(move o 0 6 (linear -tx (0 0) (6 4)));\n")
    plans, opts = prepare_all([path], ImportOptions.from_any(options), fan, BLENDER_RANGE)
    assert (opts.range_mode, plans[0].frame_count, opts.time_increment) == (range_mode, frames,
                                                                            step)


def test_a_scene_whose_length_no_motion_gives_says_what_it_shows(tmp_path):
    path = tmp_path / "q.ufo"
    path.write_text("def q; (meval v a $T$ 0 0; v b 1 0 0; v c 0 1 0; f (a b c);) end;\n"
                    "i o (q);\n")
    plans, opts = prepare_all([path], ImportOptions(), fan, BLENDER_RANGE)
    act, text = time_summary(plans[0], opts)
    assert act and text.startswith("q: T = 0 … 1 in 26 frames (1–26, 0.04 a frame); no motion ")
    assert "set Time Range to Time End" in text
    plans, opts = prepare_all([path], ImportOptions(range_mode="TIME_END", time_end=50.0), fan,
                              BLENDER_RANGE)
    assert time_summary(plans[0], opts) == (False, "q: T = 0 … 50 in 51 frames (1–51, 1 a "
                                                   "frame)")
    moving = tmp_path / "m.ufo"
    moving.write_text("v a 0 0 0; v b 1 0 0; v c 0 1 0;\ndef t; f (a b c); end;\n"
                      "i o (t);\n(move o 0 2 (linear -tx (0 0) (2 4)));\n")
    plans, opts = prepare_all([moving], ImportOptions(), fan, BLENDER_RANGE)
    assert time_summary(plans[0], opts) == (False, "m: T = 0 … 2 in 41 frames (1–41, 0.05 a "
                                                   "frame)")


def test_unknown_option_is_a_type_error():
    with pytest.raises(TypeError, match=r"unknown import option.*frame_cnt"):
        ImportOptions.from_any({"frame_cnt": 3})


def test_the_stored_options_round_trip_and_old_files_get_defaults(tmp_path):
    opts = ImportOptions(time_initial=0.5, increment_mode="FIXED", time_increment=1 / 3,
                         frame_start=7, allow_exec=True, forward_axis="X")
    stored = StoredImport.from_json(opts.stored(tmp_path / "s.ufo"), "root")
    assert stored.options == opts
    assert stored.filename == str(tmp_path / "s.ufo") and stored.folder == str(tmp_path)
    old = json.dumps({"filename": "f.ufo", "folder": "", "time_initial": 0.0,
                      "time_increment": 0.1, "frame_start": 1, "allow_exec": False})
    read = StoredImport.from_json(old, "root")
    assert read.options == ImportOptions(increment_mode="FIXED", time_increment=0.1)
    assert read.folder is None


def test_options_saved_by_the_previous_version_keep_their_meaning():
    """The previous version's JSON (every field it had, its zeros for Auto and "from the
    motions", up_axis without a forward axis) reads back as what it meant."""
    previous = {"allow_exec": False, "bake_geometry": False, "filename": "/x/t.ufo",
                "folder": "/x", "fps": 30.0, "frame_count": 0, "frame_start": 1,
                "scale": 1.0, "set_camera": True, "set_frame_range": True, "set_world": True,
                "time_increment": 0.04, "time_initial": 0.0, "up_axis": "Z"}
    read = StoredImport.from_json(json.dumps(previous), "root").options
    assert (read.increment_mode, read.time_increment, read.range_mode) == ("FIXED", 0.04,
                                                                           "MOTIONS")
    assert (read.up_axis, read.forward_axis) == ("Z", "Y")
    zeros = StoredImport.from_json(json.dumps({**previous, "time_increment": 0,
                                               "frame_count": 5}), "root").options
    assert (zeros.increment_mode, zeros.range_mode, zeros.frame_count) == ("AUTO", "FRAMES", 5)


@pytest.mark.parametrize("raw", ["not json", "[1, 2]", '{"time_increment": "fast"}',
                                 '{"frame_start": 1.5}', '{"allow_exec": 1}',
                                 '{"range_mode": "ALWAYS"}'])
def test_damaged_stored_options_are_a_located_error(raw):
    with pytest.raises(UfoError, match="the import options kept on 'cube' are damaged"):
        StoredImport.from_json(raw, "cube")


def test_scopes_come_in_file_order_parents_first():
    text = ("def a;\n  def a1; end;\n  def a2;\n    def a21; end;\n  end;\nend;\n"
            "def b; end;\n")
    anim = CompiledScene(parse_text(text, "nest.ufo"))
    assert [sc.name for sc in anim.scopes()] == [None, "a", "a1", "a2", "a21", "b"]
