"""``bump-convert`` (issue 25): a scene converted to glTF, FBX, USD and Alembic with Blender's
own exporters, read back with Blender's own importers in a fresh bpy process (no extension
there), shows at every frame the faces the engine computes at that T (``bump -p``), within
float32 precision. What a format cannot hold is named in :data:`readback.LOSSES` and only
that is forgiven (glTF: triangles; glTF and FBX: a two-sided face's twin).

The scenes: every example (the frames its header gives to ``bump``) and hand-written ones
that mix what the examples do not (two colours in one mesh, a mirrored instance, a scale
motion with a disappear window on the same object, an array with step and B-spline motions).
Any scene text works: ``convert_and_compare`` takes the text, so a generated scene plugs in.
Four examples are read back on every run (:data:`EVERY_RUN`); the other eight are ``slow``,
skipped unless ``BUMP_CONVERT_ALL=1``.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import readback  # noqa: E402  (tests/blender, beside this file)
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

pytestmark = readback.SKIP_UNLESS_ASKED  # bpy 4.5 did not exit after the suite (readback.py)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
BUMP_LINE = re.compile(r"^\s+bump examples/(\S+) (\S+) (\S+) (\d+) -p \S+( --allow-exec)?$", re.M)
FORMATS = tuple(readback.SUFFIX)

TWO_COLOURS_SCALED_AND_HIDDEN = """c red 1 0 1;
c blue 1 240 1;
l glow 0.3;
def tile;
  v a 0 0 0; v b 1 0 0; v c 1 1 0; v d 0 1 0; v e 2 0 0; v g 2 1 0;
  f (a b c d) red;
  f (b e g c) blue;
end;
def pair;
  i left (tile -tx -2.5);
  i right (tile -mx -tz 1);
end;
i p (pair -sx 1.5);
i q (tile red -ty 3);
(move p 0 10 (cspline -sa (0 1) (5 2) (10 0.5)))
(move p (disappear 3 2))
(move q 0 10 (linear -rx (0 0) (10 180)))
"""

ARRAY_STEP_BSPLINE = """c teal 1 180 0.7;
l sun 0.7 -1 2 -1;
def box;
  include cube;
end;
a row (box teal -sa 0.3) 4 -tx 1;
(move row 0 4 (step -rz (0 0) (1 45) (2 90) (3 135)))
(move row 0 4 (bspline -ty (0 0) (1 2) (2 -1) (3 1) (4 0)))
"""

MOVING_CAMERA_AND_MATRIX = """c green 1 120 1;
def tri;
  v a 0 0 0; v b 1 0 0; v c 0 1 0;
  f (a b c);
end;
i x (tri green);
cam -ep 0 0 10 -vc 0 0 0 -va 60;
(move x 0 10 (linear -M3 (0 1 0 0 0 1 0 0 0 1) (10 3 0 0 0 1 0 0 0 1)))
(move -ep 0 10 (step -tx (0 20)) (linear -ry (0 0) (10 360)))
(move -va 0 10 (linear -sa (0 90) (10 30)))
"""

# name: (text, initial, increment, number)
SCENES = {
    "moving_camera_and_matrix": (MOVING_CAMERA_AND_MATRIX, 0.0, 0.5, 21),
    "two_colours_scaled_and_hidden": (TWO_COLOURS_SCALED_AND_HIDDEN, 0.0, 0.5, 21),
    "array_step_bspline": (ARRAY_STEP_BSPLINE, 0.0, 0.25, 17),
}


def header_frames(name: str) -> tuple[float, float, int, bool]:
    """(t0, dt, n, allow_exec) of an example's ``bump … -p`` line."""
    head = (EXAMPLES / name).read_text().split("}", 1)[0]
    ((file, t0, dt, n, allow),) = BUMP_LINE.findall(head)
    assert file == name
    return float(t0), float(dt), int(n), bool(allow)


def bump_convert(installed_run, tmp_path: Path, *args) -> object:
    """``bump-convert ARGS`` from the installed extension, in a child bpy process."""
    return installed_run("cli.convert", *args, env=run_installed.child_env(
        tmp_path / "config"), cwd=tmp_path)


_ENGINE: dict[tuple[str, float, float, int, bool], dict[int, readback.Shown]] = {}


def engine_frames(extension, scene: Path, t0: float, dt: float, n: int, allow_exec: bool
                  ) -> dict[int, readback.Shown]:
    """The engine's frames 1…n of ``scene`` (frame 1 at T = t0), computed once per scene text
    and times for all the formats (a mexecute scene runs its commands once)."""
    key = (scene.read_text(), t0, dt, n, allow_exec)
    if key not in _ENGINE:
        parser = extension.module("core.ufo.parser")
        policy = extension.module("core.engine.execute").ExecPolicy.allowing(allow_exec)
        anim = extension.module("core.engine.compiled_scene").CompiledScene(
            parser.parse_file(scene), exec_policy=policy)
        rgba = extension.module("core.engine.colors").rgba
        _ENGINE[key] = readback.engine_frames(anim, rgba, t0, dt, 1, n)
    return _ENGINE[key]


def convert_and_compare(extension, tmp_path: Path, scene: Path, fmt: str,
                        t0: float, dt: float, n: int, allow_exec: bool = False
                        ) -> dict[int, tuple[float, float]]:
    """Convert ``scene`` (any scene text in a file) to ``fmt``, read it back, and return
    {frame: (deviation / scene size, colour difference)} against the engine (frame 1 is at
    T = t0)."""
    out = tmp_path / f"{scene.stem}{readback.SUFFIX[fmt]}"
    extra = ["--allow-exec"] if allow_exec else []
    # in this process (the command's children are tested in test_convert_cli.py): the same
    # main(), without a bpy start per conversion
    code = extension.module("cli.convert").main(
        [str(scene), str(out), repr(t0), repr(dt), str(n), "--quiet", *extra])
    assert code == 0
    assert out.stat().st_size > 0
    read = readback.read_back(out, 30.0, 1, n)
    cores = engine_frames(extension, scene, t0, dt, n, allow_exec)
    return readback.frames_compared(cores, read, readback.LOSSES[fmt])


def assert_within_precision(deviations: dict[int, tuple[float, float]], label: str) -> None:
    """Every frame's faces within float32 precision of the engine's, and every colour on the
    same area (to 1e-5 of the whole)."""
    bad = {f: d for f, d in deviations.items()
           if not (d[0] <= readback.PRECISION and d[1] <= 1e-5)}
    assert not bad, (f"{label}: frames off (deviation / scene size, colour difference): "
                     f"{dict(list(bad.items())[:6])}")


# The examples read back on every run: together they have step, linear and nested motions
# (leap_and_spin), meval geometry baked to shape keys, appear/disappear, two-sided faces,
# several colours, sun lights and the camera (platonic), appear/disappear windows on many
# objects (twinkle), mexecute geometry and a two-sided frame of another colour (octastar):
# ~65 s a Blender version of the ~400 s all twelve take on bpy 4.5 here (truncate alone
# ~200 s, robot ~65 s). The others are ``slow``: run with BUMP_CONVERT_ALL=1.
EVERY_RUN = frozenset({"leap_and_spin.ufo", "platonic.ufo", "twinkle.ufo", "octastar.ufo"})
ALL_EXAMPLES = os.environ.get("BUMP_CONVERT_ALL") == "1"


def example_params() -> list:
    """Every example; those outside :data:`EVERY_RUN` marked slow and skipped unless
    BUMP_CONVERT_ALL=1."""
    slow = [pytest.mark.slow,
            pytest.mark.skipif(not ALL_EXAMPLES, reason="slow: set BUMP_CONVERT_ALL=1")]
    return [pytest.param(name, marks=() if name in EVERY_RUN else slow)
            for name in sorted(p.name for p in EXAMPLES.glob("*.ufo"))]


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("name", example_params())
def test_example_reads_back_like_the_engine(name, fmt, extension, tmp_path):
    for path in EXAMPLES.iterdir():  # the scene with what it includes and runs
        if path.is_file():
            shutil.copy(path, tmp_path / path.name)
    t0, dt, n, allow = header_frames(name)
    deviations = convert_and_compare(extension, tmp_path, tmp_path / name, fmt,
                                     t0, dt, n, allow)
    assert len(deviations) == n
    assert_within_precision(deviations, f"{name} as {fmt}")


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("name", list(SCENES))
def test_written_scene_reads_back_like_the_engine(name, fmt, extension,
                                                  tmp_path):
    text, t0, dt, n = SCENES[name]
    scene = tmp_path / f"{name}.ufo"
    scene.write_text(text)
    deviations = convert_and_compare(extension, tmp_path, scene, fmt, t0, dt, n)
    assert_within_precision(deviations, f"{name} as {fmt}")


@pytest.mark.parametrize("fps", [30.0, 25.0])
def test_the_file_holds_the_frames_at_the_rate_asked(fps, extension, tmp_path):
    """``--fps`` (default 30) is the rate the file is written at, whatever rate the scene
    Blender starts with (24): bump-convert chooses it (frame_rate CUSTOM, semantics §24), so
    frame f of a .gltf is at f / fps seconds. (With the import keeping the scene's rate
    every read-back at 30 fps was off: leap_and_spin's steps a few frames late.)"""
    import json

    scene = tmp_path / "tri.ufo"
    scene.write_text(SCENES["moving_camera_and_matrix"][0])
    out = tmp_path / "tri.gltf"
    rate = [] if fps == 30.0 else ["--fps", repr(fps)]
    code = extension.module("cli.convert").main(
        [str(scene), str(out), "0", "1", "11", "--quiet", *rate])
    assert code == 0
    assert bpy.context.scene.render.fps / bpy.context.scene.render.fps_base == \
        pytest.approx(fps, rel=1e-6)
    gltf = json.loads(out.read_text())
    inputs = {s["input"] for a in gltf["animations"] for s in a["samplers"]}
    for k in inputs:
        acc = gltf["accessors"][k]
        assert acc["count"] == 11
        assert acc["min"][0] == pytest.approx(1 / fps, rel=1e-5), (fps, acc)
        assert acc["max"][0] == pytest.approx(11 / fps, rel=1e-5), (fps, acc)


@pytest.mark.parametrize("fmt", [f for f in FORMATS if readback.LOSSES[f] & readback.FACE_LOSSES])
def test_a_named_loss_is_real(fmt, installed_run, extension, tmp_path):
    """What LOSSES forgives is what the format loses: compared without forgiving it, the
    read-back of the report's two-sided box differs (so the comparison can fail)."""
    shutil.copy(EXAMPLES / "platonic.ufo", tmp_path / "platonic.ufo")
    out = tmp_path / f"platonic{readback.SUFFIX[fmt]}"
    proc = bump_convert(installed_run, tmp_path, "platonic.ufo", out, "0", "1", "3", "--quiet")
    assert proc.returncode == 0, proc.stderr[-3000:]
    cores = engine_frames(extension, tmp_path / "platonic.ufo", 0.0, 1.0, 3, False)
    read = readback.read_back(out, 30.0, 1, 3)
    assert_within_precision(readback.frames_compared(cores, read, readback.LOSSES[fmt]), fmt)
    for loss in readback.LOSSES[fmt] & readback.FACE_LOSSES:
        strict = readback.frames_compared(cores, read, readback.LOSSES[fmt] - {loss})
        worst = max(max(d) for d in strict.values())
        assert worst > 1e-3, f"{fmt} does not lose {loss}"


@pytest.mark.parametrize("fmt", FORMATS)
def test_the_camera_and_the_suns_read_back(fmt, extension, tmp_path):
    """The scene's camera comes back where it was, looking the same way with the same field
    of view over a 640×480 frame (bump-render's), at every frame: the points of
    readback_child.VIEW_POINTS fall on the same places of its view. Its sun lamps come back
    with their directions and strengths, but in Alembic (a named loss: none)."""
    from readback_child import suns

    shutil.copy(EXAMPLES / "platonic.ufo", tmp_path / "platonic.ufo")
    read_suns = compare_camera(extension, tmp_path, tmp_path / "platonic.ufo", fmt, 1.0, 3)
    want_suns = suns(bpy.context.scene)
    assert len(want_suns) == 2  # platonic's two directional lights
    if "lights" in readback.LOSSES[fmt]:
        assert len(read_suns) == 0
    else:
        assert read_suns.shape == want_suns.shape
        assert np.abs(read_suns - want_suns).max() <= 1e-5, f"{read_suns}\n{want_suns}"


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_moving_camera_reads_back(fmt, extension, tmp_path):
    """A camera whose eye circles and whose view angle narrows (report Appendix C §8),
    sampled per frame by the import, comes back the same at every frame."""
    scene = tmp_path / "moving.ufo"
    text, _t0, dt, n = SCENES["moving_camera_and_matrix"]
    scene.write_text(text)
    compare_camera(extension, tmp_path, scene, fmt, dt, n)


def compare_camera(extension, tmp_path: Path, scene: Path, fmt: str, dt: float, n: int):
    """Convert ``scene`` (T from 0), read its camera back and assert it shows what the
    import's camera shows at every frame; returns the suns read back (the import is left in
    this process's scene)."""
    from readback_child import camera_view

    out = tmp_path / f"{scene.stem}{readback.SUFFIX[fmt]}"
    code = extension.module("cli.convert").main(
        [str(scene), str(out), "0", repr(dt), str(n), "--quiet"])
    assert code == 0
    views, read_suns = readback.camera_and_suns(out, 30.0, 1, n)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)  # what main() made goes
    extension.module("blender.importer").import_ug(
        scene, time_initial=0, time_increment=dt, frame_count=n)
    for frame, view in views.items():
        bpy.context.scene.frame_set(frame)
        want = camera_view(bpy.context.scene)
        assert np.abs(view - want).max() <= 1e-5, f"{fmt} frame {frame}:\n{view}\n{want}"
    return read_suns
