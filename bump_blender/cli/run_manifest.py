"""Reading a run manifest (``bump-render.json``) as untrusted input: through the one reader
(core/reading.py: capped, a regular file only), its nesting, types and ranges checked before
any of it is used. A damaged manifest is never an error that blocks its folder: bump-render
renders its frames again (it says so in one line), bump-record asks for a re-render."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..core.limits import DEFAULT_LIMITS
from ..core.reading import FileReadError, load_json

MANIFEST_NAME = "bump-render.json"
MANIFEST_MAX_BYTES = 64 << 20  # a bigger manifest is damaged: its frames are rendered again
MANIFEST_MAX_DEPTH = 8  # {"settings": {"resolution": [w, h]}, "frames": [...]} is 3 deep
MAX_FRAME = 1_048_574  # Blender's own bound on a frame number (MAXFRAME)


class DamagedManifest(ValueError):
    """The manifest exists but cannot be used; ``str()`` is one line naming it."""


def read_manifest(folder: Path) -> dict[str, Any] | None:
    """The folder's manifest, checked (``settings`` a table, ``frames`` frame numbers; a
    ``frame_start`` and ``number`` in it in range); None if there is none; DamagedManifest."""
    path = folder / MANIFEST_NAME
    try:
        data = load_json(path, MANIFEST_MAX_BYTES, "the run manifest's cap", MANIFEST_MAX_DEPTH)
    except (FileNotFoundError, NotADirectoryError):  # no manifest (or no folder) there
        return None
    except (OSError, FileReadError) as e:
        raise DamagedManifest(_damaged(path, str(e).removeprefix(f"{path}: "))) from None
    problem = _bad_manifest(data)
    if problem:
        raise DamagedManifest(_damaged(path, problem))
    return data  # type: ignore[no-any-return]  # (checked by _bad_manifest)


def _damaged(path: Path, why: str) -> str:
    return f"{path} is damaged ({why})"


def _bad_manifest(data: Any) -> str | None:
    if not isinstance(data, dict):
        return "not a JSON object"
    settings, frames = data.get("settings", {}), data.get("frames", [])
    if not isinstance(settings, dict):
        return "its settings are not an object"
    if not isinstance(frames, list) or not all(_is_frame(f) for f in frames):
        return f"its frames are not a list of frame numbers within ±{MAX_FRAME}"
    if "frame_start" in settings and not _is_frame(settings["frame_start"]):
        return f"its frame_start is not a frame number within ±{MAX_FRAME}"
    number = settings.get("number", 0)
    if not _is_whole(number) or not 0 <= number <= DEFAULT_LIMITS.max_frames:
        return f"its number of frames is not from 0 to {DEFAULT_LIMITS.max_frames} (max_frames)"
    return None


def _is_whole(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_frame(value: Any) -> bool:
    return _is_whole(value) and -MAX_FRAME <= value <= MAX_FRAME
