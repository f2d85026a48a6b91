"""Polyhedra for the UNIGRAFIX filters (``ugtrunc``, ``ugstar``, ``mkrobot``): pure functions.

A :class:`Polyhedron` is read from UFO text (the top-level ``v`` and ``f`` statements, includes
followed, through the core parser), changed by :func:`truncate` or :func:`stellate`, and written
back by :func:`write_ufo`. Every function returns a new value and never changes its argument.

Conventions (those of the shape library, ``bump_blender/core/ufo/shapes``):

* faces are lists of vertex indices, counter-clockwise seen from outside; :func:`read_ufo`
  checks that the solid is closed and manifold, and turns faces round where needed so that
  they are (each connected piece is oriented consistently and then so that it encloses a positive
  volume);
* a face's colour is the colour name written after it (``None``: inherit the instance's); the
  input's top-level colour statements (``c``, ``c_rgb``) are kept verbatim and written out again
  so that those names still mean something downstream;
* written vertices are named ``p0``, ``p1``, … (always valid UG names, never clashing with each
  other, however many filters a pipeline chains); face names are not kept.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.engine.frame_writer import color_stmt, exact
from ..core.engine.scope import declare
from ..core.ufo import model as m
from ..core.ufo.parser import parse_text

Face = tuple[int, ...]

# A vertex figure (the cap ugtrunc puts where a vertex was) whose points stray further than this
# (relative to its size) from one plane is not a face but a fan of triangles (see truncate).
CAP_PLANARITY = 1e-7


class PolyhedronError(ValueError):
    """The input is not a polyhedron the filters can work on (the message says why)."""


@dataclass(frozen=True, slots=True, eq=False)
class Polyhedron:
    """Vertices (``(n, 3)`` floats), faces (index tuples, CCW from outside), one colour name
    or ``None`` per face, and the colour statements (UFO text, one per line) to carry along."""

    vertices: np.ndarray
    faces: tuple[Face, ...]
    colors: tuple[str | None, ...]
    color_defs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len(self.colors) != len(self.faces):
            raise ValueError("one colour (or None) per face")

    @property
    def edges(self) -> set[tuple[int, int]]:
        """Undirected edges as ``(low, high)`` index pairs."""
        return {(min(a, b), max(a, b)) for f in self.faces for a, b in _sides(f)}

    @property
    def euler_characteristic(self) -> int:
        """V − E + F (2 for each closed piece of genus 0)."""
        return len(self.vertices) - len(self.edges) + len(self.faces)


# --- reading ------------------------------------------------------------------------------------
def read_ufo(text: str, filename: str = "<stdin>", base_dir: str | None = None) -> Polyhedron:
    """The polyhedron of a UFO text's top-level ``v`` and ``f`` statements (includes followed).

    Definitions, instances, wires, lights and bump statements are ignored; top-level colour
    statements are kept. Vertices no face uses are dropped, vertices at exactly the same place are
    merged, and faces are turned round where needed to face outward. Raises
    :class:`bump_blender.core.errors.UfoError` for text that does not parse and
    :class:`PolyhedronError` for a surface that is not a closed manifold polyhedron (or has faces
    with holes). Includes are looked for from ``base_dir`` (default: the current folder).
    """
    scene = parse_text(text, filename, base_dir=base_dir)
    sc = declare(scene.block, None)  # vertex table (and its duplicate-name check)
    faces: list[list[int]] = []
    colors: list[str | None] = []
    for ch in scene.block.walk(m.FaceChunk):
        if ch.kind != "f":
            continue  # wires
        for k, color in enumerate(ch.colors):
            contours = ch.contour_names(k)
            if len(contours) > 1:
                raise ch.source.error("faces with holes are not supported", ch.offset_of(k))
            ring = []
            for name in contours[0]:
                i = sc.vertex_index.get(name)
                if i is None:
                    raise ch.source.error(f"unknown vertex '{name}'", ch.offset_of(k))
                ring.append(i)
            faces.append(ring)
            colors.append(color)  # kept as written: it may be defined by the scene downstream
    if not faces:
        raise PolyhedronError("no faces at the top level of the input (faces inside defs are "
                              "not read)")
    color_defs = tuple(color_stmt(st) for st in scene.block.walk(m.Color))
    return from_faces(np.asarray(sc.coords, dtype=float), faces, colors, color_defs,
                      names=sc.vertex_names)


def from_faces(
    vertices: np.ndarray,
    faces: Sequence[Sequence[int]],
    colors: Sequence[str | None] | None = None,
    color_defs: Sequence[str] = (),
    *,
    names: Sequence[str] | None = None,
) -> Polyhedron:
    """A checked polyhedron from raw arrays: as :func:`read_ufo` says (merging, dropping unused
    vertices, orienting outward), or :class:`PolyhedronError`. ``names`` (one per vertex) are
    only for the messages."""
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    if not np.isfinite(vertices).all():
        raise PolyhedronError("a vertex has a coordinate that is not a finite number")
    colors = list(colors) if colors is not None else [None] * len(faces)
    # merge vertices at exactly the same place, then drop repeated corners
    key = vertices + 0.0  # -0.0 becomes 0.0, so both spellings of zero merge
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    canon = first[inverse]
    cleaned: list[list[int]] = []
    for k, f in enumerate(faces):
        ring = _drop_repeats([int(canon[i]) for i in f])
        if len(ring) < 3:
            raise PolyhedronError(f"face {k + 1} has fewer than 3 distinct corners")
        cleaned.append(ring)
    used = sorted({i for f in cleaned for i in f})
    renumber = {old: new for new, old in enumerate(used)}
    out_faces = [tuple(renumber[i] for i in f) for f in cleaned]

    def label(i: int) -> str:
        return f"vertex '{names[used[i]]}'" if names is not None else f"vertex {used[i] + 1}"

    oriented = _orient(vertices[used], out_faces, label)
    p = Polyhedron(vertices[used].copy(), tuple(oriented), tuple(colors), tuple(color_defs))
    vertex_fans(p, label)  # checks that every vertex is manifold
    return p


def _drop_repeats(ring: list[int]) -> list[int]:
    """The ring without corners equal to the one before them (cyclically)."""
    return [v for i, v in enumerate(ring) if v != ring[i - 1]] if len(ring) > 1 else ring


def _sides(f: Sequence[int]) -> Iterable[tuple[int, int]]:
    return zip(f, (*f[1:], f[0]), strict=True)


def _orient(vertices: np.ndarray, faces: list[Face], label: Callable[[int], str]) -> list[Face]:
    """Faces turned round where needed: consistent across every edge, then outward."""
    by_edge: dict[tuple[int, int], list[int]] = {}
    for k, f in enumerate(faces):
        for a, b in _sides(f):
            by_edge.setdefault((min(a, b), max(a, b)), []).append(k)
    for (a, b), ks in by_edge.items():
        if len(ks) != 2 or ks[0] == ks[1]:
            what = ("only one face" if len(ks) == 1 else "one face twice" if ks[0] == ks[1]
                    else f"{len(ks)} faces")
            raise PolyhedronError(f"not a closed manifold polyhedron: the edge from {label(a)} "
                                  f"to {label(b)} belongs to {what} (it needs exactly 2)")
    flip = [False] * len(faces)
    seen = [False] * len(faces)
    out = list(faces)
    for start in range(len(faces)):
        if seen[start]:
            continue
        seen[start] = True
        piece, stack = [start], [start]
        while stack:  # flood the connected piece, keeping neighbours consistent with each other
            k = stack.pop()
            f = faces[k][::-1] if flip[k] else faces[k]
            for a, b in _sides(f):
                other = next(j for j in by_edge[(min(a, b), max(a, b))] if j != k)
                g = faces[other]
                same_way = any(x == a and y == b for x, y in _sides(g))
                want_flip = same_way  # the neighbour must run this edge b→a
                if not seen[other]:
                    seen[other] = True
                    flip[other] = want_flip
                    piece.append(other)
                    stack.append(other)
                elif flip[other] != want_flip:
                    raise PolyhedronError("the surface cannot be oriented (it is one-sided, like "
                                          "a Möbius strip)")
        for k in piece:
            if flip[k]:
                out[k] = faces[k][::-1]
        if _signed_volume(vertices, [out[k] for k in piece]) < 0:
            for k in piece:
                out[k] = out[k][::-1]
    return out


def _signed_volume(vertices: np.ndarray, faces: Iterable[Face]) -> float:
    total = 0.0
    for f in faces:
        p = vertices[list(f)]
        total += float(np.einsum("ij,ij->i", np.broadcast_to(p[0], p[1:-1].shape),
                                 np.cross(p[1:-1], p[2:])).sum())
    return total / 6.0


def vertex_fans(p: Polyhedron, label: Callable[[int], str] | None = None) -> list[list[int]]:
    """For each vertex, its neighbours in order round it, clockwise seen from outside (the order
    in which the cap that replaces the vertex runs counter-clockwise, see :func:`truncate`).

    Raises :class:`PolyhedronError` if the faces round a vertex do not make one fan (two solids
    touching at a point)."""
    back: list[dict[int, int]] = [{} for _ in range(len(p.vertices))]  # next corner → previous
    corners = [0] * len(p.vertices)
    for f in p.faces:
        n = len(f)
        for i, v in enumerate(f):
            back[v][f[(i + 1) % n]] = f[i - 1]
            corners[v] += 1
    fans = []
    for v, links in enumerate(back):
        ring: list[int] = []
        if links:
            start = next(iter(links))
            ring.append(start)
            w = links.get(start)
            while w is not None and w != start and len(ring) <= corners[v]:
                ring.append(w)
                w = links.get(w)
        if not ring or len(ring) != corners[v]:
            what = label(v) if label else f"vertex {v + 1}"
            raise PolyhedronError(f"not a manifold polyhedron: the faces round {what} do not "
                                  "make a single fan")
        fans.append(ring)
    return fans


# --- geometry -------------------------------------------------------------------------------
def newell_normal(points: np.ndarray) -> np.ndarray:
    """Newell's normal of a polygon (not normalised; its length is twice the area)."""
    points = np.asarray(points, dtype=float)
    nxt = np.roll(points, -1, axis=0)
    normal: np.ndarray = np.cross(points, nxt).sum(axis=0)
    return normal


def face_centroid(points: np.ndarray) -> np.ndarray:
    """The area centroid of a planar polygon (the corners' mean if it has no area)."""
    points = np.asarray(points, dtype=float)
    mean: np.ndarray = points.mean(axis=0)
    normal = newell_normal(points)
    nxt = np.roll(points, -1, axis=0)
    areas = np.cross(points - mean, nxt - mean) @ normal  # signed, times 2|n|
    total = float(areas.sum())
    if abs(total) <= 1e-300:
        return mean
    centroid: np.ndarray = ((mean + points + nxt) / 3.0 * areas[:, None]).sum(axis=0) / total
    return centroid


def planarity(points: np.ndarray) -> float:
    """The largest distance of a polygon's corners from the plane through their mean with the
    polygon's Newell normal (0 for a flat polygon)."""
    points = np.asarray(points, dtype=float)
    n = newell_normal(points)
    size = float(np.linalg.norm(n))
    if size == 0.0:
        return math.inf
    return float(np.abs((points - points.mean(axis=0)) @ (n / size)).max())


# --- the filters ---------------------------------------------------------------------------
def truncate(p: Polyhedron, amount: float) -> Polyhedron:
    """Cut off every vertex by the plane through the points ``amount / 2`` of the way along each
    of its edges: the report's scale (semantics §20), 0 ≤ amount ≤ 1 (ValueError otherwise).

    0 gives the solid back unchanged. At 1 every edge is cut at its midpoint, and the points from
    its two ends are merged into one vertex (a cube gives the cuboctahedron). Each face keeps its
    colour; the cap that replaces a vertex takes the colour of the faces round it if they all
    have the same one, and none otherwise. Where a vertex's points are not on one plane (a vertex
    whose edges differ in length or angle, e.g. a cube corner after ``ugstar``), its cap is a fan
    of triangles round the points' mean instead of a single (non-planar) face.
    """
    if not 0.0 <= amount <= 1.0:  # also catches NaN
        raise ValueError(f"truncation must be between 0 and 1, not {amount}")
    if amount == 0.0:
        return p
    merged = amount == 1.0
    fraction = 0.5 if merged else amount / 2.0  # how far along each edge the cut goes
    points: list[np.ndarray] = []
    index: dict[tuple[int, int], int] = {}
    verts = p.vertices

    def cut(v: int, w: int) -> int:
        key = (min(v, w), max(v, w)) if merged else (v, w)
        k = index.get(key)
        if k is None:
            k = index[key] = len(points)
            points.append(verts[v] + fraction * (verts[w] - verts[v]))
        return k

    faces: list[Face] = []
    colors: list[str | None] = []
    around: list[set[str | None]] = [set() for _ in range(len(verts))]
    for f, color in zip(p.faces, p.colors, strict=True):
        n = len(f)
        ring: list[int] = []
        for i, v in enumerate(f):
            ring += [cut(v, f[i - 1]), cut(v, f[(i + 1) % n])]
            around[v].add(color)
        faces.append(tuple(_drop_repeats(ring)))
        colors.append(color)
    for v, fan in enumerate(vertex_fans(p)):
        cap = [cut(v, w) for w in fan]
        color = next(iter(around[v])) if len(around[v]) == 1 else None
        cap_points = np.array([points[k] for k in cap])
        size = float(np.ptp(cap_points, axis=0).max())
        if planarity(cap_points) <= CAP_PLANARITY * size:
            faces.append(tuple(cap))
            colors.append(color)
            continue
        centre = len(points)
        points.append(cap_points.mean(axis=0))
        for a, b in _sides(cap):
            faces.append((a, b, centre))
            colors.append(color)
    return Polyhedron(np.array(points), tuple(faces), tuple(colors), p.color_defs)


def stellate(p: Polyhedron, height: float) -> Polyhedron:
    """Raise on every face a pyramid whose apex is ``height`` from the face's centroid along its
    outward unit normal; each triangle keeps its face's colour.

    0 gives the solid back unchanged (not flat pyramids). A negative height dents every face
    inward instead (deeper than the solid's inner radius it passes through itself).
    """
    if not math.isfinite(height):
        raise ValueError(f"pyramid height must be a finite number, not {height}")
    if height == 0.0:
        return p
    apexes = []
    faces: list[Face] = []
    colors: list[str | None] = []
    n0 = len(p.vertices)
    for k, (f, color) in enumerate(zip(p.faces, p.colors, strict=True)):
        pts = p.vertices[list(f)]
        normal = newell_normal(pts)
        length = float(np.linalg.norm(normal))
        if length == 0.0:
            raise PolyhedronError(f"face {k + 1} has no area, so no normal to raise a pyramid on")
        apexes.append(face_centroid(pts) + height * normal / length)
        for a, b in _sides(f):
            faces.append((a, b, n0 + k))
            colors.append(color)
    vertices = np.concatenate([p.vertices, np.array(apexes)])
    return Polyhedron(vertices, tuple(faces), tuple(colors), p.color_defs)


def write_ufo(p: Polyhedron, header: str | None = None, *, prefix: str = "p") -> str:
    """UFO text: an optional ``{ header }`` comment, the colour statements, one ``v`` per vertex
    (named ``prefix0``, ``prefix1``, …; numbers that read back exactly) and one ``f`` per face."""
    if not prefix or not (prefix[0].isalpha() or prefix[0] == "_") or \
            not all(ch.isalnum() or ch == "_" for ch in prefix):
        raise ValueError(f"vertex name prefix must be a UG name (letters, digits, _): {prefix!r}")
    out: list[str] = []
    if header:
        out.append("{ " + header.replace("{", "(").replace("}", ")") + " }\n")
    out += [d + "\n" for d in p.color_defs]
    out += [f"v {prefix}{k} {exact(x)} {exact(y)} {exact(z)};\n"
            for k, (x, y, z) in enumerate(p.vertices.tolist())]
    for f, color in zip(p.faces, p.colors, strict=True):
        names = " ".join(f"{prefix}{i}" for i in f)
        out.append(f"f ({names}){' ' + color if color else ''};\n")
    return "".join(out)
