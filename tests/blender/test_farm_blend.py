"""``bump-render --save-blend`` (issue 15.3): a baked .blend that stock Blender renders with
``blender -b FILE.blend -a`` and no extension, with the same frames as bump-render.

The scenes: the report's quadrilateral (meval: baked to shape keys) and a square whose
geometry comes from an mexecute command that also appends a line to a log, so the test sees
every time a shell command of the scene runs. The saved file is opened in a child bpy with a
fresh user folder, so the extension is not installed there; it renders the animation as a
farm node would (``render(animation=True)``: the file's own output path, frame range, engine,
resolution and format), and its frames must equal bump-render's pixel for pixel. Then the
file is opened where the extension *is* enabled and Blender trusts every file (Auto Run
Python Scripts on): scrubbing and rendering it still runs no shell command (semantics §21).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
from images import pixels  # noqa: E402  (tests/blender, beside this file)

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

TINY = ("--resolution", "64x48", "--samples", "2")
TIMEOUT = 300

LOGGED_SQUARE = """c red 1 0 1;
l sun 1 0 0 1;
l fill 0.4;
def square;
  (mexecute echo ran >> ran.log && cat square.ug # $T$)
end;
i sq (square red);
(move sq 0 3 (linear -tx (0 -3) (3 3)))
cam -ep 0 0 10 -vc 0 0 0 -ud 0 1 0 -va 60;
"""

STOCK_RENDER = """
import sys
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[-1])
assert not [m for m in sys.modules if "bump_blender" in m], "the extension is loaded"
assert not bpy.data.texts, [t.name for t in bpy.data.texts]
scene = bpy.context.scene
print("SETTINGS", scene.frame_start, scene.frame_end, scene.render.engine,
      scene.render.resolution_x, scene.render.resolution_y,
      scene.render.image_settings.file_format, flush=True)
bpy.ops.render.render(animation=True)
"""


def frames(out: Path) -> list[str]:
    return sorted(p.name for p in out.glob("frame_*.png"))


def stock_blender(tmp_path: Path, blend: Path) -> subprocess.CompletedProcess[str]:
    """``blender -b FILE.blend -a`` with the bpy module and no extension anywhere."""
    stock = tmp_path / "stock-user"
    stock.mkdir()
    env = run_installed.child_env(tmp_path / "config", BLENDER_USER_RESOURCES=str(stock))
    proc = subprocess.run([sys.executable, "-P", "-c", STOCK_RENDER, str(blend)], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


@pytest.mark.parametrize("scene", ["quadrilateral", "logged_square"])
def test_saved_blend_renders_like_bump_render_without_the_extension(tmp_path, bump_render,
                                                                    scene):
    if scene == "quadrilateral":
        src = shutil.copy(ROOT / "examples" / "quadrilateral.ufo", tmp_path / "scene.ufo")
        times, extra = ("0", "0.25", "4"), ()
    else:
        shutil.copy(FIXTURES / "render" / "square.ug", tmp_path / "square.ug")
        src = tmp_path / "scene.ufo"
        src.write_text(LOGGED_SQUARE)
        times, extra = ("0", "1", "3"), ("--allow-exec",)
    ref, out, blend = tmp_path / "ref", tmp_path / "farm-out", tmp_path / "shot.blend"
    bump_render(tmp_path, src, *times, "-o", ref, *TINY, *extra)
    saved = bump_render(tmp_path, src, *times, "-o", out, *TINY, *extra, "--save-blend", blend)
    assert blend.is_file() and f"blender -b {blend} -a" in saved.stderr
    assert frames(out) == [], "--save-blend renders nothing"
    log = tmp_path / "ran.log"
    runs = log.read_text().count("ran") if log.exists() else 0

    stock = stock_blender(tmp_path, blend)
    n = int(times[2])
    assert f"SETTINGS 1 {n} BLENDER_WORKBENCH 64 48 PNG" in stock.stdout
    assert frames(out) == frames(ref) == [f"frame_{f:04d}.png" for f in range(1, n + 1)]
    for name in frames(ref):
        assert np.array_equal(pixels(bpy, out / name), pixels(bpy, ref / name)), f"{name} differs"
    assert not np.array_equal(pixels(bpy, ref / frames(ref)[0]), pixels(bpy, ref / frames(ref)[-1]))
    if scene == "logged_square":
        assert runs > 0  # the bake ran the command (the scene allowed it)
        assert log.read_text().count("ran") == runs, "stock Blender ran a shell command"


def test_saved_blend_runs_no_command_where_the_extension_is_trusted(tmp_path, bump_render,
                                                                   extension):
    shutil.copy(FIXTURES / "render" / "square.ug", tmp_path / "square.ug")
    src = tmp_path / "scene.ufo"
    src.write_text(LOGGED_SQUARE)
    blend = tmp_path / "shot.blend"
    bump_render(tmp_path, src, 0, 1, 3, "-o", tmp_path / "out", *TINY, "--allow-exec",
                "--save-blend", blend)
    log = tmp_path / "ran.log"
    runs = log.read_text().count("ran")
    code = (f"bpy.context.preferences.filepaths.use_scripts_auto_execute = True\n"
            f"bpy.ops.wm.open_mainfile(filepath={str(blend)!r})\n"
            f"scene = bpy.context.scene\n"
            f"for f in (1, 2, 3, 2):\n"
            f"    scene.frame_set(f)\n"
            f"scene.render.filepath = {str(tmp_path / 'trusted' / 'f_')!r}\n"
            f"bpy.ops.render.render(animation=True)\n"
            f"print('TEXTS', len(bpy.data.texts))\n")
    proc = subprocess.run(run_installed.command(extension.repo_dir, code=code),
                          env=run_installed.child_env(tmp_path / "config"), cwd=tmp_path,
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "TEXTS 0" in proc.stdout
    assert len(list((tmp_path / "trusted").glob("f_*.png"))) == 3
    assert log.read_text().count("ran") == runs, "a shell command ran from the .blend"

    # the control: a .blend saved straight after an import that allowed mexecute (live, not
    # baked) does run the command when opened like that, so the check above can fail
    live = tmp_path / "live.blend"
    save = (f"import importlib\n"
            f"importer = importlib.import_module(pkg.__name__ + '.blender.importer')\n"
            f"importer.import_ug({str(src)!r}, time_increment=1, frame_count=3, "
            f"allow_exec=True)\n"
            f"bpy.ops.wm.save_as_mainfile(filepath={str(live)!r})\n")
    counts = []
    scrub = code.replace(str(blend), str(live)).split("scene.render.filepath")[0]
    for script in (save, scrub):
        proc = subprocess.run(run_installed.command(extension.repo_dir, code=script),
                              env=run_installed.child_env(tmp_path / "config"), cwd=tmp_path,
                              capture_output=True, text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, proc.stderr[-3000:]
        counts.append(log.read_text().count("ran"))
    assert runs < counts[0] < counts[1], f"the live .blend ran no command: {runs}, {counts}"


# --- File ▸ Export ▸ Farm-ready .blend: the same from the open session ---------------------------
STOCK_VERTS = """
import json, sys
import bpy
LIVE = {"bump_scene_text", "bump_options", "bump_def", "bump_inherited", "bump_flip",
        "bump_exec_session"}  # what the live handler reads, and the session's approval
bpy.ops.wm.open_mainfile(filepath=sys.argv[-2])
assert not [m for m in sys.modules if "bump_blender" in m], "the extension is loaded"
scene = bpy.context.scene
obj = bpy.data.objects[sys.argv[-1]]
out = {"texts": [t.name for t in bpy.data.texts],
       "props": sorted({k for o in bpy.data.objects for k in o.keys() if k in LIVE}),
       "range": [scene.frame_start, scene.frame_end], "filepath": scene.render.filepath,
       "verts": {}}
for f in range(scene.frame_start, scene.frame_end + 1):
    scene.frame_set(f)
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = ev.to_mesh()
    out["verts"][f] = [list(v.co) for v in me.vertices]
    ev.to_mesh_clear()
print("RESULT " + json.dumps(out), flush=True)
"""


def _stock_verts(tmp_path: Path, blend: Path, name: str) -> dict:
    import json

    stock = tmp_path / "stock-user"
    stock.mkdir(exist_ok=True)
    env = run_installed.child_env(tmp_path / "config", BLENDER_USER_RESOURCES=str(stock))
    proc = subprocess.run([sys.executable, "-P", "-c", STOCK_VERTS, str(blend), name], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line.removeprefix("RESULT "))


def _live_verts(scene, obj, frames) -> dict:
    out = {}
    for f in frames:
        scene.frame_set(f)
        out[str(f)] = [list(v.co) for v in obj.data.vertices]
    return out


def _session(extension, src: Path, **options):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    root = extension.module("blender.importer").import_ug(src, **options)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    return bpy.context.scene, root, obj


def test_the_export_operator_bakes_a_copy_and_leaves_the_session_live(tmp_path, extension):
    src = shutil.copy(ROOT / "examples" / "quadrilateral.ufo", tmp_path / "scene.ufo")
    scene, root, obj = _session(extension, src, time_initial=0.0, time_increment=0.25,
                                frame_count=5)
    frames_out = str(tmp_path / "frames" / "frame_####")
    blend = tmp_path / "farm.blend"
    texts = sorted(t.name for t in bpy.data.texts)
    result = bpy.ops.export_scene.bump_farm_blend(filepath=str(blend), frames_output=frames_out)
    assert result == {"FINISHED"} and blend.is_file()
    # the session is as it was: still live, its text and tags kept, nothing baked
    assert sorted(t.name for t in bpy.data.texts) == texts
    assert obj.get("bump_def") and root.get("bump_scene_text") and not obj.data.shape_keys
    live = _live_verts(scene, obj, range(1, 6))
    got = _stock_verts(tmp_path, blend, obj.name)
    assert got["texts"] == [] and got["props"] == []
    assert got["range"] == [1, 5] and got["filepath"] == frames_out
    assert got["verts"].keys() == live.keys()
    for f, verts in live.items():
        assert np.allclose(got["verts"][f], verts, atol=1e-6), f"frame {f}"
    assert not np.allclose(live["1"], live["5"])  # it moves: the comparison means something


def test_the_export_is_a_job_with_progress_and_a_quiet_console(tmp_path, extension, capfd):
    """The export runs its child as a job whose progress reaches 1, and prints nothing of its
    own on the session's console (it printed 'Saved copy as "session.blend"')."""
    src = shutil.copy(ROOT / "examples" / "quadrilateral.ufo", tmp_path / "scene.ufo")
    _session(extension, src, time_increment=0.25, frame_count=9)
    farm_export = extension.module("blender.farm_export")
    capfd.readouterr()
    job = farm_export.ExportJob(bpy, str(tmp_path / "job.blend"), "//frames/frame_####")
    assert job.folder.is_dir() and job.progress < 1.0
    summary = job.wait()
    assert job.progress == 1.0 and summary.startswith(f"wrote {tmp_path / 'job.blend'}")
    assert not job.folder.exists()  # the session's copy is gone
    blend = tmp_path / "farm.blend"
    assert bpy.ops.export_scene.bump_farm_blend(filepath=str(blend)) == {"FINISHED"}
    out, err = capfd.readouterr()
    assert "Saved" not in out + err and "session.blend" not in out + err, (out, err)
    assert blend.is_file()


def test_the_export_bakes_the_sessions_scene_when_there_are_several(tmp_path, extension):
    """The copy holds no window saying which scene is open: the child is told."""
    src = shutil.copy(ROOT / "examples" / "quadrilateral.ufo", tmp_path / "scene.ufo")
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    bpy.context.window.scene = bpy.data.scenes.new("second")
    root = extension.module("blender.importer").import_ug(src, time_increment=0.25,
                                                          frame_count=5)
    obj = next(o for o in root.children_recursive if o.get("bump_def"))
    blend = tmp_path / "farm.blend"
    assert bpy.ops.export_scene.bump_farm_blend(filepath=str(blend)) == {"FINISHED"}
    got = _stock_verts(tmp_path, blend, obj.name)
    assert got["range"] == [1, 5] and got["props"] == []
    assert not np.allclose(got["verts"]["1"], got["verts"]["5"])  # baked: it moves


def test_a_cancelled_export_stops_its_child_and_writes_nothing(tmp_path, extension):
    src = shutil.copy(ROOT / "examples" / "quadrilateral.ufo", tmp_path / "scene.ufo")
    _session(extension, src, time_increment=0.01, frame_count=400)
    farm_export = extension.module("blender.farm_export")
    target = tmp_path / "cancelled.blend"
    job = farm_export.ExportJob(bpy, str(target), "//frames/frame_####")
    assert not job.poll()  # running
    job.cancel()
    with pytest.raises(ProcessLookupError):
        os.killpg(job.pid, 0)  # the child's whole process group is gone
    assert not job.folder.exists() and not target.exists()


def test_the_export_runs_mexecute_only_where_the_session_may(tmp_path, extension):
    shutil.copy(FIXTURES / "render" / "square.ug", tmp_path / "square.ug")
    src = tmp_path / "scene.ufo"
    src.write_text(LOGGED_SQUARE)
    _scene, _root, obj = _session(extension, src, time_initial=0.0, time_increment=1.0,
                                  frame_count=3, allow_exec=True)
    log = tmp_path / "ran.log"
    before = log.read_text().count("ran")
    blend = tmp_path / "farm.blend"
    assert bpy.ops.export_scene.bump_farm_blend(filepath=str(blend)) == {"FINISHED"}
    baked = log.read_text().count("ran")
    assert baked > before  # the child baked it, running the command (allowed and trusted)
    got = _stock_verts(tmp_path, blend, obj.name)
    assert got["texts"] == [] and got["props"] == []
    assert log.read_text().count("ran") == baked, "the farm-ready file ran a shell command"
    # the same session saved and opened untrusted: the export refuses, and writes nothing
    saved = tmp_path / "session.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(saved))
    bpy.ops.wm.open_mainfile(filepath=str(saved), use_scripts=False)
    refused = tmp_path / "refused.blend"
    with pytest.raises(RuntimeError, match=r"does not trust this \.blend"):
        bpy.ops.export_scene.bump_farm_blend(filepath=str(refused))
    assert not refused.exists()
    assert log.read_text().count("ran") == baked
