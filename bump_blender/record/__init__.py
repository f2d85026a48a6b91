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

Nothing here imports ``bpy`` (and ``serial`` only when a port is opened), so the package is
importable and testable without Blender; the Blender side (the Output Properties panel and
``attach_to_blender``, a ``render_write`` hook) is :mod:`bump_blender.blender.record_panel`.

The package, one small module a job (one exception family, :mod:`.errors`):

* :mod:`.codec` -- bytes with backslash escapes (``parse_bytes``, ``format_bytes``);
* :mod:`.journal` -- the journal file and its format;
* :mod:`.device` -- the :class:`Recorder` on the serial line;
* :mod:`.config` -- the bumprc (``config_path``, ``load_config``, the ``[render]`` and
  ``[record]`` keys);
* :mod:`.arguments` -- ``--record URL`` and its options (``add_record_arguments``,
  ``recorder_from_args``).
"""

from __future__ import annotations

from .arguments import add_record_arguments, recorder_from_args
from .codec import format_bytes, parse_bytes
from .config import CONFIG_ENV, RECORD_KEYS, RENDER_KEYS, config_path, load_config
from .device import (
    DEFAULT_BAUD,
    DEFAULT_RESUME,
    DEFAULT_RETRIES,
    DEFAULT_SEND,
    DEFAULT_TIMEOUT,
    DEFAULT_WAIT,
    FRAME_PLACEHOLDER,
    RESUME_CHOICES,
    Recorder,
)
from .errors import ConfigError, RecordError
from .journal import (
    JOURNAL_NAME,
    Journal,
    JournalDamaged,
    confirmed_frames,
    first_unconfirmed,
    frames_in_doubt,
    journal_for,
)

__all__ = [
    "CONFIG_ENV",
    "DEFAULT_BAUD",
    "DEFAULT_RESUME",
    "DEFAULT_RETRIES",
    "DEFAULT_SEND",
    "DEFAULT_TIMEOUT",
    "DEFAULT_WAIT",
    "FRAME_PLACEHOLDER",
    "JOURNAL_NAME",
    "RECORD_KEYS",
    "RENDER_KEYS",
    "RESUME_CHOICES",
    "ConfigError",
    "Journal",
    "JournalDamaged",
    "RecordError",
    "Recorder",
    "add_record_arguments",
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
