"""The user's scene settings change on import only through options (semantics §23), and the
operators behave as Blender's own importers do: presets, a Bake with a frame range that says
why it is greyed out."""

from __future__ import annotations

from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
LIGHTS_CAMERA = ROOT / "tests" / "fixtures" / "import" / "lights_camera.ufo"
PLANETS = ROOT / "examples" / "planets.ufo"
SQUID = ROOT / "examples" / "squid.ufo"
HIERARCHY = ROOT / "tests" / "fixtures" / "import" / "hierarchy.ufo"


def users_scene() -> tuple:
    """A scene as a user left it: frames 1–500 at 24 fps, a camera, a red world."""
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end, scene.frame_current = 1, 500, 7
    scene.render.fps, scene.render.fps_base = 24, 1.0
    cam = bpy.data.objects.new("User camera", bpy.data.cameras.new("User camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.world = bpy.data.worlds.new("User world")
    scene.world.color = (1.0, 0.0, 0.0)
    return settings(scene)


def settings(scene) -> tuple:
    return ((scene.frame_start, scene.frame_end, scene.frame_current),
            (scene.render.fps, scene.render.fps_base),
            scene.camera.name if scene.camera else None,
            scene.world.name if scene.world else None,
            tuple(scene.world.color) if scene.world else None)


@pytest.mark.parametrize("path", [PLANETS, LIGHTS_CAMERA])
def test_options_off_keep_the_users_scene(extension, path):
    before = users_scene()
    result = bpy.ops.import_scene.unigrafix(filepath=str(path), set_frame_range=False,
                                            set_camera=False, set_world=False)
    assert result == {"FINISHED"}
    assert settings(bpy.context.scene) == before


def test_no_fitted_camera_when_the_camera_is_kept(extension):
    """A file without ``cam`` gets a camera fitted to it only to be the scene's camera."""
    users_scene()
    bpy.ops.import_scene.unigrafix(filepath=str(HIERARCHY), set_camera=False)
    assert [o.name for o in bpy.data.objects if o.type == "CAMERA"] == ["User camera"]
    bpy.ops.import_scene.unigrafix(filepath=str(HIERARCHY))
    assert len([o for o in bpy.data.objects if o.type == "CAMERA"]) == 2


def test_options_on_by_default_set_the_scene(extension):
    before = users_scene()
    bpy.ops.import_scene.unigrafix(filepath=str(LIGHTS_CAMERA))
    after = settings(bpy.context.scene)
    assert after[2] != before[2]  # the file's cam is the scene camera
    assert after[4] != before[4]  # the ambient light's colour
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    users_scene()
    bpy.ops.import_scene.unigrafix(filepath=str(PLANETS), time_increment=0.05)
    scene = bpy.context.scene
    # the range and current frame follow the motions; the rate stays the user's (§24)
    assert (scene.frame_start, scene.frame_end, scene.frame_current) == (1, 21, 1)
    assert (scene.render.fps, scene.render.fps_base) == (24, 1.0)


@pytest.mark.parametrize("option", ["set_frame_range", "set_camera", "set_world"])
def test_each_option_alone(extension, option):
    """Each option switches exactly its own settings."""
    before = users_scene()
    kw = {"set_frame_range": True, "set_camera": True, "set_world": True, option: False}
    bpy.ops.import_scene.unigrafix(filepath=str(LIGHTS_CAMERA), **kw)
    after = settings(bpy.context.scene)
    kept = {"set_frame_range": (0,), "set_camera": (2,), "set_world": (3, 4)}[option]
    for k in kept:
        assert after[k] == before[k], (option, k)


def test_import_operator_has_presets(extension):
    assert "PRESET" in bpy.types.IMPORT_SCENE_OT_unigrafix.bl_options


def test_bake_greyed_out_says_why(extension):
    assert not bpy.ops.object.bump_bake_geometry.poll()
    with pytest.raises(RuntimeError, match="not part of an imported UNIGRAFIX scene"):
        bpy.ops.object.bump_bake_geometry()


def test_bake_takes_a_frame_range(extension):
    bpy.ops.import_scene.unigrafix(filepath=str(SQUID))
    live = next(o for o in bpy.data.objects if o.get("bump_def"))
    bpy.context.view_layer.objects.active = live
    result = bpy.ops.object.bump_bake_geometry(use_scene_range=False, frame_start=3,
                                               frame_end=6)
    assert result == {"FINISHED"}
    keys = live.data.shape_keys
    assert keys is not None
    assert sorted(kb.name for kb in keys.key_blocks if kb.name != "Basis") == [
        f"frame {f}" for f in range(3, 7)]


def test_bake_refuses_an_empty_range(extension):
    bpy.ops.import_scene.unigrafix(filepath=str(SQUID))
    live = next(o for o in bpy.data.objects if o.get("bump_def"))
    bpy.context.view_layer.objects.active = live
    with pytest.raises(RuntimeError, match="before Start"):
        bpy.ops.object.bump_bake_geometry(use_scene_range=False, frame_start=9, frame_end=4)


EXAMPLES = sorted((ROOT / "examples").glob("*.ufo"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_default_time_mapping_gives_every_example_a_watchable_animation(extension, path):
    """The operator's default Time Increment (Auto) gives every example's whole motion at least
    24 frames (mexecute scenes import with their commands skipped: the motions are the same)."""
    result = bpy.ops.import_scene.unigrafix(filepath=str(path))
    assert result == {"FINISHED"}
    scene = bpy.context.scene
    assert scene.frame_end - scene.frame_start + 1 >= 24, (scene.frame_start, scene.frame_end)
    root = next(o for o in bpy.data.objects if o.get("ug_time_increment") is not None)
    step = root["ug_time_increment"]
    assert step in (1.0, 0.5, 0.4, 0.25, 0.2, 0.1, 0.05, 0.04, 0.025, 0.02, 0.01), step


@pytest.mark.parametrize(("increment", "frames"), [(1.0, 2), (0.5, 3)])
def test_an_explicit_increment_keeps_the_exact_mapping(extension, increment, frames):
    bpy.ops.import_scene.unigrafix(filepath=str(PLANETS), time_increment=increment)
    scene = bpy.context.scene
    assert scene.frame_end - scene.frame_start + 1 == frames


def test_the_operator_properties_are_the_import_options(extension):
    """One options object: the operator's properties (less the file browser's) are exactly
    ImportOptions' fields, which `as_keywords` hands to the import."""
    import dataclasses

    ops = extension.module("blender.operators")
    rna = bpy.ops.import_scene.unigrafix.get_rna_type()
    names = {p.identifier for p in rna.properties} - {"rna_type"} - set(ops.NOT_OPTIONS)
    options = extension.module("core.plan.options").ImportOptions
    assert names == {f.name for f in dataclasses.fields(options)}
