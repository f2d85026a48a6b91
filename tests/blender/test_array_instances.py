"""Big arrays as Geometry Nodes instances (issue 21, item 3), in real bpy through the installed
zip: the evaluated scene, instances included (``depsgraph.object_instances``), is the same
whether the arrays import as objects or as instances, and equals ``bump -p`` at every frame
checked: each face's world-space vertices (through the root's inverse, in UG coordinates), the
side Blender shows as front (semantics §2) and its colour (semantics §5). The fixture has plain
copies, copies mirrored by ``-sx -1`` (their sides alternate), by ``-mx``, sheared by ``-M4``,
faces inheriting the array's colour, motions of the whole array and an array hidden for a
while (``disappear``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

ROOT = Path(__file__).resolve().parents[2]
ARRAYS = ROOT / "tests" / "fixtures" / "instances" / "arrays.ufo"
TOL = 1e-5  # relative to the scene's size
T0, DT, FRAMES = 0.0, 1.0, 5  # frame f shows T = f - 1


def evaluated_faces(root) -> list[tuple[str, np.ndarray]]:
    """(material name, front-side vertices in UG coordinates) of every face Blender shows
    below ``root`` now: each evaluated object's mesh and each instance's, at its world matrix.
    Front: the loop order, reversed under a negative determinant (Blender turns normals by the
    inverse transpose)."""
    dg = bpy.context.evaluated_depsgraph_get()
    inv = np.array(root.evaluated_get(dg).matrix_world.inverted())
    ours = {root.name, *(o.name for o in root.children_recursive)}
    out = []
    for inst in dg.object_instances:
        owner = inst.parent if inst.is_instance else inst.object
        if owner is None or owner.name not in ours or inst.object.type != "MESH":
            continue
        mtx = inv @ np.array(inst.matrix_world)
        out.extend(_mesh_faces(inst.object, mtx))
    return out


def _mesh_faces(obj, mtx: np.ndarray) -> list[tuple[str, np.ndarray]]:
    me = obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    world = co.reshape(-1, 3) @ mtx[:3, :3].T + mtx[:3, 3]
    loops = np.empty(len(me.loops), dtype=np.int64)
    me.loops.foreach_get("vertex_index", loops)
    slots = [s.material.name if s.material else "" for s in obj.material_slots]
    negative = np.linalg.det(mtx[:3, :3]) < 0
    faces = []
    for poly in me.polygons:
        pts = world[loops[poly.loop_start:poly.loop_start + poly.loop_total]]
        faces.append((slots[poly.material_index], pts[::-1] if negative else pts))
    return faces


def bump_faces(extension, tmp_path: Path, frame: int) -> list[tuple[str, np.ndarray]]:
    """(colour name, vertices) of every face of ``bump -p``'s frame (world coordinates, the
    order that shows the front), read back with the package's own parser."""
    prefix = tmp_path / "frame"
    t = T0 + (frame - 1) * DT
    assert extension.module("cli.bump").main([str(ARRAYS), str(t), "1", "1", "-p",
                                              str(prefix)]) == 0
    parser = extension.module("core.ufo.parser")
    compiled = extension.module("core.engine.compiled_scene")
    scene = compiled.CompiledScene(parser.parse_file(prefix.with_suffix(".0")))
    default = extension.module("blender.materials").DEFAULT_NAME
    return [(color.name if color is not None else default, contours[0])
            for color, contours, _ in scene.frame(0.0).faces()]


def deviation(want: list, got: list) -> float:
    """The worst distance between faces matched one to one, same colour, same front (vertex
    order up to rotation); inf if they cannot all be matched."""
    if len(want) != len(got):
        return np.inf
    free = list(range(len(got)))
    worst = 0.0
    centres = np.array([f.mean(axis=0) for _, f in got])
    for color, face in want:
        near = sorted(free, key=lambda j: float(np.abs(centres[j] - face.mean(axis=0)).max()))
        best, pick = np.inf, None
        for j in near[:6]:
            other_color, other = got[j]
            if other_color != color or len(other) != len(face):
                continue
            d = min(float(np.abs(face - np.roll(other, k, axis=0)).max())
                    for k in range(len(face)))
            if d < best:
                best, pick = d, j
        if pick is None:
            return np.inf
        free.remove(pick)
        worst = max(worst, best)
    return worst


def import_as(extension, array_instances: int):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    importer = extension.module("blender.importer")
    return importer.import_ug(str(ARRAYS), time_initial=T0, time_increment=DT,
                              frame_count=FRAMES, array_instances=array_instances)


def test_arrays_as_instances_show_what_objects_and_bump_show(extension, tmp_path):
    want = {f: bump_faces(extension, tmp_path, f) for f in (1, 2, 3, 4, 5)}
    assert len(want[3]) == len(want[1]) - 12  # T = 2: the 6 plain copies hidden
    pts = np.concatenate([face for faces in want.values() for _, face in faces])
    size = float(np.ptp(pts, axis=0).max())
    seen = {}
    for mode in (0, 1):
        root = import_as(extension, mode)
        objects = [o for o in root.children_recursive if o.type == "MESH"]
        modifiers = [o for o in objects if any(m.type == "NODES" for m in o.modifiers)]
        if mode:  # plain, mirrored, sheared: one instancer each; -sx -1: even and odd copies
            assert len(modifiers) == 5 and len(objects) == 5, [o.name for o in objects]
        else:
            assert not modifiers and len(objects) == 6 + 5 + 4 + 5
        for frame, faces in want.items():
            bpy.context.scene.frame_set(frame)
            got = evaluated_faces(root)
            assert len(got) == len(faces)
            dev = deviation(faces, got)
            assert dev <= TOL * size, f"array_instances={mode}, frame {frame}: {dev}"
            seen[mode, frame] = got
    default = extension.module("blender.materials").DEFAULT_NAME
    assert {c for c, _ in seen[1, 1]} == {c for c, _ in seen[0, 1]} == {
        "red", "green", "blue", default}
    # the motion moved the arrays: frame 5 is not frame 1
    assert deviation(want[1], seen[1, 5]) > 0.1 * size


def test_instancer_holds_each_copy_matrix_exactly(extension):
    """The points carry the copies' matrices (float32 of the plan's), the -M4 shear among
    them; below the threshold an array stays objects."""
    root = import_as(extension, 5)
    names = sorted(o.name for o in root.children_recursive if o.modifiers)
    assert names == ["plain ×6", "scaled odd ×2", "scaled ×3", "sheared ×5"], names
    sheared = next(o for o in root.children_recursive if o.name == "sheared ×5")
    attr = sheared.data.attributes["ug_matrix"]
    values = np.empty(len(attr.data) * 16, dtype=np.float32)
    attr.data.foreach_get("value", values)
    columns = values.reshape(-1, 4, 4)
    step = np.array([[1, 0.3, 0, 0], [0, 1, 0, 0], [0.2, 0, 1, 0], [0.5, -3, 0.1, 1]]).T
    for k in range(5):
        assert np.allclose(columns[k].T, np.linalg.matrix_power(step, k), atol=1e-6), k
    assert sorted(o.name for o in root.children_recursive if o.type == "MESH"
                  and o.name.startswith("mirrored")) == [f"mirrored [{k}]" for k in range(4)]


def test_the_option_is_checked(extension):
    options = extension.module("core.plan.options")
    with pytest.raises(ValueError, match="array_instances"):
        options.ImportOptions(array_instances=-1).check((0, 100))
    assert options.ImportOptions().array_instances == 1000
