"""The command line: ``--record URL`` and its ``--record-*`` options, and the Recorder they
ask for."""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping
from typing import Any

from .codec import parse_bytes
from .device import (
    DEFAULT_BAUD,
    DEFAULT_RESUME,
    DEFAULT_RETRIES,
    DEFAULT_SEND,
    DEFAULT_TIMEOUT,
    DEFAULT_WAIT,
    RESUME_CHOICES,
    Recorder,
)

__all__ = ["add_record_arguments", "recorder_from_args"]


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
