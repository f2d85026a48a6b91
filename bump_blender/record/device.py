"""The recorder on a serial line: :class:`Recorder` sends the record command for a frame,
waits for the acknowledgement (or a fixed time) and journals the frame once it is confirmed."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import RecordError
from .journal import Journal, journal_for
from .values import MAX_BAUD, MAX_RETRIES, bad_count, bad_seconds

__all__ = ["DEFAULT_BAUD", "DEFAULT_RESUME", "DEFAULT_RETRIES", "DEFAULT_SEND", "DEFAULT_TIMEOUT",
           "DEFAULT_WAIT", "FRAME_PLACEHOLDER", "RESUME_CHOICES", "Recorder"]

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
FRAME_PLACEHOLDER = b"{frame}"

# The port is read in short slices so that the per-frame deadline is kept to within this many
# seconds without reconfiguring the port for every read (which costs a tcsetattr on a tty and a
# network negotiation on rfc2217://).
_POLL = 0.05
# After a byte that cannot be the start of the acknowledgement, how long to keep reading so
# that the error message can quote the whole wrong answer rather than its first byte.
_GRACE = 0.1


def _print_report(message: str) -> None:
    print(f"bump: recording: {message}", file=sys.stderr, flush=True)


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
        problems = [f"{name} {problem}" for name, problem in (
            ("wait", bad_seconds(wait, zero=True)), ("timeout", bad_seconds(timeout, zero=False)),
            ("retries", bad_count(retries, 0, MAX_RETRIES)), ("baud", bad_count(baud, 1, MAX_BAUD)),
        ) if problem]
        if problems:  # before the port is opened and anything is sent or journalled
            raise ValueError("; ".join(problems))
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
        if self.journal is not None:
            self.journal_of(self.journal)  # JournalDamaged before the port is opened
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
        errors: tuple[type[BaseException], ...] = (ValueError, *_port_errors())
        try:
            self._port = serial.serial_for_url(self.url, baudrate=self.baud,
                                               timeout=_POLL, write_timeout=self.timeout)
        except errors as exc:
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
        args: tuple[Any, ...] = getattr(exc, "args", ())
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
