"""The frames bump-render writes: whole files only, and a run manifest to resume by.

Nothing here imports ``bpy``.

* :func:`is_whole` — a PNG ends with its IEND chunk, an OpenEXR's last chunk ends where the
  file does (its offset table, read from the header): a file cut short by a full disk or a
  crash is not whole, nor is an empty one.
* :func:`commit` — fsync a file written under its temporary name, rename it to its own name,
  fsync the folder: once it has its name it survives a power cut.
* :class:`Manifest` — ``bump-render.json`` in the output folder: the scene's digest (its text
  with its includes), the times, engine, resolution, samples, format and mexecute, and the
  frames written under those settings. A re-run keeps a frame only if the settings match,
  the manifest lists it and the file is whole; everything else is rendered again.
* :class:`FrameBatch` — frames rendered whole under their temporary names, given their own
  names together once ``seconds`` have passed since the last batch, on a thread of their own:
  each fsync'd, then listed in the manifest (one durable write for the batch), then renamed,
  then the folder fsync'd. A kill or power cut loses at most the frame in flight and the
  batches not yet named (about ``seconds`` of rendering), never leaves a torn frame under its
  name, and every frame under its name is listed.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import struct
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, NamedTuple, NoReturn

from .run_manifest import MANIFEST_NAME, DamagedManifest, read_manifest

__all__ = ["MANIFEST_NAME", "FrameBatch", "FrameWriteError", "Manifest", "commit", "discard",
           "is_whole", "scene_digest", "unwritable", "why"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"  # length 0, type, CRC
EXR_MAGIC = b"\x76\x2f\x31\x01"
EXR_MAX_HEADER = 1 << 20  # bytes of header attributes read at most
EXR_MAX_CHUNKS = 1 << 24  # scanline blocks in one image at most (a damaged header says more)
MAX_BATCHES_IN_FLIGHT = 2  # FrameBatch: batches handed to the naming thread, not yet named
SYNC_THREADS = 4  # FrameBatch: frames fsync'd at once
# FrameBatch batches frames only while the disk has this much free, and room for this many
# frames of the size of the last (the manifest must still fit when the disk fills)
BATCH_MIN_FREE = 64 << 20
BATCH_FREE_FRAMES = 16
# scanlines per chunk for each OpenEXR compression (NONE RLE ZIPS ZIP PIZ PXR24 B44 B44A DWAA
# DWAB)
EXR_LINES = (1, 1, 1, 16, 32, 16, 32, 32, 32, 256)


class FrameWriteError(Exception):
    """A frame could not be written whole; the message names it."""


# --- whole files -------------------------------------------------------------------------------
def is_whole(path: str | os.PathLike[str], fmt: str) -> bool:
    """Whether the frame file at ``path`` is complete (``fmt`` is "png" or "exr")."""
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if fmt == "png":
                return _png_whole(f, size)
            return _exr_whole(f, size)
    except (OSError, ValueError, KeyError, IndexError, struct.error):
        return False  # a damaged header: not whole


def _png_whole(f: BinaryIO, size: int) -> bool:
    if size < len(PNG_SIGNATURE) + len(PNG_IEND) or f.read(8) != PNG_SIGNATURE:
        return False
    f.seek(size - len(PNG_IEND))
    return f.read(len(PNG_IEND)) == PNG_IEND


def _exr_whole(f: BinaryIO, size: int) -> bool:
    """A single-part scanline OpenEXR (what Blender writes): its last chunk, found through the
    offset table, ends at the end of the file."""
    head = f.read(EXR_MAX_HEADER)
    if head[:4] != EXR_MAGIC or struct.unpack_from("<I", head, 4)[0] & 0x1A00:
        return False  # not EXR, or tiled / deep / multi-part: not what we write
    attrs, pos = _exr_attributes(head)
    xmin, ymin, xmax, ymax = struct.unpack("<4i", attrs["dataWindow"])
    lines = EXR_LINES[attrs["compression"][0]]
    chunks = math.ceil((ymax - ymin + 1) / lines)
    if not 0 < chunks <= EXR_MAX_CHUNKS or xmax < xmin:
        return False
    f.seek(pos)
    table = f.read(8 * chunks)
    if len(table) != 8 * chunks:
        return False
    last = max(struct.unpack(f"<{chunks}Q", table))
    f.seek(last)
    chunk = f.read(8)
    if len(chunk) != 8:
        return False
    length: int
    _y, length = struct.unpack("<ii", chunk)
    return bool(length >= 0 and last + 8 + length == size)


def _exr_attributes(head: bytes) -> tuple[dict[str, bytes], int]:
    """The header's attributes {name: value} and where the offset table starts."""
    attrs: dict[str, bytes] = {}
    pos = 8
    while True:
        end = head.index(b"\0", pos)
        name = head[pos:end].decode("latin-1")
        pos = end + 1
        if not name:
            return attrs, pos
        pos = head.index(b"\0", pos) + 1  # the type name
        (length,) = struct.unpack_from("<i", head, pos)
        pos += 4
        if length < 0 or pos + length > len(head):
            raise ValueError("damaged OpenEXR header")
        attrs[name] = head[pos:pos + length]
        pos += length


# --- durable writes ------------------------------------------------------------------------------
def commit(tmp: Path, path: Path) -> None:
    """Make the written file ``tmp`` durable and give it its name ``path`` (OSError if not)."""
    fsync_file(tmp)
    rename(tmp, path)


def fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def rename(tmp: Path, path: Path) -> None:
    """Give ``tmp`` its name ``path``, durably."""
    os.replace(tmp, path)
    fsync_dir(path.parent)


def fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a folder
    finally:
        os.close(fd)


def discard(tmp: Path) -> None:
    try:
        tmp.unlink(missing_ok=True)
    except IsADirectoryError:
        pass  # not ours to remove; rendering the frame will fail and say so
    except OSError as e:
        raise FrameWriteError(f"cannot remove {tmp}: {e.strerror}") from None


def why(folder: Path, e: OSError | None = None) -> str:
    """Why a write into ``folder`` failed: the error, else a full disk if it is full."""
    if e is not None and e.strerror:
        return e.strerror
    try:
        st = os.statvfs(folder)
        if st.f_bavail * st.f_frsize < 64 * 1024:
            return "no space left on the device"
    except OSError:
        pass
    return "the file is missing or cut short"


def unwritable(folder: Path) -> str | None:
    """Why frames cannot be written into ``folder`` (made if missing), or None if they can."""
    if folder.exists() and not folder.is_dir():
        return f"{folder} exists and is not a folder"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".bump-render-probe-{os.getpid()}"
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        os.close(fd)
        probe.unlink()
    except OSError as e:
        return f"cannot write into {folder}: {e.strerror or e}"
    return None


# --- the run manifest ----------------------------------------------------------------------------
def scene_digest(texts: Iterable[str]) -> str:
    """SHA-256 of a scene's texts (the file, then each include), each with its length."""
    h = hashlib.sha256()
    for text in texts:
        data = text.encode("utf-8", "surrogateescape")
        h.update(b"%d\n" % len(data))
        h.update(data)
    return h.hexdigest()


@dataclass
class Manifest:
    """What a run renders with (``settings``) and the frames written under it (``frames``)."""

    folder: Path
    settings: dict[str, Any]
    frames: set[int] = field(default_factory=set)

    @classmethod
    def resume(cls, folder: Path, settings: dict[str, Any]) -> Manifest:
        """The manifest for a run with ``settings``: the folder's frames listed when its
        manifest has the same settings, none otherwise."""
        try:
            old = read_manifest(folder)
        except DamagedManifest as e:  # never a dead folder: its frames are rendered again
            print(f"bump-render: warning: {e}: its frames are rendered again", file=sys.stderr)
            old = None
        same = old is not None and old.get("settings") == settings
        return cls(folder, settings, set(old["frames"]) if old is not None and same else set())

    def keeps(self, frame: int, path: Path, fmt: str) -> bool:
        """Whether a frame already written under these settings can stay."""
        return frame in self.frames and is_whole(path, fmt)

    def forget(self, frames: Iterable[int]) -> None:
        self.frames.difference_update(frames)

    def add(self, frame: int) -> None:
        self.frames.add(frame)
        self.save()

    def save(self) -> None:
        """Write the manifest atomically and durably (OSError if it cannot)."""
        path = self.folder / MANIFEST_NAME
        tmp = path.with_name(f".{MANIFEST_NAME}.part")
        data = json.dumps({"settings": self.settings, "frames": sorted(self.frames)},
                          indent=1, sort_keys=True).encode("utf-8")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
            finally:
                os.close(fd)
            commit(tmp, path)
        except OSError:
            discard(tmp)
            raise


@dataclass
class FrameBatch:
    """Frames rendered whole under temporary names (:meth:`add`), given their own names
    together (:meth:`commit`) once ``seconds`` have passed since the last batch.

    With ``seconds`` > 0 a batch is named on a thread of its own while the next frames
    render, in order, at most ``MAX_BATCHES_IN_FLIGHT`` batches behind: its frames fsync'd
    together (on ``SYNC_THREADS`` threads, so they share the file system's journal commits),
    then listed, then renamed; the folder's fsync that makes the names durable is the next
    batch's (the manifest's) or the end's. A batch it could not name stops the run at the
    next :meth:`add` (FrameWriteError naming the frame). With 0, or while the disk is nearly
    full (:func:`_roomy`), each frame is named at once and durably, on the caller's thread.
    Used as a context manager, the frames still waiting get their names however the block
    ends (a frame that failed, Ctrl-C), and it returns when every name is durable."""

    manifest: Manifest
    seconds: float
    clock: Callable[[], float] = time.monotonic
    named: set[int] = field(default_factory=set)  # the frames given their names so far
    waiting: list[Rendered] = field(default_factory=list)
    since: float = field(default=0.0, init=False)
    _namer: ThreadPoolExecutor | None = field(default=None, init=False)
    _syncer: ThreadPoolExecutor | None = field(default=None, init=False)
    _in_flight: list[Future[None]] = field(default_factory=list, init=False)

    def __post_init__(self) -> None:
        self.since = self.clock()
        if self.seconds > 0:
            self._namer = ThreadPoolExecutor(1, thread_name_prefix="bump-render-frames")
            self._syncer = ThreadPoolExecutor(SYNC_THREADS, thread_name_prefix="bump-render-sync")

    def __enter__(self) -> FrameBatch:
        return self

    def __exit__(self, kind: type[BaseException] | None, *rest: object) -> None:
        try:
            self.finish()
        except FrameWriteError:
            if kind is None:
                raise
            # else the error that ended the block is the one to report

    def add(self, frame: int, tmp: Path, path: Path) -> None:
        """Take frame ``frame``, whole at ``tmp``, for ``path``."""
        self._raise_failure(block=False)
        self.waiting.append(Rendered(frame, tmp, path))
        if not _roomy(self.manifest.folder, tmp):
            self.commit(at_once=True)
        elif self.clock() - self.since >= self.seconds:
            self.commit()

    def commit(self, at_once: bool = False) -> None:
        """Give the waiting frames their names: on the naming thread if there is one, else
        or ``at_once`` here and now, durably (after the batches handed over)."""
        batch, self.waiting = self.waiting, []
        self.since = self.clock()
        if not batch:
            return
        if self._namer is None or at_once:
            self.settle()
            _name(batch, self.manifest, self.named, None)
            fsync_dir(self.manifest.folder)
            return
        self._in_flight.append(self._namer.submit(_name, batch, self.manifest, self.named,
                                                  self._syncer))
        if len(self._in_flight) > MAX_BATCHES_IN_FLIGHT:
            self._raise_failure(block=True)

    def finish(self) -> None:
        """Name the waiting frames and wait until every name is durable (FrameWriteError for
        the first batch that could not be named)."""
        try:
            self.commit()
        finally:
            for pool in (self._namer, self._syncer):
                if pool is not None:
                    pool.shutdown(wait=True)
        self.settle()
        fsync_dir(self.manifest.folder)

    def settle(self) -> None:
        """Wait until every batch handed over is named (FrameWriteError for the first that
        could not be)."""
        while self._in_flight:
            self._raise_failure(block=True)

    def _raise_failure(self, block: bool) -> None:
        """Forget the batches named; the error of the first that failed (``block``: wait for
        the oldest first)."""
        while self._in_flight and (block or self._in_flight[0].done()):
            self._in_flight.pop(0).result()
            block = False


def _roomy(folder: Path, tmp: Path) -> bool:
    """Whether the disk has room to spare for batches: a full disk must not keep a batch of
    frames written whole from being listed (then each frame is named at once, and a full disk
    keeps every frame that fit)."""
    try:
        st = os.statvfs(folder)
        need = max(BATCH_MIN_FREE, BATCH_FREE_FRAMES * os.stat(tmp).st_size)
    except (OSError, AttributeError):  # no statvfs (Windows): no batches
        return False
    return st.f_bavail * st.f_frsize >= need


class Rendered(NamedTuple):
    """A frame written whole under its temporary name, waiting for its own."""

    frame: int
    tmp: Path
    path: Path


def _name(batch: list[Rendered], manifest: Manifest, named: set[int],
          syncer: ThreadPoolExecutor | None) -> None:
    """Each frame's data on disk (a crash leaves no torn frame; on ``syncer``'s threads all at
    once), then the manifest lists the batch (durably), then each frame takes its name."""
    _sync_all(batch, syncer)
    new = {r.frame for r in batch} - manifest.frames
    manifest.frames.update(new)
    _list_and_rename(batch, manifest, new)
    named.update(r.frame for r in batch)


def _sync_all(batch: list[Rendered], syncer: ThreadPoolExecutor | None) -> None:
    """fsync each frame of the batch (FrameWriteError for the first that fails, the batch
    dropped)."""
    if syncer is None:
        for r in batch:
            try:
                fsync_file(r.tmp)
            except OSError as e:
                _sync_failed(batch, r, e)
        return
    synced = [syncer.submit(fsync_file, r.tmp) for r in batch]
    wait(synced)
    for r, done in zip(batch, synced, strict=True):
        error = done.exception()
        if error is not None:
            _sync_failed(batch, r, error)


def _sync_failed(batch: list[Rendered], r: Rendered, error: BaseException) -> NoReturn:
    if not isinstance(error, OSError):
        raise error
    _drop(batch)
    raise _write_failed(r.frame, r.path, error) from None


def _list_and_rename(batch: list[Rendered], manifest: Manifest, new: set[int]) -> None:
    """An earlier file of each name goes, the manifest lists the batch (durably: its folder
    fsync'd, which also makes the earlier batches' names durable), then each frame takes its
    name: a frame under its name is listed."""
    at = batch[0]  # the frame being written, for the message
    try:
        for at in batch:
            discard(at.path)
        at = batch[0]
        manifest.save()
        for at in batch:
            os.replace(at.tmp, at.path)
    except (OSError, FrameWriteError) as e:
        manifest.frames.difference_update(new)
        _drop(batch)
        if isinstance(e, FrameWriteError):
            raise
        raise _write_failed(at.frame, at.path, e) from None


def _drop(batch: list[Rendered]) -> None:
    for r in batch:
        discard(r.tmp)


def _write_failed(frame: int, path: Path, e: OSError) -> FrameWriteError:
    return FrameWriteError(f"frame {frame}: writing {path.name} failed: "
                           f"{why(path.parent, e)}")
