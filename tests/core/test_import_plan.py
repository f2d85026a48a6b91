"""The import's plan without Blender (core/plan/import_plan.py, options.py, slots.py): one tree per
file whose objects carry the matrix, mesh, colour slots, visibility and face side the Blender
builders then only copy; and the one options object, from the operator's keywords to the JSON a
.blend keeps and back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecNotAllowed, ExecPolicy
from bump_blender.core.errors import UfoError
from bump_blender.core.plan.import_plan import prepare, prepare_all
from bump_blender.core.plan.options import ImportOptions, StoredImport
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
    plans, opts = prepare_all([path], ImportOptions(time_increment=0.0), fan, BLENDER_RANGE)
    assert opts.time_increment > 0
    assert plans[0].frame_count >= 24
    assert plans[0].frame_range(opts) == (1, plans[0].frame_count)
    with pytest.raises(UfoError, match="past Blender's last frame 40"):
        prepare_all([path], ImportOptions(time_increment=0.01, frame_start=10), fan, (0, 40))


@pytest.mark.parametrize("options, message", [
    ({"up_axis": "X"}, "up_axis must be one of"),
    ({"time_increment": -1.0}, "time_increment must be 0"),
    ({"fps": 0.0}, "fps must be positive"),
    ({"frame_start": -1}, "outside Blender's frame range"),
    ({"frame_count": -2}, "frame_count must be 0"),
    ({"scale": 0.0}, "scale must be a non-zero number"),
])
def test_bad_options_are_named(options, message):
    with pytest.raises(ValueError, match=message):
        ImportOptions.from_any(options).check(BLENDER_RANGE)


def test_unknown_option_is_a_type_error():
    with pytest.raises(TypeError, match=r"unknown import option.*frame_cnt"):
        ImportOptions.from_any({"frame_cnt": 3})


def test_the_stored_options_round_trip_and_old_files_get_defaults(tmp_path):
    opts = ImportOptions(time_initial=0.5, time_increment=1 / 3, frame_start=7, allow_exec=True)
    stored = StoredImport.from_json(opts.stored(tmp_path / "s.ufo"), "root")
    assert stored.options == opts
    assert stored.filename == str(tmp_path / "s.ufo") and stored.folder == str(tmp_path)
    old = json.dumps({"filename": "f.ufo", "folder": "", "time_initial": 0.0,
                      "time_increment": 0.1, "frame_start": 1, "allow_exec": False})
    read = StoredImport.from_json(old, "root")
    assert read.options == ImportOptions(time_increment=0.1) and read.folder is None


@pytest.mark.parametrize("raw", ["not json", "[1, 2]", '{"time_increment": "fast"}',
                                 '{"frame_start": 1.5}', '{"allow_exec": 1}'])
def test_damaged_stored_options_are_a_located_error(raw):
    with pytest.raises(UfoError, match="the import options kept on 'cube' are damaged"):
        StoredImport.from_json(raw, "cube")


def test_scopes_come_in_file_order_parents_first():
    text = ("def a;\n  def a1; end;\n  def a2;\n    def a21; end;\n  end;\nend;\n"
            "def b; end;\n")
    anim = CompiledScene(parse_text(text, "nest.ufo"))
    assert [sc.name for sc in anim.scopes()] == [None, "a", "a1", "a2", "a21", "b"]
