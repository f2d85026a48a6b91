"""The journal beside the frames (``bump-record.journal``): which frames the recorder has
confirmed, which are in doubt.

**The journal format.**  A UTF-8 text file, one line per event, fields separated by tabs::

    # bump record journal: frame, file, time confirmed
    # sent<TAB>12<TAB>frame_0012.png<TAB>2025-01-31T10:00:00.000+01:00
    12<TAB>frame_0012.png<TAB>2025-01-31T10:00:06.004+01:00

    # skipped<TAB>13<TAB>frame_0013.png<TAB>2025-01-31T10:02:00.000+01:00

A plain line is a frame the recorder confirmed (frame number, file name, ISO 8601 time).  A
``# sent`` line is written *before* the record command goes out, so a frame whose command was
sent but whose confirmation never made it into the journal (the renderer was killed while the
recorder was busy, or the run stopped on a timeout) is known to be *in doubt*
(:func:`frames_in_doubt`).  On resume the Recorder says what it does with it: with
``resume="resend"`` it sends the command again (the tape may hold the frame twice), with
``resume="skip"`` it does not and writes a ``# skipped`` line, after which the frame counts as
done.  Lines are only counted when they are complete (newline-terminated and well formed), so
a line torn by a crash is ignored.
"""

from __future__ import annotations

import os
import re
from collections.abc import Collection, Iterable
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from ..core.reading import FileReadError, read_limited

__all__ = ["JOURNAL_MAX_BYTES", "JOURNAL_NAME", "Journal", "JournalDamaged", "confirmed_frames",
           "first_unconfirmed", "frames_in_doubt", "journal_for"]

JOURNAL_NAME = "bump-record.journal"
JOURNAL_MAX_BYTES = 256 << 20  # three lines of ~80 bytes for each of max_frames frames
MAX_FRAME = 1_048_574  # Blender's own bound on a frame number (MAXFRAME)

_TIME = r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(?:\.\d{1,6})?(?:Z|[+-]\d\d:\d\d)"
_CONFIRMED_LINE = re.compile(rf"(-?\d+)\t([^\t\n]*)\t({_TIME})\n")
_SENT_LINE = re.compile(rf"# sent\t(-?\d+)\t([^\t\n]*)\t({_TIME})\n")
_SKIPPED_LINE = re.compile(rf"# skipped\t(-?\d+)\t([^\t\n]*)\t({_TIME})\n")
_HEADER = "# bump record journal: frame, file, time confirmed\n"


def journal_for(output: str | os.PathLike[str]) -> Path:
    """The journal for an output: ``<dir>/bump-record.journal``.

    ``output`` is a frame file (its directory is used), an existing directory, or a path
    ending in a separator (taken as a directory).
    """
    text = os.fspath(output)
    path = Path(text)
    if text.endswith(os.sep) or path.is_dir():
        return path / JOURNAL_NAME
    return path.parent / JOURNAL_NAME


@dataclass
class Journal:
    """An append-only journal file; ``confirmed``, ``in_doubt`` and ``skipped`` (frames in
    doubt that a resume chose not to send again) mirror its contents."""

    path: Path
    confirmed: set[int] = field(default_factory=set)
    in_doubt: set[int] = field(default_factory=set)
    skipped: set[int] = field(default_factory=set)
    # a torn last line has been closed off / the directory entry is on disk (see _append)
    _sealed: bool = field(default=False, init=False, repr=False)
    _dir_synced: bool = field(default=False, init=False, repr=False)

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Journal:
        """Read the journal at ``path``; a missing file is an empty journal."""
        journal = cls(Path(path))
        try:
            data = read_limited(journal.path, JOURNAL_MAX_BYTES, "a journal's cap")
        except (FileNotFoundError, NotADirectoryError):
            return journal
        except FileReadError as e:
            raise JournalDamaged(_damaged(journal.path, e)) from None
        # splitlines(keepends) so that an unterminated (torn) last line fails the patterns,
        # which all require the newline.
        for number, line in enumerate(data.decode("utf-8", "replace").splitlines(True), 1):
            try:
                journal._add(line)
            except ValueError:
                raise JournalDamaged(_damaged(journal.path, f"line {number}: a frame number "
                                              f"past ±{MAX_FRAME}")) from None
        return journal

    def _add(self, line: str) -> None:
        """Count one line of the journal (ValueError: a frame number out of range)."""
        for pattern, kind in ((_CONFIRMED_LINE, "confirmed"), (_SENT_LINE, "sent"),
                              (_SKIPPED_LINE, "skipped")):
            match = pattern.fullmatch(line)
            if match:
                frame = _frame_number(match.group(1))
                if kind == "confirmed":
                    self.confirmed.add(frame)
                    self.in_doubt.discard(frame)
                elif kind == "sent" and frame not in self.confirmed:
                    self.in_doubt.add(frame)
                elif kind == "skipped":
                    self.skipped.add(frame)
                    self.in_doubt.discard(frame)
                return

    def done(self, frame: int) -> bool:
        """Whether ``frame`` needs no record command: confirmed, or skipped on a resume."""
        return frame in self.confirmed or frame in self.skipped

    def mark_sent(self, frame: int, name: str) -> None:
        """Note that the record command for ``frame`` is about to be sent."""
        # Not fsync'd: the line must survive the renderer being killed, which the page cache
        # ensures; after a power cut losing it only loses the "in doubt" warning (the frame is
        # unconfirmed either way), and the fsync of the next confirmation writes it too.
        self._append(f"# sent\t{frame}\t{_clean(name)}\t{_now()}\n", durable=False)
        self.in_doubt.add(frame)

    def mark_confirmed(self, frame: int, name: str) -> None:
        """Note that the recorder confirmed ``frame`` (durable when this returns)."""
        self._append(f"{frame}\t{_clean(name)}\t{_now()}\n")
        self.confirmed.add(frame)
        self.in_doubt.discard(frame)

    def mark_skipped(self, frame: int, name: str) -> None:
        """Note that a resume did not send ``frame`` again (durable when this returns)."""
        self._append(f"# skipped\t{frame}\t{_clean(name)}\t{_now()}\n")
        self.skipped.add(frame)
        self.in_doubt.discard(frame)

    def _append(self, line: str, durable: bool = True) -> None:
        # One os.write per line: a killed process cannot tear a single write to a local file,
        # and fsync makes the line survive a power cut before the next frame is sent.
        self.path.parent.mkdir(parents=True, exist_ok=True)
        created = not self.path.exists()
        fd = os.open(self.path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            data = line.encode("utf-8")
            if created:
                data = _HEADER.encode("utf-8") + data
            elif not self._sealed:
                # A crash during a write (power loss) may leave a last line without its
                # newline; start ours on a fresh line so the fragment stays unparseable.
                if os.pread(fd, 1, max(os.fstat(fd).st_size - 1, 0)) not in (b"\n", b""):
                    data = b"\n" + data
            self._sealed = True
            os.write(fd, data)
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
        if durable and not self._dir_synced:
            _fsync_dir(self.path.parent)  # once per run: the file may be new
            self._dir_synced = True


def confirmed_frames(journal: str | os.PathLike[str]) -> set[int]:
    """The frames the journal at ``journal`` lists as confirmed by the recorder."""
    return Journal.read(journal).confirmed


def frames_in_doubt(journal: str | os.PathLike[str]) -> set[int]:
    """Frames whose record command was sent but never confirmed (the tape may hold them)."""
    return Journal.read(journal).in_doubt


def first_unconfirmed(frames: Iterable[int], confirmed: Collection[int]) -> int | None:
    """The first of ``frames`` (in the order given) not in ``confirmed``; None if all are."""
    for frame in frames:
        if frame not in confirmed:
            return frame
    return None


class JournalDamaged(ValueError):
    """The journal exists but cannot be read as one; ``str()`` is one line naming it and
    saying what to do (start over)."""


def _damaged(path: Path, why: object) -> str:
    reason = str(why).removeprefix(f"{path}: ")
    return (f"{path} is damaged ({reason}): start over by moving it away (every frame is then "
            "recorded again)")


def _frame_number(digits: str) -> int:
    if len(digits.lstrip("-")) > 8 or abs(int(digits)) > MAX_FRAME:
        raise ValueError(digits[:20])
    return int(digits)


def _clean(name: str) -> str:
    # Tabs and newlines would break the line format; file names with them are rare enough
    # that a lossy journal entry (it is only informative) is fine.
    return name.replace("\t", " ").replace("\n", " ").replace("\r", " ")


def _now() -> str:
    return datetime.now().astimezone().isoformat(timespec="milliseconds")


def _fsync_dir(directory: Path) -> None:
    # A new file's directory entry must reach the disk too, or a power cut can lose the file.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems (and Windows) cannot fsync a directory
    finally:
        os.close(fd)
