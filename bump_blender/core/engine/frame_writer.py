"""Writing UFO text: a parsed Block as it was (round trip), a flattened frame (``bump -p``), and
a frame kept unflattened (``bump -d``)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import cast

import numpy as np

from ..ufo import model as m
from . import geometry_text, piece_stacks
from .flatten import Frame, Piece
from .scope import Geometry, Scope
from .states import CameraState, TimedScene


def num(x: float) -> str:
    """A number as UFO text: integers without a point, others to 9 significant digits
    (float32 precision and then some; flattened frames are for renderers)."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return f"{x:.9g}"


def exact(x: float) -> str:
    """A number that reads back to the same double (round trips)."""
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def tforms(ts: Iterable[m.Transform], fmt: Callable[[float], str] = exact) -> str:
    return " ".join(" ".join([t.op, *(fmt(a) for a in t.args)]) for t in ts)


def color_stmt(c: m.Color, fmt: Callable[[float], str] = exact) -> str:
    word = "c_rgb" if c.rgb else "c"
    name = f" {c.name}" if c.name else ""
    return f"{word}{name} {' '.join(fmt(v) for v in c.values)};"


# --- round trip ---------------------------------------------------------------------------------
def write_block(block: m.Block, indent: str = "") -> str:
    """A Block as UFO text that parses back to the same model."""
    out: list[str] = []
    for st in block.statements:
        out.append(_statement(st, indent))
    return "".join(out)


def _statement(st: m.Statement, ind: str) -> str:
    if isinstance(st, m.VertexChunk):
        return "".join(f"{ind}v {n} {exact(x)} {exact(y)} {exact(z)};\n"
                       for n, (x, y, z) in zip(st.names, st.coords.tolist(), strict=True))
    if isinstance(st, m.FaceChunk):
        lines = []
        for k, (name, color) in enumerate(zip(st.names, st.colors, strict=True)):
            conts = " ".join(f"({' '.join(c)})" for c in st.contour_names(k))
            head = f"{st.kind} {name} " if name else f"{st.kind} "
            lines.append(f"{ind}{head}{conts}{' ' + color if color else ''};\n")
        return "".join(lines)
    if isinstance(st, m.Color):
        return f"{ind}{color_stmt(st)}\n"
    if isinstance(st, m.Light):
        name = f" {st.name}" if st.name else ""
        color = f" {st.color}" if st.color else ""
        return f"{ind}l{name} {' '.join(exact(v) for v in st.values)}{color};\n"
    if isinstance(st, m.Instance):
        return f"{ind}{_instance(st, st.transforms, st.increment)}\n"
    if isinstance(st, m.Definition):
        return f"{ind}def {st.name};\n{write_block(st.block, ind + '  ')}{ind}end;\n"
    if isinstance(st, m.Camera):
        return f"{ind}{_camera(st.name, st.options)}\n"
    if isinstance(st, m.Escape):
        return f"{ind}{st.text}\n"
    if isinstance(st, m.Execute):
        # a name read bare may hold a '"' (never white space): it can only be written bare
        path = st.path if '"' in st.path else f'"{st.path}"'
        return f"{ind}execute {path};\n"
    if isinstance(st, m.Template):
        return f"{ind}({st.kind}{st.text})\n"
    if isinstance(st, m.MotionDef):
        head = f"(mdef {st.name} {exact(st.start)} {exact(st.duration)}"
        return f"{ind}{head}{_components(st.components, ind)})\n"
    if isinstance(st, m.Move):
        window = ("" if st.start is None  # a window has both numbers or neither
                  else f" {exact(st.start)} {exact(cast(float, st.duration))}")
        return f"{ind}(move {st.target}{window}{_components(st.components, ind)})\n"
    if isinstance(st, m.MApply):
        return f"{ind}(mapply {st.target}{_components(st.components, ind)})\n"
    raise TypeError(f"cannot write {type(st).__name__}")  # pragma: no cover


def _instance(st: m.Instance, transforms: Iterable[m.Transform],
              increment: Iterable[m.Transform], fmt: Callable[[float], str] = exact) -> str:
    word = "a" if st.is_array else "i"
    name = f" {st.name}" if st.name else ""
    color = f" {st.color}" if st.color else ""
    inner = tforms(transforms, fmt)
    text = f"{word}{name} ({st.def_name}{color}{' ' + inner if inner else ''})"
    if st.is_array:
        inc = tforms(increment, fmt)
        text += f" {st.count}{' ' + inc if inc else ''}"
    return text + ";"


def _camera(name: str | None, options: Iterable[m.Transform],
            fmt: Callable[[float], str] = exact) -> str:
    opts = tforms(options, fmt)
    return f"cam{' ' + name if name else ''}{' ' + opts if opts else ''};"


def _components(comps: Sequence[m.Component], ind: str) -> str:
    out = []
    for c in comps:
        if isinstance(c, m.TransformComponent):
            keys = " ".join(f"({' '.join(exact(v) for v in (k.time, *k.params))})" for k in c.keys)
            out.append(f"\n{ind}  ({c.style} {c.op} {keys})")
        else:
            reps = f" {c.repetitions}" if c.repetitions is not None else ""
            out.append(f"\n{ind}  ({c.name} {exact(c.start)} {exact(c.duration)}{reps})")
    return "".join(out)


# --- flattened frames (bump -p) -------------------------------------------------------------------
def write_frame(frame: Frame, header: str | None = None) -> str:
    """Every visible face and wire in world coordinates, keeping its colour name, after the
    colour, light and camera statements it needs (semantics §18)."""
    out: list[str] = []
    if header:
        out.append(f"{{ {header} }}\n")
    for used_color in frame.colors():
        out.append(color_stmt(used_color, num) + "\n")
    for pl in frame.lights:
        values = (pl.intensity,) if pl.is_ambient else (
            pl.intensity, *cast(tuple[float, ...], pl.direction()), *pl.light.values[4:])
        name = f" {pl.light.name}" if pl.light.name else ""
        color = f" {pl.color.name}" if pl.color is not None and pl.color.name else ""
        out.append(f"l{name} {' '.join(num(v) for v in values)}{color};\n")
    if frame.camera is not None:
        out.append(_camera(frame.camera.name, camera_options(frame.camera), num) + "\n")
    serial = 0
    pieces = frame.pieces
    for start, stop in piece_stacks.stacks(pieces) if _FAST_WRITER else _one_by_one(pieces):
        got = (piece_stacks.stack_text(pieces[start:stop], serial, _face_tails, num)
               if stop - start > 1 else None)
        if got is not None:  # many copies of one def at once
            out.append(got[0])
            serial += got[1]
            continue
        for piece in pieces[start:stop]:
            serial = _piece_text(piece, serial, out)
    return "".join(out)


def _one_by_one(pieces: Sequence[Piece]) -> Iterator[tuple[int, int]]:
    return ((k, k + 1) for k in range(len(pieces)))


def _piece_text(piece: Piece, serial: int, out: list[str]) -> int:
    """Append one piece's faces and wires with the vertices they use; return the next name."""
    world: np.ndarray | None = None
    for geo, word in ((piece.scope.faces, "f"), (piece.scope.wires, "w")):
        if geo is None or geo.face_count == 0:
            continue
        seen = np.zeros(len(piece.scope.coords), dtype=bool)
        seen[geo.loops] = True
        used = np.flatnonzero(seen)  # (np.unique, without its sort)
        text = (_geometry_text(piece, geo, word, serial, used, seen)
                if _FAST_WRITER else None)
        if text is None:  # (or something the vectorised writer does not do)
            world = piece.world_coords() if world is None else world
            text = _geometry_text_slowly(piece, geo, word, world, serial, used)
        out.append(text)
        serial += len(used)
    return serial


_FAST_WRITER = True  # (the tests compare the two)


def _geometry_text_slowly(piece: Piece, geo: Geometry, word: str, world: np.ndarray, serial: int,
                          used: np.ndarray) -> str:
    """A piece's faces (or wires) and the vertices they use (``used``, in their order), one
    statement at a time."""
    out: list[str] = []
    names = {int(i): f"V{serial + j}" for j, i in enumerate(used.tolist())}
    out.extend(f"v {names[i]} {num(x)} {num(y)} {num(z)};\n"
               for i, (x, y, z) in zip(used.tolist(), world[used].tolist(), strict=True))
    for k in range(geo.face_count):
        conts = []
        for c in geo.contours(k):
            ids = c[::-1] if piece.flip else c
            conts.append("(" + " ".join(names[int(i)] for i in ids) + ")")
        col = piece.face_color(k, geo)
        cname = f" {col.name}" if col is not None and col.name else ""
        out.append(f"{word} {' '.join(conts)}{cname};\n")
    return "".join(out)


def _geometry_text(piece: Piece, geo: Geometry, word: str, serial: int, used: np.ndarray,
                   seen: np.ndarray) -> str | None:
    """The same text in whole-array passes (:mod:`geometry_text`); None for what it does not
    do (a face without contours or a contour without corners, a coordinate not finite, names
    past nine digits, a colour name not Latin-1 or with a NUL)."""
    cs, fs = geo.contour_start, geo.face_start
    if (not len(cs) > 1 or not np.diff(cs).all() or not np.diff(fs).all()
            or serial + len(used) > geometry_text.MAX_NAMES):
        return None
    xyz = _world_of_used(piece, used)
    tails = _face_tails(piece, geo)
    if tails is None or not np.isfinite(xyz).all():
        return None
    jloops = (np.cumsum(seen) - 1)[geo.loops]  # each corner's vertex among the used ones
    if piece.flip:  # each contour's corners the other way round
        cs_of = np.repeat(np.arange(len(cs) - 1), np.diff(cs))
        jloops = jloops[cs[cs_of] + cs[cs_of + 1] - 1 - np.arange(len(jloops))]
    names = geometry_text.Names(serial, len(used))
    text = (geometry_text.vertex_lines(xyz, names, num)
            + geometry_text.face_lines(word, cs, fs, jloops, names, *tails))
    return text.decode("latin-1")


def _world_of_used(piece: Piece, used: np.ndarray) -> np.ndarray:
    """``piece.world_coords()[used]`` (but for the sign of zeros, which :func:`num` writes
    alike), without the matrix product where the matrix only scales and moves: each coordinate
    of the product is then one product plus two products with an exact zero (each ±0, exact),
    so whatever the order of the sum it is that one product; the move is added after it, as
    :func:`transforms.apply` adds it."""
    mtx = piece.matrix
    linear = mtx[:3, :3]
    scale = np.diag(linear)
    if (mtx[3] == (0.0, 0.0, 0.0, 1.0)).all() and not (linear - np.diag(scale)).any():
        with np.errstate(over="ignore", invalid="ignore"):  # (not finite: the slow writer)
            moved: np.ndarray = piece.scope.coords[used] * scale + mtx[:3, 3]
        return moved
    world: np.ndarray = piece.world_coords()[used]
    return world


def _face_tails(piece: Piece, geo: Geometry) -> tuple[list[bytes], np.ndarray] | None:
    """Each face's tail (`` red;\n`` or ``;\n``): the distinct ones and which each face has."""
    index = _FirstUse()
    of_face = _ids_in_first_use_order(index, geo.colors)
    tails = []
    for name in index:
        col = piece.inherited if name is None else piece.scope.lookup("colors", name)
        text = f" {col.name};\n" if col is not None and col.name else ";\n"
        try:
            tails.append(text.encode("latin-1"))
        except UnicodeEncodeError:
            return None
        if b"\0" in tails[-1]:  # (the compaction deletes NULs)
            return None
    return tails, of_face


class _FirstUse(dict[str | None, int]):
    """Numbers for names, each new one the next: in the order of first use."""

    def __missing__(self, name: str | None) -> int:
        self[name] = k = len(self)
        return k


def _ids_in_first_use_order(index: _FirstUse, names: list[str | None]) -> np.ndarray:
    try:  # one byte a name, while there are at most 256 of them
        return np.frombuffer(bytes(map(index.__getitem__, names)), dtype=np.uint8)
    except ValueError:  # (bytes must be in range(0, 256))
        index.clear()
        return np.fromiter(map(index.__getitem__, names), dtype=np.int64, count=len(names))


def camera_options(cs: CameraState) -> list[m.Transform]:
    opts: list[m.Transform] = []
    for flag, value in (("-ep", cs.eye), ("-vc", cs.center), ("-ud", cs.up),
                        ("-va", cs.view_angle)):
        if value is not None:
            opts.append(m.Transform(flag, tuple(value)))
    opts.extend(m.Transform(f, v) for f, v in cs.options.items())
    return opts


# --- unflattened frames (bump -d) -----------------------------------------------------------------
def write_unflattened(anim: TimedScene, frame: Frame) -> str:
    """The frame as bump's -d wrote it: defs and instances kept, each moving instance's list
    extended by its motions, hidden instances and bump statements left out, meval and
    mexecute defs replaced by what they gave at this time. What the motions computed is
    written as flattened frames write numbers (:func:`num`, ``%.9g``)."""
    states = frame.states

    def block_text(sc: Scope, ind: str) -> str:
        out: list[str] = []
        for st in sc.block.statements:
            if isinstance(st, (m.MotionDef, m.Move, m.MApply, m.Template)):
                continue
            if isinstance(st, m.Instance):
                s = states.get(st) or anim.instance_state(st, frame.T)
                if s.visible:
                    out.append(f"{ind}{_instance(st, s.transforms, s.increment, num)}\n")
                continue
            if isinstance(st, m.Definition):
                live = anim.scope_at(anim.def_scope(st), st, frame.T)
                out.append(f"{ind}def {st.name};\n{block_text(live, ind + '  ')}{ind}end;\n")
                continue
            if isinstance(st, m.Camera):
                if frame.camera is not None and st is frame.camera.node:
                    out.append(f"{ind}{_camera(st.name, camera_options(frame.camera), num)}\n")
                    continue
            out.append(_statement(st, ind))
        return "".join(out)

    return block_text(anim.scope_at(anim.root, None, frame.T), "")
