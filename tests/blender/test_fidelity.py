"""Blender shows exactly what the engine computes (issue 20): random scenes, and what they found.

Each scene drawn by :func:`scenegen.scenes` is imported through the installed extension and
compared, by :mod:`fidelity`, with the engine's frame (``CompiledScene.frame``, what ``bump -p``
writes: tests/core/test_scenegen.py holds the two equal) at every frame and at the half
sub-frames between them: every visible face (world space, depsgraph-evaluated) within 1e-5 of
the scene's size with its colour's material, nothing the engine hides, the Suns and the camera.
Three ways: **live** (after the import), **reopened** (saved and opened again, trusted, so a
mexecute runs), **baked** (meval/mexecute baked over the frames).

Expected differences, Blender's limits that the README's known limits list, and only where the
import warned about them (``bump_approximations``: core/plan/approximations.py): a matrix
motion, a camera motion and a jump at a repeated key time are exact on frames only, so between
frames they are not compared; the lights a meval/mexecute def makes are not shown, so the Suns
are not compared. A bake is sampled on whole frames: baked, only frames are compared.

Examples per run: ``EXAMPLES`` (fixed seed); ``HYPOTHESIS_PROFILE=thorough``: ten times as many,
fresh randomness.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy")

import fidelity  # noqa: E402
import scenegen  # noqa: E402
from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402

THOROUGH = os.environ.get("HYPOTHESIS_PROFILE") == "thorough"
EXAMPLES = int(os.environ.get("BUMP_FIDELITY_EXAMPLES", "100")) * (10 if THOROUGH else 1)


class _Engine:
    """The installed package's engine for one scene: its frames, each computed once."""

    def __init__(self, extension, scene: scenegen.GeneratedScene, path: Path) -> None:
        parser = extension.module("core.ufo.parser")
        compiled = extension.module("core.engine.compiled_scene")
        policy = extension.module("core.engine.execute").ExecPolicy.allowing(scene.allow_exec)
        self.anim = compiled.CompiledScene(parser.parse_file(path), exec_policy=policy,
                                           cwd=str(path.parent))
        self.rgba = extension.module("core.engine.colors").rgba
        self.scene = scene
        self.frames = {f: self.anim.frame(scene.time(f)) for f in self.samples(True)}
        self.size = fidelity.scene_size(self.frames.values())

    def samples(self, subframes: bool) -> list[float]:
        n = self.scene.frame_count
        whole = [float(f) for f in range(1, n + 1)]
        return sorted(whole + [f + 0.5 for f in range(1, n)]) if subframes else whole


class Expected:
    """The differences the import warned about (``bump_approximations`` on the root, from
    core/plan/approximations.py): the only comparisons left out."""

    def __init__(self, extension, root) -> None:
        kinds = extension.module("core.plan.approximations")
        notes = list(root.get("bump_approximations", ()))
        self.notes = notes

        def noted(what: str) -> bool:
            return any(n.endswith(what) for n in notes)

        # objects sampled per frame or a jump at a key: exact on frames only
        self.subframes = not (noted(kinds.MATRIX) or noted(kinds.JUMP))
        self.camera_between = not noted(kinds.CAMERA)


def check(engine: _Engine, root, how: str, expected: Expected, subframes: bool = True
          ) -> list[str]:
    """Every difference between Blender and the engine at the samples, labelled."""
    scene = bpy.context.scene
    out = []
    for f in engine.samples(subframes and expected.subframes):
        whole = f == int(f)
        scene.frame_set(int(f), subframe=f - int(f))
        diffs = fidelity.differences(bpy, root, engine.frames[f], engine.rgba, engine.size,
                                     camera=whole or expected.camera_between)
        out += [f"{how}, frame {f} (T = {engine.scene.time(f)}): {d}" for d in diffs]
    return out


def _reopen(tmp: Path, root_name: str):
    blend = tmp / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    bpy.ops.wm.open_mainfile(filepath=str(blend), use_scripts=True)  # trusted: mexecute runs
    return bpy.data.objects[root_name]


def compare_scene(extension, scene: scenegen.GeneratedScene, tmp: Path,
                  ways=("live", "reopened", "baked")) -> list[str]:
    """Import ``scene`` and compare it with the engine live, reopened and baked."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    path = scene.write(tmp)
    engine = _Engine(extension, scene, path)
    importer = extension.module("blender.importer")
    root = importer.import_ug(path, time_initial=scene.time_initial,
                              time_increment=scene.time_increment,
                              frame_count=scene.frame_count, frame_start=1,
                              allow_exec=scene.allow_exec)
    expected = Expected(extension, root)
    out = check(engine, root, "live", expected) if "live" in ways else []
    if "reopened" in ways or "baked" in ways:
        root = _reopen(tmp, root.name)
    if "reopened" in ways:
        out += check(engine, root, "reopened", expected)
    if "baked" in ways and extension.module("blender.bake").bake(root, 1, scene.frame_count):
        out += check(engine, root, "baked", expected, subframes=False)  # sampled on frames
    return out


# --- the disagreements found, each with its reduced scene (issue 20) ---------------------------
def _nine(text: str, **kw) -> scenegen.GeneratedScene:
    """A scene imported as in the issue: T0 0, increment 0.5, 9 frames."""
    return scenegen.GeneratedScene(text, time_initial=0.0, time_increment=0.5, frame_count=9,
                                   **kw)


TRI = "c k0 1 0 1;\ndef d0; v P 0 0 0; v Q 1 0 0; v R 0 1 0.5; f (P Q R) k0; end;\n"
REGRESSIONS = {
    # a meval def whose faces use two colours showed every face in the first after a frame
    # change: blender/meshes._rebuild cleared the materials after bm.to_mesh, which drops
    # the mesh's material_index attribute
    "two-colour meval": _nine("""c red 1 0 1;
c blue 1 240 1;
def pair;
  (meval
    v A 0 0 0; v B 1 0 $T$; v C 0 1 0;
    v D 2 0 0; v E 3 0 0; v F 3 1 $T/2$;
    f (A B C) red;
    f (D E F) blue;
  )
end;
i p (pair);
"""),
    # the same through mexecute, the colours changing with the topology held (in place)
    "two-colour mexecute": _nine("""c red 1 0 1;
c blue 1 240 1;
def pair;
  (mexecute echo "v A 0 0 0; v B 1 0 $T$; v C 0 1 0; v D 2 0 0; v E 3 0 0; v F 3 1 0;
   f (A B C) k$T < 2 ? 0 : 1$; f (D E F) k$T < 2 ? 1 : 0$;")
end;
c k0 1 0 1;
c k1 1 240 1;
i p (pair);
""", allow_exec=True),
    # a disappear inside an mdef applied by mapply was lost: the window's edges, mapped from
    # local time to global and back, rounded to the wrong side (local 0.4999… and 1.0000…)
    "disappear in an mdef": _nine(TRI + """(mdef m0 0 3.5 (linear -sz (-0.5 1.5) (3 0.75))
  (disappear 0.5 0.5))
i o0 (d0 -ry 30);
(mapply o0 (m0 2 2 1))
"""),
    "disappear in an mdef, three repetitions": _nine(TRI + """
(mdef m0 0 3.5 (linear -sz (-0.5 1.5) (3 0.75))
  (disappear 0.5 0.5))
i o0 (d0 -ry 30);
(mapply o0 (m0 2 2 3))
"""),
    # the same, as the thorough run found it again with the fix undone, shrunk
    "disappear in an mdef, shrunk": scenegen.GeneratedScene(TRI + """
(mdef m0 0.5 2.5 (linear -tx (0.5 0)) (linear -tx (0.5 0)) (disappear 1 1.25))
i o0 (d0);
(mapply o0 (m0 0.5 1))
""", time_initial=0.0, time_increment=0.5, frame_count=3),
    # a valid file failed with "segment_bezier_many: x0 is before the first key" at 1:1: the
    # time a component starts, mapped back to local time, rounded below its first key
    "first key rounded below": _nine(TRI + """c k1 1 60 1;
c k2 1 120 1;
c k3 1 180 1;
(mdef m0 1 3.5 (step -ty (0.5 3.75) (2.5 -2.5)) (step -tx (0.5 5) (3 2.75) (3.5 0.25))
  (disappear 4 1.5))
(mdef m2 0.5 2.5 (cspline -sx (1 1.5) (2 2) (3.5 1)) (step -rx (0.5 -7.5) (2 20.5) (2.5 97.25))
  (m0 1 1 2) (step -rx (3.5 76.5)) (disappear 1 1.5))
a o0 (d0 -rz 45 -ty -1) 3 -tx 1.5;
(mapply o0 (m2 1 3 2) (m2 0.5 3 3))
def mv0;
 (meval
  v A $1-T$ 0 0; v B 1 $T/2$ 0; v C 0 1 0; v D 1 1 $1-T$;
  v E 2 0 0; v F 3 0 0; v G 3 1 $T$;
  f (A B C) k1; f (B D C) k2; f (E F G) k3;
 )
end;
def mv1;
 (meval
  v A $1-T$ 0 0; v B 1 $T/2$ 0; v C 0 1 0; v D 1 1 $1-T$;
  v E 2 0 0; v F 3 0 0; v G 3 1 $T$;
  f (A B C) k3; f (B D C) k3; f (E F G) k2;
 )
end;
"""),
    # found by the generator: the Sun of a def stayed on while its instance was hidden
    "light of a hidden instance": _nine(TRI.replace("end;", "l d0l 0.5 1 0 1; end;")
                                        + "i o0 (d0);\n(mapply o0 (disappear 0.5 0.5))\n"),
    # found by the generator: a meval def whose topology changes, baked as one mesh per
    # frame, showed its frames' meshes while the object itself was hidden
    "hidden meval baked as a sequence": _nine(TRI + """
def d1; (meval a (d0) $T < 0.25 ? 1 : 2$ -tx 3;) end;
i o1 (d1);
(move o1 0.5 1 (disappear 0.5 0.5))
"""),
    # found by the generator: the lights a meval def makes (in its text, or in a def it
    # instances) were not shown at all; now Suns below its object, per frame, live and baked
    # found by the generator, a bug of the comparison itself: two Suns at once (a def's own
    # and one a meval def makes) made match_suns compare arrays with ==
    "two Suns of two kinds": _nine(TRI.replace("end;", "l d0l 0.5 1 0 1; end;") + """
def d1; (meval v A 0 0 0; v B 1 0 $T$; v C 0 1 0; f (A B C); l d1l 0.5 $T$ 1 0;) end;
i o0 (d1);
i o1 (d0);
"""),
    "lights a meval def makes": _nine(TRI.replace("end;", "l d0l 0.5 1 0 1 k0; end;") + """
def d1; (meval v A 0 0 0; v B 1 0 $T$; v C 0 1 0; f (A B C);
  l s1 0.75 $T$ 1 0; a (d0 -ry $30*T$) $T < 2 ? 1 : 2$ -tx 3;) end;
i o1 (d1 -rz 90);
(move o1 0 4 (disappear 3 0.5))
"""),
}


@pytest.mark.parametrize("name", list(REGRESSIONS))
def test_the_disagreements_found_stay_fixed(name, extension, tmp_path):
    problems = compare_scene(extension, REGRESSIONS[name], tmp_path)
    assert not problems, "\n".join(problems[:12])


STATS: dict = {"scenes": 0, "seconds": 0.0, "extension": None}


@settings(max_examples=EXAMPLES, deadline=None, derandomize=not THOROUGH,
          suppress_health_check=list(HealthCheck), database=None,
          phases=[Phase.explicit, Phase.generate, Phase.target, Phase.shrink])
@given(scene=scenegen.scenes())
def _random_scenes_agree(scene):
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bump_fidelity_") as tmp:
        problems = compare_scene(STATS["extension"], scene, Path(tmp))
    STATS["scenes"] += 1
    STATS["seconds"] += time.monotonic() - start
    assert not problems, f"{scene}\n" + "\n".join(problems[:12])


def test_random_scenes_agree_live_reopened_and_baked(extension):
    STATS.update(scenes=0, seconds=0.0, extension=extension)  # not an argument: a failure
    _random_scenes_agree()  # prints the scene, not the installed extension's file list
    print(f"\n{STATS['scenes']} generated scenes agree live, reopened and baked in "
          f"{STATS['seconds']:.1f} s (bpy {bpy.app.version_string})")


# --- the operator: the third scene imports; an internal error is not located at 1:1;
# --- what Blender can only approximate is a warning naming file:line -----------------------
def test_the_operator_imports_the_scene_that_failed_at_1_1(extension, tmp_path):
    path = REGRESSIONS["first key rounded below"].write(tmp_path)
    result = bpy.ops.import_scene.unigrafix(filepath=str(path), time_initial=0.0,
                                            time_increment=0.5, frame_count=9)
    assert result == {"FINISHED"}


def test_an_internal_error_is_not_located_at_1_1(extension, tmp_path, monkeypatch):
    path = tmp_path / "s.ufo"
    path.write_text(TRI + "i o (d0);\n")

    def broken(*_args, **_kw):  # a bug deep in the import: a ValueError no option caused
        raise ValueError("segment_bezier_many: x0 is before the first key")

    monkeypatch.setattr(extension.module("blender.importer"), "import_files", broken)
    with pytest.raises(RuntimeError) as info:
        bpy.ops.import_scene.unigrafix(filepath=str(path))
    message = str(info.value)
    assert f"{path}:1:1" not in message and "UNIGRAFIX import failed (ValueError" in message


def test_what_blender_cannot_show_exactly_is_a_warning_naming_the_line(extension, tmp_path,
                                                                         capfd):
    path = tmp_path / "s.ufo"
    path.write_text(TRI + "i o (d0);\ncam c -ep 0 0 9 -vc 0 0 0;\n"
                    "(move -ep 0 1 (linear -tx (0 0) (1 2)))\n"
                    "(move o 0 1 (linear -M3 (0 1 0 0 0 1 0 0 0 1) (1 2 0 0 0 1 0 0 0 1)))\n")
    assert bpy.ops.import_scene.unigrafix(filepath=str(path), frame_count=5) == {"FINISHED"}
    out = capfd.readouterr()
    text = out.out + out.err
    kinds = extension.module("core.plan.approximations")
    for line, what in ((5, kinds.CAMERA), (6, kinds.MATRIX)):
        assert f"{path}:{line}: {what}" in text, text
    root = next(o for o in bpy.data.objects if o.get("bump_approximations"))
    assert list(root["bump_approximations"]) == [f"{path}:6: {kinds.MATRIX}",
                                                 f"{path}:5: {kinds.CAMERA}"]
