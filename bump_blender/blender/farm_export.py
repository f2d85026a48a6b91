"""File ▸ Export ▸ Farm-ready .blend (bump): the open scene, its meval/mexecute geometry baked,
saved as a .blend that stock Blender renders on any farm (``blender -b FILE.blend -a``) with no
extension — what ``bump-render --save-blend`` writes, but from the session as the user has it
(their materials, camera, render settings).

The session is never changed: its data is written as a copy (quietly, through
``bpy.data.libraries.write``), and a child process (this Blender in the background, or this
Python with bpy) opens the copy, bakes every live import over the scene's
frame range (:mod:`.bake`), strips everything that could run code when the file is opened
(:func:`..cli.farm_blend.make_farm_ready`: semantics §21) and saves it
(:mod:`..cli.farm_export`). A mexecute runs in the
child only where it may run here: the import allowed it and Blender trusts this file now; the
child is then told to trust the copy (and, by the copy's trust text, approves those imports
again). Otherwise the export refuses before anything is written. The child runs as a job
(:class:`ExportJob`): it reports its progress, the operator shows it in the status bar and
Esc kills it; it is bounded by :data:`EXPORT_TIMEOUT`, its process group killed past it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

EXPORT_TIMEOUT = 3600.0  # s: the longest a child may bake and save
POLL_INTERVAL = 0.05  # s: how often a waiting export looks at its child
RESULT = "BUMP_FARM_EXPORT "  # the child's last line: what it left unbaked, or OK
PROGRESS = "BUMP_FARM_PROGRESS "  # the child's progress lines: "done/total"


class ExportError(Exception):
    """The export could not be made; the message says why (nothing was written)."""


def live_roots(bpy) -> list:
    """The roots of the scene's imports whose geometry the live handler rebuilds."""
    from .live import TEXT_PROP

    return [o for o in bpy.context.scene.objects if o.get(TEXT_PROP)]


def needs_trust(root) -> bool:
    """Whether baking ``root`` runs shell commands (its import allowed mexecute)."""
    from .live import stored_import

    return stored_import(root).options.allow_exec


class ExportJob:
    """One export running in its child: started at once (the copy written, the child
    launched), then polled (:meth:`poll`, :attr:`progress`) by the operator's timer or
    :meth:`wait`, or cancelled (:meth:`cancel`: the child's process group killed, nothing
    written). Raises ExportError from the constructor when a mexecute may not run."""

    def __init__(self, bpy, filepath: str, frames_output: str) -> None:
        from . import trust

        roots = live_roots(bpy)
        untrusted = [r.name for r in roots if needs_trust(r) and not trust.exec_allowed(r)]
        if untrusted:
            raise ExportError(f"{', '.join(untrusted)}: {trust.REFUSED}")
        scene = bpy.context.scene
        self.target = Path(bpy.path.abspath(filepath)).resolve()
        self.frames = (scene.frame_start, scene.frame_end)
        self.progress = 0.0  # 0 … 1: the child's bake, then its save
        self._tmp = tempfile.TemporaryDirectory(prefix="bump-farm-export-")
        copy = Path(self._tmp.name) / "session.blend"
        write_copy(bpy, copy)
        trusted = "trust" if any(needs_trust(r) for r in roots) else "no-trust"
        args = [str(copy), str(self.target), frames_output, str(self.frames[0]),
                str(self.frames[1]), trusted, scene.name]
        self._proc = subprocess.Popen(_child_command(bpy, args), stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True,
                                      start_new_session=True)
        self._started = time.monotonic()
        self._lines: list[str] = []
        self._errors: list[str] = []
        self._readers = [_reader(self._proc.stdout, self._heard),
                         _reader(self._proc.stderr, self._errors.append)]

    @property
    def pid(self) -> int:
        """The child's process id (its process group's too)."""
        return self._proc.pid

    @property
    def folder(self) -> Path:
        """The temporary folder of the session's copy (removed when the job ends)."""
        return Path(self._tmp.name)

    def _heard(self, line: str) -> None:
        if line.startswith(PROGRESS):
            self.progress = _fraction(line.removeprefix(PROGRESS))
        else:
            self._lines.append(line)

    def poll(self) -> bool:
        """Whether the child has ended (killed, with an ExportError to come, past
        :data:`EXPORT_TIMEOUT`)."""
        if self._proc.poll() is None:
            if time.monotonic() - self._started <= EXPORT_TIMEOUT:
                return False
            self._kill()
            self._errors.append(f"the export took over {EXPORT_TIMEOUT:g} s and was stopped")
        for reader in self._readers:
            reader.join(timeout=5)
        return True

    def wait(self) -> str:
        """Poll until the child ends; its :meth:`result`."""
        while not self.poll():
            time.sleep(POLL_INTERVAL)
        return self.result()

    def cancel(self) -> None:
        """Stop the child (its whole process group) and clean up; nothing is written."""
        if self._proc.poll() is None:
            self._kill()
        self.close()

    def close(self) -> None:
        self._tmp.cleanup()

    def _kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self._proc.pid, signal.SIGKILL)
        self._proc.wait()

    def result(self) -> str:
        """The summary line of a finished export; ExportError if it failed."""
        self.close()
        lines = [ln for ln in self._lines if ln.startswith(RESULT)]
        if self._proc.returncode != 0 or not lines:
            why = ([e for e in self._errors if e.strip()] or ["no message"])[-1].strip()
            raise ExportError(f"the export failed: {why}")
        left = lines[-1].removeprefix(RESULT).strip()
        note = f"; not baked (kept as they are): {left}" if left != "OK" else ""
        first, last = self.frames
        return (f"wrote {self.target} (frames {first}–{last}){note}; render it with: "
                f"blender -b {self.target} -a")


def export(bpy, filepath: str, frames_output: str) -> str:
    """Write the farm-ready copy of the open scene to ``filepath`` and wait for it; returns a
    summary line. Raises ExportError (nothing written) when a mexecute may not run or the
    child fails."""
    return ExportJob(bpy, filepath, frames_output).wait()


def write_copy(bpy, path: Path) -> None:
    """The session's data as a .blend at ``path``, for the child (every local datablock and
    what it uses, paths made absolute), without changing the session or saying anything (a
    copy saved with ``save_as_mainfile`` prints ``Saved copy as …``)."""
    from .importer import id_collections  # not the window manager, screens, workspaces

    ids = {idb for name in id_collections() if name != "libraries"
           for idb in getattr(bpy.data, name) if idb.library is None}
    bpy.data.libraries.write(str(path), ids, path_remap="ABSOLUTE")


def _reader(stream, take) -> threading.Thread:
    """A thread handing each line of ``stream`` to ``take`` (so the pipes never fill)."""
    def run() -> None:
        for line in stream:
            take(line.rstrip("\n"))
        stream.close()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def _fraction(text: str) -> float:
    try:
        done, total = (float(x) for x in text.split("/"))
    except ValueError:
        return 0.0
    return min(max(done / total, 0.0), 1.0) if total > 0 else 0.0


def _child_command(bpy, args: list[str]) -> list[str]:
    """This Blender in the background, or (bpy as a module) this Python, running
    :func:`..cli.farm_export.main` from this very copy of the package."""
    from ..core.engine.launchers import module_command

    return module_command("cli.farm_export", args, blender=bpy.app.binary_path or None)
