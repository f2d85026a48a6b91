"""The frame-record hook: tell a recorder on a serial line to record each rendered frame.

In 1987 ``bump`` rendered a frame into the Ikonas frame buffer and then ran (report, Appendix C
§7 and §4.2.7)::

    echo \\' > /dev/ttyh4; sleep 6

that is, it sent a single quote and a newline to the Lyon/Lamb VAS-IV controller on
``/dev/ttyh4`` and gave the video recorder six seconds to lay the frame down on tape.  This
module does the same for any device pyserial can reach, and adds what the 1987 loop lacked:

* **an acknowledgement** (optional): wait until the recorder answers ``ack`` instead of
  sleeping blindly, with a per-frame ``timeout`` and ``retries``;
* **a journal** beside the output (``<output dir>/bump-record.journal``), one fsync'd line per
  frame the recorder confirmed, so an interrupted run resumes at the first unconfirmed frame:
  no frame lost, and at most one recorded twice — the frame whose command was sent but whose
  confirmation never came (a kill during the acknowledgement), which ``resume`` decides:
  ``"resend"`` (the default: it may then be on the tape twice) or ``"skip"`` (it is taken as
  recorded: missing from the tape if the recorder did not record it);
* **clear failures**: every fault raises :class:`RecordError` naming the frame and what
  happened (the port cannot be opened, the port vanished, no answer after the retries, a wrong
  answer, quoting the bytes received);
* **defaults from** ``~/.config/bump/bumprc.toml`` (the report's §5.1 ``.bumprc`` wish), see
  :func:`load_config`.

Typical use by a renderer::

    confirmed = confirmed_frames(journal_for(output_dir))
    with Recorder("/dev/ttyUSB0", ack=b"OK\\n", timeout=20, retries=1) as recorder:
        for frame in frames:
            path = render(frame)                  # skipped if the file already exists
            recorder.record(frame, path)          # skipped if the journal has the frame

Nothing here imports ``bpy`` (and ``serial`` only when a port is opened), so the module is
importable and testable without Blender; :func:`attach_to_blender` is the one Blender-facing
function and imports ``bpy`` itself.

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

import argparse
import logging
import os
import re
import sys
import time
import tomllib
from collections.abc import Callable, Collection, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

__all__ = [
    "CONFIG_ENV",
    "DEFAULT_BAUD",
    "DEFAULT_RESUME",
    "DEFAULT_RETRIES",
    "DEFAULT_SEND",
    "DEFAULT_TIMEOUT",
    "DEFAULT_WAIT",
    "JOURNAL_NAME",
    "RESUME_CHOICES",
    "ConfigError",
    "Journal",
    "RecordError",
    "Recorder",
    "add_record_arguments",
    "attach_to_blender",
    "config_path",
    "confirmed_frames",
    "first_unconfirmed",
    "format_bytes",
    "frames_in_doubt",
    "journal_for",
    "load_config",
    "parse_bytes",
    "recorder_from_args",
]

log = logging.getLogger(__name__)

DEFAULT_BAUD = 9600
DEFAULT_SEND = b"'\n"  # the report's VAS-IV record command: echo \' > /dev/ttyh4
DEFAULT_WAIT = 6.0  # ... ; sleep 6
DEFAULT_TIMEOUT = 30.0  # per attempt, when an acknowledgement is expected
# No re-send by default: a recorder that did record but whose answer was lost would record the
# frame twice.  Retries are for links known to drop commands.
DEFAULT_RETRIES = 0
# What a resumed run does with the frame whose command was sent but never confirmed
RESUME_CHOICES = ("resend", "skip")
DEFAULT_RESUME = "resend"  # a frame twice on the tape rather than one missing
JOURNAL_NAME = "bump-record.journal"
FRAME_PLACEHOLDER = b"{frame}"

# The port is read in short slices so that the per-frame deadline is kept to within this many
# seconds without reconfiguring the port for every read (which costs a tcsetattr on a tty and a
# network negotiation on rfc2217://).
_POLL = 0.05
# After a byte that cannot be the start of the acknowledgement, how long to keep reading so
# that the error message can quote the whole wrong answer rather than its first byte.
_GRACE = 0.1


class RecordError(Exception):
    """Recording a frame failed; the message names the frame and what happened.

    ``reason`` is one of ``"open"`` (the port cannot be opened), ``"vanished"`` (the port went
    away: a read or write failed), ``"timeout"`` (no acknowledgement after all the attempts),
    ``"wrong-answer"`` (the recorder sent bytes that are not the acknowledgement; they are in
    ``received``) and ``"closed"`` (``record`` called on a closed Recorder).
    """

    def __init__(self, message: str, *, reason: str, frame: int | None = None,
                 received: bytes = b""):
        super().__init__(message)
        self.reason = reason
        self.frame = frame
        self.received = received


class ConfigError(ValueError):
    """The bumprc file is not valid TOML or holds a key or value bump does not understand."""


# --------------------------------------------------------------------------------------------
# Bytes on the command line: "\\'\\n" -> b"'\n"

_ESCAPES = {
    "\\": b"\\", "'": b"'", '"': b'"', "n": b"\n", "r": b"\r", "t": b"\t", "0": b"\0",
    "a": b"\a", "b": b"\b", "f": b"\f", "v": b"\v", "e": b"\x1b",
}


def parse_bytes(text: str | bytes) -> bytes:
    r"""Turn a command-line or config string with backslash escapes into bytes.

    ``\n \r \t \0 \a \b \f \v \\ \' \"``, ``\e`` (ESC) and ``\xHH`` are understood; other
    characters stand for themselves (non-ASCII ones in UTF-8).  Shells make the report's
    command awkward to type, so ``"'\n"`` and ``"\'\n"`` both give ``b"'\n"``.
    Raises ValueError on an unknown or incomplete escape, rather than guessing.  Bytes are
    returned unchanged (already parsed, e.g. from :func:`load_config`).
    """
    if isinstance(text, bytes | bytearray):
        return bytes(text)
    out = bytearray()
    i = 0
    while i < len(text):
        ch = text[i]
        if ch != "\\":
            out += ch.encode("utf-8")
            i += 1
            continue
        if i + 1 >= len(text):
            raise ValueError(f"{text!r}: a lone backslash at the end")
        esc = text[i + 1]
        if esc == "x":
            digits = text[i + 2:i + 4]
            if len(digits) != 2 or not all(c in "0123456789abcdefABCDEF" for c in digits):
                raise ValueError(f"{text!r}: \\x needs two hex digits")
            out.append(int(digits, 16))
            i += 4
        elif esc in _ESCAPES:
            out += _ESCAPES[esc]
            i += 2
        else:
            raise ValueError(f"{text!r}: unknown escape \\{esc}")
    return bytes(out)


def format_bytes(data: bytes) -> str:
    """The inverse of :func:`parse_bytes` for messages: ``b"'\\n"`` -> ``'\\n``."""
    out = []
    names = {v[0]: k for k, v in _ESCAPES.items() if k not in "'\"0"}
    for byte in data:
        if byte in names:
            out.append("\\" + names[byte])
        elif 0x20 <= byte < 0x7F:
            out.append(chr(byte))
        else:
            out.append(f"\\x{byte:02x}")
    return "".join(out)


# --------------------------------------------------------------------------------------------
# The journal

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
            text = journal.path.read_text(encoding="utf-8", errors="replace")
        except FileNotFoundError:
            return journal
        # splitlines(keepends) so that an unterminated (torn) last line fails the patterns,
        # which all require the newline.
        for line in text.splitlines(keepends=True):
            match = _CONFIRMED_LINE.fullmatch(line)
            if match:
                frame = int(match.group(1))
                journal.confirmed.add(frame)
                journal.in_doubt.discard(frame)
                continue
            match = _SENT_LINE.fullmatch(line)
            if match and int(match.group(1)) not in journal.confirmed:
                journal.in_doubt.add(int(match.group(1)))
                continue
            match = _SKIPPED_LINE.fullmatch(line)
            if match:
                journal.skipped.add(int(match.group(1)))
                journal.in_doubt.discard(int(match.group(1)))
        return journal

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


def _print_report(message: str) -> None:
    print(f"bump: recording: {message}", file=sys.stderr, flush=True)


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


# --------------------------------------------------------------------------------------------
# The recorder


def _port_errors() -> tuple[type[BaseException], ...]:
    # serial.SerialException is an OSError; termios.error (tcflush on a vanished tty, raised
    # by reset_input_buffer) is not.
    try:
        import termios
    except ImportError:
        return (OSError,)
    return (OSError, termios.error)


class Recorder:
    """A recorder on a serial line (or anything else pyserial's URLs reach).

    ``url`` is a device (``/dev/ttyUSB0``, ``COM3``) or a pyserial URL (``loop://``,
    ``socket://host:port``, ``rfc2217://host:port``).  The port is opened at once (unless
    ``do_not_open``), so that a wrong port fails before hours of rendering, not after.
    ``baud`` is the serial speed (network URLs ignore it).

    For each frame, :meth:`record` sends ``send`` (``{frame}`` in it is replaced by the frame
    number, for controllers that take a frame address), then either waits until the recorder
    sends ``ack`` or, when ``ack`` is None, sleeps ``wait`` seconds as the 1987 loop did.
    ``timeout`` bounds each attempt (and each write); on a timeout the command is sent again,
    up to ``retries`` more times.  A wrong answer is not retried: the recorder has spoken.

    ``journal`` is the journal file; by default each frame's journal is
    :func:`journal_for` its file, i.e. ``bump-record.journal`` in the output directory.

    ``resume`` is what to do with a frame the journal has in doubt (sent, never confirmed):
    ``"resend"`` or ``"skip"`` (see the module's docstring); ``report`` receives the sentence
    saying which (default: printed on stderr).
    """

    def __init__(self, url: str, baud: int = DEFAULT_BAUD, send: bytes = DEFAULT_SEND,
                 ack: bytes | None = None, wait: float = DEFAULT_WAIT,
                 timeout: float = DEFAULT_TIMEOUT, retries: int = DEFAULT_RETRIES,
                 journal: str | os.PathLike[str] | None = None,
                 do_not_open: bool = False, resume: str = DEFAULT_RESUME,
                 report: Callable[[str], None] | None = None) -> None:
        if not send:
            raise ValueError("send must be at least one byte")
        if ack is not None and not ack:
            ack = None  # an empty acknowledgement means "do not wait for one"
        if wait < 0:
            raise ValueError(f"wait must be >= 0, not {wait}")
        if timeout <= 0:
            raise ValueError(f"timeout must be > 0, not {timeout}")
        if retries < 0:
            raise ValueError(f"retries must be >= 0, not {retries}")
        if resume not in RESUME_CHOICES:
            raise ValueError(f"resume must be one of {', '.join(RESUME_CHOICES)}, not {resume!r}")
        self.resume = resume
        self.report = report or _print_report
        self.url = url
        self.baud = baud
        self.send = bytes(send)
        self.ack = None if ack is None else bytes(ack)
        self.wait = wait
        self.timeout = timeout
        self.retries = retries
        self.journal = None if journal is None else Path(journal)
        self.error: RecordError | None = None  # the failure that stopped recording, if any
        self._port: Any = None
        self._journals: dict[Path, Journal] = {}
        if not do_not_open:
            self.open()

    def __repr__(self) -> str:
        ack = "None" if self.ack is None else repr(self.ack)
        return (f"{self.__class__.__name__}(url={self.url!r}, baud={self.baud}, "
                f"send={self.send!r}, ack={ack}, wait={self.wait}, timeout={self.timeout}, "
                f"retries={self.retries}, open={self.is_open})")

    @property
    def is_open(self) -> bool:
        """True while the port is open."""
        return self._port is not None

    def open(self) -> None:
        """Open the port; raises RecordError(reason="open") if it cannot be opened."""
        if self._port is not None:
            return
        try:
            import serial  # lazily: journal and config helpers work without pyserial
        except ImportError as exc:
            raise RecordError(f"cannot open the recorder port {self.url!r}: pyserial is not "
                              f"installed ({exc})", reason="open") from exc
        try:
            self._port = serial.serial_for_url(self.url, baudrate=self.baud,
                                               timeout=_POLL, write_timeout=self.timeout)
        except (ValueError, *_port_errors()) as exc:
            # pyserial raises ValueError for malformed URLs and settings
            raise RecordError(f"cannot open the recorder port {self.url!r} (no frame was "
                              f"recorded): {exc}", reason="open") from exc

    def close(self) -> None:
        """Close the port (again is harmless)."""
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except _port_errors():
                pass  # a vanished port may fail to close; there is nothing left to release

    def __enter__(self) -> Recorder:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def journal_of(self, path: str | os.PathLike[str]) -> Journal:
        """The (cached) journal that records the frame file ``path``."""
        where = self.journal if self.journal is not None else journal_for(path)
        journal = self._journals.get(where)
        if journal is None:
            journal = self._journals[where] = Journal.read(where)
        return journal

    def confirmed(self, path: str | os.PathLike[str] | None = None) -> set[int]:
        """Frames confirmed in the journal :meth:`record` uses: this Recorder's ``journal``
        if it was given one, else the journal of the frame file (or output directory)
        ``path``, which is then required."""
        if self.journal is not None:
            journal = self.journal_of(self.journal)
        elif path is None:
            raise ValueError("confirmed() needs a path when the Recorder has no journal")
        else:
            journal = self.journal_of(path)
        return journal.confirmed | journal.skipped

    def command_for(self, frame: int) -> bytes:
        """The bytes sent to record ``frame``."""
        return self.send.replace(FRAME_PLACEHOLDER, str(frame).encode("ascii"))

    def record(self, frame: int, path: str | os.PathLike[str]) -> bool:
        """Record ``frame`` (whose file is ``path``) and journal it once it is confirmed.

        Returns False, sending nothing, if the journal already lists the frame as confirmed
        or skipped (a resumed run), or if it is in doubt and ``resume`` is "skip"; True once
        the recorder confirmed it.  Raises RecordError on any fault; the frame is then not
        journalled, so a re-run records it again.
        """
        journal = self.journal_of(path)
        if journal.done(frame):
            return False
        if self._port is None:
            raise self._fail(RecordError(f"frame {frame}: the recorder port {self.url!r} is "
                                         f"not open", reason="closed", frame=frame))
        name = os.path.basename(os.fspath(path))
        if frame in journal.in_doubt and not self._resend(journal, frame, name):
            return False
        command = self.command_for(frame)
        journal.mark_sent(frame, name)
        attempts = 1 + self.retries
        received = b""
        problem = ""
        for attempt in range(1, attempts + 1):
            if not self._send(frame, command):
                problem = f"could not send {command!r} within {self.timeout:g} s (line blocked)"
                log.info("frame %d: %s (attempt %d of %d)", frame, problem, attempt, attempts)
                continue
            if self.ack is None:
                time.sleep(self.wait)
                break
            confirmed, received = self._wait_for_ack(frame)
            if confirmed:
                break
            got = "nothing" if not received else f"only {received!r}"
            problem = (f"no acknowledgement within {self.timeout:g} s (sent {command!r}, "
                       f"waiting for {self.ack!r}, received {got})")
            log.info("frame %d: %s (attempt %d of %d)", frame, problem, attempt, attempts)
        else:
            raise self._fail(RecordError(
                f"frame {frame}: the recorder on {self.url!r} timed out after {attempts} "
                f"attempt{'s' if attempts > 1 else ''}: {problem}",
                reason="timeout", frame=frame, received=received))
        journal.mark_confirmed(frame, name)
        return True

    def _resend(self, journal: Journal, frame: int, name: str) -> bool:
        """Say what a resume does with a frame in doubt; whether to send it again."""
        doubt = (f"frame {frame}: its record command was sent but never confirmed (the run "
                 f"stopped during the acknowledgement)")
        if self.resume == "skip":
            journal.mark_skipped(frame, name)
            self.report(f"{doubt}; not sent again (resume: skip): it is on the tape once, or "
                        f"missing if the recorder did not record it")
            return False
        self.report(f"{doubt}; sending it again (resume: resend): the tape may hold it twice")
        return True

    def _send(self, frame: int, command: bytes) -> bool:
        """Send ``command``; False on a write timeout, RecordError if the port vanished."""
        import serial

        try:
            # Drop stale input (a late answer to an earlier attempt, line noise) so that only
            # an answer to this command can confirm it.
            self._port.reset_input_buffer()
            self._port.write(command)
            # No flush(): on POSIX it is tcdrain, which has no timeout and can hang forever on
            # a stuck line; write() has handed the bytes to the driver, which is enough.
        except serial.SerialTimeoutException:
            return False
        except _port_errors() as exc:
            raise self._vanished(frame, "sending the record command", exc) from exc
        return True

    def _wait_for_ack(self, frame: int) -> tuple[bool, bytes]:
        """Read until the acknowledgement arrives (True) or the time is up (False).

        Returns what was received as well.  Bytes that cannot begin the acknowledgement are a
        wrong answer: RecordError at once, quoting them.
        """
        assert self.ack is not None
        ack = self.ack
        received = b""
        deadline = time.monotonic() + self.timeout
        try:
            while time.monotonic() < deadline:
                received += self._port.read(len(ack) - len(received))
                if received == ack:
                    return True, received
                if not ack.startswith(received):
                    received += self._read_rest()
                    raise self._fail(RecordError(
                        f"frame {frame}: the recorder on {self.url!r} answered {received!r} "
                        f"instead of {ack!r}", reason="wrong-answer", frame=frame,
                        received=received))
        except _port_errors() as exc:
            raise self._vanished(frame, "waiting for the acknowledgement", exc) from exc
        return False, received

    def _read_rest(self) -> bytes:
        # Collect the rest of a wrong answer (up to a line) for the message.
        rest = b""
        deadline = time.monotonic() + _GRACE
        while time.monotonic() < deadline and not rest.endswith(b"\n") and len(rest) < 200:
            rest += self._port.read(1)
        return rest

    def _vanished(self, frame: int, doing: str, exc: BaseException) -> RecordError:
        self.close()
        # termios.error prints as a bare tuple, "(5, 'Input/output error')"
        args = getattr(exc, "args", ())
        if not isinstance(exc, OSError) and len(args) == 2 and isinstance(args[0], int):
            why = f"[Errno {args[0]}] {args[1]}"
        else:
            why = str(exc)
        return self._fail(RecordError(
            f"frame {frame}: the recorder port {self.url!r} vanished while {doing}: {why}",
            reason="vanished", frame=frame))

    def _fail(self, error: RecordError) -> RecordError:
        self.error = error
        return error


# --------------------------------------------------------------------------------------------
# ~/.config/bump/bumprc.toml

CONFIG_ENV = "BUMP_CONFIG"

# The keys bumprc.toml may hold, with their TOML types.  Every key is optional; the command
# line overrides them.  [render] is read by the renderer (cli/render.py), [record] here.
RENDER_KEYS: dict[str, tuple[type, ...]] = {
    "engine": (str,),  # "eevee", "cycles" or "workbench"              (--engine)
    "resolution": (str,),  # "WxH", e.g. "1920x1080"                    (--resolution)
    "samples": (int,),  # render samples                                (--samples)
    "fps": (int, float),  # frames per second of the video              (--fps)
    "format": (str,),  # "png" or "exr"                                 (--format)
    "overwrite": (bool,),  # re-render frames whose files exist         (--overwrite)
    "allow_exec": (bool,),  # let mexecute run shell commands           (--allow-exec)
}
RECORD_KEYS: dict[str, tuple[type, ...]] = {
    "url": (str,),  # the recorder's port or pyserial URL; unset: no recording (--record)
    "baud": (int,),  # 9600                                             (--record-baud)
    "send": (str,),  # record command with escapes, "'\\n"             (--record-send)
    "ack": (str,),  # acknowledgement with escapes; "" or unset: sleep `wait` (--record-ack)
    "wait": (int, float),  # seconds to wait when there is no ack, 6  (--record-wait)
    "timeout": (int, float),  # seconds per attempt, 30               (--record-timeout)
    "retries": (int,),  # re-sends after a timeout, 0                 (--record-retries)
    "resume": (str,),  # a frame sent, never confirmed: "resend" or "skip" (--record-resume)
}
_CHOICES = {("render", "engine"): ("eevee", "cycles", "workbench"),
            ("render", "format"): ("png", "exr"), ("record", "resume"): RESUME_CHOICES}


def config_path() -> Path:
    """Where the bumprc lives: ``$BUMP_CONFIG``, else ``$XDG_CONFIG_HOME/bump/bumprc.toml``
    (``~/.config/bump/bumprc.toml`` when XDG_CONFIG_HOME is unset)."""
    override = os.environ.get(CONFIG_ENV)
    if override:
        return Path(override).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join("~", ".config")
    return Path(base).expanduser() / "bump" / "bumprc.toml"


def load_config(path: str | os.PathLike[str] | None = None) -> dict[str, dict[str, Any]]:
    """Read the bumprc (see :func:`config_path`) into ``{"render": {...}, "record": {...}}``.

    Example ``~/.config/bump/bumprc.toml``::

        [render]
        engine = "cycles"
        resolution = "1280x720"
        samples = 64

        [record]
        url = "/dev/ttyUSB0"
        send = "'\\n"       # the VAS-IV command (TOML needs the backslash doubled)
        ack = "OK\\r\\n"    # wait for this answer instead of sleeping `wait` seconds
        timeout = 20
        retries = 1

    Only keys present are returned: callers keep their own defaults for the rest.  ``send``
    and ``ack`` come back as bytes (escapes resolved by :func:`parse_bytes`; an empty ``ack``
    as None).  A missing file gives empty sections; a file that is not valid TOML, or an
    unknown section, key, type or value, raises ConfigError naming the file.
    """
    where = Path(path).expanduser() if path is not None else config_path()
    result: dict[str, dict[str, Any]] = {"render": {}, "record": {}}
    try:
        with open(where, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        if path is not None or os.environ.get(CONFIG_ENV):
            # a file the user named explicitly should exist
            raise ConfigError(f"{where}: no such config file") from None
        return result
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    schemas = {"render": RENDER_KEYS, "record": RECORD_KEYS}
    for section, table in data.items():
        if section not in schemas:
            raise ConfigError(f"{where}: unknown section [{section}] "
                              f"(known: {', '.join(f'[{s}]' for s in schemas)})")
        if not isinstance(table, dict):
            raise ConfigError(f"{where}: {section} must be a [{section}] table")
        for key, value in table.items():
            result[section][key] = _config_value(where, section, key, value, schemas[section])
    return result


def _config_value(where: Path, section: str, key: str, value: Any,
                  schema: Mapping[str, tuple[type, ...]]) -> Any:
    if key not in schema:
        raise ConfigError(f"{where}: unknown key {key!r} in [{section}] "
                          f"(known: {', '.join(schema)})")
    types = schema[key]
    # bool is an int in Python, but `retries = true` is a mistake, not 1
    if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
        wanted = {(str,): "a string", (int,): "an integer", (bool,): "true or false",
                  (int, float): "a number"}[types]
        raise ConfigError(f"{where}: [{section}] {key} must be {wanted}, not {value!r}")
    choices = _CHOICES.get((section, key))
    if choices and value not in choices:
        raise ConfigError(f"{where}: [{section}] {key} must be one of {', '.join(choices)}, "
                          f"not {value!r}")
    if section == "render" and key == "resolution" and not re.fullmatch(r"\d+x\d+", value):
        raise ConfigError(f"{where}: [render] resolution must look like 1920x1080, "
                          f"not {value!r}")
    if section == "render" and key in ("samples", "fps") and value <= 0:
        raise ConfigError(f"{where}: [render] {key} must be positive, not {value!r}")
    if section == "record":
        if key in ("send", "ack"):
            try:
                value = parse_bytes(value)
            except ValueError as exc:
                raise ConfigError(f"{where}: [record] {key}: {exc}") from exc
            if key == "ack" and not value:
                value = None
            if key == "send" and not value:
                raise ConfigError(f"{where}: [record] send must not be empty")
        elif key in ("baud", "timeout") and value <= 0:
            raise ConfigError(f"{where}: [record] {key} must be positive, not {value!r}")
        elif key in ("wait", "retries") and value < 0:
            raise ConfigError(f"{where}: [record] {key} must not be negative, not {value!r}")
    return value


# --------------------------------------------------------------------------------------------
# Command line


def add_record_arguments(parser: argparse.ArgumentParser,
                         defaults: Mapping[str, Any] | None = None) -> argparse._ArgumentGroup:
    """Add ``--record URL`` and its ``--record-*`` options to ``parser``.

    ``defaults`` is the ``[record]`` section of :func:`load_config`; the command line
    overrides it.  ``--no-record`` turns off a recorder configured in the bumprc.
    Build the Recorder with :func:`recorder_from_args`.
    """
    d = dict(defaults or {})
    group = parser.add_argument_group("frame recorder (the report's VAS-IV hook)")
    group.add_argument("--record", dest="record_url", metavar="URL", default=d.get("url"),
                       help="after each frame is written, tell the recorder on this serial "
                            "port or pyserial URL (/dev/ttyUSB0, socket://host:port, "
                            "rfc2217://host:port, loop://) to record it")
    group.add_argument("--no-record", dest="record_url", action="store_const", const=None,
                       help="do not record, even if the bumprc names a recorder")
    group.add_argument("--record-baud", type=int, metavar="BAUD",
                       default=d.get("baud", DEFAULT_BAUD),
                       help="serial speed (default %(default)s)")
    group.add_argument("--record-send", type=_bytes_arg, metavar="BYTES",
                       default=d.get("send", DEFAULT_SEND),
                       help="record command, with escapes such as \\n and \\x1b; {frame} is "
                            "replaced by the frame number (default: the VAS-IV's \"'\\n\")")
    group.add_argument("--record-ack", type=_bytes_arg, metavar="BYTES",
                       default=d.get("ack"),
                       help="wait until the recorder answers these bytes (escapes as above) "
                            "instead of waiting --record-wait seconds")
    group.add_argument("--record-wait", type=float, metavar="SECONDS",
                       default=d.get("wait", DEFAULT_WAIT),
                       help="without --record-ack, seconds to give the recorder per frame "
                            "(default %(default)s, as in 1987)")
    group.add_argument("--record-timeout", type=float, metavar="SECONDS",
                       default=d.get("timeout", DEFAULT_TIMEOUT),
                       help="seconds to wait for the acknowledgement, per attempt "
                            "(default %(default)s)")
    group.add_argument("--record-retries", type=int, metavar="N",
                       default=d.get("retries", DEFAULT_RETRIES),
                       help="send the command again up to N times after a timeout "
                            "(default %(default)s)")
    group.add_argument("--record-resume", choices=RESUME_CHOICES,
                       default=d.get("resume", DEFAULT_RESUME),
                       help="on resume, the frame whose command was sent but never confirmed "
                            "(a kill during the acknowledgement): send it again (it may be "
                            "recorded twice) or skip it (default %(default)s)")
    return group


def recorder_from_args(args: argparse.Namespace,
                       journal: str | os.PathLike[str] | None = None) -> Recorder | None:
    """The Recorder the options of :func:`add_record_arguments` ask for (opened), or None."""
    if not args.record_url:
        return None
    return Recorder(args.record_url, baud=args.record_baud, send=args.record_send,
                    ack=args.record_ack or None, wait=args.record_wait,
                    timeout=args.record_timeout, retries=args.record_retries,
                    journal=journal, resume=getattr(args, "record_resume", DEFAULT_RESUME))


def _bytes_arg(text: str) -> bytes:
    try:
        return parse_bytes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


# --------------------------------------------------------------------------------------------
# Blender


def attach_to_blender(recorder: Recorder,
                      on_error: Callable[[RecordError], None] | None = None
                      ) -> Callable[[], None]:
    """Record every frame Blender writes (F12 animation renders): a ``render_write`` handler.

    ``render_write`` runs right after each frame's file is written.  A handler cannot stop a
    render, so after the first RecordError the handler records nothing more (later frames on
    the tape after a gap would be worse than stopping): the error is kept in
    ``recorder.error`` and passed to ``on_error`` (default: print it).  Re-rendering resumes at
    the first unconfirmed frame through the journal.  Returns a function that detaches the
    handler.  Attaching again replaces the previous handler rather than adding a second one.
    """
    import bpy
    from bpy.app.handlers import persistent

    def report(error: RecordError) -> None:
        print(f"bump: recording stopped: {error}", file=sys.stderr)

    handle_error = on_error or report

    @persistent  # survive loading a .blend after the handler is attached
    def bump_record_render_write(scene: Any, *_args: Any) -> None:
        if recorder.error is not None:
            return
        frame = scene.frame_current
        try:
            recorder.record(frame, scene.render.frame_path(frame=frame))
        except RecordError as error:
            handle_error(error)

    handlers = bpy.app.handlers.render_write
    for handler in list(handlers):
        if getattr(handler, "__name__", "") == bump_record_render_write.__name__:
            handlers.remove(handler)
    handlers.append(bump_record_render_write)

    def detach() -> None:
        if bump_record_render_write in handlers:
            handlers.remove(bump_record_render_write)

    return detach
