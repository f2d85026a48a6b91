"""Big arrays as instances: which arrays import as one object that instances the def's mesh
(Blender's Geometry Nodes, :mod:`...blender.instancers`), and the matrix of every copy.

An array qualifies when its copies keep their places relative to each other (no motion in its
increment list, semantics §14: a motion of the whole array moves a parent object), it has at
least ``threshold`` copies, and its def is one static mesh (its own faces and wires: no
instances, lights or meval/mexecute of its own). Each copy keeps its full 4×4 matrix (the
instance list, then the increment k times: semantics §4), so mirrors and shears stay exact;
an array whose copies' matrices are not affine (a perspective ``-M4``) or singular (a copy
flattened to a plane or a line) stays objects.

A copy shows its faces' front as the file says (semantics §2): where a copy's determinant and
its mirror parity disagree Blender needs the def's reversed mesh. All copies share one side
unless the increment's own determinant and mirror parity disagree (``-sx -1``, say); then the
even and the odd copies differ, and each half is an instancer object of its own.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import cast

import numpy as np

from ..engine.scope import Scope
from ..engine.transforms import compose
from ..ufo import model as m

__all__ = ["DEFAULT_THRESHOLD", "copy_groups", "copy_matrices", "instanceable", "regular"]

DEFAULT_THRESHOLD = 1000  # copies; the import option ``array_instances`` (0: never)


def instanceable(inst: m.Instance, scope: Scope, threshold: int) -> bool:
    """Whether the array ``inst`` (whose def's scope is ``scope``, its increment constant)
    imports as instances with this threshold."""
    if threshold <= 0 or cast(int, inst.count) < threshold:  # an array's
        return False
    if scope.is_dynamic or scope.instances or scope.lights:
        return False
    has_geometry = any(g is not None and g.face_count for g in (scope.faces, scope.wires))
    return has_geometry and _affine_and_regular(inst)


def _affine_and_regular(inst: m.Instance) -> bool:
    """Whether the copies' matrices are affine and keep volume: a singular one flattens its
    copy, whose face side is then a matter of rounding that the objects' import and the
    instancer could read differently, so such an array stays objects."""
    base, _ = compose(inst.transforms)
    step, _ = compose(inst.increment)
    affine = np.array([0.0, 0.0, 0.0, 1.0])
    if not (np.array_equal(base[3], affine) and np.array_equal(step[3], affine)):
        return False
    return regular(base) and (inst.count == 1 or regular(step))


def regular(matrix: np.ndarray) -> bool:
    """Whether a matrix's 3×3 part keeps volume: its determinant is not zero up to rounding
    (1e-9 of the largest entry cubed)."""
    a = matrix[:3, :3]
    size = float(np.abs(a).max())
    return size > 0.0 and abs(float(np.linalg.det(a))) > 1e-9 * size ** 3


def copy_matrices(inst: m.Instance) -> np.ndarray:
    """(n, 4, 4): copy k's matrix in its parent's frame (column vectors), the increment to the
    power k after the instance list, each power made from the one before, as the objects'
    import makes them."""
    base, _ = compose(inst.transforms)
    step, _ = compose(inst.increment)
    n = cast(int, inst.count)  # an array's
    out = np.empty((n, 4, 4))
    power = np.eye(4)
    for k in range(n):
        if k:
            power = step @ power
        out[k] = power @ base
    return out


def copy_groups(inst: m.Instance) -> Iterator[np.ndarray]:
    """The copies (their indices k) that share a face side: all of them, or the even and the
    odd ones when the increment's determinant and mirror parity disagree."""
    step, mirrors = compose(inst.increment)
    k = np.arange(cast(int, inst.count))  # an array's
    if (np.linalg.det(step[:3, :3]) < 0.0) != mirrors:
        yield k[0::2]
        if len(k) > 1:
            yield k[1::2]
    else:
        yield k
