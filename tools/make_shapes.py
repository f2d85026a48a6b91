"""Generate the shipped shape library (bump_blender/core/ufo/shapes/*.ug).

The five Platonic solids, centred on the origin and inscribed in the sphere of radius √3 that
holds the cube spanning ±1 (the report's `box`), faces counter-clockwise seen from outside.
Faces are found by brute force (every plane through three vertices with all others behind it),
which is plenty for at most 20 points. Run: python tools/make_shapes.py
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

PHI = (1 + 5**0.5) / 2


def solids() -> dict[str, np.ndarray]:
    cube = np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float)
    tetra = np.array([(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)], dtype=float)
    octa = np.array([(s * (i == 0), s * (i == 1), s * (i == 2)) for i in range(3) for s in (1, -1)],
                    dtype=float)
    icos = np.array([p for a, b in itertools.product((-1, 1), repeat=2)
                     for p in ((0, a, b * PHI), (a, b * PHI, 0), (b * PHI, 0, a))], dtype=float)
    ip = 1 / PHI
    dodeca = np.array([*cube.tolist(),
                       *[p for a, b in itertools.product((-1, 1), repeat=2)
                         for p in ((0, a * ip, b * PHI), (a * ip, b * PHI, 0),
                                   (b * PHI, 0, a * ip))]], dtype=float)
    out = {"cube": cube, "tetra": tetra, "octa": octa, "icos": icos, "dodeca": dodeca}
    return {k: v * (math.sqrt(3) / np.linalg.norm(v[0])) for k, v in out.items()}


def hull_faces(pts: np.ndarray) -> list[list[int]]:
    faces: dict[tuple[int, ...], list[int]] = {}
    for i, j, k in itertools.combinations(range(len(pts)), 3):
        n = np.cross(pts[j] - pts[i], pts[k] - pts[i])
        if np.linalg.norm(n) < 1e-9:
            continue
        n /= np.linalg.norm(n)
        d = (pts - pts[i]) @ n
        if np.all(d <= 1e-9):
            pass
        elif np.all(d >= -1e-9):
            n, d = -n, -d
        else:
            continue
        on = tuple(sorted(np.nonzero(np.abs(d) <= 1e-9)[0].tolist()))
        if on in faces:
            continue
        c = pts[list(on)].mean(axis=0)
        u = pts[on[0]] - c
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        ang = [math.atan2((pts[q] - c) @ w, (pts[q] - c) @ u) for q in on]
        faces[on] = [q for _, q in sorted(zip(ang, on, strict=True))]
    return list(faces.values())


def main() -> None:
    folder = Path(__file__).resolve().parents[1] / "bump_blender" / "core" / "ufo" / "shapes"
    folder.mkdir(exist_ok=True)
    for name, pts in solids().items():
        faces = hull_faces(pts)
        lines = [f"{{ {name}: {len(pts)} vertices, {len(faces)} faces; centred on the origin, "
                 "circumradius sqrt(3); made by tools/make_shapes.py }"]
        lines += [f"v p{i} {x:.9g} {y:.9g} {z:.9g};" for i, (x, y, z) in enumerate(pts)]
        lines += ["f (" + " ".join(f"p{q}" for q in f) + ");" for f in faces]
        (folder / f"{name}.ug").write_text("\n".join(lines) + "\n")
        print(name, len(pts), len(faces))


if __name__ == "__main__":
    main()
