"""Matrices as Blender objects carry them: an affine matrix split into two objects' exact parts,
and location, quaternion and scale of a rotation-and-scale matrix."""

from __future__ import annotations

import math

import numpy as np


def split_matrix(mtx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Write an affine matrix as outer @ inner, inner a rotation and outer scale-then-rotation-
    then-translation (what two Blender objects carry exactly): by SVD, A = U·S·Vᵀ."""
    a = mtx[:3, :3]
    u, s, vt = np.linalg.svd(a)
    if np.linalg.det(vt) < 0:  # keep inner a proper rotation; a reflection goes into S
        vt[2] *= -1
        s[2] *= -1
    if np.linalg.det(u) < 0:
        u[:, 2] *= -1
        s[2] *= -1
    inner = np.eye(4)
    inner[:3, :3] = vt
    outer = np.eye(4)
    outer[:3, :3] = u @ np.diag(s)
    outer[:3, 3] = mtx[:3, 3]
    return inner, outer


def decompose(mtx: np.ndarray) -> tuple[list[float], list[float], list[float]]:
    """Location, quaternion (w, x, y, z) and scale of a matrix R·S plus translation whose
    R is a proper rotation (as :func:`split_matrix` makes them)."""
    a = mtx[:3, :3]
    scale = np.linalg.norm(a, axis=0)
    r = a / np.where(scale == 0, 1.0, scale)
    if np.linalg.det(r) < 0:  # a reflection: carry it in the scale
        r[:, 2] *= -1
        scale[2] *= -1
    return [float(v) for v in mtx[:3, 3]], rotation_quaternion(r), [float(v) for v in scale]


def rotation_quaternion(r: np.ndarray) -> list[float]:
    """The unit quaternion (w, x, y, z) of a proper rotation matrix, by Shepperd's method:
    divide by the largest of 4w², 4x², 4y², 4z², so that rotations by 180° (w = 0), where the
    signs of x, y and z are only in the off-diagonal sums, come out right."""
    d0, d1, d2 = float(r[0, 0]), float(r[1, 1]), float(r[2, 2])
    tr = d0 + d1 + d2
    if tr >= max(d0, d1, d2):
        q = math.sqrt(max(0.0, 1.0 + tr)) * 2.0  # 4w
        w, x, y, z = (0.25 * q, (r[2, 1] - r[1, 2]) / q, (r[0, 2] - r[2, 0]) / q,
                      (r[1, 0] - r[0, 1]) / q)
    elif d0 >= d1 and d0 >= d2:
        q = math.sqrt(max(0.0, 1.0 + d0 - d1 - d2)) * 2.0  # 4x
        w, x, y, z = ((r[2, 1] - r[1, 2]) / q, 0.25 * q, (r[0, 1] + r[1, 0]) / q,
                      (r[0, 2] + r[2, 0]) / q)
    elif d1 >= d2:
        q = math.sqrt(max(0.0, 1.0 - d0 + d1 - d2)) * 2.0  # 4y
        w, x, y, z = ((r[0, 2] - r[2, 0]) / q, (r[0, 1] + r[1, 0]) / q, 0.25 * q,
                      (r[1, 2] + r[2, 1]) / q)
    else:
        q = math.sqrt(max(0.0, 1.0 - d0 - d1 + d2)) * 2.0  # 4z
        w, x, y, z = ((r[1, 0] - r[0, 1]) / q, (r[0, 2] + r[2, 0]) / q,
                      (r[1, 2] + r[2, 1]) / q, 0.25 * q)
    if w < 0.0:  # one of the two equal quaternions: w ≥ 0
        w, x, y, z = -w, -x, -y, -z
    return [float(w), float(x), float(y), float(z)]
