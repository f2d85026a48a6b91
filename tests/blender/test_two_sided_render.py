"""Two-sided faces in Blender (core/plan/two_sided.py, blender/materials.py): a face written
twice, once each way round, is one polygon; in Cycles it shows its front colour from the front
and its back colour from behind, with no stripes of two coincident faces (issue 23)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from images import pixels  # noqa: E402
from mathutils import Matrix  # noqa: E402

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "import"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture
def importer(extension):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    return extension.module("blender.importer")


def _mesh_objects(root):
    return [o for o in (root, *root.children_recursive) if o.type == "MESH"]


def render_centre(tmp_path: Path, name: str) -> np.ndarray:
    """The central pixels of a small Cycles render (8 samples, no denoising)."""
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 8
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / f"{name}.png")
    bpy.ops.render.render(write_still=True)
    px = pixels(bpy, tmp_path / f"{name}.png")[:, :, :3]
    h, w, _ = px.shape
    return px[h // 2 - 6:h // 2 + 6, w // 2 - 8:w // 2 + 8].reshape(-1, 3)


def _look_from_behind(scene) -> None:
    """The camera turned half round the vertical axis through the square (the origin)."""
    cam = scene.camera
    world = cam.matrix_world.copy()
    cam.parent = None
    cam.matrix_world = Matrix.Rotation(math.pi, 4, "Z") @ world


def test_a_two_coloured_face_shows_each_colour_on_its_side_without_stripes(importer, tmp_path):
    root = importer.import_ug(FIXTURES / "two_sided.ufo")
    (obj,) = _mesh_objects(root)
    me = obj.data
    assert len(me.polygons) == 1  # not two coincident polygons
    back = np.empty(1, dtype=np.int32)
    me.attributes["ug_back_face"].data.foreach_get("value", back)
    face = np.empty(1, dtype=np.int32)
    me.attributes["ug_face"].data.foreach_get("value", face)
    assert (face[0], back[0]) == (0, 1)
    mat = me.materials[me.polygons[0].material_index]
    assert mat.name == "red|green"
    kinds = {n.type for n in mat.node_tree.nodes}
    assert {"NEW_GEOMETRY", "MIX_SHADER"} <= kinds
    front = render_centre(tmp_path, "front")
    _look_from_behind(bpy.context.scene)
    behind = render_centre(tmp_path, "behind")
    for px, (high, low) in ((front, (0, 1)), (behind, (1, 0))):
        mean = px.mean(axis=0)
        assert mean[high] > mean[low] + 0.3, mean  # the side's own colour
        # uniform: every pixel shows that colour (two coincident faces give stripes of both)
        assert (px[:, high] > px[:, low] + 0.2).all(), px[px[:, high] <= px[:, low] + 0.2]
        assert px.std(axis=0).max() < 0.08, px.std(axis=0)


def test_the_raw_faces_stay_two_polygons_when_asked(importer):
    root = importer.import_ug(FIXTURES / "two_sided.ufo", merge_two_sided=False)
    (obj,) = _mesh_objects(root)
    assert len(obj.data.polygons) == 2 and "ug_back_face" not in obj.data.attributes


def test_platonic_box_has_no_coincident_faces(importer):
    """platonic.ufo writes each face of its box twice: one polygon each in Blender, and no
    two polygons of any mesh on the same vertices."""
    root = importer.import_ug(EXAMPLES / "platonic.ufo")
    by_name = {o.data.name: o.data for o in _mesh_objects(root)}
    assert len(by_name["box"].polygons) == 5 and len(by_name["lid"].polygons) == 1
    for me in by_name.values():
        sets = [frozenset(p.vertices) for p in me.polygons]
        assert len(sets) == len(set(sets)), me.name


INHERITING = """c_rgb red 0.8 0.1 0.1;
c_rgb blue 0.1 0.1 0.8;
c_rgb white 1 1 1;
l ambient 1 white;
def card; v a -1 -1 0; v b 1 -1 0; v c 1 1 0; v d -1 1 0;
f (a b c d) red; f (d c b a); end;
i one (card blue);
i two (card -tx 5);
cam -ep 0 0 10 -vc 0 0 0 -ud 0 1 0 -va 40;
"""


def test_a_pair_with_an_inherited_side_shows_each_objects_colour(importer, tmp_path):
    """The back face names no colour: each instance shows its own colour there (a two-sided
    material linked per object), the front stays red; one shared polygon."""
    path = tmp_path / "card.ufo"
    path.write_text(INHERITING)
    root = importer.import_ug(path)
    one, two = (next(o for o in _mesh_objects(root) if o.name.startswith(n))
                for n in ("one", "two"))
    assert one.data is two.data and len(one.data.polygons) == 1
    k = one.data.polygons[0].material_index
    assert one.material_slots[k].link == "OBJECT"
    assert one.material_slots[k].material.name == "red|blue"
    assert two.material_slots[k].material.name == "red|UG default"
    front = render_centre(tmp_path, "front")
    _look_from_behind(bpy.context.scene)
    behind = render_centre(tmp_path, "behind")
    assert front.mean(axis=0)[0] > front.mean(axis=0)[2] + 0.3, front.mean(axis=0)
    assert behind.mean(axis=0)[2] > behind.mean(axis=0)[0] + 0.3, behind.mean(axis=0)
    assert front.std(axis=0).max() < 0.08 and behind.std(axis=0).max() < 0.08
