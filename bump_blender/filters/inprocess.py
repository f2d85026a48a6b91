"""The project's own filters (``ugtrunc``, ``ugstar``, ``mkrobot``) run inside the process that
calls them, for mexecute commands that are exactly a pipeline of them (core/engine/execute.py
decides that, and runs everything else, and any run that does not end cleanly here, with
``/bin/sh`` as before). Starting a Python with numpy for each call cost ~0.3 s, which dominated
scenes that call a filter every frame (the report's octastar: 252 calls).

A filter run here reads its standard input from the bytes it is given (empty, as /dev/null is
in the shell) and its file arguments relative to the command's folder, through the package's
one reader (regular files only, capped); a /dev or /proc file is left to the shell. It hands its
text back; a run that would print anything on standard error, warn, or fail is reported as not
done (None), so that the shell runs the command and its real messages and exit status are what
the user sees. The caller (execute.run_command) holds a run here to the shell's deadline and
output cap, with the shell's messages.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from ..core.engine.execute import register_in_process
from . import mkrobot, ugstar, ugtrunc
from .command import IN_PROCESS

MAINS = {"ugtrunc": ugtrunc.main, "ugstar": ugstar.main, "mkrobot": mkrobot.main}


@dataclass
class _Call:
    stdin: bytes
    cwd: str
    out: str | None = None


def run_filter(name: str, argv: list[str], stdin: bytes, cwd: str) -> str | None:
    """The standard output of ``name argv`` (stdin given), or None if it did not end cleanly."""
    if any(w.startswith("--") and w != "--no-colors" for w in argv):  # --help prints; -- …
        return None
    call = _Call(stdin, cwd)
    token = IN_PROCESS.set(call)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            MAINS[name](argv)
    except Exception:
        return None
    finally:
        IN_PROCESS.reset(token)
    if caught:
        return None
    return call.out


def register() -> None:
    for name in MAINS:
        register_in_process(name, run_filter)


register()
