"""Command-line plumbing shared by ``ugtrunc``, ``ugstar`` and ``mkrobot``: argparse that
raises, numbers that must be finite, the input read through the package's one reader (a FILE
that is not a regular file is refused; run in process, a /dev or /proc file is left to the
shell), and one-line errors with exit status 2."""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import math
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import NoReturn, Protocol

import numpy as np

from ..core.errors import UfoError
from ..core.limits import DEFAULT_LIMITS
from ..core.reading import FileReadError, read_limited
from .polyhedra import PolyhedronError


class UsageError(Exception):
    """A bad command line (the message is printed as ``prog: message``, exit status 2)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises :class:`UsageError` instead of printing and exiting."""

    def error(self, message: str) -> NoReturn:
        usage = " ".join(self.format_usage().split()).removeprefix("usage: ")
        raise UsageError(f"{message} (usage: {usage})")


def join_number_values(argv: Sequence[str], options: Iterable[str]) -> list[str]:
    """``-d -1e-05`` as ``-d=-1e-05``: argparse takes a negative number in exponent form (as
    bump's ``$…$`` fields can print one) for an option, so glue numbers to their options."""
    options = set(options)
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in options and i + 1 < len(argv) and _is_number(argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return x


class InProcessCall(Protocol):
    """A filter's call inside the process that called it (filters/inprocess.py's _Call)."""

    stdin: bytes
    cwd: str
    out: str | None


# set while a filter runs inside the process that called it (filters/inprocess.py)
IN_PROCESS: contextvars.ContextVar[InProcessCall | None] = contextvars.ContextVar(
    "in_process", default=None)


def read_input(path: str | None) -> tuple[str, str, str | None]:
    """(text, name for messages, folder for includes) of a file, or of standard input if
    ``path`` is None or ``-``."""
    io = IN_PROCESS.get()
    if path is None or path == "-":
        data = sys.stdin.buffer.read() if io is None else io.stdin
        return data.decode("latin-1"), "<stdin>", None
    file = Path(path) if io is None else Path(io.cwd, path)
    if io is not None and _is_special(file):
        raise NotHere(path)  # /dev/stdin is the caller's stdin here, /dev/null in the shell
    try:
        data = read_limited(file, DEFAULT_LIMITS.max_text_bytes, "max_text_bytes")
    except OSError as e:
        raise UsageError(f"cannot read {path}: {e.strerror}") from None
    except FileReadError as e:
        raise UsageError(f"cannot read {path}: {str(e).removeprefix(f'{file}: ')}") from None
    return data.decode("latin-1"), path, str(file.parent)


class NotHere(Exception):
    """A file a filter run in process must leave to the shell (a /dev or /proc file)."""


def _is_special(file: Path) -> bool:
    """Whether ``file``, or any link on the way to it, is under /dev, /proc or /sys (whose
    /dev/stdin, /proc/self/fd/0 mean the process reading them)."""
    path = os.path.abspath(file)
    for _ in range(40):  # the kernel's own bound on links followed
        if path.startswith(("/dev/", "/proc/", "/sys/")):
            return True
        if not os.path.islink(path):
            return os.path.realpath(path).startswith(("/dev/", "/proc/", "/sys/"))
        path = os.path.join(os.path.dirname(path), os.readlink(path))
    return True


def run(prog: str, body: Callable[[], str]) -> int:
    """Run a command's ``body`` (which returns the UFO text to print): errors become
    ``prog: message`` on stderr and exit status 2, never a traceback (130 on an interrupt).
    Run in process, the text is handed over and any error goes to the caller."""
    io = IN_PROCESS.get()
    if io is not None:
        io.out = _finite_body(body)
        return 0
    try:
        text = _finite_body(body)
    except SystemExit as e:  # --help
        return e.code if isinstance(e.code, int) else 0
    except (UsageError, UfoError, PolyhedronError, ValueError) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # a bug of ours: still one line, not a traceback
        print(f"{prog}: internal error ({type(e).__name__}: {e})", file=sys.stderr)
        return 2
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into head: nothing more to say
        with contextlib.suppress(OSError, ValueError):  # so the flush at exit is quiet too
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    return 0


def _finite_body(body: Callable[[], str]) -> str:
    """``body()`` with numpy's overflows and invalid values raised at once, as one ValueError
    (not a page of RuntimeWarnings and then an internal error)."""
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return body()
    except (FloatingPointError, OverflowError) as e:
        raise ValueError("the numbers overflow (coordinates or option values too large for "
                         f"double precision: {e})") from None
