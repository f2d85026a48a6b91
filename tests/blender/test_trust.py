"""A .blend is a document, not a program (semantics §21): the mexecute shell commands kept in
an imported scene run in the session that imported it with Allow mexecute, and later only when
Blender trusts the file; otherwise the def keeps its geometry and ``bump_error`` says why.
meval (no shell) always runs.

The scene's mexecute touches ``ran_<T>`` in its folder, so a command that ran leaves a file.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

SCENE = """def shape;
  (mexecute touch ran_$T$; cat tri.ug)
end;
i (shape);
def quad;
  (meval v A $1-T$ 1 0; v B 1 -1 0; v C -1 -1 0; f (A B C);)
end;
i (quad -tx 3);
"""
TRI = "v a 0 0 0; v b 1 0 0; v c 0 1 0; f (a b c);\n"


def ran(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("ran_*"))


def live(name: str) -> bpy.types.Object:
    """The live object showing def ``name``."""
    return next(o for o in bpy.data.objects if o.get("bump_def") == name)


def quad_x() -> float:
    """x of the meval vertex A (1 - T)."""
    co = np.empty(len(live("quad").data.vertices) * 3)
    live("quad").data.vertices.foreach_get("co", co)
    return float(co.reshape(-1, 3)[:, 0].min())


@pytest.fixture
def blend(extension, tmp_path) -> Path:
    """The scene imported with Allow mexecute (its commands run in this session), saved."""
    (tmp_path / "tri.ug").write_text(TRI)
    path = tmp_path / "exec.ufo"
    path.write_text(SCENE)
    extension.module("blender.importer").import_ug(path, time_initial=0.0, time_increment=1.0,
                                           frame_count=5, allow_exec=True)
    assert len(ran(tmp_path)) == 1  # T = 0, at import
    bpy.context.scene.frame_set(3)
    assert len(ran(tmp_path)) == 2  # the importing session runs it at every frame change
    assert "bump_error" not in live("shape")
    out = tmp_path / "exec.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(out))
    for p in tmp_path.glob("ran_*"):
        p.unlink()
    yield out
    prefs = bpy.context.preferences
    prefs.filepaths.use_scripts_auto_execute = False
    for p in list(prefs.autoexec_paths):
        prefs.autoexec_paths.remove(p)


def change_frames() -> None:
    for f in (2, 4, 1, 5):
        bpy.context.scene.frame_set(f)


def test_untrusted_open_runs_no_command(blend, capfd):
    capfd.readouterr()
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=False)
    assert bpy.app.autoexec_fail  # Blender skipped the registered text: its own warning
    assert bpy.app.autoexec_fail_message == "Text 'bump_trust.py'"
    shape = live("shape")
    before = len(shape.data.vertices)
    change_frames()
    assert ran(blend.parent) == []  # no command ran
    assert "does not trust this .blend" in shape["bump_error"]
    assert shape["bump_error"].startswith(f"{blend.parent / 'exec.ufo'}:2:")
    assert len(shape.data.vertices) == before == 3  # the geometry as saved
    assert quad_x() == pytest.approx(1 - 4)  # meval still follows the frame (T = 4 at 5)
    err = capfd.readouterr().err
    assert err.count("does not trust") == 1, err  # said once, not once per frame
    assert "Traceback" not in err


def test_trusted_open_runs(blend):
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=True)
    change_frames()
    assert len(ran(blend.parent)) == 4
    assert "bump_error" not in live("shape")


def test_reload_trusted_runs(blend):
    """Blender's Allow Execution / Reload Trusted is revert_mainfile(use_scripts=True)."""
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=False)
    change_frames()
    assert ran(blend.parent) == [] and "bump_error" in live("shape")
    bpy.ops.wm.revert_mainfile(use_scripts=True)
    change_frames()
    assert len(ran(blend.parent)) == 4
    assert "bump_error" not in live("shape")


def test_auto_run_preference_and_excluded_paths(blend):
    prefs = bpy.context.preferences
    bpy.ops.wm.open_mainfile(filepath=str(blend))  # Auto Run off (the default): untrusted
    change_frames()
    assert ran(blend.parent) == []
    prefs.filepaths.use_scripts_auto_execute = True  # Blender trusts the open file at once
    change_frames()
    assert len(ran(blend.parent)) == 4
    for p in blend.parent.glob("ran_*"):
        p.unlink()
    excluded = prefs.autoexec_paths.new()
    excluded.path = str(blend.parent) + os.sep
    bpy.ops.wm.open_mainfile(filepath=str(blend))  # Auto Run on, but the folder is excluded
    change_frames()
    assert ran(blend.parent) == []
    prefs.autoexec_paths.remove(excluded)
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=True)
    change_frames()
    assert len(ran(blend.parent)) == 4


def test_bake_of_an_untrusted_file_says_why(blend):
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=False)
    shape = live("shape")
    with bpy.context.temp_override(active_object=shape, object=shape), \
            pytest.raises(RuntimeError, match=r"does not trust this \.blend"):
        bpy.ops.object.bump_bake_geometry()
    assert ran(blend.parent) == []


CHILD = """import os, sys
os.environ["BLENDER_USER_RESOURCES"] = sys.argv[2]
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1], use_scripts=True)
assert getattr(sys, "bump_blender_trusted_load", False) is True, "the trust text did not run"
print("opened trusted")
"""


def test_a_script_opening_the_file_trusted_exits(blend, tmp_path):
    """The trust text keeps no reference to bpy (bpy 4.5 as a module never exits once
    something pins it, e.g. bpy.app.driver_namespace)."""
    resources = tmp_path / "child_user"
    resources.mkdir()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(blend), str(resources)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "opened trusted" in proc.stdout, proc.stderr


def test_a_trusted_load_made_while_the_extension_was_off_vouches_for_nothing(blend, extension):
    """The trust text ran at a load the extension did not see (it was disabled): its marker
    must not make the next, untrusted, load look trusted."""
    bpy.ops.preferences.addon_disable(module=extension.module_name)
    try:
        bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=True)
        assert getattr(sys, "bump_blender_trusted_load", False) is True
    finally:
        bpy.ops.preferences.addon_enable(module=extension.module_name)
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=False)
    change_frames()
    assert ran(blend.parent) == []
    assert "does not trust" in live("shape")["bump_error"]


def test_an_untrusted_blend_cannot_include_a_file_outside_its_folder(extension, tmp_path, capfd):
    """issue 24, finding 8: a stored scene text edited to ``(meval include /etc/passwd;)`` put
    the file's first line into ``bump_error``, saved with the .blend. Untrusted, its includes
    come only from the .blend's folder and the shape library; the message quotes the name."""
    secret = tmp_path.parent / f"{tmp_path.name}-secret.txt"
    secret.write_text("SECRET-LINE:x:0:0:root\n")
    path = tmp_path / "s.ufo"
    path.write_text("def shape;\n (meval v A $T$ 0 0; v B 1 0 0; v C 0 1 0; f (A B C);)\n"
                    "end;\ni (shape);\n")
    (tmp_path / "inside.ug").write_text(TRI)
    extension.module("blender.importer").import_ug(path, time_initial=0.0, time_increment=1.0,
                                                   frame_count=5)
    root = next(o for o in bpy.data.objects if o.get("bump_scene_text"))
    for target, works in ((secret, False), ("inside.ug", True), ("cube", True),
                          (f"../{secret.name}", False)):
        text = bpy.data.texts[root["bump_scene_text"]]
        text.from_string(f"def shape;\n (meval include {target};)\nend;\ni (shape);\n")
        out = tmp_path / "tampered.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(out))
        bpy.ops.wm.open_mainfile(filepath=str(out), use_scripts=False)
        change_frames()
        error = live("shape").get("bump_error", "")
        assert "SECRET" not in error and "SECRET" not in capfd.readouterr().err
        if works:
            assert error == "" and len(live("shape").data.vertices) >= 3, (target, error)
        else:
            assert "refused: the file is not trusted" in error, (target, error)
            assert f"include '{target}'" in error
        root = next(o for o in bpy.data.objects if o.get("bump_scene_text"))
