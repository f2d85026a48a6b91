"""Random bump scenes, as text (issue 20): Hypothesis strategies for the differential tests.

:func:`scenes` draws a :class:`GeneratedScene`: a scene file, the files it includes or pipes,
and the frames to import (time initial, increment, count). It covers every statement a bump
file can hold and the ways they combine: ``v``/``f``/``w`` with inherited and explicit colours
(several per def), defs nested in defs, instances and arrays with static transformations
(mirrors, ``-sx -1``, ``-M3``, ``-M4``), ``move``/``mdef``/``mapply`` in every style with nested
motion references and repetitions, ``appear``/``disappear``, motion windows before, inside and
after the imported frames, ``meval`` defs (several colours, topology changing with T through an
array count, ``?:``), ``mexecute`` defs (``echo`` and the project's ``ugstar`` filter), lights,
cameras and camera motions, and includes.

Only text is made here, with the standard library and Hypothesis: tests/core and
tests/blender both use it, and the Blender tests run with ``python -P`` where the checkout's
``bump_blender`` must not be imported (the installed extension is the package under test).
Every choice is drawn from a small integer or a list, so shrinking reduces a failing scene to
few statements and small numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from hypothesis import strategies as st

SCENE_NAME = "scene.ufo"

# a closed cube (the shape library's), piped through ugstar by a mexecute def
CUBE = """v p0 -1 -1 -1; v p1 -1 -1 1; v p2 -1 1 -1; v p3 -1 1 1;
v p4 1 -1 -1; v p5 1 -1 1; v p6 1 1 -1; v p7 1 1 1;
f (p2 p0 p1 p3); f (p1 p0 p4 p5); f (p4 p0 p2 p6);
f (p3 p1 p5 p7); f (p6 p2 p3 p7); f (p5 p4 p6 p7);
"""

# face shapes: offsets of their corners (non-degenerate, planar or not)
SHAPES = (
    ((0, 0, 0), (1, 0, 0), (0, 1, 0.5)),
    ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)),
    ((0, 0, 0), (2, 0, 0), (2, 1, 1), (1, 2, 0), (0, 1, 0)),
)
CHANNELS = ("-tx", "-ty", "-tz", "-rx", "-ry", "-rz", "-sx", "-sy", "-sz", "-sa")
STYLES = ("linear", "step", "cspline", "bspline")
M4S = ("-M4 0 1 0 0 -1 0 0 0 0 0 1 0 1 2 0 1", "-M4 1 0 0 0 0 1 0 0 0 0 -1 0 0 0 1 1",
       "-M4 2 0 0 0 0 1 0 0 0 0.5 1 0 -1 0 0 1")
M3S = ("-M3 1 0.3 0 0 1 0 0 0 1", "-M3 0 0 1 0 1 0 -1 0 0", "-M3 -1 0 0 0 1 0 0 0 1")
STATIC = ("-tx 1.5", "-ty -1", "-tz 0.5", "-rx 90", "-ry -45", "-rz 30", "-sx -1", "-sa 2",
          "-sy 0.5", "-mx", "-my", "-mz", *M4S, *M3S)


def _num(k: int) -> str:
    """A short decimal for k/4 (so shrinking goes to 0)."""
    v = k / 4
    return str(int(v)) if v == int(v) else repr(v)


@dataclass(frozen=True)
class GeneratedScene:
    text: str
    files: tuple[tuple[str, str], ...] = ()
    time_initial: float = 0.0
    time_increment: float = 0.5
    frame_count: int = 5
    allow_exec: bool = False
    camera_moves: bool = False
    kinds: frozenset[str] = field(default_factory=frozenset)  # what the scene holds

    def write(self, folder: Path) -> Path:
        """Write the scene and its files into ``folder``; returns the scene's path."""
        for name, text in self.files:
            (folder / name).write_text(text)
        path = folder / SCENE_NAME
        path.write_text(self.text)
        return path

    def time(self, frame: float) -> float:
        """T at a (fractional) frame, the first frame being 1."""
        return self.time_initial + (frame - 1) * self.time_increment

    def __str__(self) -> str:  # what a failure prints
        extra = "".join(f"\n--- {n}\n{t}" for n, t in self.files)
        return (f"--- {SCENE_NAME} (T0 {self.time_initial}, dT {self.time_increment}, "
                f"{self.frame_count} frames, allow_exec {self.allow_exec})\n{self.text}{extra}")


class _Scene:
    """The statements drawn so far, and the names they define."""

    def __init__(self, draw) -> None:
        self.draw = draw
        self.lines: list[str] = []
        self.colors: list[str] = []
        self.defs: list[str] = []
        self.objects: list[str] = []
        self.mdefs: list[str] = []
        self.lit: set[str] = set()  # defs holding a light (their own or an instance's)
        self.files: list[tuple[str, str]] = []
        self.kinds: set[str] = set()
        self.allow_exec = False
        self.camera_moves = False
        self.t0 = draw(st.sampled_from([0.0, -1.0, 0.5]))
        self.dt = draw(st.sampled_from([0.5, 0.25, 1.0]))
        self.frames = draw(st.integers(2, 7))

    @property
    def t_end(self) -> float:
        return self.t0 + (self.frames - 1) * self.dt

    def span(self, make):
        """``make()`` with its draws in a span of their own, which the shrinker deletes as one
        (a statement with all its numbers)."""

        @st.composite
        def one(draw):
            outer, self.draw = self.draw, draw
            try:
                return make()
            finally:
                self.draw = outer

        return self.draw(one())

    def items(self, least: int, most: int, make) -> list:
        """``make(k)`` for k = 0, 1, …: at least ``least``, then while a "more?" says so (3
        times in 4, and no once shrunk), up to ``most``; each item a span."""
        out = []
        for k in range(most):
            if k >= least and not self.draw(st.integers(0, 3)):  # more: 3 times in 4
                break
            out.append(self.span(lambda k=k: make(k)))
        return out

    def sometimes(self, n: int) -> bool:
        """True one time in n, and False once shrunk (Hypothesis shrinks integers to 0)."""
        return bool(self.draw(st.integers(0, n - 1)) == n - 1)

    def color(self) -> str:
        """A colour name, or '' (the face or instance inherits)."""
        if not self.colors or not self.draw(st.booleans()):
            return ""
        return " " + self.draw(st.sampled_from(self.colors))

    def window(self) -> tuple[float, float]:
        """A motion window starting before, inside or after the imported frames."""
        where = self.draw(st.sampled_from(["inside", "before", "after", "across"]))
        dur = self.draw(st.sampled_from([1.0, 0.5, 2.0, 3.5]))
        start = {"inside": self.t0 + self.dt, "before": self.t0 - dur - 1.0,
                 "after": self.t_end + 0.5, "across": self.t0 - 0.5}[where]
        self.kinds.add(f"window {where}")
        return start, dur


def _colors(s: _Scene) -> None:
    s.items(0, 4, lambda k: _color(s, k))


def _color(s: _Scene, k: int) -> None:
    hue = 60 * k + 20 * s.draw(st.integers(0, 2))
    if s.sometimes(5):
        s.lines.append(f"c_rgb k{k} 0.2 {0.25 * (k % 4)} 1;")
    elif s.sometimes(5):
        s.lines.append(f"c k{k} 1 {hue} 1 0.5;")  # translucent
    else:
        s.lines.append(f"c k{k} 1 {hue} 1;")
    s.colors.append(f"k{k}")


def _faces(s: _Scene, prefix: str) -> list[str]:
    """One to three faces (and perhaps a wire), each over vertices of its own."""
    return [ln for face in s.items(1, 3, lambda j: _face(s, f"{prefix}{j}")) for ln in face]


def _face(s: _Scene, prefix: str) -> list[str]:
    shape = SHAPES[s.draw(st.integers(0, len(SHAPES) - 1))]
    ox, oy, oz = (s.draw(st.integers(-4, 4)) for _ in range(3))
    names = [f"{prefix}_{k}" for k in range(len(shape))]
    out = [f"v {name} {_num(ox + 4 * x)} {_num(oy + 4 * y)} {_num(oz + 4 * z)};"
           for name, (x, y, z) in zip(names, shape, strict=True)]
    out.append(f"f ({' '.join(names)}){s.color()};")
    if s.sometimes(6):
        out.append(f"w ({' '.join(names[:2])}){s.color()};")
        s.kinds.add("wire")
    return out


def _transforms(s: _Scene, most: int = 3) -> str:
    picks = s.draw(st.lists(st.sampled_from(STATIC), max_size=most))
    s.kinds.update(p.split()[0] for p in picks)
    return "".join(" " + p for p in picks)


def _static_def(s: _Scene) -> None:
    name = f"d{len(s.defs)}"
    body = _faces(s, f"{name}v")
    if s.sometimes(4):  # a def nested in this one, instanced in it
        body = [f"def {name}n;", *_faces(s, f"{name}n"), "end;", *body,
                f"i ({name}n{s.color()}{_transforms(s, 2)});"]
        s.kinds.add("nested def")
    if s.defs and s.sometimes(4):  # an instance of an earlier def
        inner = s.draw(st.sampled_from(s.defs))
        body.append(f"i ({inner}{s.color()}{_transforms(s, 2)});")
        s.kinds.add("instance in def")
        if inner in s.lit:
            s.lit.add(name)
    if s.sometimes(6):
        body.append(f"l {name}l 0.5 1 {_num(s.draw(st.integers(-4, 4)))} 1{s.color()};")
        s.kinds.add("light in def")
        s.lit.add(name)
    s.lines += [f"def {name};", *body, "end;"]
    s.defs.append(name)


def _expression(s: _Scene) -> str:
    return s.draw(st.sampled_from(["T", "1-T", "T/2", "T < 1 ? 0 : 1", "sin(T)",
                                   "T*T/4", "(T > 0.5) ? (T/2) : (1-T)", "floor(T)/2"]))


def _meval_face(s: _Scene, prefix: str) -> list[str]:
    verts = [f"{prefix}_{k}" for k in range(3)]
    base = s.draw(st.integers(-2, 2))
    return [f"v {verts[0]} {base} 0 0; v {verts[1]} ${base}+1+({_expression(s)})$ 0 0; "
            f"v {verts[2]} {base} 1 ${_expression(s)}$;", f"f ({' '.join(verts)}){s.color()};"]


def _meval_def(s: _Scene) -> None:
    name = f"d{len(s.defs)}"
    lines = [ln for face in s.items(1, 3, lambda j: _meval_face(s, f"{name}m{j}"))
             for ln in face]
    if s.defs and s.draw(st.booleans()):  # topology that changes with T: an array's count
        d = s.draw(st.sampled_from(s.defs))
        lines.append(f"a ({d}{s.color()}) $T < {_num(s.draw(st.integers(0, 8)))} ? 1 : 2$ "
                     f"-tx 3;")
        s.kinds.add("meval topology")
        if d in s.lit:
            s.kinds.add("light in meval")
    if s.sometimes(3):  # a light the meval text makes: Blender shows none
        lines.append(f"l {name}l 0.5 $T$ 1 0{s.color()};")
        s.kinds.add("light in meval")
    s.lines += [f"def {name};", " (meval", *("  " + x for x in lines), " )", "end;"]
    s.defs.append(name)
    s.kinds.add("meval")


def _mexecute_def(s: _Scene) -> None:
    name = f"d{len(s.defs)}"
    s.allow_exec = True
    if s.draw(st.booleans()):
        if ("cube.ug", CUBE) not in s.files:
            s.files.append(("cube.ug", CUBE))
        body = "(mexecute cat cube.ug | ugstar -h $T/4 + 0.5$)"
        s.kinds.add("mexecute filter")
    else:
        c1, c2 = s.color().strip(), s.color().strip()
        body = (f'(mexecute echo "v A 0 0 0; v B 1 0 $T$; v C 0 1 0; v D 2 0 0; v E 3 0 $T/2$; '
                f'v F 3 1 0; f (A B C) {c1}; f (D E F) {c2};")')
        s.kinds.add("mexecute echo")
    s.lines += [f"def {name};", f" {body}", "end;"]
    s.defs.append(name)


def _include_def(s: _Scene) -> None:
    name = f"d{len(s.defs)}"
    part = f"part{len(s.files)}"
    s.files.append((f"{part}.ug", "\n".join(_faces(s, f"{name}i")) + "\n"))
    s.lines += [f"def {name};", f" include {part};", "end;"]
    s.defs.append(name)
    s.kinds.add("include")


def _key_times(s: _Scene, start: float, dur: float) -> list[int]:
    """One to four strictly increasing key times, in quarters, around the window."""
    count = s.draw(st.integers(1, 4))
    span = max(1, round(4 * dur) // 4)
    steps = s.draw(st.lists(st.integers(1, 4), min_size=count, max_size=count))
    t = round(4 * start) + span * s.draw(st.integers(-2, 4))
    out = []
    for k in steps:
        out.append(t)
        t += span * k
    return out


def _track(s: _Scene, start: float, dur: float) -> str:
    style = s.draw(st.sampled_from(STYLES))
    op = s.draw(st.sampled_from(CHANNELS))
    s.kinds.add(style)
    if s.sometimes(6):  # several numbers a key: a translation, or a matrix (sampled per frame)
        op = s.draw(st.sampled_from(["-ta", "-M3"]))
        s.kinds.add(f"{op} motion")
    keys = [f"({_num(t)} {_key_value(s, op)})" for t in _key_times(s, start, dur)]
    return f"({style} {op} {' '.join(keys)})"


def _key_value(s: _Scene, op: str) -> str:
    k = s.draw(st.integers(-8, 8))
    if op == "-ta":
        return f"{k / 2:g} {s.draw(st.integers(-4, 4)) / 2:g} 0"
    if op == "-M3":  # a shear growing with k
        return f"1 {k / 8:g} 0 0 1 0 0 0 1"
    v = 1 + k / 10 if op.startswith("-s") else (15 * k if op.startswith("-r") else k / 2)
    return f"{v:g}"


def _visibility(s: _Scene, start: float, dur: float) -> str:
    which = s.draw(st.sampled_from(["disappear", "appear"]))
    a = start + dur * s.draw(st.integers(0, 4)) / 4
    s.kinds.add(which)
    return f"({which} {_num(round(4 * a))} {_num(max(1, round(4 * dur / 2)))})"


def _components(s: _Scene, start: float, dur: float, refs: bool) -> list[str]:
    return s.items(1, 3, lambda _k: _component(s, start, dur, refs))


def _component(s: _Scene, start: float, dur: float, refs: bool) -> str:
    kind = s.draw(st.integers(0, 5))
    if kind == 4:
        return _visibility(s, start, dur)
    if kind == 5 and refs and s.mdefs:
        s.kinds.add("nested motion")
        return _reference(s, start, dur)
    return _track(s, start, dur)


def _reference(s: _Scene, start: float, dur: float) -> str:
    name = s.draw(st.sampled_from(s.mdefs))
    reps = s.draw(st.integers(1, 3))
    if reps > 1:
        s.kinds.add("repetitions")
    sub = dur / reps
    tail = f" {reps}" if reps > 1 or s.draw(st.booleans()) else ""
    return f"({name} {_num(round(4 * start))} {_num(max(1, round(4 * sub)))}{tail})"


def _mdef(s: _Scene) -> None:
    name = f"m{len(s.mdefs)}"
    start, dur = s.draw(st.sampled_from([(0.0, 1.0), (0.0, 3.5), (1.0, 2.0), (0.5, 2.5)]))
    comps = _components(s, start, dur, refs=True)
    s.lines.append(f"(mdef {name} {_num(round(4 * start))} {_num(round(4 * dur))} "
                   f"{' '.join(comps)})")
    s.mdefs.append(name)


def _object(s: _Scene) -> None:
    name = f"o{len(s.objects)}"
    d = s.draw(st.sampled_from(s.defs))
    if s.sometimes(4):
        n = s.draw(st.integers(1, 3))
        s.lines.append(f"a {name} ({d}{s.color()}{_transforms(s)}) {n}"
                       f"{_transforms(s, 2) or ' -tx 1.5'};")
        s.kinds.add("array")
    else:
        s.lines.append(f"i {name} ({d}{s.color()}{_transforms(s)});")
        s.kinds.add("instance")
    s.objects.append(name)


def _motion(s: _Scene) -> None:
    obj = s.draw(st.sampled_from(s.objects))
    start, dur = s.window()
    if s.mdefs and s.draw(st.booleans()):
        parts = [_reference(s, start, dur)]
        if s.sometimes(4):
            parts.append(_visibility(s, start, dur))
        s.lines.append(f"(mapply {obj} {' '.join(parts)})")
        s.kinds.add("mapply")
    else:
        comps = _components(s, start, dur, refs=True)
        s.lines.append(f"(move {obj} {_num(round(4 * start))} {_num(round(4 * dur))} "
                       f"{' '.join(comps)})")
        s.kinds.add("move")


def _lights_camera(s: _Scene) -> None:
    if s.sometimes(4):
        s.lines.append(f"l sun 0.7 -1 1 {_num(s.draw(st.integers(-4, 4)))}{s.color()};")
        s.kinds.add("light")
    if s.sometimes(5):
        s.lines.append("l glow 0.2;")
    if s.sometimes(4):
        s.lines.append("cam view -ep 4 3 12 -vc 0 0 0 -ud 0 1 0 -va 40;")
        s.kinds.add("camera")
        if s.draw(st.booleans()):
            start, dur = s.window()
            op = s.draw(st.sampled_from(["-ep", "-vc"]))
            s.lines.append(f"(move {op} {_num(round(4 * start))} {_num(round(4 * dur))} "
                           f"(linear -tx ({_num(round(4 * start))} 0) "
                           f"({_num(round(4 * (start + dur)))} 2)))")
            s.camera_moves = True
            s.kinds.add("camera motion")


@st.composite
def scenes(draw, exec_allowed: bool = True) -> GeneratedScene:
    """A random scene (see the module's docstring); ``exec_allowed=False``: no mexecute."""
    s = _Scene(draw)
    _colors(s)
    makers = [_static_def, _static_def, _meval_def, _meval_def, _include_def]
    if exec_allowed:
        makers.append(_mexecute_def)
    _static_def(s)
    s.items(0, 3, lambda _k: s.draw(st.sampled_from(makers))(s))
    s.items(0, 2, lambda _k: _mdef(s))
    s.items(1, 3, lambda _k: _object(s))
    s.items(0, 3, lambda _k: _motion(s))
    _lights_camera(s)
    return GeneratedScene("\n".join(s.lines) + "\n", tuple(s.files), s.t0, s.dt, s.frames,
                          s.allow_exec, s.camera_moves, frozenset(s.kinds))
