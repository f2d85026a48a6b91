"""File > Import UNIGRAFIX, the static scene (issue 3), in real bpy through the installed zip.

Every check is against the core engine (the installed extension's own ``core``): each face's
evaluated world-space vertices, taken back through the root object's inverse into UG
coordinates, equal the core's flattened frame at T = 0 (:mod:`contract`), with the orientation
the file gives (semantics §2) and the material of its colour (semantics §5). Faces with holes are
checked as regions (area, side, every triangle inside the outline and outside the holes), wires
as loose edges. Then lights, world colour and camera against what :mod:`lights_camera` promises;
atomicity (a broken file, or a failure in the Blender phase, leaves every ID collection of
bpy.data and the scene's settings as they were); double import and name clashes; several files;
the axis and scale options; frame range and rate; Workbench and Cycles renders read back.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from contract import blender_faces, compare, core_faces, scene_size, shown_meshes  # noqa: E402
from images import pixels  # noqa: E402  (tests/blender, beside this file)
from mathutils import Matrix, Vector  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures" / "import"
CSB5 = ROOT / "tests" / "fixtures" / "real-ug" / "csb5.macro.ug"
TOL = 1e-5  # relative to the scene's size
OP = "import_scene.unigrafix"


# --- the core side ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def core(extension) -> SimpleNamespace:
    return SimpleNamespace(
        parser=extension.module("core.ufo.parser"),
        animation=extension.module("core.engine.compiled_scene"),
        colors=extension.module("core.engine.colors"),
        errors=extension.module("core.errors"),
    )


@pytest.fixture(scope="module")
def importer(extension):
    return extension.module("blender.importer")


def core_anim(core, path: Path):
    return core.animation.CompiledScene(core.parser.parse_file(path))


@dataclass
class CoreFace:
    contours: list[np.ndarray]  # front order; [0] the outline, the rest holes
    color: Any  # the resolved colour statement, or None (the neutral default)


def core_records(frame) -> list[CoreFace]:
    return [CoreFace(contours, color) for color, contours, _ in frame.faces()]


def core_segments(frame) -> list[np.ndarray]:
    """Every wire segment (open polylines: consecutive vertices of each contour)."""
    out = []
    for _color, contours, _ in frame.faces(wires=True):
        for c in contours:
            out.extend(np.array((c[k], c[k + 1])) for k in range(len(c) - 1)
                       if np.abs(c[k] - c[k + 1]).max() > 0)
    return out


# --- the Blender side ---------------------------------------------------------------------------
@dataclass
class Poly:
    coords: np.ndarray  # UG coordinates (through the root's inverse), in the mesh's order
    front: np.ndarray  # the same, turned so that it shows the side Blender shows as front
    obj: Any
    ug_face: int
    material: Any


def blender_polys(root) -> list[Poly]:
    """Every polygon of every visible mesh object below ``root``, with its object, UG face index
    and effective material (object-linked slots resolved by ``MaterialSlot.material``).

    Blender transforms normals by the inverse transpose, so under a negative-determinant matrix
    the side it shows as front is the one the transformed vertex order turns away: ``front``
    is that order reversed there (what the viewer sees, and what semantics §2 is about)."""
    out = []
    for obj, me, world, mtx in shown_meshes(bpy, root):
        n = len(me.polygons)
        loops = np.empty(len(me.loops), dtype=np.int64)
        me.loops.foreach_get("vertex_index", loops)
        starts, totals, mis = (np.empty(n, dtype=np.int64) for _ in range(3))
        me.polygons.foreach_get("loop_start", starts)
        me.polygons.foreach_get("loop_total", totals)
        me.polygons.foreach_get("material_index", mis)
        ug = np.empty(n, dtype=np.int64)
        me.attributes["ug_face"].data.foreach_get("value", ug)
        slots = [s.material for s in obj.material_slots]
        negative = np.linalg.det(mtx[:3, :3]) < 0
        for s, t, mi, k in zip(starts.tolist(), totals.tolist(), mis.tolist(), ug.tolist(),
                               strict=True):
            co = world[loops[s:s + t]]
            out.append(Poly(co, co[::-1] if negative else co, obj, k,
                            slots[mi] if slots else None))
    return out


def blender_segments(root) -> list[np.ndarray]:
    """Every loose edge (an edge no polygon uses) below ``root``, in UG coordinates."""
    out = []
    for _obj, me, world, _mtx in shown_meshes(bpy, root):
        used = np.empty(len(me.loops), dtype=np.int64)
        me.loops.foreach_get("edge_index", used)
        ev_ = np.empty(len(me.edges) * 2, dtype=np.int64)
        me.edges.foreach_get("vertices", ev_)
        ev_ = ev_.reshape(-1, 2)
        loose = np.ones(len(me.edges), dtype=bool)
        loose[used] = False
        out.extend(world[e] for e in ev_[loose])
    return out


def mesh_objects(root) -> list:
    return [o for o in [root, *root.children_recursive] if o.type == "MESH"]


# --- geometry helpers ---------------------------------------------------------------------------
def newell(p: np.ndarray) -> np.ndarray:
    q = np.roll(p, -1, axis=0)
    return np.array((np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
                     np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
                     np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]))))


def area_centroid(p: np.ndarray, normal: np.ndarray) -> tuple[float, np.ndarray]:
    """Area and centroid of a simple planar polygon (signed along ``normal``)."""
    n = normal / np.linalg.norm(normal)
    a = np.cross(p[1:-1] - p[0], p[2:] - p[0]) @ n / 2.0
    c = (p[0] + p[1:-1] + p[2:]) / 3.0
    return float(a.sum()), (a[:, None] * c).sum(axis=0) / a.sum()


def inside(pt2: np.ndarray, poly2: np.ndarray) -> bool:
    """Even-odd point-in-polygon test in 2-D."""
    x, y = pt2
    hit = False
    for (x0, y0), (x1, y1) in zip(poly2, np.roll(poly2, -1, axis=0), strict=True):
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            hit = not hit
    return hit


def rotations_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest max-vertex distance over the cyclic rotations of ``b`` only: a polygon turned
    the other way does not match (unlike :func:`contract.compare`)."""
    if len(a) != len(b):
        return np.inf
    return min(float(np.abs(a - np.roll(b, k, axis=0)).max()) for k in range(len(b)))


def oriented_pairs(core: list[np.ndarray], blender: list[np.ndarray],
                   tol: float) -> tuple[list[tuple[int, int]], list[int]]:
    """Pair every core face with an unused Blender polygon having the same vertices in the same
    cyclic order (within ``tol``); returns the pairs and the core faces left without one."""
    cc = np.array([f.mean(axis=0) for f in core]).reshape(-1, 3)
    bc = np.array([f.mean(axis=0) for f in blender]).reshape(-1, 3)
    free = np.ones(len(blender), dtype=bool)
    pairs, unmatched = [], []
    for i, f in enumerate(core):
        d = np.abs(bc - cc[i]).max(axis=1) if len(bc) else np.zeros(0)
        pick = -1
        for j in np.flatnonzero((d <= 10 * tol) & free):
            if rotations_distance(f, blender[j]) <= tol:
                pick = j
                break
        if pick < 0:
            unmatched.append(i)
        else:
            free[pick] = False
            pairs.append((i, pick))
    return pairs, unmatched


def expected_material(core, color) -> tuple[str, tuple[float, ...]]:
    name = "UG default" if color is None else color.name
    return name, tuple(core.colors.rgba(color))


def check_material(core, mat, color) -> None:
    name, rgba = expected_material(core, color)
    assert mat is not None, f"no material where colour {name} is expected"
    base = mat.name.rsplit(".", 1)[0] if mat.name.rsplit(".", 1)[-1].isdigit() else mat.name
    assert base == name, (mat.name, name)
    assert tuple(mat.diffuse_color) == pytest.approx(rgba, abs=1e-6), (mat.name, name)
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    assert tuple(bsdf.inputs["Base Color"].default_value) == pytest.approx(rgba, abs=1e-6)
    assert bsdf.inputs["Alpha"].default_value == pytest.approx(rgba[3], abs=1e-6)


def check_scene(core, root, frame, *, expect_holes: bool = False) -> dict[str, float]:
    """Everything a static import must show, against the core's frame; returns measures."""
    records = core_records(frame)
    polys = blender_polys(root)
    size = scene_size([frame])
    tol = TOL * size
    # the same polygons contract.blender_faces sees (same objects, same order)
    assert [p.coords.shape for p in polys] == [f.shape for f in blender_faces(bpy, root)]

    simple = [r for r in records if len(r.contours) == 1]
    holed = [r for r in records if len(r.contours) > 1]
    assert bool(holed) == expect_holes
    groups: dict[tuple[int, int], list[Poly]] = {}
    for p in polys:
        groups.setdefault((p.obj.as_pointer(), p.ug_face), []).append(p)
    singles = [g[0] for g in groups.values() if len(g) == 1]
    tessellated = [g for g in groups.values() if len(g) > 1]
    assert len(groups) == len(records), (len(groups), len(records))

    # 1. the contract: every simple face's world vertices equal the core's
    dev = compare([r.contours[0] for r in simple], [p.coords for p in singles])
    assert dev <= tol, f"deviation {dev} (size {size})"
    if not holed:
        assert compare(core_faces(frame), blender_faces(bpy, root)) <= tol
    # 2. orientation (no reversal allowed) and material per face
    pairs, unmatched = oriented_pairs([r.contours[0] for r in simple],
                                      [p.front for p in singles], tol)
    assert not unmatched, (f"{len(unmatched)} faces without a polygon turned the same way, "
                           f"e.g. {simple[unmatched[0]].contours[0].tolist()}")
    for i, j in pairs:
        check_material(core, singles[j].material, simple[i].color)
    # 3. faces with holes: triangles covering exactly the outline minus the holes
    assert len(tessellated) == len(holed)
    if holed:
        check_holes(core, holed, tessellated, tol)
    # 4. wires as loose edges
    cs, bs = core_segments(frame), blender_segments(root)
    assert compare(cs, bs) <= tol
    return {"deviation": dev, "faces": len(records), "segments": len(cs)}


def check_holes(core, holed: list[CoreFace], groups: list[list[Poly]], tol: float) -> None:
    infos = []
    for g in groups:
        tris = [p.front for p in g]
        assert all(len(t) == 3 for t in tris)
        areas = [np.linalg.norm(np.cross(t[1] - t[0], t[2] - t[0])) / 2 for t in tris]
        c = sum(a * t.mean(axis=0) for a, t in zip(areas, tris, strict=True)) / sum(areas)
        infos.append((c, sum(areas), tris, g))
    free = set(range(len(groups)))
    for face in holed:
        outline, holes = face.contours[0], face.contours[1:]
        n = newell(outline)
        a_out, c_out = area_centroid(outline, n)
        hole_ac = [area_centroid(h, n) for h in holes]
        area = a_out - sum(abs(a) for a, _ in hole_ac)
        centroid = (a_out * c_out - sum(abs(a) * c for a, c in hole_ac)) / area
        j = min(free, key=lambda k: np.abs(infos[k][0] - centroid).max())
        c, got_area, tris, g = infos[j]
        free.discard(j)
        assert np.abs(c - centroid).max() <= 10 * tol
        assert got_area == pytest.approx(area, rel=1e-6)
        # a 2-D frame in the face's plane
        nz = n / np.linalg.norm(n)
        ux = outline[1] - outline[0]
        ux = ux - (ux @ nz) * nz
        ux /= np.linalg.norm(ux)
        uy = np.cross(nz, ux)

        def flat(p, ux=ux, uy=uy, o=outline[0]):
            return np.stack(((p - o) @ ux, (p - o) @ uy), axis=-1)

        corners = np.concatenate(face.contours)
        for t in tris:
            assert np.cross(t[1] - t[0], t[2] - t[0]) @ nz > 0, "triangle turned the wrong way"
            assert all(np.abs(corners - v).max(axis=1).min() <= tol for v in t)
            mid = flat(t.mean(axis=0))
            assert inside(mid, flat(outline))
            assert not any(inside(mid, flat(h)) for h in holes)
        for p in g:
            check_material(core, p.material, face.color)


# --- bpy.data and scene snapshots ---------------------------------------------------------------
def id_collections() -> list[str]:
    out = []
    for prop in bpy.data.bl_rna.properties:
        if prop.type != "COLLECTION":
            continue
        fixed = getattr(bpy.types, prop.fixed_type.identifier, None)
        if isinstance(fixed, type) and issubclass(fixed, bpy.types.ID):
            out.append(prop.identifier)
    return out


def data_snapshot() -> dict[str, Any]:
    """Every datablock of every ID collection of bpy.data (name, address, users), plus the scene
    and world settings an import may change."""
    snap: dict[str, Any] = {}
    names = id_collections()
    assert {"objects", "meshes", "materials", "lights", "cameras", "worlds", "collections",
            "actions", "texts", "images", "node_groups"} <= set(names)
    for name in names:
        snap[name] = sorted((idb.name, idb.as_pointer(), idb.users)
                            for idb in getattr(bpy.data, name))
    scene = bpy.context.scene
    world = scene.world
    snap["scene"] = (scene.frame_start, scene.frame_end, scene.frame_current, scene.render.fps,
                     scene.render.fps_base, scene.camera.name if scene.camera else None,
                     world.name if world else None, tuple(world.color) if world else None,
                     len(scene.collection.children), len(scene.collection.objects))
    if world is not None and world.node_tree is not None:
        bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
        snap["background"] = (tuple(bg.inputs["Color"].default_value),
                              bg.inputs["Strength"].default_value)
    return snap


def populate() -> None:
    """A scene that is not empty: a world with nodes and a colour, an object with a material, a
    camera, a custom frame range."""
    scene = bpy.context.scene
    world = bpy.data.worlds.new("mine")
    if world.node_tree is None:
        world.use_nodes = True
    world.color = (0.1, 0.2, 0.3)
    bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    bg.inputs["Color"].default_value = (0.3, 0.2, 0.1, 1.0)
    scene.world = world
    me = bpy.data.meshes.new("mine")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    me.materials.append(bpy.data.materials.new("mine"))
    obj = bpy.data.objects.new("mine", me)
    scene.collection.objects.link(obj)
    cam = bpy.data.objects.new("my camera", bpy.data.cameras.new("my camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.frame_start, scene.frame_end, scene.frame_current = 3, 77, 5
    scene.render.fps, scene.render.fps_base = 25, 1.0


def assert_matrix(a: Matrix, b: Matrix, tol: float = 1e-6) -> None:
    assert np.abs(np.array(a) - np.array(b)).max() <= tol, (a, b)


def world_matrix(obj) -> Matrix:
    bpy.context.view_layer.update()
    return obj.matrix_world.copy()


# --- 1. registration ----------------------------------------------------------------------------
class _Layout:
    def __init__(self) -> None:
        self.calls: list[tuple[str, dict]] = []

    def operator(self, idname: str, **kw):
        self.calls.append((idname, kw))


def test_operator_menu_entry_and_file_handler(extension):
    ops_mod = extension.module_name + ".blender.operators"
    cls = bpy.types.IMPORT_SCENE_OT_unigrafix
    assert cls.__module__ == ops_mod  # the installed zip's, not the source tree's
    assert {"REGISTER", "UNDO"} <= set(cls.bl_options)
    rna = bpy.ops.import_scene.unigrafix.get_rna_type()
    props = {p.identifier: p for p in rna.properties}
    # one set of defaults: the operator's are ImportOptions' (import_ug's), field for field
    options = extension.module("core.plan.options")
    defaults = dataclasses.asdict(options.ImportOptions())
    assert defaults["increment_mode"] == "AUTO" and defaults["range_mode"] == "MOTIONS"
    assert {name: props[name].default for name in defaults} == pytest.approx(defaults)
    assert set(defaults) == set(props) - {"filepath", "files", "directory", "filter_glob",
                                          "rna_type"}
    assert {"filepath", "files", "directory", "filter_glob"} <= set(props)
    assert set(props["filter_glob"].default.split(";")) == {"*.ug", "*.ufo"}
    # the File > Import entry
    entries = [f for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
               if f.__module__ == ops_mod]
    assert len(entries) == 1
    layout = _Layout()
    entries[0](SimpleNamespace(layout=layout), bpy.context)
    assert layout.calls and layout.calls[0][0] == OP
    assert ".ug" in layout.calls[0][1].get("text", "")
    # the drag-and-drop FileHandler
    fh = bpy.types.IO_FH_unigrafix
    assert fh.__module__ == ops_mod
    assert fh.bl_import_operator == OP
    assert set(fh.bl_file_extensions.split(";")) == {".ug", ".ufo"}
    assert callable(fh.poll_drop)


# --- 2. the real 1994 file ----------------------------------------------------------------------
def test_csb5_macro(extension, core):
    assert CSB5.exists(), CSB5
    result = bpy.ops.import_scene.unigrafix(filepath=str(CSB5))
    assert result == {"FINISHED"}
    root = bpy.data.objects["csb5.macro"]
    assert root.parent is None
    assert sum(len(o.data.polygons) for o in mesh_objects(root)) == 1685
    mat = bpy.data.materials["b"]
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    assert tuple(bsdf.inputs["Base Color"].default_value)[:3] == pytest.approx(
        (0.115166, 0.373934, 0.354029), abs=1e-5)
    assert tuple(mat.diffuse_color)[:3] == pytest.approx((0.115166, 0.373934, 0.354029),
                                                         abs=1e-5)
    assert bpy.data.materials["B"] != mat  # names are case-sensitive (b and B differ)
    # all 93 colours are materials, used or not
    assert len([m for m in bpy.data.materials if "ug_rgba" in m]) == 93
    frame = core_anim(core, CSB5).frame(0.0)
    measures = check_scene(core, root, frame)
    assert measures["faces"] == 1685
    assert_matrix(world_matrix(root), Matrix.Rotation(math.pi / 2, 4, "X"))


# --- 3. the contract on fixtures ----------------------------------------------------------------
CONTRACT_CASES = {
    "hierarchy": ("hierarchy.ufo", {}),
    "hierarchy z-up scaled": ("hierarchy.ufo", {"up_axis": "Z", "scale": 2.5}),
    "holes": ("holes.ufo", {}),
    "holes scaled": ("holes.ufo", {"scale": 0.01}),
    "lights and camera": ("lights_camera.ufo", {}),
}


@pytest.mark.parametrize("case", list(CONTRACT_CASES))
def test_faces_match_the_core(case, importer, core):
    name, options = CONTRACT_CASES[case]
    path = FIXTURES / name
    root = importer.import_ug(path, **options)
    assert root.name == path.stem and root.parent is None
    frame = core_anim(core, path).frame(0.0)
    measures = check_scene(core, root, frame, expect_holes=name == "holes.ufo")
    print(f"{case}: {measures}")


def test_hierarchy_has_everything_it_claims(importer, core):
    """The fixture really holds what the contract test is meant to cover."""
    path = FIXTURES / "hierarchy.ufo"
    frame = core_anim(core, path).frame(0.0)
    pieces = frame.pieces
    assert any(p.flip for p in pieces) and any(not p.flip for p in pieces)
    dets = [np.linalg.det(p.matrix[:3, :3]) for p in pieces]
    assert any(d < 0 and not p.flip for d, p in zip(dets, pieces, strict=True))  # -sx -1, -M3
    assert any(d < 0 and p.flip for d, p in zip(dets, pieces, strict=True))  # -mx
    assert any(d > 0 and not p.flip and len(p.path) == 1 and p.path[0].name == "m4"
               for d, p in zip(dets, pieces, strict=True))  # two mirrors
    assert max(len(p.path) for p in pieces) >= 3  # nested defs through arrays
    sizes = {len(c[0]) for _, c, _ in frame.faces()}
    assert {3, 4, 5, 6} <= sizes
    assert core_segments(frame)
    colors = {c.name if c else None for c, _, _ in frame.faces()}
    assert {"red", "green", "blue", "gold", "glass", None} <= colors
    root = importer.import_ug(path)
    # the translucent colour is blended
    glass = bpy.data.materials["glass"]
    assert glass.diffuse_color[3] == pytest.approx(0.7)
    assert glass.surface_render_method == "BLENDED"
    assert "unused" in bpy.data.materials  # every colour is a material
    assert root.name == "hierarchy"


def test_the_checks_can_fail(extension, importer, core, monkeypatch):
    """Break the importer on purpose: the contract must notice a face turned the wrong way, a
    hole filled in, a wrong colour."""
    path = FIXTURES / "hierarchy.ufo"
    frame = core_anim(core, path).frame(0.0)
    monkeypatch.setattr(extension.module("core.plan.import_plan"), "mirror_parity",
                        lambda state_of, path, copies: False)
    root = importer.import_ug(path)
    with pytest.raises(AssertionError, match="turned the same way"):
        check_scene(core, root, frame)
    monkeypatch.undo()

    holes = FIXTURES / "holes.ufo"
    meshes = extension.module("blender.meshes")
    real = meshes.tessellate_polygon
    monkeypatch.setattr(meshes, "tessellate_polygon", lambda conts: real(conts[:1]))
    root = importer.import_ug(holes)
    with pytest.raises(AssertionError):
        check_scene(core, root, core_anim(core, holes).frame(0.0), expect_holes=True)
    monkeypatch.undo()

    materials = extension.module("blender.materials")
    real_get = materials.MaterialCache.get
    monkeypatch.setattr(materials.MaterialCache, "get", lambda self, c: real_get(self, None))
    root = importer.import_ug(path)
    with pytest.raises(AssertionError):
        check_scene(core, root, frame)


def test_one_mesh_per_def(importer, core):
    path = FIXTURES / "hierarchy.ufo"
    root = importer.import_ug(path)
    frame = core_anim(core, path).frame(0.0)
    by_def: dict[str, int] = {}
    for p in frame.pieces:
        by_def[p.scope.name or "<file>"] = by_def.get(p.scope.name or "<file>", 0) + 1
    objs = mesh_objects(root)
    for def_name, count in by_def.items():
        if def_name == "<file>":
            continue
        users = [o for o in objs if o.data.name.split(" ")[0] == def_name]
        assert len(users) == count, def_name
        meshes = {o.data.as_pointer() for o in users}
        # one datablock, plus at most one reversed copy for negative-determinant placements
        assert 1 <= len(meshes) <= 2, (def_name, [o.data.name for o in users])
        assert all(o.data.name in (def_name, def_name + " reversed") for o in users)
    assert bpy.data.meshes["tri"].users >= 5
    # no stray meshes: every mesh is used by an object of the import
    assert {me.as_pointer() for me in bpy.data.meshes} == {o.data.as_pointer() for o in objs}


# --- 4. lights and camera -----------------------------------------------------------------------
def test_lights(importer, core):
    path = FIXTURES / "lights_camera.ufo"
    root = importer.import_ug(path)
    frame = core_anim(core, path).frame(0.0)
    world = bpy.context.scene.world
    assert world is not None
    # ambient: 0.5 white + 0.5 skyblue (0.2 0.3 0.5)
    expected = (0.6, 0.65, 0.75)
    assert tuple(world.color) == pytest.approx(expected, abs=1e-6)
    bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    assert tuple(bg.inputs["Color"].default_value)[:3] == pytest.approx(expected, abs=1e-6)
    # directional: a Sun each, its +Z (where the light comes from) along (x, y, z)
    suns = [o for o in root.children_recursive if o.type == "LIGHT"]
    directional = [pl for pl in frame.lights if not pl.is_ambient]
    assert len(directional) == 3 and len(suns) == 3
    inv = world_matrix(root).inverted()
    free = list(suns)
    for pl in directional:
        want = Vector(pl.direction()).normalized()
        got = None
        for s in free:
            z = ((inv @ s.matrix_world).to_3x3() @ Vector((0, 0, 1))).normalized()
            if s.data.name == pl.light.name and (z - want).length < 1e-6:
                got = s
                break
        assert got is not None, f"no Sun {pl.light.name} from {tuple(want)}"
        free.remove(got)
        assert got.data.type == "SUN"
        assert got.data.energy == pytest.approx(pl.intensity)
        rgb = core.colors.rgba(pl.color)[:3] if pl.color is not None else (1, 1, 1)
        assert tuple(got.data.color) == pytest.approx(rgb, abs=1e-6)
    key = next(s for s in suns if s.data.name == "key")
    z = ((inv @ key.matrix_world).to_3x3() @ Vector((0, 0, 1))).normalized()
    assert tuple(z) == pytest.approx(tuple(Vector((1, 2, 3)).normalized()), abs=1e-6)
    # the def's light turns with its instance: (0 1 0) under -rz 90 comes from -x
    beam = next(s for s in suns if s.parent.name.startswith("la"))
    z = ((inv @ beam.matrix_world).to_3x3() @ Vector((0, 0, 1))).normalized()
    assert tuple(z) == pytest.approx((-1, 0, 0), abs=1e-6)


def cam_file(tmp_path: Path, options: str) -> Path:
    path = tmp_path / "cam.ufo"
    path.write_text("v a -1 -1 0; v b 1 -1 0; v c 1 1 0; v d -1 1 0; f (a b c d);\n"
                    f"cam view {options};\n")
    return path


def cam_axes(cam, root) -> tuple[Vector, Vector, Vector, Vector]:
    """The camera's position and its x, y, view (−z) axes, in UG coordinates."""
    m = world_matrix(root).inverted() @ world_matrix(cam)
    r = m.to_3x3()
    return (m.translation, (r @ Vector((1, 0, 0))).normalized(),
            (r @ Vector((0, 1, 0))).normalized(), (r @ Vector((0, 0, -1))).normalized())


CAMERAS = {
    # options: expected (lens, sensor width, angle x, angle y, type); None = not pinned
    "-ep 10 5 20 -vc 1 2 3 -ud 0 1 0 -va 35": {"angle": 35},
    "-ep 0 0 10 -vc 0 0 0 -ud 1 0 0 -va 30 -fl 50": {"angle": 30, "lens": 50},
    "-ep 0 -8 0 -vc 0 0 0 -ud 0 0 1 -fl 35 -fs 36 24": {"lens": 35, "sensor": (36, 24)},
    "-ep 3 4 12 -vc 0 1 0 -ud 0 1 0 -va 60 40": {"angle_x": 60, "angle_y": 40},
    "-ep 0 0 10 -vc 0 0 0 -ud 0 1 0 -va 30 -og": {"ortho": 2 * 10 * math.tan(math.radians(15))},
    "-ep 0 0 10 -vc 0 0 0 -ud 0 1 0 -va 30 -ps -cl 0.5 200": {"angle": 30, "clip": (0.5, 200)},
}


@pytest.mark.parametrize("scale", [1.0, 2.0])
@pytest.mark.parametrize("options", list(CAMERAS))
def test_camera_statement(options, scale, importer, tmp_path):
    path = cam_file(tmp_path, options)
    root = importer.import_ug(path, scale=scale)
    cam = bpy.context.scene.camera
    assert cam is not None and cam.parent == root and cam.type == "CAMERA"
    assert cam.name == "view"
    args: dict[str, list[float]] = {}
    flag = ""
    for word in options.split():
        if word.startswith("-") and word[1:2].isalpha():
            flag = word
            args[flag] = []
        else:
            args[flag].append(float(word))
    eye, cx, cy, view = cam_axes(cam, root)
    ep, vc, ud = Vector(args["-ep"]), Vector(args["-vc"]), Vector(args["-ud"])
    assert tuple(eye) == pytest.approx(tuple(ep), abs=1e-5)
    assert tuple(view) == pytest.approx(tuple((vc - ep).normalized()), abs=1e-6)
    assert abs(cx.dot(ud)) < 1e-6 and cy.dot(ud) > 0  # -ud is up in the picture
    data = cam.data
    want = CAMERAS[options]
    if "angle" in want:
        assert data.angle == pytest.approx(math.radians(want["angle"]), abs=1e-6)
    if "lens" in want:
        assert data.lens == pytest.approx(want["lens"], abs=1e-5)
    if "sensor" in want:
        assert (data.sensor_width, data.sensor_height) == pytest.approx(want["sensor"])
        assert data.angle_x == pytest.approx(2 * math.atan(want["sensor"][0] / 2 / want["lens"]))
    if "angle_x" in want:
        assert data.sensor_fit == "HORIZONTAL"
        assert data.angle_x == pytest.approx(math.radians(want["angle_x"]), abs=1e-6)
        assert data.angle_y == pytest.approx(math.radians(want["angle_y"]), abs=1e-6)
    if "ortho" in want:
        assert data.type == "ORTHO"
        assert data.ortho_scale == pytest.approx(want["ortho"] * scale, rel=1e-6)
    else:
        assert data.type == "PERSP"
    if "clip" in want:
        assert (data.clip_start, data.clip_end) == pytest.approx(
            tuple(v * scale for v in want["clip"]))
    else:  # the scene lies between the clip planes
        dist = (ep - vc).length * scale
        assert data.clip_start < dist < data.clip_end


def bbox_corners(frame) -> list[Vector]:
    pts = np.concatenate([c for _, cs, _ in frame.faces() for c in cs])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return [Vector((x, y, z)) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
            for z in (lo[2], hi[2])]


@pytest.mark.parametrize("options", [{}, {"up_axis": "Z"}, {"scale": 3.0},
                                     {"up_axis": "Z", "scale": 0.02}])
@pytest.mark.parametrize("name", ["hierarchy.ufo", "csb5"])
def test_fitted_camera_frames_the_scene(name, options, importer, core):
    path = CSB5 if name == "csb5" else FIXTURES / name
    root = importer.import_ug(path, **options)
    scene = bpy.context.scene
    cam = scene.camera
    assert cam is not None and cam.parent == root
    assert cam.name == f"{root.name} camera"
    frame = core_anim(core, path).frame(0.0)
    to_world = world_matrix(root)
    world_matrix(cam)
    uv = np.array([tuple(world_to_camera_view(scene, cam, to_world @ c))
                   for c in bbox_corners(frame)])
    assert (uv[:, 2] > cam.data.clip_start).all() and (uv[:, 2] < cam.data.clip_end).all()
    assert (uv[:, :2] >= 0).all() and (uv[:, :2] <= 1).all(), uv
    assert np.ptp(uv[:, :2], axis=0).max() > 0.4  # it fills the frame, not a speck
    # looking down a little, upright: the file's up is up in the picture
    up = Vector((0, 1, 0)) if options.get("up_axis", "Y") == "Y" else Vector((0, 0, 1))
    _eye, cx, cy, view = cam_axes(cam, root)
    assert abs(cx.dot(up)) < 1e-6 and cy.dot(up) > 0 and view.dot(up) < 0


# --- 5. atomicity -------------------------------------------------------------------------------
BROKEN = {
    "syntax.ug": ("syntax.ug", 4, 9, "unexpected ';'"),
    "unknown_vertex.ug": ("unknown_vertex.ug", 5, 1, "unknown vertex 'nowhere'"),
    "cycle_a.ug": ("cycle_b.ug", 2, 3, "include cycle: cycle_a.ug -> cycle_b.ug -> cycle_a.ug"),
    "unknown_def.ug": ("unknown_def.ug", 3, 1, "unknown def 'nothing'"),
    "unknown_colour.ug": ("unknown_colour.ug", 2, 1, "unknown colour 'mauve'"),
    "self_instance.ug": ("self_instance.ug", 2, 19, "def 'a' instances itself"),
}


@pytest.mark.parametrize("populated", [False, True], ids=["empty", "populated"])
@pytest.mark.parametrize("name", list(BROKEN))
def test_broken_file_reports_and_changes_nothing(name, populated, extension, core):
    if populated:
        populate()
        assert bpy.ops.import_scene.unigrafix(filepath=str(FIXTURES / "lights_camera.ufo")) == {
            "FINISHED"}
    path = FIXTURES / "broken" / name
    where, line, col, message = BROKEN[name]
    before = data_snapshot()
    with pytest.raises(RuntimeError) as err:
        bpy.ops.import_scene.unigrafix(filepath=str(path))
    text = str(err.value)
    assert f"{FIXTURES / 'broken' / where}:{line}:{col}: {message}" in text, text
    # the very message the core gives
    with pytest.raises(core.errors.UfoError) as core_err:
        core_anim(core, path)
    assert str(core_err.value) in text
    assert data_snapshot() == before


def test_broken_file_among_several_imports_none(extension):
    populate()
    before = data_snapshot()
    with pytest.raises(RuntimeError, match=r"unknown_vertex\.ug:5:1: unknown vertex"):
        bpy.ops.import_scene.unigrafix(
            directory=str(FIXTURES), files=[{"name": "hierarchy.ufo"},
                                            {"name": "broken/unknown_vertex.ug"},
                                            {"name": "lights_camera.ufo"}])
    assert data_snapshot() == before


class Boom(RuntimeError):
    pass


def _fail_after(real, calls: int):
    """``real``, raising Boom on call number ``calls`` (after running it: what it made must be
    rolled back too)."""
    count = [0]

    def wrapper(*args, **kwargs):
        result = real(*args, **kwargs)
        count[0] += 1
        if count[0] >= calls:
            raise Boom(f"boom in {real.__name__}")
        return result

    return wrapper


FAILURES = {
    # (installed module[:class], attribute, which call fails)
    "second mesh": ("blender.meshes", "new_mesh", 2),
    "an object's channels": ("blender.objects", "set_channels", 7),
    "a sun": ("blender.lights_camera", "new_sun", 2),
    "the camera": ("blender.lights_camera", "new_camera", 2),
    "the motions": ("blender.fcurves", "animate", 2),
    "after the world": ("blender.scene_settings", "set_timing", 1),
}


@pytest.mark.parametrize("case", list(FAILURES))
def test_failure_in_the_blender_phase_rolls_everything_back(case, extension, monkeypatch):
    modname, attr, calls = FAILURES[case]
    module, _, cls = modname.partition(":")
    owner = extension.module(module)
    if cls:
        owner = getattr(owner, cls)
    monkeypatch.setattr(owner, attr, _fail_after(getattr(owner, attr), calls))
    populate()
    before = data_snapshot()
    # three files at once: a failure in the last undoes the first two as well
    with pytest.raises(RuntimeError, match="boom in"):
        bpy.ops.import_scene.unigrafix(
            directory=str(FIXTURES), files=[{"name": "lights_camera.ufo"},
                                            {"name": "motion.ufo"},
                                            {"name": "hierarchy.ufo"}])
    assert data_snapshot() == before
    monkeypatch.undo()
    # and the same import then works
    assert bpy.ops.import_scene.unigrafix(
        directory=str(FIXTURES), files=[{"name": "lights_camera.ufo"}, {"name": "motion.ufo"},
                                        {"name": "hierarchy.ufo"}]) == {"FINISHED"}
    assert {"lights_camera", "motion", "hierarchy"} <= set(bpy.data.objects.keys())


def test_failure_check_can_fail(extension, monkeypatch):
    """The snapshot sees a stray datablock (so the rollback tests above mean something)."""
    before = data_snapshot()
    bpy.data.node_groups.new("stray", "GeometryNodeTree")
    assert data_snapshot() != before
    bpy.data.node_groups.remove(bpy.data.node_groups["stray"])
    assert data_snapshot() == before
    bpy.context.scene.frame_end += 1
    assert data_snapshot() != before


# --- 6. double import, name clashes, several files ---------------------------------------------
def test_double_import_corrupts_nothing(importer, core):
    path = FIXTURES / "hierarchy.ufo"
    frame = core_anim(core, path).frame(0.0)
    assert bpy.ops.import_scene.unigrafix(filepath=str(path)) == {"FINISHED"}
    first = bpy.data.objects["hierarchy"]
    n_materials = len(bpy.data.materials)
    first_objects = {o.as_pointer() for o in [first, *first.children_recursive]}
    assert bpy.ops.import_scene.unigrafix(filepath=str(path), scale=2.0) == {"FINISHED"}
    second = bpy.data.objects["hierarchy.001"]
    assert second != first
    assert len(bpy.data.materials) == n_materials  # the same colours share their materials
    assert {o.as_pointer() for o in [first, *first.children_recursive]} == first_objects
    assert not set(o.as_pointer() for o in second.children_recursive) & first_objects
    check_scene(core, first, frame)
    check_scene(core, second, frame)
    assert_matrix(world_matrix(second), world_matrix(first) @ Matrix.Scale(2.0, 4))


def test_name_clashes_corrupt_nothing(importer, core):
    path = FIXTURES / "hierarchy.ufo"
    frame = core_anim(core, path).frame(0.0)
    scene = bpy.context.scene
    mine = {}
    mine["root"] = bpy.data.objects.new("hierarchy", None)
    mine["t1"] = bpy.data.objects.new("t1", None)
    mine["camera"] = bpy.data.objects.new("hierarchy camera", None)
    for o in mine.values():
        scene.collection.objects.link(o)
    tri = bpy.data.meshes.new("tri")
    tri.from_pydata([(5, 5, 5)], [], [])
    red = bpy.data.materials.new("red")
    red.diffuse_color = (0, 1, 0, 1)
    green = bpy.data.materials.new("green")
    green["ug_rgba"] = [0.0, 0.0, 0.0, 1.0]  # looks like ours, with other values
    green.diffuse_color = (0, 0, 0, 1)
    glass = bpy.data.materials.new("glass")
    glass["ug_rgba"] = [1.0, 2.0]  # malformed
    gold = bpy.data.materials.new("gold")
    gold["ug_rgba"] = 5  # not even a list
    bpy.data.collections.new("hierarchy")
    bpy.data.lights.new("key", "POINT")
    root = importer.import_ug(path)
    assert root.name.startswith("hierarchy.") and root not in mine.values()
    check_scene(core, root, frame)
    # what was there is untouched
    assert [tuple(v.co) for v in tri.vertices] == [(5, 5, 5)] and not tri.polygons
    assert tuple(red.diffuse_color) == (0, 1, 0, 1) and "ug_rgba" not in red
    assert list(green["ug_rgba"]) == [0, 0, 0, 1] and tuple(green.diffuse_color) == (0, 0, 0, 1)
    assert list(glass["ug_rgba"]) == [1, 2] and gold["ug_rgba"] == 5
    for o in mine.values():
        assert o.type == "EMPTY" and o.parent is None and not o.children
    assert all(o.data != tri for o in mesh_objects(root))
    users = {o.data.name for o in mesh_objects(root)}
    assert "tri" not in users and any(n.startswith("tri.") for n in users)


def test_several_files_at_once(importer, core):
    names = ["hierarchy.ufo", "holes.ufo", "lights_camera.ufo"]
    result = bpy.ops.import_scene.unigrafix(directory=str(FIXTURES),
                                            files=[{"name": n} for n in names])
    assert result == {"FINISHED"}
    for n in names:
        root = bpy.data.objects[Path(n).stem]
        assert root.parent is None
        check_scene(core, root, core_anim(core, FIXTURES / n).frame(0.0),
                    expect_holes=n == "holes.ufo")
    # the file's own camera wins over the fitted ones
    assert bpy.context.scene.camera.name == "view"
    # through the script function too
    roots = importer.import_files(bpy.context, [FIXTURES / n for n in names[:2]])
    assert [r.name for r in roots] == ["hierarchy.001", "holes.001"]
    assert bpy.context.view_layer.objects.active == roots[0]


# --- 7. options ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("up", "scale"), [("Y", 1.0), ("Y", 2.5), ("Z", 1.0), ("Z", 0.5),
                                           ("Y", 1e-3)])
def test_up_axis_and_scale(up, scale, importer, core):
    path = FIXTURES / "hierarchy.ufo"
    reference = importer.import_ug(path)
    root = importer.import_ug(path, up_axis=up, scale=scale)
    axis = Matrix.Rotation(math.pi / 2, 4, "X") if up == "Y" else Matrix()
    want = axis @ Matrix.Scale(scale, 4)
    got = world_matrix(root)
    assert_matrix(got, want)
    # the root's matrix alone carries the conversion: below it, the same UG coordinates
    # (compared as multisets of matrices: the second import's names are numbered; the fitted
    # camera is left out, as it looks from above, whichever way up is)
    def below(r) -> np.ndarray:
        inv = world_matrix(r).inverted()
        return np.array([np.array(inv @ world_matrix(o)).ravel() for o in r.children_recursive
                         if o.type != "CAMERA"])

    ours, theirs = below(reference), below(root)
    assert ours.shape == theirs.shape and len(ours) > 30
    free = np.ones(len(theirs), dtype=bool)
    for row in ours:
        d = np.abs(theirs - row).max(axis=1)
        d[~free] = np.inf
        assert d.min() < 1e-5
        free[np.argmin(d)] = False
    check_scene(core, root, core_anim(core, path).frame(0.0))
    # the ground (UG y = -1, a floor in x-z) lies level in Blender at z = -scale for Y-up
    ground = np.array([tuple(got @ v.co) for v in root.data.vertices])
    level = ground[:, 2] if up == "Y" else ground[:, 1]
    assert np.abs(level + scale).max() < TOL * 40 * abs(scale)


def test_bad_options_change_nothing(extension, importer):
    populate()
    before = data_snapshot()
    for bad in ({"up_axis": "W"}, {"scale": 0.0}, {"scale": -1.0}, {"fps": -1.0}, {"nonsense": 1},
                {"frame_start": -3}, {"time_increment": -0.5}, {"frame_count": -1},
                {"up_axis": "X", "forward_axis": "-X"}):
        with pytest.raises((ValueError, TypeError)):
            importer.import_ug(FIXTURES / "hierarchy.ufo", **bad)
    assert data_snapshot() == before


def test_an_option_error_is_named_as_the_option_not_located_in_the_file(extension):
    """A bad option reports the option's name (``Time End (time_end) …``), never
    ``file:1:1`` as if the file were wrong; the numbers are clamped as Blender's own are."""
    populate()
    before = data_snapshot()
    path = str(FIXTURES / "motion.ufo")
    with pytest.raises(RuntimeError, match=r"Error: Time End \(time_end\) \(-5\) must not") as e:
        bpy.ops.import_scene.unigrafix(filepath=path, range_mode="TIME_END", time_end=-5.0)
    assert ":1:1" not in str(e.value) and path not in str(e.value)
    assert data_snapshot() == before
    rna = {p.identifier: p for p in bpy.ops.import_scene.unigrafix.get_rna_type().properties}
    assert rna["frame_start"].hard_min == 0 and rna["scale"].hard_min > 0
    assert rna["time_increment"].hard_min > 0
    for name in ("time_initial", "time_end", "time_increment"):
        assert rna[name].hard_max <= 1e9, name
    numbers = [p for p in rna.values() if p.type in ("INT", "FLOAT")]
    assert all(p.soft_min > -3e38 and p.soft_max < 3e38 for p in numbers), [
        p.identifier for p in numbers if not (p.soft_min > -3e38 and p.soft_max < 3e38)]


def test_tooltips_are_one_clean_line(extension):
    """Every operator's tooltip and every option's (no docstring's raw newline and indent)."""
    for op in (bpy.ops.import_scene.unigrafix, bpy.ops.object.bump_bake_geometry,
               bpy.ops.export_scene.bump_farm_blend):
        rna = op.get_rna_type()
        texts = [rna.description] + [p.description for p in rna.properties
                                     if p.identifier != "rna_type" and not p.is_hidden]
        for text in texts:
            assert text and "\n" not in text and "  " not in text, (op.idname(), text)
        for p in rna.properties:
            for item in getattr(p, "enum_items", ()):
                assert "\n" not in item.description, (p.identifier, item.identifier)


@pytest.mark.parametrize(("axes", "expected"), [
    ({}, ((1, 0, 0), (0, 0, 1), (0, -1, 0))),  # Y up, -Z forward: +90° about X
    ({"up_axis": "Z"}, ((1, 0, 0), (0, 1, 0), (0, 0, 1))),  # Z up (forward Y): no turn
    ({"up_axis": "Y", "forward_axis": "X"}, ((0, 1, 0), (0, 0, 1), (1, 0, 0))),  # x to +Y
])
def test_forward_and_up_axes_turn_the_root(importer, axes, expected):
    root = importer.import_ug(FIXTURES / "hierarchy.ufo", **axes)
    got = root.matrix_basis.to_3x3()
    # columns: where the file's x, y and z go
    for k, column in enumerate(expected):
        assert tuple(got.col[k]) == pytest.approx(column, abs=1e-6), (axes, k)


@pytest.mark.parametrize(
    ("options", "start", "end", "rate", "dt"),
    [({}, 1, 26, None, 0.4),  # the operator's defaults: Auto, T = 0 … 10 in 26 frames; the
     # scene's own rate (semantics §24)
     ({"time_increment": 0.5, "frame_start": 5, "frame_rate": "CUSTOM", "fps": 24.0}, 5, 25,
      24.0, 0.5),
     ({"frame_count": 7, "frame_rate": "CUSTOM", "fps": 29.97}, 1, 7, 29.97, 0.4),
     ({"frame_count": 7, "frame_rate": "29.97"}, 1, 7, 30 / 1.001, 0.4),
     ({"time_initial": 4.0, "frame_start": 0, "frame_rate": "CUSTOM", "fps": 12.5}, 0, 24,
      12.5, 0.25),
     ({"range_mode": "TIME_END", "time_end": 20.0, "increment_mode": "FIXED"}, 1, 21, None,
      1.0)])
def test_frame_range_and_rate(options, start, end, rate, dt, importer):
    path = FIXTURES / "motion.ufo"
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 25, 1.0
    root = importer.import_ug(path, **options)
    assert (scene.frame_start, scene.frame_end) == (start, end)
    assert scene.render.fps / scene.render.fps_base == pytest.approx(rate or 25.0, rel=1e-6)
    # frame_start + k shows T = time_initial + k * increment; x moves tx 0 -> 5 over T 0 -> 10
    obj = next(o for o in root.children_recursive if o.type == "MESH")
    t0 = options.get("time_initial", 0.0)
    for k in (0, 2, end - start):
        scene.frame_set(start + k)
        t = t0 + k * dt
        x = (world_matrix(root).inverted() @ world_matrix(obj)).translation.x
        assert x == pytest.approx(min(max(t, 0.0), 10.0) / 2.0, abs=1e-5), (k, t)


def test_static_file_leaves_the_frame_range(importer):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end, scene.render.fps = 3, 77, 25
    importer.import_ug(FIXTURES / "hierarchy.ufo", fps=60.0, frame_start=10)
    assert (scene.frame_start, scene.frame_end, scene.render.fps) == (3, 77, 25)


# --- 8. renders ---------------------------------------------------------------------------------
def srgb(c: float) -> float:
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def render_png(tmp_path: Path, engine: str) -> np.ndarray:
    scene = bpy.context.scene
    scene.render.engine = engine
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    scene.render.dither_intensity = 0.0
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    if engine == "CYCLES":
        scene.cycles.device = "CPU"
        scene.cycles.samples = 8
        scene.cycles.use_denoising = False
        scene.cycles.use_adaptive_sampling = False
    else:
        shading = scene.display.shading
        shading.light = "FLAT"
        shading.color_type = "MATERIAL"
        shading.background_type = "WORLD"
    out = tmp_path / f"{engine.lower()}.png"
    scene.render.filepath = str(out)
    bpy.ops.render.render(write_still=True)
    assert out.exists()
    return pixels(bpy, out)[:, :, :3]  # rows bottom-up


@pytest.mark.parametrize("engine", ["BLENDER_WORKBENCH", "CYCLES"])
def test_render_shows_the_colours(engine, importer, core, tmp_path):
    path = FIXTURES / "render.ufo"
    root = importer.import_ug(path)
    scene = bpy.context.scene
    assert scene.camera is not None and scene.camera.parent == root
    paint = np.array(core.colors.rgba(core_anim(core, path).root.colors["paint"])[:3])
    sky = np.array(tuple(scene.world.color))
    assert sky == pytest.approx((0.2, 0.4, 0.9))
    px = render_png(tmp_path, engine)
    h, w, _ = px.shape
    # where the square is (the central quarter: it spans ±1 at distance 10 with a 40° view,
    # about ±0.27 of the width) and where it is not (the corners)
    centre = px[h // 2 - 4:h // 2 + 4, w // 2 - 4:w // 2 + 4].reshape(-1, 3)
    corners = np.concatenate([px[:4, :4], px[:4, -4:], px[-4:, :4], px[-4:, -4:]]).reshape(-1, 3)
    background = np.array([srgb(c) for c in sky])
    assert np.abs(corners - background).max() < 2.5 / 255, (corners.mean(axis=0), background)
    if engine == "BLENDER_WORKBENCH":  # flat lighting: the material's colour itself
        want = np.array([srgb(c) for c in paint])
        assert np.abs(centre - want).max() < 2.5 / 255, (centre.mean(axis=0), want)
    else:  # a diffuse red lit by a uniform blue-white sky: about paint × sky, plus a sheen
        want = np.array([srgb(c) for c in paint * sky])
        mean = centre.mean(axis=0)
        assert np.abs(mean - want).max() < 0.06, (mean, want)
        assert np.abs(mean - background).max() > 0.3  # not the background
        assert mean[0] > mean[1]  # red shows
    # the edge of the square is where the camera says: rows and columns of object vs sky
    row = px[h // 2]
    on = np.abs(row - background).max(axis=1) > 0.05
    cols = np.flatnonzero(on)
    share = 1.0 / (10 * math.tan(math.radians(20)))  # the square's width / the view's
    assert abs((cols.max() - cols.min() + 1) / w - share) < 3 / w
