"""The import options: one object from the operator (or ``import_ug``'s keywords) through the
import, into the .blend (JSON on the root) and back to the live handler and the bake.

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
from ..errors import UfoError
from ..reading import parse_json
from .framemap import FLT_MAX, FrameMap

UP_AXES = ("Y", "Z")
BLENDER_FRAMES = (-1_048_574, 1_048_574)  # the frames a Blender scene can start at (MAXFRAME)
MAX_FRAME_COUNT = 2 * 1_048_574  # frames from Blender's first to its last
STORED_MAX_CHARS = 1 << 20  # the stored options of one import (a few hundred characters)
STORED_MAX_DEPTH = 4  # they are one flat table


@dataclass(frozen=True)
class ImportOptions:
    """The import options (the operator's properties, or keyword arguments of import_ug)."""

    time_initial: float = 0.0  # T at frame_start
    time_increment: float = 1.0  # T step per frame; 0: automatic (framemap.auto_increment)
    frame_count: int = 0  # 0: from the motions' extent
    frame_start: int = 1
    fps: float = 30.0
    up_axis: str = "Y"  # the file's up axis: 'Y' (UG) or 'Z'
    scale: float = 1.0
    allow_exec: bool = False  # run mexecute commands (shell)
    bake_geometry: bool = False  # bake meval/mexecute geometry (no handler, no extension needed)
    # the scene's own settings change only through these (semantics §23)
    set_frame_range: bool = True  # frame range, current frame and fps from the motions
    set_camera: bool = True  # the file's cam (or a camera fitted to the scene) becomes active
    set_world: bool = True  # ambient light sets the World colour

    @classmethod
    def from_any(cls, options: ImportOptions | Mapping[str, Any] | None) -> ImportOptions:
        """The options as given: an ImportOptions, a mapping of its field names (an unknown
        name is a TypeError, as a wrong keyword argument is), or None for the defaults."""
        if options is None:
            return cls()
        if isinstance(options, ImportOptions):
            return options
        unknown = set(options) - _FIELD_NAMES
        if unknown:
            raise TypeError(f"unknown import option(s): {', '.join(sorted(unknown))}")
        return cls(**dict(options))

    def check(self, frame_range: tuple[int, int]) -> None:
        """ValueError naming the first option out of range; ``frame_range``: the frames a
        Blender scene can start at."""
        if self.up_axis not in UP_AXES:
            raise ValueError(f"up_axis must be one of {UP_AXES}, not {self.up_axis!r}")
        if not (self.time_increment >= 0 and _single(self.time_increment)):
            raise ValueError("time_increment must be 0 (automatic) or a positive number below "
                             f"FLT_MAX, not {_shown(self.time_increment)}")
        if not _single(self.time_initial):
            raise ValueError("time_initial must be a finite number below FLT_MAX in size, not "
                             f"{_shown(self.time_initial)}")
        if not (self.fps > 0 and _single(self.fps)):
            raise ValueError(f"fps must be positive and below FLT_MAX, not {_shown(self.fps)}")
        low, high = frame_range
        if not low <= self.frame_start <= high:
            raise ValueError(f"frame_start {_shown(self.frame_start)} is outside Blender's frame "
                             f"range ({low} to {high})")
        if not 0 <= self.frame_count <= MAX_FRAME_COUNT:
            raise ValueError(f"frame_count must be 0 (from the motions) or positive, at most "
                             f"{MAX_FRAME_COUNT}, not {_shown(self.frame_count)}")
        if not self.scale or not _single(self.scale):
            raise ValueError(f"scale must be a non-zero number below FLT_MAX in size, not "
                             f"{_shown(self.scale)}")

    @property
    def exec_policy(self) -> ExecPolicy:
        """What the import does with a mexecute: run it, or leave it out and list it."""
        return ExecPolicy.RUN if self.allow_exec else ExecPolicy.SKIP

    @property
    def up(self) -> tuple[float, float, float]:
        """The file's up direction, in its own coordinates."""
        return (0.0, 1.0, 0.0) if self.up_axis == "Y" else (0.0, 0.0, 1.0)

    def frame_map(self) -> FrameMap:
        return FrameMap(self.time_initial, self.time_increment, self.frame_start)

    def stored(self, path: Path) -> str:
        """What the .blend keeps on the root (JSON), for the live handler and the bake."""
        return json.dumps({**asdict(self), "filename": str(path), "folder": str(path.parent)},
                          sort_keys=True)


_FIELD_NAMES = frozenset(f.name for f in fields(ImportOptions))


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
        existed gets its default); a damaged entry is a UfoError naming ``owner``."""
        try:
            if not isinstance(raw, str) or len(raw) > STORED_MAX_CHARS:
                raise ValueError(f"not a text of at most {STORED_MAX_CHARS} characters")
            data = parse_json(raw, "the stored options", STORED_MAX_DEPTH)
            if not isinstance(data, dict):
                raise ValueError("not a table")
            known = {k: v for k, v in data.items() if k in _FIELD_NAMES}
            options = ImportOptions(**known)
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
    return math.isfinite(x) and abs(x) < FLT_MAX


def _shown(value: object) -> str:
    """``value`` for a message, cut short (a stored 4,000-digit number is not quoted whole)."""
    text = repr(value) if not isinstance(value, int) or abs(value) < 10 ** 30 else "a huge number"
    return text if len(text) <= 40 else text[:37] + "..."


def _text_or_none(value: Any) -> str | None:
    return value if isinstance(value, str) and value else None
