"""Flattening: a scene at time T as world-space geometry (what ``bump -p`` writes per frame).

The instance tree is walked from the file: each instance's list (own transformations, then its
motions) is composed into a matrix, each array copy k gets its list and then the increment k
times (semantics §4), mirrors flip face winding (semantics §2), a hidden instance hides its whole
subtree, and a face's colour is its own, else the innermost instance or array colour
(semantics §5). Geometry stays per placed def (:class:`Piece`: a def's arrays plus one matrix),
so nothing is copied until a consumer asks for world coordinates.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from ..errors import LimitError
from ..limits import Limits
from ..ufo import model as m
from .scope import Geometry, Scope
from .states import CameraState, InstanceState, TimedScene, collector_paused
from .transforms import apply, compose


@dataclass(eq=False, slots=True)
class Piece:
    """One placed copy of a def's own geometry."""

    scope: Scope
    matrix: np.ndarray
    flip: bool  # an odd number of mirrors: face winding reversed
    inherited: m.Color | None  # the colour faces without one of their own take
    path: tuple[m.Instance, ...]  # the instances leading here, outermost first
    copies: tuple[int, ...]  # the array copy index at each level (0 for instances)

    def world_coords(self) -> np.ndarray:
        return apply(self.matrix, self.scope.coords)

    def face_color(self, k: int, geo: Geometry | None = None) -> m.Color | None:
        geo = geo or self.scope.faces
        assert geo is not None  # a face k of the scope's faces, or of the geometry given
        name = geo.colors[k]
        if name is None:
            return self.inherited
        return cast(m.Color | None, self.scope.lookup("colors", name))


@dataclass(slots=True)
class PlacedLight:
    light: m.Light
    matrix: np.ndarray
    color: m.Color | None

    @property
    def is_ambient(self) -> bool:
        return len(self.light.values) == 1

    @property
    def intensity(self) -> float:
        return self.light.values[0]

    def direction(self) -> tuple[float, float, float] | None:
        """World direction toward the light (semantics §6), or None for ambient light."""
        if self.is_ambient:
            return None
        d = self.matrix[:3, :3] @ np.array(self.light.values[1:4], dtype=float)
        return (float(d[0]), float(d[1]), float(d[2]))


@dataclass
class Frame:
    T: float
    pieces: list[Piece] = field(default_factory=list)
    lights: list[PlacedLight] = field(default_factory=list)
    camera: CameraState | None = None
    states: dict[m.Instance, InstanceState] = field(default_factory=dict)

    def faces(self, wires: bool = False
              ) -> Iterator[tuple[m.Color | None, list[np.ndarray], Piece]]:
        """Yield (colour, [contour (k, 3) arrays in world coordinates], piece) per visible face
        (or wire), contours in the order that shows the front (mirrors reversed)."""
        for piece in self.pieces:
            geo = piece.scope.wires if wires else piece.scope.faces
            if geo is None or geo.face_count == 0:
                continue
            world = piece.world_coords()
            for k in range(geo.face_count):
                contours = [world[c[::-1] if piece.flip else c] for c in geo.contours(k)]
                yield piece.face_color(k, geo), contours, piece

    def face_count(self) -> int:
        return sum(p.scope.faces.face_count for p in self.pieces if p.scope.faces)

    def colors(self) -> list[m.Color]:
        """Every colour a visible face or light uses, each once, in first-use order."""
        seen: dict[int, m.Color] = {}
        for piece in self.pieces:
            for geo in (piece.scope.faces, piece.scope.wires):
                if geo is None:
                    continue
                for name in dict.fromkeys(geo.colors):  # each name once, in first-use order
                    c = piece.inherited if name is None else piece.scope.lookup("colors", name)
                    if c is not None:
                        seen.setdefault(id(c), c)
        for pl in self.lights:
            if pl.color is not None:
                seen.setdefault(id(pl.color), pl.color)
        return list(seen.values())


def flatten(anim: TimedScene, T: float, definition: m.Definition | None = None) -> Frame:
    """The scene at T; or, with ``definition``, only that def's contents in its own frame (what
    one instance of a meval/mexecute def shows: the Blender layer rebuilds its mesh from it)."""
    limits = anim.limits
    frame = Frame(T, camera=anim.camera_state(T))
    states = frame.states
    counts = {"copies": 0, "faces": 0}

    def state_of(inst: m.Instance) -> InstanceState:
        st = states.get(inst)
        if st is None:
            st = states[inst] = anim.instance_state(inst, T)
        return st

    def walk(sc: Scope, mtx: np.ndarray, flip: bool, color: m.Color | None,
             path: tuple[m.Instance, ...], copies: tuple[int, ...]) -> None:
        if len(path) > limits.max_nesting:
            raise LimitError(f"instances nested more than {limits.max_nesting} deep "
                             "(max_nesting)", *path[-1].source.where(path[-1].offset))
        n = (sc.faces.face_count if sc.faces else 0) + (sc.wires.face_count if sc.wires else 0)
        if n:
            counts["faces"] += n
            if counts["faces"] > limits.max_faces:
                where = path[-1].source.where(path[-1].offset) if path else ()
                raise LimitError(f"the flattened frame has over {limits.max_faces} faces "
                                 "(max_faces)", *where)
            _check_finite(sc, mtx, path)
            frame.pieces.append(Piece(sc, mtx, flip, color, path, copies))
        elif sc.lights and path and not np.isfinite(mtx).all():
            raise path[-1].error(_NOT_FINITE)
        for light in sc.lights:
            lc = sc.lookup("colors", light.color) if light.color else None
            frame.lights.append(PlacedLight(light, mtx, lc))
        for inst in sc.instances:
            st = state_of(inst)
            if not st.visible:
                continue
            d = sc.lookup("defs", inst.def_name)
            child = anim.scope_at(anim.def_scope(d), d, T)
            inner_color = sc.lookup("colors", inst.color) if inst.color else color
            base, base_flip = compose(st.transforms)  # the flips as mirror_parity counts them
            if not inst.is_array:
                _count(counts, 1, limits, inst)
                walk(child, mtx @ base, flip ^ base_flip, inner_color, (*path, inst),
                     (*copies, 0))
                continue
            count = cast(int, inst.count)  # an array's
            _count(counts, count, limits, inst)
            step, step_flip = compose(st.increment)
            if count >= _MANY_COPIES and _is_leaf(child) and len(path) < limits.max_nesting:
                _place_copies(frame, counts, limits, child, _copy_matrices(mtx, base, step, count),
                              (flip ^ base_flip, step_flip), inner_color, (*path, inst), copies)
                continue
            acc = base
            for k in range(count):
                walk(child, mtx @ acc, flip ^ base_flip ^ (step_flip and k % 2 == 1),
                     inner_color, (*path, inst), (*copies, k))
                acc = step @ acc

    with collector_paused():
        if definition is None:
            anim.realize_all(T)
            root = anim.scope_at(anim.root, None, T)
        else:
            root = anim.scope_at(anim.def_scope(definition), definition, T)
        with np.errstate(all="ignore"):  # an overflow is reported where it shows (_check_finite)
            walk(root, np.eye(4), False, None, (), ())
    return frame


_MANY_COPIES = 16  # below this, one walk per copy is as quick as the checks made on all at once


def _is_leaf(sc: Scope) -> bool:
    """A def placing nothing but its own geometry (no instances, no lights)."""
    return not sc.instances and not sc.lights


def _copy_matrices(mtx: np.ndarray, base: np.ndarray, step: np.ndarray, count: int) -> np.ndarray:
    """The world matrix of each copy of an array, ``mtx @ step^k @ base``, made product by
    product in the order the walk makes them (so the same bits)."""
    out = np.empty((count, 4, 4))
    acc = base
    for k in range(count):
        np.matmul(mtx, acc, out=out[k])
        acc = step @ acc
    return out


def _place_copies(frame: Frame, counts: dict[str, int], limits: Limits, sc: Scope,
                  mats: np.ndarray, flips: tuple[bool, bool], color: m.Color | None,
                  path: tuple[m.Instance, ...], copies: tuple[int, ...]) -> None:
    """The pieces of an array's copies of a leaf def, as the walk would place them one by one
    (the same checks, the first failing copy's error), with the checks made on all at once."""
    n = (sc.faces.face_count if sc.faces else 0) + (sc.wires.face_count if sc.wires else 0)
    if not n or not len(mats):
        return
    inst = path[-1]
    fits = min(len(mats), max(limits.max_faces - counts["faces"], 0) // n)  # copies in limit
    bad = _first_not_finite(sc, mats[:fits])  # (a copy before the first past the limit)
    if fits < len(mats) and bad is None:
        raise LimitError(f"the flattened frame has over {limits.max_faces} faces "
                         "(max_faces)", *inst.source.where(inst.offset))
    if bad is not None:
        raise inst.error(_NOT_FINITE)
    counts["faces"] += n * len(mats)
    flip, step_flip = flips
    odd = flip ^ step_flip
    frame.pieces.extend(Piece(sc, mats[k], odd if k % 2 else flip, color, path, (*copies, k))
                        for k in range(len(mats)))


def _first_not_finite(sc: Scope, mats: np.ndarray) -> int | None:
    """The first of ``mats`` :func:`_check_finite` would refuse for ``sc``, or None."""
    finite = np.isfinite(mats).all(axis=(1, 2))
    perspective = (mats[:, 3, :3] != 0).any(axis=1) | (mats[:, 3, 3] != 1.0)
    with np.errstate(all="ignore"):
        bound = np.abs(mats[:, :3]).sum(axis=(1, 2)) * (_reach(sc) + 1.0)
    suspect = np.flatnonzero(~finite | perspective | ~(bound < 1e300))
    for k in suspect.tolist():
        if not finite[k]:
            return k
        with np.errstate(all="ignore"):
            world = apply(mats[k], sc.coords)
        if not np.isfinite(world).all():
            return k
    return None


def mirror_parity(state_of: Callable[[m.Instance], InstanceState],
                  path: tuple[m.Instance, ...], copies: tuple[int, ...]) -> bool:
    """Whether UG reverses the faces placed along ``path`` (copy ``copies[k]`` of each array):
    an odd number of ``-m*`` (semantics §2), counted as :func:`flatten`'s walk counts them."""
    flip = False
    for inst, k in zip(path, copies, strict=False):
        st = state_of(inst)
        flip ^= compose(st.transforms)[1]
        if inst.is_array and k % 2 == 1:
            flip ^= compose(st.increment)[1]
    return flip


_NOT_FINITE = ("the transformations here make a vertex that is not finite (inf or NaN): a "
               "scale that overflows, or a perspective -M4 whose w is 0 at a vertex")


def _check_finite(sc: Scope, mtx: np.ndarray, path: tuple[m.Instance, ...]) -> None:
    """Non-finite geometry is an error, at the innermost instance placing it: a matrix that
    overflowed (a scale in a long repetition), or a perspective divide by a zero w. World
    coordinates are only worked out when a bound on them says they might not be finite."""
    if not path:
        return  # the file's own geometry: its numbers were checked when it was parsed
    if not np.isfinite(mtx).all():
        raise path[-1].error(_NOT_FINITE)
    perspective = mtx[3, 0] or mtx[3, 1] or mtx[3, 2] or mtx[3, 3] != 1.0
    if not perspective and np.abs(mtx[:3]).sum() * (_reach(sc) + 1.0) < 1e300:
        return
    with np.errstate(all="ignore"):
        world = apply(mtx, sc.coords)
    if not np.isfinite(world).all():
        raise path[-1].error(_NOT_FINITE)


def _reach(sc: Scope) -> float:
    """The largest absolute coordinate of a scope's vertices (kept on the scope)."""
    r = sc.__dict__.get("_reach")
    if r is None:
        r = sc.__dict__["_reach"] = float(np.abs(sc.coords).max()) if sc.coords.size else 0.0
    return r


def _count(counts: dict[str, int], n: int, limits: Limits, inst: m.Instance) -> None:
    counts["copies"] += n
    if counts["copies"] > limits.max_copies:
        raise LimitError(f"the flattened frame has over {limits.max_copies} instance and array "
                         "copies (max_copies)", *inst.source.where(inst.offset))
