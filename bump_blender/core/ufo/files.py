"""Where UFO text comes from: files read in chunks up to a cap (a size on disk is never
trusted), and the file an ``include`` names (its folder, ``$BUMP_PATH``, the shape library)."""

from __future__ import annotations

import os
import stat
from collections.abc import Sequence
from pathlib import Path

from ..errors import LimitError, UfoError
from ..limits import Limits
from . import model as m

SHAPES_DIR = Path(__file__).with_name("shapes")
INCLUDE_SUFFIXES = ("", ".ug", ".ufo")
READ_CHUNK = 1 << 20  # bytes a read asks for when no size is known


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


def read_text(path: Path, limits: Limits, where: m.Node | None, cap: int | None = None,
          limit_name: str = "max_text_bytes") -> str:
    """The file's text, read in chunks up to ``cap`` bytes (default ``max_text_bytes``): its
    size on disk is never trusted, so /dev/zero, a FIFO or a /proc file stops at the cap."""
    cap = limits.max_text_bytes if cap is None else cap
    try:
        data = read_capped(path, cap)
    except OSError as e:
        if where is None:  # the file named on the command line or to the import
            raise UfoError(f"cannot read this file: {e.strerror}", str(path)) from None
        err = UfoError(f"cannot read {path}: {e.strerror}")
        raise err.located(*where.source.where(where.offset)) from None
    if data is None:
        err = LimitError(f"{path} is over the limit of {cap} bytes ({limit_name})")
        place = where.source.where(where.offset) if where is not None else (str(path), None, None)
        raise err.located(*place)
    return data.decode("latin-1")  # 1980s files: bytes are characters


def read_capped(path: str | os.PathLike[str], cap: int) -> bytes | None:
    """The bytes of a file, or None if it holds more than ``cap`` (reading at most cap + 1).
    A regular file's size only sizes the first read (one read and one copy for the whole file);
    the reading goes on to the end or past the cap all the same, so a file that grows, a FIFO or
    a /proc file that says 0 is read as it is."""
    chunks: list[bytes] = []
    total = 0
    with open(path, "rb", buffering=0) as f:
        want = min(_size_hint(f.fileno()), cap) + 1
        while total <= cap:
            chunk = f.read(min(want, cap + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            want = READ_CHUNK
    if total > cap:
        return None
    return chunks[0] if len(chunks) == 1 else b"".join(chunks)


def _size_hint(fd: int) -> int:
    """A regular file's size on disk (only a hint), else a chunk's size."""
    st = os.fstat(fd)
    return st.st_size if stat.S_ISREG(st.st_mode) else READ_CHUNK
