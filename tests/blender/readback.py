"""Reading a converted file back (issue 25): Blender's own importer in a fresh bpy process
(:mod:`readback_child`, no extension there), and the faces it shows at every frame compared
with the engine's frame at the same T.

Any scene text works: :func:`check_scene` takes the text, converts it with ``bump-convert``
(through the installed extension), reads it back and returns the worst deviation per frame,
so a generated scene plugs in as ``check_scene(installed_run, tmp_path, text, fmt, …)``.

What a format cannot hold is named, not hidden: :data:`LOSSES` lists, per format, what the
comparison has to forgive, and :func:`compare_surfaces` forgives exactly that.

* ``triangles``: glTF holds triangles only; each face comes back as triangles, so every
  read-back triangle must lie in one of the engine's faces (its corners among that face's
  vertices) and the triangles of each face must cover its area.
* ``colours``: Alembic has no materials: its faces keep their material's name (face sets),
  Blender's Alembic importer makes empty materials of those names, so no colour comes back.
* ``lights``: Alembic has no lamps; the others keep a sun's direction and strength.
* ``twins``: a two-sided face (two faces on the same vertices, one reversed: the report's
  box) comes back as one face — Blender's FBX and glTF importers merge the twin (mesh
  validation) — so both sides are compared as surfaces, twins counted once.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

# With test_convert.py and test_convert_cli.py in the whole Blender suite, bpy 4.5's pytest
# process did not exit after its last test (every test passed, then a futex wait for ever;
# seen five times; never with both left out, nor with either run beside a third of the suite;
# not the in-process exports; the cause is not found yet: docs/known-limits.md). Until it is,
# the test command leaves both out; BUMP_CONVERT_TESTS=1 runs them (they pass, 4.5 and 5.2).
SKIP_UNLESS_ASKED = pytest.mark.skipif(
    os.environ.get("BUMP_CONVERT_TESTS") != "1",
    reason="keeps bpy 4.5's test process from exiting; BUMP_CONVERT_TESTS=1 runs it")


HERE = Path(__file__).resolve().parent
CHILD = HERE / "readback_child.py"
# format → what it cannot hold (see the module's docstring)
LOSSES: dict[str, frozenset[str]] = {
    "gltf": frozenset({"triangles", "twins"}),
    "fbx": frozenset({"twins"}),
    "usd": frozenset(),
    "abc": frozenset({"colours", "lights"}),
}
# the losses frames_compared forgives (lights are compared by the camera-and-suns test)
FACE_LOSSES = frozenset({"triangles", "twins", "colours"})
SUFFIX = {"gltf": ".glb", "fbx": ".fbx", "usd": ".usdc", "abc": ".abc"}
# float32 coordinates in every format: a deviation within this much of the scene's size
PRECISION = 2e-6
TIMEOUT = 300


class Shown(NamedTuple):
    """What a frame shows: its faces (UG coordinates) and each one's RGBA."""

    faces: list[np.ndarray]
    rgba: np.ndarray


def read_back(path: Path, fps: float, first: int, last: int) -> dict[int, Shown]:
    """Every visible polygon (UG coordinates) and its colour at every frame, as Blender's
    importer for the file's format shows it, in a fresh bpy process with a user folder of
    its own."""
    with tempfile.TemporaryDirectory(prefix="bump-readback-") as tmp:
        out = Path(tmp) / "faces.npz"
        _run_child(path, fps, first, last, out, tmp)
        data = np.load(out)
        return {f: Shown(_split(data[f"co_{f}"], data[f"n_{f}"]), data[f"rgba_{f}"])
                for f in range(first, last + 1)}


def camera_and_suns(path: Path, fps: float, first: int, last: int
                    ) -> tuple[dict[int, np.ndarray], np.ndarray]:
    """Where the read-back camera puts ``readback_child.VIEW_POINTS`` at every frame, and the
    sun lamps read back (``readback_child.suns``)."""
    with tempfile.TemporaryDirectory(prefix="bump-readback-") as tmp:
        out = Path(tmp) / "faces.npz"
        _run_child(path, fps, first, last, out, tmp)
        data = np.load(out)
        return {f: data[f"view_{f}"] for f in range(first, last + 1)}, data["suns"]


def _run_child(path: Path, fps: float, first: int, last: int, out: Path, tmp: str) -> None:
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(Path(tmp) / "user"))
    proc = subprocess.run([sys.executable, "-P", str(CHILD), str(Path(path).resolve()),
                           str(fps), str(first), str(last), str(out)], env=env, cwd=tmp,
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-3000:]


def _split(co: np.ndarray, counts: np.ndarray) -> list[np.ndarray]:
    return np.split(co, np.cumsum(counts)[:-1]) if len(counts) else []


def _twins(faces: list[np.ndarray]) -> np.ndarray:
    """Which faces have the same vertices as an earlier one (its reversed twin)."""
    seen: set[bytes] = set()
    out = np.zeros(len(faces), dtype=bool)
    for k, face in enumerate(faces):
        key = np.round(face, 5)
        key = key[np.lexsort(key.T[::-1])].tobytes()
        out[k] = key in seen
        seen.add(key)
    return out


def _without_twins(shown: Shown) -> Shown:
    keep = ~_twins(shown.faces)
    return Shown([f for f, k in zip(shown.faces, keep, strict=True) if k], shown.rgba[keep])


def _area(face: np.ndarray) -> float:
    """The area of a planar polygon (or triangle) in 3-D."""
    rel = face - face[0]
    return float(np.linalg.norm(np.cross(rel[1:-1], rel[2:]).sum(axis=0)) / 2)


def _triangles_cover(core: list[np.ndarray], triangles: list[np.ndarray], tol: float) -> float:
    """The worst corner distance of the triangles from the engine's faces they lie in, or inf
    when a triangle lies in none or the triangles of a face do not cover it."""
    left = np.array([_area(f) for f in core])
    boxes_lo = np.array([f.min(axis=0) for f in core]) - tol
    boxes_hi = np.array([f.max(axis=0) for f in core]) + tol
    worst = 0.0
    for tri in triangles:
        inside = np.nonzero(((tri.min(axis=0) >= boxes_lo) & (tri.max(axis=0) <= boxes_hi))
                            .all(axis=1))[0]
        best, pick = np.inf, -1
        for i in inside:
            d = np.abs(core[i][None, :, :] - tri[:, None, :]).max(axis=2).min(axis=1).max()
            if d <= tol and (pick < 0 or left[i] > left[pick]):
                best, pick = float(d), int(i)
        if pick < 0:
            return np.inf
        left[pick] -= _area(tri)
        worst = max(worst, best)
    scale = np.array([max(_area(f), tol) for f in core])
    return worst if (np.abs(left) <= 1e-4 * scale).all() else np.inf


def compare_surfaces(core: list[np.ndarray], read: list[np.ndarray], losses: frozenset[str],
                     tol: float) -> float:
    """The worst deviation between the engine's faces and the read-back ones, forgiving only
    ``losses`` (inf when they do not match)."""
    from contract import compare

    if "triangles" in losses:
        return _triangles_cover(core, read, tol)
    return compare(core, read)


def engine_shown(anim, T: float, rgba) -> Shown:
    """What the engine's frame at T shows (outlines: the scenes compared have no holes), each
    face's colour as ``rgba`` (the engine's ``core.engine.colors.rgba``) gives it."""
    from contract import core_faces

    frame = anim.frame(T)
    colors = [rgba(color) for color, _, _ in frame.faces()]
    return Shown(core_faces(frame), np.array(colors, dtype=float).reshape(-1, 4))


COLOUR_TOLERANCE = 1e-4  # float32 colours, written and read back


def colour_areas(shown: Shown, palette: list[np.ndarray] | None = None
                 ) -> dict[int, float]:
    """The area of the faces of each colour, by its index in ``palette`` (colours within
    :data:`COLOUR_TOLERANCE` are one); a colour not in it is added."""
    palette = [] if palette is None else palette
    out: dict[int, float] = {}
    for face, color in zip(shown.faces, shown.rgba, strict=True):
        near = [k for k, c in enumerate(palette)
                if np.abs(c - color).max() <= COLOUR_TOLERANCE]
        if not near:
            palette.append(np.asarray(color, dtype=float))
            near = [len(palette) - 1]
        out[near[0]] = out.get(near[0], 0.0) + _area(face)
    return out


def colour_difference(core: Shown, read: Shown) -> float:
    """The largest difference, per colour, between the area the engine and the read-back
    give it, as a fraction of the whole area shown (0: every colour on the same area)."""
    palette: list[np.ndarray] = []
    a, b = colour_areas(core, palette), colour_areas(read, palette)
    total = max(sum(a.values()), 1e-12)
    return max((abs(a.get(k, 0.0) - b.get(k, 0.0)) / total for k in a.keys() | b.keys()),
               default=0.0)


def engine_frames(anim, rgba, t0: float, dt: float, first: int, last: int
                  ) -> dict[int, Shown]:
    """What the engine shows at every frame (frame ``first`` is at T = t0)."""
    return {f: engine_shown(anim, t0 + (f - first) * dt, rgba) for f in range(first, last + 1)}


def frames_compared(cores: dict[int, Shown], read: dict[int, Shown], losses: frozenset[str]
                    ) -> dict[int, tuple[float, float]]:
    """(deviation relative to the scene's size, colour difference) at every frame of
    ``cores`` (the engine's) against ``read`` (the read-back); the colour difference is 0
    where the format loses colours."""
    assert read.keys() == cores.keys(), (sorted(read)[:3], sorted(cores)[:3])
    if "twins" in losses:
        cores = {f: _without_twins(s) for f, s in cores.items()}
        read = {f: _without_twins(s) for f, s in read.items()}
    size = scene_size_of(s.faces for s in cores.values())
    tol = 10 * PRECISION * size
    return {f: (compare_surfaces(cores[f].faces, read[f].faces, losses, tol) / size,
                0.0 if "colours" in losses else colour_difference(cores[f], read[f]))
            for f in read}


def scene_size_of(frames) -> float:
    pts = [c for faces in frames for f in faces for c in f]
    return float(max(np.ptp(np.array(pts), axis=0).max(), 1e-9)) if pts else 1.0
