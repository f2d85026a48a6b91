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

import numpy as np

HERE = Path(__file__).resolve().parent
CHILD = HERE / "readback_child.py"
# format → what it cannot hold (see the module's docstring)
LOSSES: dict[str, frozenset[str]] = {
    "gltf": frozenset({"triangles", "twins"}),
    "fbx": frozenset({"twins"}),
    "usd": frozenset(),
    "abc": frozenset(),
}
SUFFIX = {"gltf": ".glb", "fbx": ".fbx", "usd": ".usdc", "abc": ".abc"}
# float32 coordinates in every format: a deviation within this much of the scene's size
PRECISION = 2e-6
TIMEOUT = 300


def read_back(path: Path, fps: float, first: int, last: int) -> dict[int, list[np.ndarray]]:
    """Every visible polygon (UG coordinates) at every frame, as Blender's importer for the
    file's format shows it, in a fresh bpy process with a user folder of its own."""
    with tempfile.TemporaryDirectory(prefix="bump-readback-") as tmp:
        out = Path(tmp) / "faces.npz"
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(Path(tmp) / "user"))
        proc = subprocess.run([sys.executable, "-P", str(CHILD), str(path), str(fps),
                               str(first), str(last), str(out)], env=env, cwd=tmp,
                              capture_output=True, text=True, timeout=TIMEOUT)
        assert proc.returncode == 0, proc.stderr[-3000:]
        data = np.load(out)
        return {f: np.split(data[f"co_{f}"], np.cumsum(data[f"n_{f}"])[:-1])
                if len(data[f"n_{f}"]) else [] for f in range(first, last + 1)}


def _drop_twins(faces: list[np.ndarray]) -> list[np.ndarray]:
    """Faces with the same vertices as an earlier one (its reversed twin) left out."""
    seen: set[bytes] = set()
    out = []
    for face in faces:
        key = np.round(face, 5)
        key = key[np.lexsort(key.T[::-1])].tobytes()
        if key not in seen:
            seen.add(key)
            out.append(face)
    return out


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

    if "twins" in losses:
        core, read = _drop_twins(core), _drop_twins(read)
    if "triangles" in losses:
        return _triangles_cover(core, read, tol)
    return compare(core, read)


def frames_compared(anim, read: dict[int, list[np.ndarray]], t0: float, dt: float, first: int,
                    losses: frozenset[str]) -> dict[int, float]:
    """The deviation at every read-back frame (frame ``first`` is at T = t0), relative to the
    scene's size over all of them."""
    from contract import core_faces

    cores = {f: core_faces(anim.frame(t0 + (f - first) * dt)) for f in read}
    size = scene_size_of(cores.values()) if cores else 1.0
    tol = 10 * PRECISION * size
    return {f: compare_surfaces(cores[f], read[f], losses, tol) / size for f in read}


def scene_size_of(frames) -> float:
    pts = [c for faces in frames for f in faces for c in f]
    return float(max(np.ptp(np.array(pts), axis=0).max(), 1e-9)) if pts else 1.0
