"""Where UFO text comes from: files read by the package's one reader (core/reading.py: up to a
cap, a size on disk never trusted, a FIFO waited for no longer than ``read_timeout``), and the
file an ``include`` names (its folder, ``$BUMP_PATH``, the shape library)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import LimitError, UfoError
from ..limits import Limits
from ..reading import READ_CHUNK, FileReadError, read_capped
from . import model as m

__all__ = ["INCLUDE_SUFFIXES", "READ_CHUNK", "SHAPES_DIR", "find_include", "locate_include",
           "read_capped", "read_text"]

SHAPES_DIR = Path(__file__).with_name("shapes")
INCLUDE_SUFFIXES = ("", ".ug", ".ufo")


def find_include(
    name: str, base_dir: Path, search_path: Sequence[str | os.PathLike[str]] | None = None
) -> Path | None:
    """The file ``include name;`` means: the including file's folder, then each folder of
    ``search_path`` (default: ``$BUMP_PATH``, split like ``$PATH``), then the shipped shape
    library; each tried as written and with ``.ug`` and ``.ufo`` appended."""
    if search_path is None:
        search_path = [p for p in os.environ.get("BUMP_PATH", "").split(os.pathsep) if p]
    p = Path(os.path.expanduser(name))
    folders = [Path()] if p.is_absolute() else [base_dir, *map(Path, search_path), SHAPES_DIR]
    for folder in folders:
        for suffix in INCLUDE_SUFFIXES:
            candidate = folder / (name + suffix) if suffix else folder / p
            if candidate.is_file():
                return candidate
    return None


def locate_include(name: str, base_dir: Path, search_path: Sequence[str | os.PathLike[str]] | None,
                   within: str | None) -> tuple[Path | None, str]:
    """(the file ``include name;`` means, "") or (None, why not). ``within`` (an untrusted
    .blend's folder, "" for none) confines includes to that folder and the shape library: not
    ``$BUMP_PATH``, not an absolute path or a link elsewhere (a stored scene text once read
    /etc/passwd into the .blend's error messages)."""
    if within is None:
        path = find_include(name, base_dir, search_path)
        return path, "" if path else (f"include '{name}' not found (searched {base_dir}, "
                                      "BUMP_PATH and the shape library)")
    path = find_include(name, Path(within) if within else SHAPES_DIR, [])
    if path is not None and _inside(path, within):
        return path, ""
    return None, (f"include '{name}' refused: the file is not trusted, so its includes come "
                  "only from its own folder and the shape library")


def _inside(path: Path, folder: str) -> bool:
    real = path.resolve()
    homes = [SHAPES_DIR.resolve(), *([Path(folder).resolve()] if folder else [])]
    return any(real.is_relative_to(home) for home in homes)


def read_text(path: Path, limits: Limits, where: m.Node | None, cap: int | None = None,
              limit_name: str = "max_text_bytes") -> str:
    """The file's text, read by the one reader (core/reading.py) up to ``cap`` bytes (default
    ``max_text_bytes``): its size on disk is never trusted, so /dev/zero, a FIFO or a /proc
    file stops at the cap, and a FIFO or device silent for ``read_timeout`` seconds stops."""
    cap = limits.max_text_bytes if cap is None else cap
    try:
        data = read_capped(path, cap, deadline=limits.read_timeout)
    except (OSError, FileReadError) as e:
        why = e.strerror if isinstance(e, OSError) else str(e).removeprefix(f"{path}: ")
        if where is None:  # the file named on the command line or to the import
            raise UfoError(f"cannot read this file: {why}", str(path)) from None
        err = UfoError(f"cannot read {path}: {why}")
        raise err.located(*where.source.where(where.offset)) from None
    if data is None:
        err = LimitError(f"{path} is over the limit of {cap} bytes ({limit_name})")
        place = where.source.where(where.offset) if where is not None else (str(path), None, None)
        raise err.located(*place)
    return data.decode("latin-1")  # 1980s files: bytes are characters
