"""``bump-convert`` as a command (issue 25): its errors (one line, status 2, nothing written),
the import's Auto, mexecute only with ``--allow-exec``, the .blend that is ``bump-render
--save-blend``'s, and the same preparation in Blender before File ▸ Export with the exporters'
own defaults. The read-back of every format is in test_convert.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import readback  # noqa: E402  (tests/blender, beside this file)
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

pytestmark = readback.SKIP_UNLESS_ASKED  # bpy 4.5 did not exit after the suite (readback.py)
from test_convert import bump_convert, engine_frames  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

LOGGED_SQUARE = """c red 1 0 1;
def square;
  (mexecute echo ran >> ran.log && cat square.ug # $T$)
end;
i sq (square red);
(move sq 0 3 (linear -tx (0 -3) (3 3)))
"""
SQUARE = "v a 0 0 0; v b 1 0 0; v c 1 1 0; v d 0 1 0; f (a b c d);\n"

BLEND_SUMMARY = """
import json, sys
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[-1])
scene = bpy.context.scene
keys = sorted(len(o.data.shape_keys.key_blocks) for o in bpy.data.objects
              if o.type == "MESH" and o.data.shape_keys)
print("SUMMARY", json.dumps({"texts": len(bpy.data.texts), "range": [scene.frame_start,
      scene.frame_end], "engine": scene.render.engine, "shape_keys": keys,
      "modules": [m for m in sys.modules if "bump_blender" in m]}))
"""


def test_a_bad_scene_is_one_line_and_writes_nothing(installed_run, tmp_path):
    scene = tmp_path / "bad.ufo"
    scene.write_text("v a 0 0 0;\nf (a b c);\n")
    out = tmp_path / "bad.glb"
    proc = bump_convert(installed_run, tmp_path, scene, out, "0", "1", "3")
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "bad.ufo:" in line]
    assert len(errors) == 1 and errors[0].startswith(f"{scene}:2:"), proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "config") == ["bad.ufo"]


def test_auto_times_are_the_imports(installed_run, extension, tmp_path):
    """Without the three numbers the import's Auto decides: planets.ufo, T = 0 … 1, is
    0.04 per frame, 26 frames (README), and the file holds those frames."""
    out = tmp_path / "planets.usdc"
    proc = bump_convert(installed_run, tmp_path, EXAMPLES / "planets.ufo", out)
    assert proc.returncode == 0, proc.stderr
    assert "frames 1–26 at 30 fps" in proc.stderr and f"wrote {out}" in proc.stderr
    cores = engine_frames(extension, EXAMPLES / "planets.ufo", 0.0, 0.04, 26, False)
    read = readback.read_back(out, 30.0, 1, 26)
    worst = max(max(d) for d in readback.frames_compared(cores, read, frozenset()).values())
    assert worst <= readback.PRECISION


def test_mexecute_runs_only_with_allow_exec(installed_run, tmp_path):
    (tmp_path / "square.ug").write_text(SQUARE)
    scene = tmp_path / "logged.ufo"
    scene.write_text(LOGGED_SQUARE)
    out = tmp_path / "logged.abc"
    proc = bump_convert(installed_run, tmp_path, scene, out, "0", "1", "4")
    assert proc.returncode == 0, proc.stderr
    assert f"warning: {scene}:3" in proc.stderr and "no --allow-exec" in proc.stderr
    assert not (tmp_path / "ran.log").exists()
    proc = bump_convert(installed_run, tmp_path, scene, out, "0", "1", "4", "--allow-exec")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "ran.log").read_text().count("ran") >= 4  # at least once per frame
    faces = readback.read_back(out, 30.0, 1, 4)
    assert all(len(shown.faces) == 1 for shown in faces.values())


def test_blend_is_the_farm_ready_file(installed_run, tmp_path):
    """.blend: what bump-render --save-blend writes (one code path): baked (the quadrilateral's
    meval as shape keys), no text left, the frame range set; it opens without the extension."""
    out = tmp_path / "quad.blend"
    proc = bump_convert(installed_run, tmp_path, EXAMPLES / "quadrilateral.ufo", out, "0",
                        "0.25", "5")
    assert proc.returncode == 0, proc.stderr
    env = run_installed.child_env(tmp_path / "config",
                                  BLENDER_USER_RESOURCES=str(tmp_path / "stock"))
    child = subprocess.run([sys.executable, "-P", "-c", BLEND_SUMMARY, str(out)], env=env,
                           capture_output=True, text=True, timeout=120)
    assert child.returncode == 0, child.stderr[-2000:]
    line = next(x for x in child.stdout.splitlines() if x.startswith("SUMMARY "))
    summary = json.loads(line.removeprefix("SUMMARY "))
    assert summary == {"texts": 0, "range": [1, 5], "engine": "BLENDER_WORKBENCH",
                       "shape_keys": [6], "modules": []}


def _addon_export(addon: str, op: str, **options):
    def export(path: str):
        import addon_utils

        addon_utils.enable(addon, default_set=True)
        group, name = op.split(".")
        return getattr(getattr(bpy.ops, group), name)(filepath=path, **options)

    return export


# File ▸ Export of each format with its defaults, but USD: Animation ticked; FBX: Bake
# Animation's NLA Strips and All Actions unticked (with them, the meval's shape keys read back
# frozen at their first frame)
FILE_EXPORT = {
    "gltf": _addon_export("io_scene_gltf2", "export_scene.gltf"),
    "fbx": _addon_export("io_scene_fbx", "export_scene.fbx", bake_anim_use_all_actions=False,
                         bake_anim_use_nla_strips=False),
    "usd": lambda path: bpy.ops.wm.usd_export(filepath=path, export_animation=True),
    "abc": lambda path: bpy.ops.wm.alembic_export(filepath=path),
}


def scene_fps() -> float:
    render = bpy.context.scene.render
    return render.fps / render.fps_base


@pytest.mark.parametrize("fmt", list(FILE_EXPORT))
def test_prepare_then_file_export_with_the_exporters_defaults(fmt, extension, tmp_path):
    """In Blender: import, Object ▸ Animation ▸ Prepare UNIGRAFIX for Export, then File ▸
    Export with the exporter's own defaults (but for the options FILE_EXPORT names) reads back
    like the engine: twinkle's appear/disappear and the quadrilateral's meval."""
    importer = extension.module("blender.importer")
    for name, dt, n in (("twinkle.ufo", 0.5, 21), ("quadrilateral.ufo", 0.25, 5)):
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        importer.import_ug(EXAMPLES / name, time_initial=0, time_increment=dt, frame_count=n)
        assert bpy.ops.object.bump_prepare_export() == {"FINISHED"}
        out = tmp_path / f"{Path(name).stem}{readback.SUFFIX[fmt]}"
        assert FILE_EXPORT[fmt](str(out)) == {"FINISHED"}
        cores = engine_frames(extension, EXAMPLES / name, 0.0, dt, n, False)
        # at the scene's own rate (the import keeps it, semantics §24: 24 here), the one the
        # exporters write (glTF and Alembic in seconds): read back at 30, frames came late
        read = readback.read_back(out, scene_fps(), 1, n)
        deviations = readback.frames_compared(cores, read, readback.LOSSES[fmt])
        bad = {f: d for f, d in deviations.items()
               if not (d[0] <= readback.PRECISION and d[1] <= 1e-5)}
        assert not bad, f"{name} as {fmt}: {bad}"


@pytest.mark.parametrize(("name", "dt", "n", "allow"), [
    ("twinkle.ufo", 0.5, 81, False),  # appear/disappear: CONSTANT scale keys
    ("truncate.ufo", 4.0, 26, True),  # changing topology: one mesh per frame
    ("two_colours_scaled_and_hidden", 0.5, 21, False),  # a scale motion and a disappear
])
def test_prepared_scene_still_shows_what_the_engine_shows(name, dt, n, allow, extension,
                                                          tmp_path):
    """The export-ready scene, evaluated by Blender itself at every frame, shows the engine's
    faces: baking and visibility-as-scale (read from the keys, not sampled) change nothing
    that is seen, and nothing the exporters then read is hidden from them."""
    from readback_child import polygons_now
    from test_convert import SCENES

    if name in SCENES:
        scene = tmp_path / f"{name}.ufo"
        scene.write_text(SCENES[name][0])
    else:
        scene = EXAMPLES / name
    extension.module("blender.importer").import_ug(
        scene, time_initial=0, time_increment=dt, frame_count=n, allow_exec=allow)
    assert bpy.ops.object.bump_prepare_export() == {"FINISHED"}
    keyed = [o.name for o in bpy.context.scene.objects
             for fc in extension.module("blender.action_api").fcurves_of(o)
             if fc.data_path in ("hide_viewport", "hide_render")]
    assert keyed == [], "visibility keys are left"
    cores = engine_frames(extension, scene, 0.0, dt, n, allow)
    shown = {}
    for frame in range(1, n + 1):
        bpy.context.scene.frame_set(frame)
        faces, rgba = polygons_now()
        shown[frame] = readback.Shown(faces, np.array(rgba).reshape(-1, 4))
    deviations = readback.frames_compared(cores, shown, frozenset())
    bad = {f: d for f, d in deviations.items() if not (d[0] <= 1e-6 and d[1] <= 1e-6)}
    assert not bad, f"{name}: {dict(list(bad.items())[:6])}"


@pytest.mark.parametrize("bake", [False, True])
def test_generated_geometry_keeps_its_face_colours(bake, extension, tmp_path):
    """The robot's mexecute geometry (mkrobot: three colours in one mesh) shows each face in
    its own colour, live and baked to shape keys. A mesh rebuilt over one with fewer material
    slots used to get every face in slot 0 (BMesh.to_mesh clamps the indices to the slots
    there), which the read-back of every format found."""
    from readback_child import polygons_now

    extension.module("blender.importer").import_ug(
        EXAMPLES / "robot.ufo", time_initial=0, time_increment=0.1, frame_count=3,
        allow_exec=True, bake_geometry=bake)
    cores = engine_frames(extension, EXAMPLES / "robot.ufo", 0.0, 0.1, 3, True)
    for frame in (1, 3):
        bpy.context.scene.frame_set(frame)
        faces, rgba = polygons_now()
        shown = readback.Shown(faces, np.array(rgba).reshape(-1, 4))
        assert len(readback.colour_areas(cores[frame])) == 6  # mkrobot's three among them
        assert readback.colour_difference(cores[frame], shown) <= 1e-6, f"frame {frame}"


@pytest.mark.parametrize("suffix", [".gltf", ".usda", ".usd"])
def test_the_other_suffixes(suffix, installed_run, extension, tmp_path):
    """.gltf is glTF with its buffer beside it (a .bin), .usda and .usd are USD: each reads
    back like the engine, and nothing else is left beside OUTFILE (no temporary folder)."""
    out = tmp_path / f"platonic{suffix}"
    proc = bump_convert(installed_run, tmp_path, EXAMPLES / "platonic.ufo", out, "0", "1", "3")
    assert proc.returncode == 0, proc.stderr
    left = sorted(p.name for p in tmp_path.iterdir() if p.name != "config")
    assert left == (["platonic.bin", "platonic.gltf"] if suffix == ".gltf" else [out.name])
    if suffix == ".usda":
        assert out.read_text().startswith("#usda")
    fmt = "gltf" if suffix == ".gltf" else "usd"
    cores = engine_frames(extension, EXAMPLES / "platonic.ufo", 0.0, 1.0, 3, False)
    deviations = readback.frames_compared(cores, readback.read_back(out, 30.0, 1, 3),
                                          readback.LOSSES[fmt])
    assert max(max(d) for d in deviations.values()) <= readback.PRECISION


SLOW_SQUARE = """c red 1 0 1;
def square;
  (mexecute echo ran >> ran.log && sleep 0.2 && cat square.ug # $T$)
end;
i sq (square red);
(move sq 0 3 (linear -tx (0 -3) (3 3)))
"""


def test_ctrl_c_is_status_130_and_writes_nothing(extension, tmp_path):
    """Ctrl-C (SIGINT to the command's process group, as a terminal sends it) while the scene
    is imported and baked: status 130, one line, no OUTFILE and no temporary file beside it."""
    (tmp_path / "square.ug").write_text(SQUARE)
    (tmp_path / "slow.ufo").write_text(SLOW_SQUARE)
    cmd = run_installed.command(extension.repo_dir, run="cli.convert", args=(
        "slow.ufo", "slow.glb", "0", "0.1", "40", "--allow-exec"))
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=run_installed.child_env(tmp_path / "config"),
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        log = tmp_path / "ran.log"
        while not (log.exists() and log.read_text().count("ran") >= 3):
            assert time.monotonic() < deadline and proc.poll() is None, "never started baking"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1] == "bump-convert: interrupted; nothing written"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "config") == [
        "ran.log", "slow.ufo", "square.ug"]
