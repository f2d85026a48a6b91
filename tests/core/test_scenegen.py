"""The random scenes of tests/scenegen.py (issue 20), without Blender.

- every generated scene is valid: ``bump -p`` writes all its frames (exit 0), and each frame it
  writes, read back, shows exactly the faces and colours of ``CompiledScene.frame`` at that T
  (the engine the Blender differential test compares with: so that test compares with
  ``bump -p``);
- the generator covers every kind of statement it promises, and shrinking reduces a scene to
  a few statements;
- what Blender can only approximate is named with its file and line
  (core/plan/approximations.py), for the import's warning and the test's expected differences.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import numpy as np
import pytest
import scenegen
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st

import bump_blender.filters.inprocess  # noqa: F401 - mexecute's filters run in process
from bump_blender.cli.bump import main as bump
from bump_blender.core.engine.colors import rgba
from bump_blender.core.engine.compiled_scene import CompiledScene
from bump_blender.core.engine.execute import ExecPolicy
from bump_blender.core.plan import approximations as ap
from bump_blender.core.plan.import_plan import prepare_all
from bump_blender.core.plan.options import ImportOptions
from bump_blender.core.ufo.parser import parse_file


def _faces(frame) -> list[tuple[tuple[float, ...], np.ndarray]]:
    out = [(tuple(round(float(v), 6) for v in rgba(c)), contours[0])
           for c, contours, _ in frame.faces()]
    return sorted(out, key=lambda f: (f[0], tuple(np.round(f[1].mean(axis=0), 5))))


def _same(a, b, tol: float) -> bool:
    return len(a) == len(b) and all(
        ca == cb and pa.shape == pb.shape and np.abs(pa - pb).max() <= tol
        for (ca, pa), (cb, pb) in zip(a, b, strict=True))


def _bump_frames(scene: scenegen.GeneratedScene, folder: Path) -> list[Path]:
    path = scene.write(folder)
    args = [str(path), repr(scene.time_initial), repr(scene.time_increment),
            str(scene.frame_count), "-p", str(folder / "f")]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = bump(args + (["--allow-exec"] if scene.allow_exec else []))
    assert code == 0, f"{scene}\nbump exited {code}: {err.getvalue()}"
    return [folder / f"f.{k}" for k in range(scene.frame_count)]


@settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
          max_examples=max(10, settings().max_examples // 2))
@given(scene=scenegen.scenes())
def test_bump_p_writes_every_frame_as_the_engine_computes_it(scene):
    with tempfile.TemporaryDirectory(prefix="bump_scenegen_") as tmp:
        folder = Path(tmp)
        written = _bump_frames(scene, folder)
        anim = CompiledScene(parse_file(folder / scenegen.SCENE_NAME), cwd=tmp,
                             exec_policy=ExecPolicy.allowing(scene.allow_exec))
        for k, out in enumerate(written):
            want = _faces(anim.frame(scene.time(k + 1)))
            got = _faces(CompiledScene(parse_file(out)).frame(0))
            size = max([float(np.ptp(np.vstack([p for _c, p in want]), axis=0).max())
                        ] if want else [1.0])
            assert _same(got, want, 1e-5 * max(size, 1.0)), f"{scene}\nframe {k}"


KINDS = {"-M4", "-M3", "-sx", "-mx", "array", "instance", "nested def", "instance in def",
         "meval", "meval topology", "mexecute echo", "mexecute filter", "include", "light",
         "light in def", "light in meval", "camera", "camera motion", "move", "mapply",
         "nested motion", "repetitions", "appear", "disappear", "linear", "step", "cspline",
         "bspline", "window before", "window inside", "window after", "window across", "wire",
         "-ta motion", "-M3 motion"}


def test_the_generator_covers_every_kind_of_statement():
    seen: set[str] = set()

    @settings(max_examples=300, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(scenegen.scenes())
    def collect(scene):
        seen.update(scene.kinds)

    collect()
    assert KINDS <= seen, sorted(KINDS - seen)


@pytest.mark.slow
def test_shrinking_reduces_a_scene_to_a_few_statements():
    """Found among a few hundred scenes, a scene with a mapply and a disappear shrinks to about
    its def, its mdef, its instance and the mapply (the smallest such scene has 9 lines)."""
    small = find(scenegen.scenes(),
                 lambda s: {"mapply", "disappear"} <= s.kinds,
                 settings=settings(max_examples=500, database=None, derandomize=True,
                                   suppress_health_check=list(HealthCheck)))
    statements = [ln for ln in small.text.splitlines() if ln.strip()]
    assert len(statements) <= 16, small.text


# --- what Blender shows only approximately, by file and line ---------------------------------
TRI = "def d0; v P 0 0 0; v Q 1 0 0; v R 0 1 0; f (P Q R); end;\n"
NOTES = {
    ap.MATRIX: TRI + "i o (d0);\n(move o 0 1 (linear -M3 (0 1 0 0 0 1 0 0 0 1) "
                     "(1 2 0 0 0 1 0 0 0 1)))\n",
    ap.CAMERA: TRI + "i o (d0);\ncam c -ep 0 0 9 -vc 0 0 0;\n"
                     "(move -ep 0 1 (linear -tx (0 0) (1 2)))\n",
    ap.JUMP: TRI + "i o (d0);\n(move o 0 2 (linear -tx (0 0) (1 1) (1 3) (2 4)))\n",
}


def _notes(tmp_path: Path, text: str) -> list[str]:
    path = tmp_path / "s.ufo"
    path.write_text(text)
    plans, _opts = prepare_all([path], ImportOptions(frame_count=3), lambda c: [],
                              (0, 1_000_000))
    return ap.approximations(plans[0].anim, plans[0].root)


@pytest.mark.parametrize("what", list(NOTES))
def test_each_approximation_is_named_with_its_line(what, tmp_path):
    text = NOTES[what]
    line = next(k for k, ln in enumerate(text.splitlines(), 1)
                if ln.startswith("(move"))
    assert _notes(tmp_path, text) == [f"{tmp_path / 's.ufo'}:{line}: {what}"]


@given(st.sampled_from([TRI + "i o (d0 -M3 1 0.3 0 0 1 0 0 0 1);\n(move o 0 1 (linear -tx "
                        "(0 0) (1 2)) (step -ry (0 0) (1 90)))\n",
                        TRI + "l s 1 1 0 0;\ni o (d0);\n(mapply o (disappear 0 1))\n",
                        "def d0; (meval v A 0 0 0; v B 1 0 $T$; v C 0 1 0; f (A B C);\n"
                        "  l sun 1 1 0 0;) end;\ni o (d0);\n"]))
@settings(max_examples=3)
def test_what_blender_shows_exactly_has_no_note(text):
    with tempfile.TemporaryDirectory() as tmp:
        assert _notes(Path(tmp), text) == []
