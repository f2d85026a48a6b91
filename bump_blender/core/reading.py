"""The one way the package reads a file: scenes and includes, a filter's FILE argument,
``bumprc.toml``, the run manifest, the recorder journal.

:func:`read_capped` reads at most ``cap + 1`` bytes whatever the file's size says (a size on
disk is never trusted: ``/dev/zero``, a FIFO or a ``/proc`` file stops at the cap). It opens
without blocking, so a FIFO nobody writes cannot hang the open, and it waits for a FIFO's or a
device's bytes only until ``deadline`` seconds have passed. Where a regular file is expected
(``regular=True``: everything but a scene) a FIFO, a device or a socket is refused, and so is a
symlink to one. Every failure but a missing file is a :class:`FileReadError` whose message is
one line naming the file (``FileNotFoundError`` and ``NotADirectoryError`` pass through: a
missing bumprc or journal is not damage). :func:`read_utf8` decodes, :func:`load_json` checks
a JSON file's nesting depth as well; the callers check types and ranges.

Standard library only (the recorder, which imports nothing else of ``core``, reads through it).
"""

from __future__ import annotations

import errno
import json
import os
import stat
import time
from typing import Any

READ_CHUNK = 1 << 20  # bytes a read asks for when no size is known
DEFAULT_DEADLINE = 30.0  # seconds a FIFO or a device may keep a read waiting


class FileReadError(ValueError):
    """A file could not be read as what it should be; ``str()`` is one line naming it."""


class FileTooBig(FileReadError):
    """The file holds more than the cap."""


def read_capped(path: str | os.PathLike[str], cap: int, *, regular: bool = False,
                deadline: float = DEFAULT_DEADLINE) -> bytes | None:
    """The bytes of a file, or None if it holds more than ``cap`` (reading at most cap + 1).
    FileReadError for a folder, a file that is not regular when ``regular``, a FIFO or device
    silent past ``deadline`` seconds, or any other OSError but a missing file."""
    name = os.fspath(path)
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except (FileNotFoundError, NotADirectoryError):
        raise
    except OSError as e:
        raise FileReadError(f"{name}: {_why(e)}") from None
    try:
        mode = os.fstat(fd).st_mode
        _check_kind(name, mode, regular)
        if stat.S_ISREG(mode):
            os.set_blocking(fd, True)  # a regular file never waits; O_NONBLOCK is for the open
            return _read_all(fd, cap, min(os.fstat(fd).st_size, cap) + 1, None)
        return _read_all(fd, cap, READ_CHUNK, time.monotonic() + deadline)
    except OSError as e:
        raise FileReadError(f"{name}: {_why(e)}") from None
    finally:
        os.close(fd)


def read_limited(path: str | os.PathLike[str], cap: int, what: str, *, regular: bool = True,
                 deadline: float = DEFAULT_DEADLINE) -> bytes:
    """:func:`read_capped`, with a file over ``cap`` a FileTooBig naming ``what`` (the limit)."""
    data = read_capped(path, cap, regular=regular, deadline=deadline)
    if data is None:
        raise FileTooBig(f"{os.fspath(path)}: over the limit of {cap} bytes ({what})")
    return data


def read_utf8(path: str | os.PathLike[str], cap: int, what: str) -> str:
    """A regular file's text as UTF-8; bytes that are not UTF-8 are a FileReadError."""
    data = read_limited(path, cap, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise FileReadError(f"{os.fspath(path)}: not UTF-8 text (byte {e.start})") from None


def load_json(path: str | os.PathLike[str], cap: int, what: str, max_depth: int) -> Any:
    """A regular file's JSON value, nested at most ``max_depth`` deep (FileReadError if not
    JSON, deeper, or over the cap); its types and ranges are the caller's to check."""
    text = read_utf8(path, cap, what)
    return parse_json(text, os.fspath(path), max_depth)


def parse_json(text: str, name: str, max_depth: int) -> Any:
    """``text`` as JSON nested at most ``max_depth`` deep, else FileReadError naming ``name``."""
    try:
        value = json.loads(text)
    except RecursionError:
        raise FileReadError(f"{name}: nested more than {max_depth} deep") from None
    except ValueError as e:
        raise FileReadError(f"{name}: not JSON ({e})") from None
    if json_depth(value, max_depth) > max_depth:
        raise FileReadError(f"{name}: nested more than {max_depth} deep")
    return value


def json_depth(value: Any, stop: int) -> int:
    """How deep lists and objects nest in ``value`` (0 for a scalar), counted no further than
    ``stop + 1``; iterative, so no depth can exhaust the stack."""
    deepest = 0
    todo: list[tuple[Any, int]] = [(value, 0)]
    while todo:
        item, depth = todo.pop()
        if isinstance(item, (list, dict)):
            depth += 1
            deepest = max(deepest, depth)
            if depth > stop:
                return depth
            todo.extend((v, depth) for v in (item.values() if isinstance(item, dict) else item))
    return deepest


def _check_kind(name: str, mode: int, regular: bool) -> None:
    if stat.S_ISDIR(mode):
        raise FileReadError(f"{name}: is a folder, not a file")
    if regular and not stat.S_ISREG(mode):
        raise FileReadError(f"{name}: is {_kind(mode)}, not a regular file")


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device"


def _read_all(fd: int, cap: int, want: int, deadline: float | None) -> bytes | None:
    """Read to the end or past ``cap``; a FIFO or device (``deadline`` set) is waited for with
    poll, never past the deadline."""
    chunks: list[bytes] = []
    total = 0
    while total <= cap:
        chunk = _read_some(fd, min(want, cap + 1 - total), deadline)
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
        want = READ_CHUNK
    if total > cap:
        return None
    return chunks[0] if len(chunks) == 1 else b"".join(chunks)


def _read_some(fd: int, size: int, deadline: float | None) -> bytes:
    if deadline is None:
        return os.read(fd, size)
    import select  # (only for FIFOs and devices)

    poller = select.poll()
    poller.register(fd, select.POLLIN | select.POLLHUP)
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise OSError(errno.ETIMEDOUT, "timed out")
        if not poller.poll(min(left, 1.0) * 1000):
            continue
        try:
            return os.read(fd, size)
        except BlockingIOError:
            continue


def _why(e: OSError) -> str:
    if e.errno == errno.ETIMEDOUT:
        return "no bytes came within the deadline (a FIFO or device nobody writes?)"
    if e.errno == errno.EISDIR:
        return "is a folder, not a file"
    return e.strerror or str(e)
