"""meval and mexecute in Blender (issue 5): live geometry per frame, bakes that need no
extension, and the safety of mexecute. Every check compares with the core engine through the
same contract as the motion tests.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from contract import blender_faces, check_frames, compare, core_faces  # noqa: E402

QUAD = """def quadrilateral;
  (meval
    v A $1-T$ 1 0;
    v B 1 -1 0;
    v C -1 -1 0;
    v D $T-1$ 1 0;
    f (A B C D);
  )
end;
i quad (quadrilateral -tx 3);
"""

SQUID = """c ink 0.6 270 0.5;
def body; v a -1 0 -1; v b 1 0 -1; v c 1 0 1; v d -1 0 1; f (a b c d); end;
def tentacle; v p 0 0 0; v q 2 0 0.2; v r 2 0 -0.2; f (p q r); end;
def squid;
  i (body);
  (meval
    i (tentacle -rx $360*T + 120$);
    i (tentacle -ry $360*T + 240$);
    i (tentacle -rz $360*T + 360$);
  )
end;
i s (squid ink);
(move s 0 1 (linear -ty (0 0) (1 2)))
"""

# a generator whose topology changes with T: a polygon of 3 + floor(4T) sides
GENERATOR = """import math, sys
n = 3 + int(4 * float(sys.argv[1]))
print(" ".join(f"v p{k} {math.cos(2*math.pi*k/n):.6f} {math.sin(2*math.pi*k/n):.6f} 0;"
               for k in range(n)))
print("f (" + " ".join(f"p{k}" for k in range(n)) + ");")
"""


def _mexecute_scene(tmp_path: Path) -> Path:
    gen = tmp_path / "polygen.py"
    gen.write_text(GENERATOR)
    scene = tmp_path / "gen.ufo"
    scene.write_text(f"""def shape;
  (mexecute {sys.executable} polygen.py $T$)
end;
i (shape);
""")
    return scene


def _check_frames(bpy, anim, root, t0: float, dt: float, frames, subframes=(0.0,)):
    return check_frames(bpy, anim, root, t0, dt, frames, subframes)


def _import(extension, path: Path, **opts):
    opts = {"time_initial": 0.0, "time_increment": 0.1, "frame_count": 11, "frame_start": 1,
            **opts}
    root = extension.module("blender.importer").import_ug(path, **opts)
    parser = extension.module("core.ufo.parser")
    animation = extension.module("core.engine.compiled_scene")
    allow = opts.get("allow_exec", False)
    policy = extension.module("core.engine.execute").ExecPolicy.allowing(allow)
    anim = animation.CompiledScene(parser.parse_file(path), exec_policy=policy)
    return root, anim


@pytest.mark.parametrize("name", ["quad", "squid"])
def test_live_meval_follows_the_timeline(name, extension, tmp_path):
    path = tmp_path / f"{name}.ufo"
    path.write_text(QUAD if name == "quad" else SQUID)
    root, anim = _import(extension, path)
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12), (0.0, 0.25, 0.5))


def test_live_mexecute_with_changing_topology(extension, tmp_path):
    path = _mexecute_scene(tmp_path)
    root, anim = _import(extension, path, allow_exec=True)
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))
    # the polygon really changes: 3 sides at T=0, 7 at T=1
    counts = []
    for f in (1, 11):
        bpy.context.scene.frame_set(f)
        counts.append(sorted(len(p) for p in blender_faces(bpy, root)))
    assert counts == [[3], [7]]


def test_mexecute_is_skipped_and_reported_without_allow_exec(extension, tmp_path):
    path = _mexecute_scene(tmp_path)
    (tmp_path / "gen.ufo").write_text(path.read_text() + TRI_TAIL)
    root = extension.module("blender.importer").import_ug(
        path, time_initial=0.0, time_increment=0.1, frame_count=3)
    skipped = root.get("bump_skipped_exec", "")
    assert f"{path}:2" in skipped  # the statement's file and line
    bpy.context.scene.frame_set(2)
    faces = blender_faces(bpy, root)
    assert [len(f) for f in faces] == [3]  # the rest of the file was imported: the triangle


TRI_TAIL = "def tri; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c); end;\ni (tri -tx 5);\n"


def test_save_and_reopen_keeps_it_live(extension, tmp_path):
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, anim = _import(extension, path)
    blend = tmp_path / "quad.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    path.unlink()  # the .blend carries the scene's text: the file is not needed any more
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    root = next(o for o in bpy.data.objects if o.get("bump_scene_text"))
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))


def _disable_extension(extension) -> None:
    mod = extension.module_name
    bpy.ops.preferences.addon_disable(module=mod)
    assert not any(getattr(h, "__module__", "").startswith(mod)
                   for h in bpy.app.handlers.frame_change_pre)


def _enable_extension(extension) -> None:
    bpy.ops.preferences.addon_enable(module=extension.module_name)


@pytest.mark.parametrize("scene", ["quad", "mexecute"])
def test_bake_plays_without_the_extension(scene, extension, tmp_path):
    path = tmp_path / "quad.ufo"
    if scene == "quad":
        path.write_text(QUAD)
        root, anim = _import(extension, path)
    else:
        path = _mexecute_scene(tmp_path)
        root, anim = _import(extension, path, allow_exec=True)
    baked = extension.module("blender.bake").bake(root, 1, 11)
    assert baked and all(("shape keys" in v) == (scene == "quad") for v in baked.values())
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))  # baked, extension on
    blend = tmp_path / "baked.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    _disable_extension(extension)
    try:
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        bpy.ops.wm.open_mainfile(filepath=str(blend))
        root = next(o for o in bpy.data.objects if o.get("bump_scene_text"))
        _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))  # stock Blender
    finally:
        _enable_extension(extension)


def test_headless_animation_render_shows_the_changing_shape(extension, tmp_path):
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD.replace("-tx 3", "") + "cam -ep 0 0 6 -vc 0 0 0 -ud 0 1 0 -va 50;\n")
    _import(extension, path, frame_count=3, time_increment=0.5)
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "f_")
    scene.frame_start, scene.frame_end = 1, 3
    bpy.ops.render.render(animation=True)
    images = []
    for f in (1, 2, 3):
        img = bpy.data.images.load(str(tmp_path / f"f_{f:04d}.png"))
        px = np.array(img.pixels[:]).reshape(img.size[1], img.size[0], 4)
        images.append(px)
    assert not np.allclose(images[0], images[1]) and not np.allclose(images[1], images[2])
    # the top edge shrinks from 2 wide to a point: fewer covered pixels in the top rows
    bg = images[0][0, 0]
    covered = [int((np.abs(im - bg).sum(axis=2) > 0.05).sum()) for im in images]
    assert covered[0] > covered[1] > covered[2]


def test_live_path_compiles_the_scene_once(extension, tmp_path):
    """The handler reuses the compiled scene (bench/bench_meval.py measures its time)."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, _ = _import(extension, path)
    mod = extension.module("blender.live")
    mod.update_scene(bpy.context.scene)
    anim_before = mod.animation_for(root)[0]
    bpy.context.scene.frame_set(5)
    assert mod.animation_for(root)[0] is anim_before  # compiled once, reused
    assert os.environ.get("BLENDER_USER_RESOURCES")


FAILING_GENERATOR = """import sys
t = float(sys.argv[1])
if t > 0.45:
    print("generator broke at", t, file=sys.stderr)
    sys.exit(3)
print("v a 0 0 0; v b 1 0 0; v c 0 %f 0; f (a b c);" % (1 + t))
"""


def test_failing_mexecute_reports_and_keeps_the_previous_mesh(extension, tmp_path):
    (tmp_path / "gen.py").write_text(FAILING_GENERATOR)
    path = tmp_path / "fail.ufo"
    path.write_text(f"def shape;\n  (mexecute {sys.executable} gen.py $T$)\nend;\ni (shape);\n")
    root, anim = _import(extension, path, allow_exec=True)
    scene = bpy.context.scene
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 6))  # T = 0 .. 0.4 work
    before = blender_faces(bpy, root)
    scene.frame_set(8)  # T = 0.7: the command fails
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    err = obj.get("bump_error", "")
    assert "generator broke at 0.7" in err and f"{path}:2" in err
    assert compare(before, blender_faces(bpy, root)) == 0.0  # the previous mesh stays
    scene.frame_set(3)  # works again: the message goes
    assert "bump_error" not in obj
    _check_frames(bpy, anim, root, 0.0, 0.1, [3])


def test_bake_geometry_import_option(extension, tmp_path):
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, anim = _import(extension, path, bake_geometry=True)
    dynamic = [o for o in (root, *root.children_recursive) if o.get("bump_def")]
    assert not dynamic  # nothing is left for the handler
    baked = [o for o in root.children_recursive if o.get("bump_baked")]
    assert len(baked) == 1 and "11 shape keys" in baked[0]["bump_baked"]
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))


def test_bake_operator_on_the_active_object(extension, tmp_path):
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, anim = _import(extension, path)
    child = next(o for o in root.children_recursive if o.get("bump_def"))
    with bpy.context.temp_override(active_object=child, object=child):
        assert bpy.ops.object.bump_bake_geometry() == {"FINISHED"}
    assert child.get("bump_baked") and not child.get("bump_def")
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))


FREE_STANDING = """(meval
  v A $1-T$ 1 0;
  v B 1 -1 0;
  v C -1 -1 0;
  f (A B C);
)
"""


def test_free_standing_meval_at_the_top_of_the_file(extension, tmp_path):
    path = tmp_path / "top.ufo"
    path.write_text(FREE_STANDING)
    root, anim = _import(extension, path)
    assert root.get("bump_def") == "*"
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12), (0.0, 0.5))


def _shown_sides(root) -> list[np.ndarray]:
    """Each visible polygon's Newell normal as Blender shows it, in UG coordinates (under a
    negative-determinant matrix the shown front is the transformed order reversed)."""
    from contract import shown_meshes

    out = []
    for _obj, me, world, mtx in shown_meshes(bpy, root):
        flip = np.linalg.det(mtx[:3, :3]) < 0
        for poly in me.polygons:
            p = world[list(poly.vertices)]
            out.append(_newell(p[::-1] if flip else p))
    return out


def _newell(p: np.ndarray) -> np.ndarray:
    q = np.roll(p, -1, axis=0)
    n = np.array((np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
                  np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
                  np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]))))
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("outer", ["-mx", "-sx -1", "-mz -my"])
def test_live_faces_keep_the_side_the_file_gives_them(outer, extension, tmp_path):
    """Under an outer mirror the live mesh must face as the engine says (semantics §2), at the
    import frame and after every update."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD.replace("(quadrilateral -tx 3)", f"(quadrilateral {outer} -tx 3)"))
    root, anim = _import(extension, path)
    scene = bpy.context.scene
    for f in (1, 4, 1, 9):
        scene.frame_set(f)
        (face,) = core_faces(anim.frame((f - 1) * 0.1))
        (shown,) = _shown_sides(root)
        assert np.allclose(shown, _newell(face), atol=1e-6), (outer, f, shown, _newell(face))


def test_live_updates_agree_with_and_without_what_was_written(extension, tmp_path):
    """The handler writes in place while the mesh holds what it left there, and only what
    moved (blender/meshes.py): the same mesh at every frame as a rebuild each time gives."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD.replace("v B 1 -1 0;", "v B 1 -1 $(T > 0.5) ? 1 : 0$;"))
    root, _ = _import(extension, path)
    live, meshes = extension.module("blender.live"), extension.module("blender.meshes")
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    seen = {}
    for forget in (False, True):
        out = []
        for f in (1, 2, 2, 3, 8, 8, 9, 1, 11):
            if forget:
                meshes._LEFT.clear()
            live.update_root(root, f)
            out.append(_mesh_as_held(obj.data))
        seen[forget] = out
    assert seen[False] == seen[True]
    assert seen[False][0] != seen[False][4]  # it does move


def _mesh_as_held(me) -> tuple:
    """Everything of a mesh that the live update writes, read through the legacy API."""
    co = np.empty(3 * len(me.vertices), dtype=np.float32)
    me.vertices.foreach_get("co", co)
    faces = [tuple(p.vertices) for p in me.polygons]
    edges = sorted(tuple(sorted(e.vertices)) for e in me.edges)
    slots = [m.name if m else None for m in me.materials]
    return (co.tobytes(), faces, [p.material_index for p in me.polygons],
            [p.use_smooth for p in me.polygons], edges, slots)


def _reverse_faces(me) -> None:
    import bmesh

    bm = bmesh.new()
    bm.from_mesh(me)
    bmesh.ops.reverse_faces(bm, faces=bm.faces[:])
    bm.to_mesh(me)
    bm.free()


def _edit_mode_move(obj) -> None:
    import bmesh

    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(obj.data)
    bm.verts.ensure_lookup_table()
    bm.verts[1].co.z += 0.5
    bmesh.update_edit_mesh(obj.data)
    bpy.ops.object.mode_set(mode="OBJECT")


EDITS = {
    "move a vertex": lambda obj: setattr(obj.data.vertices[1], "co", (1, -1, 0.5)),
    "reverse the face": lambda obj: _reverse_faces(obj.data),
    "smooth the face": lambda obj: obj.data.polygons[0].__setattr__("use_smooth", True),
    "change the slot": lambda obj: obj.data.materials.__setitem__(
        0, bpy.data.materials.new("user's")),
    "in Edit Mode": _edit_mode_move,
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_a_users_edit_of_a_live_mesh_is_replaced_at_the_next_frame_change(edit, extension,
                                                                            tmp_path):
    """The live mesh shows the def at the current frame, whatever was done to it (semantics
    §BL.3: a pure function of time): an edit that keeps the counts (the handler used to trust
    what it had written) is replaced too, at the same frame and at another."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, _ = _import(extension, path)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    scene = bpy.context.scene
    shown = {}
    for f in (3, 4):
        scene.frame_set(f)
        shown[f] = _mesh_as_held(obj.data)
    EDITS[edit](obj)
    assert _mesh_as_held(obj.data) != shown[4]
    scene.frame_set(4)
    assert _mesh_as_held(obj.data) == shown[4]
    EDITS[edit](obj)
    scene.frame_set(3)
    assert _mesh_as_held(obj.data) == shown[3]
    assert "bump_error" not in obj


def test_a_mesh_in_edit_mode_is_left_to_the_user(extension, tmp_path):
    """Frame changes while the live object is in Edit Mode leave it alone (its edit would
    overwrite any write on leaving); the first frame change after shows the def again."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, anim = _import(extension, path)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    scene = bpy.context.scene
    scene.frame_set(2)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        scene.frame_set(6)
        assert "bump_error" not in obj
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
    _check_frames(bpy, anim, root, 0.0, 0.1, [6, 7])


def test_steady_frames_write_in_place(extension, tmp_path, monkeypatch):
    """A def whose topology holds is rebuilt once (the first frame change after the import: no
    record of what the mesh holds yet), then written in place frame after frame."""
    path = tmp_path / "quad.ufo"
    path.write_text(QUAD)
    root, anim = _import(extension, path)
    meshes = extension.module("blender.meshes")
    rebuilds = []
    rebuild = meshes._rebuild
    monkeypatch.setattr(meshes, "_rebuild", lambda *a: (rebuilds.append(1), rebuild(*a)))
    _check_frames(bpy, anim, root, 0.0, 0.1, range(1, 12))
    assert len(rebuilds) == 1


RECOLOURING_GENERATOR = """import sys
name = "red" if float(sys.argv[1]) < 0.45 else "blue"
print("c red 1 0 1; c blue 1 240 1; v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c) %s;" % name)
"""


def test_a_new_colour_with_the_same_topology_changes_the_slot(extension, tmp_path):
    """A generator that keeps its triangle but names another colour: the topology and the
    face slots hold, the slot's material follows (written in place)."""
    (tmp_path / "gen.py").write_text(RECOLOURING_GENERATOR)
    path = tmp_path / "colour.ufo"
    path.write_text(f"def shape;\n  (mexecute {sys.executable} gen.py $T$)\nend;\ni (shape);\n")
    root, _ = _import(extension, path, allow_exec=True)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    seen = []
    for f in (2, 3, 8, 9, 2):
        bpy.context.scene.frame_set(f)
        (mat,) = obj.data.materials
        seen.append(mat.name.split(".")[0])
    assert seen == ["red", "red", "blue", "blue", "red"]
