"""Bad input in Blender: the live handler keeps each failure in ``bump_error`` once (no
traceback per frame change), and the import operator's errors are ``file:line:col: message``,
a frame range Blender cannot hold among them (it would clamp it silently).
"""

from __future__ import annotations

import json
import re

import pytest

bpy = pytest.importorskip("bpy")

QUAD = """def quadrilateral;
  (meval v A $1-T$ 1 0; v B 1 -1 0; v C -1 -1 0; v D $T-1$ 1 0; f (A B C D);)
end;
i quad (quadrilateral -tx 3);
"""
MOVING = """def t; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;
i x (t);
(move x 0 20 (linear -tx (0 0) (20 1)))
"""
LOCATED = re.compile(r"^.+:\d+:\d+: ")


def _live_quad(extension, tmp_path):
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root = extension.module("blender.importer").import_ug(
        path, time_initial=0.0, time_increment=0.1, frame_count=11)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    return path, root, obj


def _scrub(capfd) -> str:
    capfd.readouterr()
    for f in (2, 3, 4, 5, 3):
        bpy.context.scene.frame_set(f)
    return capfd.readouterr().err


def test_damaged_scene_text_is_said_once(extension, tmp_path, capfd):
    path, root, obj = _live_quad(extension, tmp_path)
    bpy.data.texts[root["bump_scene_text"]].from_string("def quadrilateral;\n  v A 1 2;\n")
    err = _scrub(capfd)
    assert "Traceback" not in err, err
    for o in (root, obj):
        assert o["bump_error"].startswith(f"{path}:2:"), o["bump_error"]
    assert err.count(f"{path}:2:") == 2, err  # once for the root, once for the object
    bpy.data.texts[root["bump_scene_text"]].from_string(QUAD)  # mended: the messages go
    bpy.context.scene.frame_set(6)
    assert "bump_error" not in root and "bump_error" not in obj


def test_damaged_stored_options_are_said_once(extension, tmp_path, capfd):
    _path, root, obj = _live_quad(extension, tmp_path)
    for damage in ("{not json", json.dumps({"frame_start": [1], "time_increment": 0.1})):
        root["bump_options"] = damage
        err = _scrub(capfd)
        assert "Traceback" not in err, err
        assert "import options kept" in obj["bump_error"], obj["bump_error"]
        assert err.count("import options kept") == 2, err


def _import_op(path, **options):
    return bpy.ops.import_scene.unigrafix(filepath=str(path), **options)


@pytest.mark.parametrize(("options", "message"), [
    # Start Frame stops at Blender's last frame, as Blender's own numbers do; from there the
    # motions' frames would run past it
    ({"frame_start": 2_000_000}, "1048574: moving.ufo's 41 frames would end at 1048614, past"),
    ({"frame_start": 1_048_570, "time_increment": 1.0},
     "end at 1048590, past Blender's last frame 1048574"),
])
def test_operator_refuses_frames_blender_would_clamp(extension, tmp_path, options, message):
    high = bpy.types.Scene.bl_rna.properties["frame_start"].hard_max
    assert high == 1_048_574
    path = tmp_path / "moving.ufo"
    path.write_text(MOVING)
    with pytest.raises(RuntimeError) as info:
        _import_op(path, **options)
    message_shown = str(info.value)
    assert message_shown.startswith("Error: Start Frame (frame_start) "), message_shown
    assert ":1:1" not in message_shown and message in message_shown, message_shown
    assert not bpy.data.objects  # nothing imported
    assert bpy.context.scene.frame_start == 1


@pytest.mark.parametrize("case", ["missing", "folder", "syntax", "option"])
def test_operator_errors_carry_file_line_col(extension, tmp_path, case):
    """A file's error is located in it; an option's is named as the option (not file:1:1)."""
    path = {"missing": tmp_path / "nope.ug", "folder": tmp_path}.get(case, tmp_path / "x.ug")
    if case == "syntax":
        path.write_text("v a 0 0 0;\nf (a b);\n")
    if case == "option":
        path.write_text(MOVING)
    with pytest.raises(RuntimeError) as info:
        _import_op(path, **({"range_mode": "TIME_END", "time_end": -1.0} if case == "option"
                            else {}))
    message = str(info.value).strip().removeprefix("Error: ")
    if case == "option":
        assert message.startswith("Time End (time_end) (-1) must not be before"), message
        return
    assert LOCATED.match(message) and message.startswith(str(path)), message


@pytest.mark.parametrize("damage", [
    "[" * 200_000 + "]" * 200_000, '{"frame_start": ' + "7" * 4000 + "}",
    json.dumps({"time_increment": 0.1, "fps": 1e300}),
])
def test_hostile_stored_options_say_re_import_not_internal_error(extension, tmp_path, capfd,
                                                                 damage):
    """issue 24, finding 7: JSON nested 200,000 deep or a 4,000-digit frame_start was shown as
    "internal error, please report it" with a traceback."""
    _path, root, obj = _live_quad(extension, tmp_path)
    root["bump_options"] = damage
    err = _scrub(capfd)
    assert "Traceback" not in err and "internal error" not in err, err[-2000:]
    assert obj["bump_error"].endswith("re-import the file"), obj["bump_error"]
    assert len(obj["bump_error"]) < 300
