"""The scenes of examples/ in Blender (issue 7): each imports through the installed extension
(with ``allow_exec`` where it calls our filters), Blender's evaluated faces match the core
engine's frame at several frames chosen around the scene's events (the contract of
:mod:`contract`), and one frame rendered with Workbench through the scene's own camera shows
something besides the background.

The frame range is the one the example's header gives to ``bump`` and ``bump-render``, so
Blender frame f is at T = t0 + (f - 1)·dt.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from contract import blender_faces, compare, core_faces, scene_size  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
BUMP_LINE = re.compile(r"^\s+bump examples/(\S+) (\S+) (\S+) (\d+) -p \S+( --allow-exec)?$", re.M)

# file: (times compared, time rendered); the times are on the header's frame grid
CASES: dict[str, tuple[tuple[float, ...], float]] = {
    "platonic.ufo": ((0, 19, 20, 45, 60, 100), 45),  # tetra at 20, box gone at 60
    "octastar.ufo": ((0, 12, 13, 50, 88), 25),  # octa → larger at 12.5, → smaller at 50, back
    "robot.ufo": ((0, 4.5, 7.5, 9), 5),  # plane hidden from 9
    "planets.ufo": ((0, 0.5, 1), 0.5),
    "turning_cube.ufo": ((0, 0.48, 1), 0.48),
    "quadrilateral.ufo": ((0, 0.5, 1), 0.5),  # at T=1 A and D are at one point
    "truncate.ufo": ((0, 12, 25, 50, 88, 100), 50),  # cuboctahedra at 50 (yellow), 100 (blue)
    "roll.ufo": ((0, 50, 100), 50),
    "spinning_cubes.ufo": ((0, 11, 45, 135), 0),
    "leap_and_spin.ufo": ((0, 4.5, 5, 17.5, 30), 10),
    "twinkle.ufo": ((0, 2.5, 5, 7.5, 15, 40), 7.5),
    "squid.ufo": ((0, 0.24, 0.5, 1), 0.5),
}


def frames_of(name: str) -> tuple[float, float, int, bool]:
    """(t0, dt, n, allow_exec) of the header's bump command."""
    head = (EXAMPLES / name).read_text().split("}", 1)[0]
    ((file, t0, dt, n, allow),) = BUMP_LINE.findall(head)
    assert file == name
    return float(t0), float(dt), int(n), bool(allow)


def frame_at(T: float, t0: float, dt: float) -> int:
    f = (T - t0) / dt + 1
    assert math.isclose(f, round(f), abs_tol=1e-9), f"T={T} is not on the frame grid"
    return round(f)


@pytest.fixture(scope="module")
def core(extension):
    return extension.module("core.ufo.parser"), extension.module("core.engine.compiled_scene")


def test_every_example_is_covered():
    assert {p.name for p in EXAMPLES.glob("*.ufo")} == set(CASES)


@pytest.mark.parametrize("name", list(CASES))
def test_example_imports_matches_the_engine_and_renders(name, extension, core, tmp_path):
    t0, dt, n, allow = frames_of(name)
    times, shown = CASES[name]
    root = extension.module("blender.importer").import_ug(
        EXAMPLES / name, time_initial=t0, time_increment=dt, frame_count=n, frame_start=1,
        allow_exec=allow)
    scene = bpy.context.scene
    assert (scene.frame_start, scene.frame_end) == (1, n)
    assert scene.camera is not None, "the example's cam statement gives the scene a camera"
    parser, animation = core
    policy = extension.module("core.engine.execute").ExecPolicy.allowing(allow)
    anim = animation.CompiledScene(parser.parse_file(EXAMPLES / name), exec_policy=policy)
    cores = {T: anim.frame(T) for T in times}
    size = scene_size(cores.values())
    for T in times:
        scene.frame_set(frame_at(T, t0, dt))
        dev = compare(core_faces(cores[T]), blender_faces(bpy, root))
        assert dev <= 1e-5 * size, f"{name} T={T}: deviation {dev} (size {size:g})"
        # UG faces are flat: so is every mesh, also one that meval/mexecute rebuilt this frame
        smooth = [o.name for o in root.children_recursive if o.type == "MESH"
                  and any(poly.use_smooth for poly in o.evaluated_get(
                      bpy.context.evaluated_depsgraph_get()).data.polygons)]
        assert not smooth, f"{name} T={T}: smooth-shaded {smooth}"

    # one small Workbench frame through the scene's camera: the action is in view
    scene.frame_set(frame_at(shown, t0, dt))
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 80, 60
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "frame.png")
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(str(tmp_path / "frame.png"))
    px = np.round(np.array(img.pixels[:], dtype=np.float32).reshape(-1, 4)[:, :3] * 255)
    bpy.data.images.remove(img)
    background = Counter(map(tuple, px.tolist())).most_common(1)[0][1]
    assert len(px) - background > 0.01 * len(px), f"{name}: the rendered frame is empty"

