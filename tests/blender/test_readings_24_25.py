"""Readings 24 and 25 in Blender (semantics §24, §25): the import keeps the scene's frame rate
unless the user chooses one, and an escape that looks like a misspelled bump statement is
reported by the import (operator and import_ug) and by bump-render, never as an error."""

from __future__ import annotations

from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
PLANETS = ROOT / "examples" / "planets.ufo"
HIERARCHY = ROOT / "tests" / "fixtures" / "import" / "hierarchy.ufo"  # no motions
TYPO = ("def tri;\n  v a 0 0 0;\n  v b 1 0 0;\n  v c 0 1 0;\n  f (a b c);\nend;\n"
        "i x (tri);\n(mdef spin 0 1 (linear -ry (0 0) (1 360)))\n(maply x (spin 0 1))\n")


def rate(scene) -> tuple[int, float]:
    return scene.render.fps, scene.render.fps_base


@pytest.mark.parametrize("users", [(24, 1.0), (30, 1.001), (25, 1.0)])
def test_the_import_keeps_the_scenes_frame_rate(extension, users):
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = users
    scene.frame_current = 40
    assert bpy.ops.import_scene.unigrafix(filepath=str(PLANETS)) == {"FINISHED"}
    assert rate(scene) == pytest.approx(users)
    # set_frame_range (on) sets the range and the current frame, nothing more
    assert (scene.frame_start, scene.frame_current) == (1, 1) and scene.frame_end > 1
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = users
    extension.module("blender.importer").import_ug(PLANETS)
    assert rate(scene) == pytest.approx(users)


@pytest.mark.parametrize(("choice", "want"), [
    ({"frame_rate": "25"}, (25, 1.0)), ({"frame_rate": "23.98"}, (24, 1.001)),
    ({"frame_rate": "CUSTOM", "fps": 12.5}, (12, 12 / 12.5)),
    ({"frame_rate": "CUSTOM", "fps": 60.0}, (60, 1.0))])
@pytest.mark.parametrize("path", [PLANETS, HIERARCHY], ids=["moving", "static"])
def test_a_chosen_frame_rate_is_set(extension, choice, want, path):
    """A rate the user chose is set, with or without Set Frame Range, moving or static."""
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 3, 77
    bpy.ops.import_scene.unigrafix(filepath=str(path), set_frame_range=False, **choice)
    assert rate(scene) == pytest.approx(want)
    assert (scene.frame_start, scene.frame_end) == (3, 77)


def test_the_frame_rate_option_is_a_menu_defaulting_to_the_scenes(extension):
    props = bpy.ops.import_scene.unigrafix.get_rna_type().properties
    menu = props["frame_rate"]
    assert menu.default == "SCENE"
    keys = [item.identifier for item in menu.enum_items]
    assert keys[0] == "SCENE" and keys[-1] == "CUSTOM" and {"24", "25", "29.97", "30"} <= set(
        keys)
    assert menu.enum_items["SCENE"].name == "Scene's"


def test_a_failed_import_puts_a_chosen_rate_back(extension, tmp_path):
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    bad = tmp_path / "bad.ufo"
    bad.write_text("v a 0 0 0;\nf (a nowhere);\n")
    with pytest.raises(RuntimeError, match="nowhere"):
        bpy.ops.import_scene.unigrafix(filepath=str(bad), frame_rate="60")
    assert rate(scene) == (24, 1.0)


def test_the_import_warns_of_a_typo_escape(extension, tmp_path, capfd):
    path = tmp_path / "typo.ufo"
    path.write_text(TYPO)
    warnings: list[str] = []
    importer = extension.module("blender.importer")
    capfd.readouterr()
    roots = importer.import_files(bpy.context, [path], {}, warnings.append)
    assert len(roots) == 1 and bpy.data.objects  # imported all the same
    assert warnings == [f"{path}:9:1: warning: (maply …) is not a bump statement and is "
                        "skipped as another program's; did you mean (mapply …)?"]
    importer.import_ug(path)  # a script's import: on the console
    assert f"{path}:9:1: warning: (maply …)" in capfd.readouterr().err


def test_the_operator_reports_a_typo_escape(extension, tmp_path, capfd):
    path = tmp_path / "typo.ufo"
    path.write_text(TYPO)
    capfd.readouterr()
    assert bpy.ops.import_scene.unigrafix(filepath=str(path)) == {"FINISHED"}
    out = capfd.readouterr()
    # Blender prints an operator's reports when it runs without a window
    assert f"{path}:9:1: warning: (maply …)" in out.out + out.err


def test_bump_render_warns_of_a_typo_escape(bump_render, tmp_path):
    path = tmp_path / "typo.ufo"
    path.write_text(TYPO)
    proc = bump_render(tmp_path, path, 0, 0.5, 1, "-o", tmp_path / "out", "--engine",
                       "workbench", "--resolution", "32x24", "--quiet")
    assert proc.stderr.count(f"{path}:9:1: warning: (maply …)") == 1, proc.stderr
    assert (tmp_path / "out" / "frame_0001.png").exists()


GENERATOR = ("def g;\n  (mexecute echo 'v A 0 0 0; v B 1 0 0; v C 0 1 0; f (A B C);')\nend;\n"
             "i gi (g);\n")


def test_a_mexecute_not_allowed_is_skipped_with_the_one_warning(extension, tmp_path, capfd):
    """The import says what bump says (ExecPolicy): the same line, once, and goes on."""
    path = tmp_path / "gen.ufo"
    path.write_text(GENERATOR)
    want = (f"{path}:2:3: warning: mexecute not run, so it gives no geometry: shell commands "
            "run only when allowed (--allow-exec, or the import's Allow mexecute)")
    capfd.readouterr()
    assert bpy.ops.import_scene.unigrafix(filepath=str(path)) == {"FINISHED"}
    out = capfd.readouterr()
    assert (out.out + out.err).count(want) == 1
    warnings: list[str] = []
    extension.module("blender.importer").import_files(bpy.context, [path], {}, warnings.append)
    assert warnings == [want]
