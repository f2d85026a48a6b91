"""The import options: one object from the operator (or ``import_ug``'s keywords) through the
import, into the .blend (JSON on the root) and back to the live handler and the bake.

One set of defaults: the operator's properties are these fields with these defaults, so
``import_ug(path)`` imports exactly what File ▸ Import ▸ UNIGRAFIX does with the dialog's
defaults (as ``bpy.ops.wm.obj_import`` and its Python call do). Choices are explicit, never a
magic zero: ``increment_mode`` (``AUTO`` or ``FIXED``: ``time_increment``) and ``range_mode``
(``MOTIONS``, ``TIME_END``: ``time_end``, or ``FRAMES``: ``frame_count``). A script that gives
``time_increment``, ``time_end`` or ``frame_count`` without its mode selects that mode (what it
plainly means); a .blend saved by the previous version (where 0 meant Auto and "from the
motions") reads back with the same meaning (:func:`normalized`).

bpy-free: Blender's own frame range is passed to :meth:`ImportOptions.check`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from ..engine.execute import ExecPolicy
from ..errors import OptionError, UfoError
from ..reading import parse_json
from .array_instances import DEFAULT_THRESHOLD
from .framemap import FLT_MAX, FrameMap

AXES = ("X", "Y", "Z", "-X", "-Y", "-Z")  # as Blender's own importers (bpy_extras.io_utils)
UP_AXES = AXES
INCREMENT_MODES = ("AUTO", "FIXED")
RANGE_MODES = ("MOTIONS", "TIME_END", "FRAMES")
MAX_TIME = 1e9  # |T| of an initial time or a time end (a FloatProperty holds up to ~3.4e38)
MIN_INCREMENT = 1e-6  # the smallest time increment (the frames are bounded by max_frames too)
MAX_SCALE = 1e6  # the root's scale lies in [1/MAX_SCALE, MAX_SCALE]
BLENDER_FRAMES = (-1_048_574, 1_048_574)  # the frames a Blender scene can start at (MAXFRAME)
MAX_FRAME_COUNT = 2 * 1_048_574  # frames from Blender's first to its last
STORED_MAX_CHARS = 1 << 20  # the stored options of one import (a few hundred characters)
STORED_MAX_DEPTH = 4  # they are one flat table
# the Frame Rate choices (semantics §24): the scene's own, Blender's presets (fps, fps_base),
# or fps as given
SCENE_RATE, CUSTOM_RATE = "SCENE", "CUSTOM"
RATE_PRESETS = {"23.98": (24, 1.001), "24": (24, 1.0), "25": (25, 1.0), "29.97": (30, 1.001),
                "30": (30, 1.0), "50": (50, 1.0), "59.94": (60, 1.001), "60": (60, 1.0),
                "120": (120, 1.0), "240": (240, 1.0)}
FRAME_RATES = (SCENE_RATE, *RATE_PRESETS, CUSTOM_RATE)

# the name a user sees beside each option (the operator's labels, and every option error)
LABELS = {
    "time_initial": "Initial Time", "increment_mode": "Increment", "time_increment":
    "Time Increment", "range_mode": "Time Range", "time_end": "Time End", "frame_count":
    "Frames", "frame_start": "Start Frame", "frame_rate": "Frame Rate", "fps": "FPS",
    "up_axis": "Up Axis",
    "forward_axis": "Forward Axis", "scale": "Scale", "merge_two_sided": "Merge Two-Sided Faces",
    "allow_exec": "Allow mexecute", "bake_geometry": "Bake Geometry", "set_frame_range":
    "Set Frame Range", "set_camera": "Set Active Camera", "set_world": "Set World Color",
    "array_instances": "Arrays as Instances From",
}

# the forward axis an up axis gets when none is given: -Z for Y-up (the OBJ importer's), Y for
# Z-up (no turn at all, as the previous version had), else one at right angles
DEFAULT_FORWARD = {"Y": "-Z", "-Y": "Z", "Z": "Y", "-Z": "-Y", "X": "Y", "-X": "Y"}
MODE_OF_VALUE = {"time_increment": ("increment_mode", "FIXED"),
                  "time_end": ("range_mode", "TIME_END"),
                  "frame_count": ("range_mode", "FRAMES")}


def option_error(name: str, message: str) -> OptionError:
    """An option out of range, named as the user sees it: ``Start Frame (frame_start) …``."""
    return OptionError(f"{LABELS.get(name, name)} ({name}) {message}", name)


@dataclass(frozen=True)
class ImportOptions:
    """The import options (the operator's properties, or keyword arguments of import_ug)."""

    time_initial: float = 0.0  # T at frame_start
    increment_mode: str = "AUTO"  # AUTO: a round step giving the motions >= 24 frames; FIXED
    time_increment: float = 1.0  # T step per frame (FIXED)
    range_mode: str = "MOTIONS"  # MOTIONS: to the end of the last motion; TIME_END; FRAMES
    time_end: float = 100.0  # the last frame's T at most (TIME_END)
    frame_count: int = 100  # frames (FRAMES)
    frame_start: int = 1
    frame_rate: str = SCENE_RATE  # SCENE: the scene keeps its own; a preset; CUSTOM: fps
    fps: float = 30.0  # frames per second with frame_rate CUSTOM
    up_axis: str = "Y"  # the file's up axis: Y (UNIGRAFIX) …
    forward_axis: str = "-Z"  # … and its forward axis (the one that becomes Blender's +Y)
    scale: float = 1.0
    merge_two_sided: bool = True  # a face written twice, once each way round, is one face
    allow_exec: bool = False  # run mexecute commands (shell)
    bake_geometry: bool = False  # bake meval/mexecute geometry (no handler, no extension needed)
    array_instances: int = DEFAULT_THRESHOLD  # arrays of this many copies or more whose
    # increment does not move: one object instancing the def (Geometry Nodes); 0: never
    # the scene's own settings change only through these (semantics §23)
    set_frame_range: bool = True  # frame range and current frame from the motions
    set_camera: bool = True  # the file's cam (or a camera fitted to the scene) becomes active
    set_world: bool = True  # ambient light sets the World colour

    @classmethod
    def from_any(cls, options: ImportOptions | Mapping[str, Any] | None) -> ImportOptions:
        """The options as given: an ImportOptions, a mapping of its field names (an unknown
        name is a TypeError, as a wrong keyword argument is; a value without its mode selects
        the mode, :func:`normalized`), or None for the defaults."""
        if options is None:
            return cls()
        if isinstance(options, ImportOptions):
            return options
        unknown = set(options) - _FIELD_NAMES
        if unknown:
            raise TypeError(f"unknown import option(s): {', '.join(sorted(unknown))}")
        return cls(**normalized(options))

    def check(self, frame_range: tuple[int, int]) -> None:
        """:class:`~..errors.OptionError` naming the first option out of range;
        ``frame_range``: the frames a Blender scene can start at."""
        _check_choices(self)
        _check_times(self)
        low, high = frame_range
        if not low <= self.frame_start <= high:
            raise option_error("frame_start", f"must lie in Blender's frame range ({low} to "
                                             f"{high}), not {_shown(self.frame_start)}")
        if not 1 <= self.frame_count <= MAX_FRAME_COUNT:
            raise option_error("frame_count", f"must be from 1 to {MAX_FRAME_COUNT}, not "
                                              f"{_shown(self.frame_count)}")
        if not (self.fps > 0 and _single(self.fps)):
            raise option_error("fps", f"must be a positive number below FLT_MAX, not "
                                      f"{_shown(self.fps)}")
        if not (1 / MAX_SCALE <= self.scale <= MAX_SCALE):
            raise option_error("scale", f"must lie in [{1 / MAX_SCALE:g}, {MAX_SCALE:g}], not "
                                       f"{_shown(self.scale)} (a mirror is a Forward or Up "
                                       "axis)")
        if self.array_instances < 0:
            raise option_error("array_instances", "must be 0 (never) or a number of copies, "
                                                 f"not {_shown(self.array_instances)}")

    @property
    def auto_increment(self) -> bool:
        return self.increment_mode == "AUTO"

    @property
    def exec_policy(self) -> ExecPolicy:
        """What the import does with a mexecute: run it, or leave it out and list it."""
        return ExecPolicy.allowing(self.allow_exec)

    def scene_rate(self) -> tuple[int, float] | None:
        """Blender's (fps, fps_base) the import sets, or None: the scene keeps its own
        (semantics §24: a UNIGRAFIX file holds no frame rate)."""
        if self.frame_rate == SCENE_RATE:
            return None
        if self.frame_rate in RATE_PRESETS:
            return RATE_PRESETS[self.frame_rate]
        fps = max(1, round(self.fps))
        return fps, fps / self.fps

    @property
    def up(self) -> tuple[float, float, float]:
        """The file's up direction, in its own coordinates."""
        return axis_vector(self.up_axis)

    def frame_map(self) -> FrameMap:
        return FrameMap(self.time_initial, self.time_increment, self.frame_start)

    def stored(self, path: Path) -> str:
        """What the .blend keeps on the root (JSON), for the live handler and the bake."""
        return json.dumps({**asdict(self), "filename": str(path), "folder": str(path.parent)},
                          sort_keys=True)


_FIELD_NAMES = frozenset(f.name for f in fields(ImportOptions))


def axis_vector(axis: str) -> tuple[float, float, float]:
    """``'-Z'`` → (0, 0, -1)."""
    out = [0.0, 0.0, 0.0]
    out["XYZ".index(axis[-1])] = -1.0 if axis.startswith("-") else 1.0
    return (out[0], out[1], out[2])


def normalized(values: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword values with every choice explicit: a value given without its mode selects the
    mode (``time_increment=0.05`` is FIXED); the previous version's zeros (``time_increment``
    0: Auto, ``frame_count`` 0: from the motions, as a .blend it saved holds them) keep their
    meaning; an up axis without a forward axis gets :data:`DEFAULT_FORWARD`'s."""
    out = dict(values)
    for name, (mode, choice) in MODE_OF_VALUE.items():
        if name not in out or mode in out:
            continue
        if _legacy_zero(name, out[name]):
            del out[name]
            out[mode] = "AUTO" if mode == "increment_mode" else "MOTIONS"
        else:
            out[mode] = choice
    if "up_axis" in out and "forward_axis" not in out:
        out["forward_axis"] = DEFAULT_FORWARD.get(out["up_axis"], "-Z")
    return out


def _legacy_zero(name: str, value: Any) -> bool:
    """The previous version's 0 for Auto (time_increment) or from the motions (frame_count)."""
    return name != "time_end" and not isinstance(value, bool) and value == 0


def _check_choices(options: ImportOptions) -> None:
    for name, choices in (("increment_mode", INCREMENT_MODES), ("range_mode", RANGE_MODES),
                          ("up_axis", AXES), ("forward_axis", AXES),
                          ("frame_rate", FRAME_RATES)):
        if getattr(options, name) not in choices:
            raise option_error(name, f"must be one of {', '.join(choices)}, not "
                                    f"{getattr(options, name)!r}")
    if options.up_axis[-1] == options.forward_axis[-1]:
        raise option_error("forward_axis", f"must be at right angles to the up axis "
                                          f"({options.up_axis}), not {options.forward_axis}")


def _check_times(options: ImportOptions) -> None:
    for name in ("time_initial", "time_end"):
        value = getattr(options, name)
        if not _within(value, MAX_TIME):
            raise option_error(name, f"must be a number between {-MAX_TIME:g} and "
                                    f"{MAX_TIME:g}, not {_shown(value)}")
    step = options.time_increment
    if not (_within(step, MAX_TIME) and step >= MIN_INCREMENT):
        raise option_error("time_increment", f"must be a number from {MIN_INCREMENT:g} to "
                                            f"{MAX_TIME:g}, not {_shown(step)} (Increment: "
                                            "Auto chooses one)")
    if options.range_mode == "TIME_END" and options.time_end < options.time_initial:
        raise option_error("time_end", f"({options.time_end:g}) must not be before the "
                                      f"Initial Time ({options.time_initial:g})")


@dataclass(frozen=True)
class StoredImport:
    """The options kept in a .blend and the file they imported (its name in messages, its
    folder for includes and mexecute)."""

    options: ImportOptions
    filename: str | None
    folder: str | None

    @classmethod
    def from_json(cls, raw: Any, owner: str) -> StoredImport:
        """Read what :meth:`ImportOptions.stored` wrote (a file saved before some option
        existed gets its default, one saved by the previous version keeps its meaning:
        :func:`normalized`); a damaged entry is a UfoError naming ``owner``."""
        try:
            if not isinstance(raw, str) or len(raw) > STORED_MAX_CHARS:
                raise ValueError(f"not a text of at most {STORED_MAX_CHARS} characters")
            data = parse_json(raw, "the stored options", STORED_MAX_DEPTH)
            if not isinstance(data, dict):
                raise ValueError("not a table")
            known = {k: v for k, v in data.items() if k in _FIELD_NAMES}
            options = ImportOptions(**normalized(known))
            _check_types(options)
            options.check(BLENDER_FRAMES)  # the numbers the handler needs are in range
        except (TypeError, ValueError) as e:
            why = str(e).removeprefix("the stored options: ")
            raise UfoError(f"the import options kept on {owner!r} are damaged ({why}): "
                           "re-import the file") from None
        return cls(options, _text_or_none(data.get("filename")), _text_or_none(data.get("folder")))


def _check_types(options: ImportOptions) -> None:
    for f in fields(options):
        value = getattr(options, f.name)
        want = {"float": (int, float), "int": (int,), "bool": (bool,), "str": (str,)}[str(f.type)]
        if not isinstance(value, want) or (f.type != "bool" and isinstance(value, bool)):
            raise ValueError(f"{f.name} is {_shown(value)}")


def _single(x: float) -> bool:
    """Whether ``x`` is finite and below FLT_MAX in size (Blender keeps times in floats)."""
    return _within(x, math.nextafter(FLT_MAX, 0.0))


def _within(x: float, bound: float) -> bool:
    """Whether ``x`` is finite and at most ``bound`` in size (an int too big for a float is
    not: math.isfinite would raise OverflowError)."""
    try:
        return math.isfinite(x) and abs(x) <= bound
    except OverflowError:
        return False


def _shown(value: object) -> str:
    """``value`` for a message, cut short (a stored 4,000-digit number is not quoted whole)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10 ** 30 else "a huge number"
    return text if len(text) <= 40 else text[:37] + "..."


def _text_or_none(value: Any) -> str | None:
    return value if isinstance(value, str) and value else None
