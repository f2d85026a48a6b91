"""The lexer's fast path for whole statements: a run of plain statements other than ``v``/``f``/
``w`` (colours, lights, cameras, instances, arrays, defs, and mdef/move/mapply with their keys)
is read with one regex match per statement and handed to the parser as finished model
statements in one BULK token, instead of a token and a tree per word through lark.

The grammar (``ufo.lark`` with the parser's builder) stays the one definition of the language:
a statement is taken here only in a plain form (no comment, no line marker, every word ended
where the ordinary lexer ends it, or stricter) and only when every check the builder makes
passes; anything else ends the run where it stands and the ordinary path reads it, and reports
it. A def is taken only whole (``def`` to its ``end``): a run ends before a def that cannot be
read to its end this way. ``tests/core/test_speed_paths.py`` holds the two paths equal (model
and located errors) over generated statements.
"""

from __future__ import annotations

import math
import re
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from sys import intern
from typing import Protocol, TypeAlias

from ..limits import Limits
from . import model as m
from .patterns import NAME, NUMBER
from .transform_flags import ARITY, problem

STYLES = frozenset(("step", "linear", "cspline", "bspline"))
# Camera options (ug(5) `cam`) and how many numbers each takes (the parser checks the same).
CAMERA_ARITY: dict[str, tuple[int, ...]] = {
    "-vc": (3,), "-ep": (3,), "-ud": (3,), "-cl": (2,), "-ph": (4,),
    "-va": (1, 2), "-fs": (1, 2), "-fl": (1,), "-og": (0,), "-ps": (0,),
}  # fmt: skip

# Every word must end where the ordinary lexer ends it (this is stricter).
_END = r"(?![A-Za-z0-9_:#.+\-])"
_W = rf"(?:{NAME}){_END}"  # a name
_N = rf"(?:{NUMBER}){_END}"  # a number
_F = rf"-[A-Za-z][A-Za-z0-9]*+{_END}"  # a flag
_TFORMS = rf"(?:\s++{_F}(?:\s++{_N})*+)*+"
_NUMS = rf"(?:\s++{_N})++"
_SPACE_RE = re.compile(r"(?:\s|;)*+")  # blanks and empty statements between statements
_COLOR_RE = re.compile(rf"c(?:\s++({_W}))?({_NUMS})\s*+;")
_RGB_RE = re.compile(rf"c_rgb\s++({_W})\s++({_N}\s++{_N}\s++{_N})\s*+;")
_LIGHT_RE = re.compile(rf"l(?:\s++({_W}))?({_NUMS})(?:\s++({_W}))?\s*+;")
_CAMERA_RE = re.compile(rf"cam(?:\s++({_W}))?({_TFORMS})\s*+;")
_PLACED = rf"(?:\s++({_W}))?\s*+\(\s*+({_W})(?:\s++({_W}))?({_TFORMS})\s*+\)"
_INSTANCE_RE = re.compile(rf"i{_PLACED}\s*+;")
_ARRAY_RE = re.compile(rf"a{_PLACED}\s*+({_N})({_TFORMS})\s*+;")
_DEF_RE = re.compile(rf"def\s++({_W})\s*+;")
_END_RE = re.compile(rf"end{_END}\s*+;")
_KEY = rf"\(\s*+{_N}(?:\s++{_N})*+\s*+\)"
_COMPONENT = (rf"\(\s*+{_W}\s++(?:{_F}(?:\s*+{_KEY})++|{_N}\s++{_N}(?:\s++{_N})?)\s*+\)")
_MOTION_RE = re.compile(rf"\(\s*+(mdef|move|mapply){_END}\s++((?:{_W}|{_F}))"
                        rf"((?:\s++{_N}){{0,2}})((?:\s*+{_COMPONENT})*+)\s*+\)")
_COMPONENT_RE = re.compile(rf"\(\s*+({_W})\s++(?:({_F})((?:\s*+{_KEY})++)|({_N}\s++{_N}"
                           rf"(?:\s++{_N})?))\s*+\)")
_KEY_RE = re.compile(rf"\(\s*+({_N}(?:\s++{_N})*+)\s*+\)")


class KeyBudget(Protocol):
    """What one parse has used of the motion keys it may read (the parser's budget)."""

    keys: int


@dataclass
class _OpenDef:
    name: str
    offset: int
    body: list[m.Statement]


class StatementReader:
    """Reads runs of plain statements of one source (see the module's docstring)."""

    def __init__(self, source: m.Source, limits: Limits, budget: KeyBudget) -> None:
        self.src = source
        self.text = source.text
        self.limits = limits
        self.budget = budget
        self.pending_keys = 0  # keys of the run not yet counted in the budget
        # where a run stopped inside a def it had opened: no def before it is opened again,
        # so that defs in defs are not read once per level (the ordinary path opens them)
        self.no_defs_before = 0

    def read(self, pos: int, open_defs: int) -> tuple[int, list[m.Statement]]:
        """The statements of the run at ``pos`` and where it ends (``pos`` and none if the
        statement there is not one this path reads); ``open_defs`` are open around it."""
        out: list[m.Statement] = []
        opened: list[_OpenDef] = []
        done_at, done = pos, 0  # the run so far outside any def it opened
        end = pos
        self.pending_keys = 0
        while True:
            end = _SPACE_RE.match(self.text, end).end()  # type: ignore[union-attr]
            got = self.statement(end, opened, open_defs)
            if got is None:
                break
            end, st = got
            if st is not None:
                (opened[-1].body if opened else out).append(st)
            if not opened:
                done_at, done = end, len(out)
                self.budget.keys += self.pending_keys
                self.pending_keys = 0
        if opened:
            self.no_defs_before = max(self.no_defs_before, end)
        del out[done:]
        return done_at, out

    def statement(self, pos: int, opened: list[_OpenDef],
                  open_defs: int) -> tuple[int, m.Statement | None] | None:
        """(end, statement) of the statement at ``pos`` (None for a def's opening), or None."""
        text = self.text
        ch = text[pos : pos + 1]
        if ch == "d" or ch == "e":
            return self.def_part(pos, opened, open_defs)
        if ch == "c" and text.startswith("cam", pos):
            return self.camera(pos)
        reader = _READERS.get(ch)
        return reader(self, pos) if reader else None

    def def_part(self, pos: int, opened: list[_OpenDef],
                 open_defs: int) -> tuple[int, m.Statement | None] | None:
        """``def name;`` (opens a def) or ``end;`` (closes the last one this run opened)."""
        if (mt := _DEF_RE.match(self.text, pos)) is not None:
            if open_defs + len(opened) >= self.limits.max_nesting or pos < self.no_defs_before:
                return None  # (the ordinary path reports the limit)
            opened.append(_OpenDef(mt.group(1), pos, []))
            return mt.end(), None
        if opened and (mt := _END_RE.match(self.text, pos)) is not None:
            d = opened.pop()
            return mt.end(), m.Definition(self.src, d.offset, d.name, m.Block(d.body))
        return None

    def color(self, pos: int) -> tuple[int, m.Statement] | None:
        if (mt := _RGB_RE.match(self.text, pos)) is not None:
            values = _numbers(mt.group(2))
            if values is None:
                return None
            return mt.end(), m.Color(self.src, pos, mt.group(1), values, rgb=True)
        if (mt := _COLOR_RE.match(self.text, pos)) is None:
            return None
        values = _numbers(mt.group(2))
        if values is None or not 1 <= len(values) <= 4:
            return None
        return mt.end(), m.Color(self.src, pos, mt.group(1), values)

    def light(self, pos: int) -> tuple[int, m.Statement] | None:
        if (mt := _LIGHT_RE.match(self.text, pos)) is None:
            return None
        values = _numbers(mt.group(2))
        if values is None or len(values) not in (1, 4, 5):
            return None
        return mt.end(), m.Light(self.src, pos, mt.group(1), values, _name(mt.group(3)))

    def camera(self, pos: int) -> tuple[int, m.Statement] | None:
        if (mt := _CAMERA_RE.match(self.text, pos)) is None:
            return None
        options = transforms(mt.group(2), CAMERA_ARITY)
        if options is None:
            return None
        return mt.end(), m.Camera(self.src, pos, mt.group(1), options)

    def instance(self, pos: int) -> tuple[int, m.Statement] | None:
        if (mt := _INSTANCE_RE.match(self.text, pos)) is None:
            return None
        tforms = transforms(mt.group(4))
        if tforms is None:
            return None
        return mt.end(), m.Instance(self.src, pos, mt.group(1), intern(mt.group(2)),
                                    _name(mt.group(3)), tforms)

    def array(self, pos: int) -> tuple[int, m.Statement] | None:
        if (mt := _ARRAY_RE.match(self.text, pos)) is None:
            return None
        inner, increment = transforms(mt.group(4)), transforms(mt.group(6))
        count = float(mt.group(5))
        if (inner is None or increment is None or count != int(count) or count < 0
                or count > self.limits.max_array_count):
            return None
        return mt.end(), m.Instance(self.src, pos, mt.group(1), intern(mt.group(2)),
                                    _name(mt.group(3)), inner, int(count), increment)

    def motion(self, pos: int) -> tuple[int, m.Statement] | None:
        """``(mdef name s d …)``, ``(move target [s d] …)`` or ``(mapply target …)``."""
        if (mt := _MOTION_RE.match(self.text, pos)) is None:
            return None
        kind, target = mt.group(1), mt.group(2)
        window = _numbers(mt.group(3)) if mt.group(3) else ()
        comps = self.components(mt.start(4), mt.end(4))
        if window is None or comps is None or len(window) == 1 or (window and window[1] < 0):
            return None
        if kind == "mdef":
            if target[0] == "-" or not window:
                return None
            return mt.end(), m.MotionDef(self.src, pos, target, window[0], window[1], comps)
        if kind == "move":
            start, duration = window or (None, None)
            return mt.end(), m.Move(self.src, pos, target, start, duration, comps)
        refs = [c for c in comps if isinstance(c, m.MotionRef)]
        if window or not refs or len(refs) != len(comps):
            return None
        return mt.end(), m.MApply(self.src, pos, target, refs)

    def components(self, start: int, end: int) -> list[m.Component] | None:
        out: list[m.Component] = []
        for mt in _COMPONENT_RE.finditer(self.text, start, end):
            comp = (self.motion_ref(mt) if mt.group(4) else
                    self.transform_component(mt.start(), mt.group(1), mt.group(2), mt.group(3)))
            if comp is None:
                return None
            out.append(comp)
        return out

    def motion_ref(self, mt: re.Match[str]) -> m.MotionRef | None:
        nums = _numbers(mt.group(4))
        if nums is None or nums[1] < 0:
            return None
        reps = None
        if len(nums) == 3:
            r = nums[2]
            if r != int(r) or r < 1 or r > self.limits.max_repetitions:
                return None
            reps = int(r)
        return m.MotionRef(self.src, mt.start(), mt.group(1), nums[0], nums[1], reps)

    def transform_component(self, pos: int, style: str, op: str,
                            keys_text: str) -> m.TransformComponent | None:
        if style not in STYLES or op not in ARITY:
            return None
        times, values = array("d"), array("d")
        width = -1
        for key in _KEY_RE.finditer(keys_text):
            nums = _numbers(key.group(1))
            if nums is None or (width >= 0 and len(nums) - 1 != width):
                return None
            if times and nums[0] < times[-1]:
                return None
            width = len(nums) - 1
            times.append(nums[0])
            values.extend(nums[1:])
        if width not in ARITY[op]:
            return None
        self.pending_keys += len(times)
        if self.budget.keys + self.pending_keys > self.limits.max_keys:
            return None  # (the ordinary path reports the limit at its key)
        return m.TransformComponent(self.src, pos, style, intern(op), times, values, width)


_Reader: TypeAlias = Callable[[StatementReader, int], tuple[int, m.Statement] | None]
_READERS: dict[str, _Reader] = {
    "c": StatementReader.color, "l": StatementReader.light, "i": StatementReader.instance,
    "a": StatementReader.array, "(": StatementReader.motion,
}  # (functions, not bound methods: a reader holding its own methods is a reference cycle)


def _name(word: str | None) -> str | None:
    """A name that refers to something (a def, a colour), one string however often it is
    used; a statement's own name is left as it is (interning it would share nothing)."""
    return None if word is None else intern(word)


def _numbers(text: str) -> tuple[float, ...] | None:
    """The numbers of ``text`` (words of NUMBER's form), or None if one is not finite."""
    values = tuple(map(float, text.split()))
    return values if all(map(math.isfinite, values)) else None


def transforms(text: str, arity: dict[str, tuple[int, ...]] = ARITY) -> list[m.Transform] | None:
    """The flags and numbers of ``text`` as transformations, or None if the builder would
    refuse one (an unknown flag, a count of numbers it does not take, a number it rejects)."""
    out: list[m.Transform] = []
    op: str | None = None
    args: list[float] = []
    for w in (*text.split(), "-"):  # (a last flag that closes the last transformation)
        if w[0] == "-" and (len(w) == 1 or w[1].isalpha()):  # a flag, not a number
            if op is not None:
                values = tuple(args)
                if len(values) not in arity.get(op, ()) or (arity is ARITY and problem(op, values)):
                    return None
                if not all(map(math.isfinite, values)):
                    return None
                out.append(m.Transform(op, values))
            op, args = intern(w), []
        else:
            args.append(float(w))
    return out
