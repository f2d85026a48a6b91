"""The zip in a user's Blender (issue 10): what a new user meets first.

Each child process here is a Blender that cannot see the checkout: this venv's bpy started by
its full path with ``python -P`` from a temporary folder, a fresh ``BLENDER_USER_RESOURCES``,
``PATH=/usr/bin:/bin`` and no virtual-environment variables. It installs the built zip as File ▸
Install from Disk does, enables it (``bl_ext.<repo>.bump_blender``), checks that ``import
bump_blender`` fails, and then runs a user's script. The script ends as a user's script ends,
without unregistering anything, and must exit by itself (bpy 4.5 hung there).

In this process: the Time Increment typed in the import operator keeps its double meaning
(semantics §22), e.g. T = 0 … 1 at 0.05 spans 21 frames, not 20.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")
import run_installed  # noqa: E402  (tools/, put on sys.path by conftest.py)

pytestmark = pytest.mark.blender

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
TIMEOUT = 420  # seconds for one child (a loaded machine; octastar runs 100+ filter commands)
PLAIN_PATH = "/usr/bin:/bin"


def users_env(resources: Path) -> dict[str, str]:
    """A desktop user's environment: no venv on PATH, no Python variables, own preferences."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("VIRTUAL_ENV", "PYTHON", "BUMP_"))}
    env.update(PATH=PLAIN_PATH, BLENDER_USER_RESOURCES=str(resources), HOME=str(resources))
    return env


def run_users_script(extension, tmp_path: Path, code: str, enable: bool = True) -> dict:
    """Install the zip into a fresh user's Blender, run ``code`` there, and return what it
    printed as ``RESULT {json}``; the child must exit 0 by itself within the timeout."""
    resources, repo = tmp_path / "user", tmp_path / "repo"
    resources.mkdir()
    repo.mkdir()
    cmd = run_installed.command(repo, zip_path=extension.zip_path, code=code, enable=enable)
    try:
        proc = subprocess.run(cmd, env=users_env(resources), cwd=tempfile.mkdtemp(),
                              capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"the user's Blender did not exit within {TIMEOUT} s:\n{e.stdout}\n{e.stderr}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    assert len(lines) == 1, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(lines[0][len("RESULT "):])


# --- time increments through the operator (semantics §22) -----------------------------------
@pytest.mark.parametrize(("increment", "frames"), [
    (0.1, 11), (0.05, 21), (0.04, 26), (0.02, 51), (1 / 3, 4)])
def test_operator_time_increment_keeps_its_double_meaning(extension, increment, frames):
    """planets.ufo moves over T = 0 … 1: the scene spans ⌊1/increment + 1e-9⌋ + 1 frames, the
    same as ``import_ug`` with the exact double, and the .blend keeps that double."""
    result = bpy.ops.import_scene.unigrafix(filepath=str(EXAMPLES / "planets.ufo"),
                                            time_increment=increment)
    assert result == {"FINISHED"}
    scene = bpy.context.scene
    assert scene.frame_end - scene.frame_start + 1 == frames
    assert frames == math.floor(1 / increment + 1e-9) + 1


@pytest.mark.parametrize("increment", [0.05, 1 / 3])
def test_live_scene_keeps_the_double_increment(extension, increment):
    """The options stored for the live handler hold the double, not the single."""
    result = bpy.ops.import_scene.unigrafix(filepath=str(EXAMPLES / "squid.ufo"),
                                            time_increment=increment)
    assert result == {"FINISHED"}
    root = next(o for o in bpy.data.objects if o.get("bump_options"))
    assert json.loads(root["bump_options"])["time_increment"] == increment


def test_operator_and_import_ug_agree_on_the_frame_range(extension):
    importer = extension.module("blender.importer")
    importer.import_ug(str(EXAMPLES / "planets.ufo"), time_increment=0.05)
    by_script = (bpy.context.scene.frame_start, bpy.context.scene.frame_end)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    bpy.ops.import_scene.unigrafix(filepath=str(EXAMPLES / "planets.ufo"), time_increment=0.05)
    assert (bpy.context.scene.frame_start, bpy.context.scene.frame_end) == by_script == (1, 21)


def test_import_ug_defaults_like_the_operator(extension):
    """One set of defaults (issue 23): import_ug(path) gave turning_cube 2 frames where the
    menu gives 26; both now give the operator's (Auto increment, the motions' range)."""
    importer = extension.module("blender.importer")
    root = importer.import_ug(str(EXAMPLES / "turning_cube.ufo"))
    by_script = (bpy.context.scene.frame_start, bpy.context.scene.frame_end,
                 root["ug_time_increment"])
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    bpy.ops.import_scene.unigrafix(filepath=str(EXAMPLES / "turning_cube.ufo"))
    root = next(o for o in bpy.data.objects if o.parent is None and "ug_time_increment" in o)
    by_menu = (bpy.context.scene.frame_start, bpy.context.scene.frame_end,
               root["ug_time_increment"])
    assert by_menu == by_script == (1, 26, 0.04)


def test_the_import_says_what_time_range_it_shows(extension, capfd):
    """truncate.ufo has no motion statement: the import shows T = 0 … 1 and says so, with how
    to show more (a warning); with Time End 100 it shows its 101 frames and says that."""
    truncate = str(EXAMPLES / "truncate.ufo")
    capfd.readouterr()
    assert bpy.ops.import_scene.unigrafix(filepath=truncate) == {"FINISHED"}
    out = "".join(capfd.readouterr())
    assert "truncate: T = 0 … 1 in 26 frames (1–26, 0.04 a frame); no motion statement" in out
    assert "set Time Range to Time End" in out and "Warning" in out, out
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    assert bpy.ops.import_scene.unigrafix(filepath=truncate, range_mode="TIME_END",
                                          time_end=100.0) == {"FINISHED"}
    out = "".join(capfd.readouterr())
    assert "Imported truncate: T = 0 … 100 in 101 frames (1–101, 1 a frame)" in out, out
    assert "no motion statement" not in out
    assert (bpy.context.scene.frame_start, bpy.context.scene.frame_end) == (1, 101)


# --- a fresh user's Blender in a child process ----------------------------------------------
IMPORT_AND_RENDER = """
import os
example, frame = {example!r}, {frame}
result = bpy.ops.import_scene.unigrafix(filepath=example, allow_exec=True)
assert result == {{"FINISHED"}}, result
scene = bpy.context.scene
scene.frame_set(frame)  # the live handler runs the mexecute commands again
live = [o for o in bpy.data.objects if o.get("bump_def")]
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x, scene.render.resolution_y = 64, 48
scene.render.resolution_percentage = 100
scene.render.filepath = os.path.join(os.getcwd(), "frame.png")
bpy.ops.render.render(write_still=True)
print("RESULT " + json.dumps({{
    "package": pkg.__name__,
    "live": len(live),
    "faces": [len(o.data.polygons) for o in live],
    "errors": [o.get("bump_error", "") for o in live],
    "rendered": os.path.getsize(scene.render.filepath),
}}))
"""


@pytest.mark.slow
@pytest.mark.parametrize(("example", "frame"), [
    ("truncate.ufo", 26), ("octastar.ufo", 40), ("robot.ufo", 31)])
def test_mexecute_examples_import_and_render_in_a_users_blender(extension, tmp_path, example,
                                                                frame):
    """ugtrunc, ugstar and mkrobot ship inside the zip and are found with a plain PATH."""
    code = "import json\n" + IMPORT_AND_RENDER.format(example=str(EXAMPLES / example),
                                                       frame=frame)
    got = run_users_script(extension, tmp_path, code)
    assert got["package"].startswith("bl_ext.") and got["package"].endswith(".bump_blender")
    assert got["live"] >= 1 and all(n > 0 for n in got["faces"]), got
    assert got["errors"] == [""] * got["live"], got["errors"]
    assert got["rendered"] > 0


EXITS = """
import json
pkg.register()  # by the script itself, or a second time after Blender enabled it: no-op
assert hasattr(bpy.types, "IMPORT_SCENE_OT_unigrafix")
result = bpy.ops.import_scene.unigrafix(filepath={path!r})
assert result == {{"FINISHED"}}, result
bpy.context.scene.frame_set(bpy.context.scene.frame_start + 1)
print("RESULT " + json.dumps({{"objects": len(bpy.data.objects)}}))
"""


@pytest.mark.parametrize("enabled_by", ["blender", "the script"])
@pytest.mark.parametrize("scene", [
    "tests/fixtures/import/hierarchy.ufo",  # static
    "examples/planets.ufo",  # motions as F-curves
    "examples/squid.ufo",  # meval: the live frame-change handler
])
def test_a_users_script_exits_without_unregistering(extension, tmp_path, scene, enabled_by):
    """Enabled as an add-on (Blender's own exit disables it), or registered by the script's own
    ``register()`` call: either way the process ends by itself (it hung in bpy 4.5)."""
    got = run_users_script(extension, tmp_path, EXITS.format(path=str(ROOT / scene)),
                           enable=enabled_by == "blender")
    assert got["objects"] > 0


def test_register_twice_and_after_a_failed_step_leaves_nothing_half_done(extension, tmp_path):
    """A step that fails undoes the steps before it; then a clean register works and the
    process still exits."""
    code = """
import json
pkg.unregister()
from importlib import import_module
record_panel = import_module(pkg.__name__ + ".blender.record_panel")
real = record_panel.register
def broken():
    raise ValueError("injected")
record_panel.register = broken
try:
    pkg.register()
except ValueError:
    pass
half = hasattr(bpy.types, "IMPORT_SCENE_OT_unigrafix")
record_panel.register = real
pkg.register()
pkg.register()
print("RESULT " + json.dumps({"half": half,
                             "after": hasattr(bpy.types, "IMPORT_SCENE_OT_unigrafix")}))
"""
    got = run_users_script(extension, tmp_path, code)
    assert got == {"half": False, "after": True}


def test_the_child_cannot_import_the_checkout(extension, tmp_path):
    code = """
import importlib.util, json, sys
print("RESULT " + json.dumps({"spec": importlib.util.find_spec("bump_blender") is None,
                             "path": sys.path, "python": sys.executable}))
"""
    got = run_users_script(extension, tmp_path, code)
    assert got["spec"] is True
    assert not any(str(ROOT) == os.path.realpath(p) for p in got["path"] if p)
    assert got["python"] == sys.executable  # this venv's python, started by its full path


def test_a_bad_field_is_a_located_error_not_a_traceback(extension, tmp_path):
    """One copy of the package, so one UfoError: the operator reports file:line:col (with two
    copies side by side a bad ``$…$`` escaped the operator's except as a foreign class)."""
    bad = tmp_path / "bad_field.ufo"
    bad.write_text("def q;\n  (meval v a $1 +$ 0 0;)\nend;\ni (q);\n")
    with pytest.raises(RuntimeError) as caught:
        bpy.ops.import_scene.unigrafix(filepath=str(bad))
    message = str(caught.value)
    assert f"{bad}:2:" in message, message
    assert "failed (" not in message and "Traceback" not in message, message
    assert not bpy.data.objects
