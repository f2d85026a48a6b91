"""File ▸ Export ▸ Farm-ready .blend (bump): the open scene, its meval/mexecute geometry baked,
saved as a .blend that stock Blender renders on any farm (``blender -b FILE.blend -a``) with no
extension — what ``bump-render --save-blend`` writes, but from the session as the user has it
(their materials, camera, render settings).

The session is never changed: it is saved as a copy, and a child process (this Blender in the
background, or this Python with bpy) opens the copy, bakes every live import over the scene's
frame range (:mod:`.bake`), strips everything that could run code when the file is opened
(:func:`..cli.farm_blend.make_farm_ready`: semantics §21) and saves it
(:mod:`..cli.farm_export`). A mexecute runs in the
child only where it may run here: the import allowed it and Blender trusts this file now; the
child is then told to trust the copy (and, by the copy's trust text, approves those imports
again). Otherwise the export refuses before anything is written. The child is bounded by
:data:`EXPORT_TIMEOUT` and its process group is killed past it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
from pathlib import Path

EXPORT_TIMEOUT = 3600.0  # s: the longest a child may bake and save
RESULT = "BUMP_FARM_EXPORT "  # the child's last line: what it left unbaked, or OK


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


def export(bpy, filepath: str, frames_output: str) -> str:
    """Write the farm-ready copy of the open scene to ``filepath``; returns a summary line.
    Raises ExportError (nothing written) when a mexecute may not run or the child fails."""
    from . import trust

    roots = live_roots(bpy)
    untrusted = [r.name for r in roots if needs_trust(r) and not trust.exec_allowed(r)]
    if untrusted:
        raise ExportError(f"{', '.join(untrusted)}: {trust.REFUSED}")
    run_commands = any(needs_trust(r) for r in roots)
    target = Path(bpy.path.abspath(filepath)).resolve()
    with tempfile.TemporaryDirectory(prefix="bump-farm-export-") as tmp:
        copy = Path(tmp) / "session.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(copy), copy=True, check_existing=False)
        scene = bpy.context.scene
        args = [str(copy), str(target), frames_output, str(scene.frame_start),
                str(scene.frame_end), "trust" if run_commands else "no-trust"]
        out = _run_child(bpy, args)
    left = out.removeprefix(RESULT).strip()
    note = f"; not baked (kept as they are): {left}" if left != "OK" else ""
    return f"wrote {target} (frames {bpy.context.scene.frame_start}–" \
           f"{bpy.context.scene.frame_end}){note}; render it with: blender -b {target} -a"


def _child_command(bpy, args: list[str]) -> list[str]:
    """This Blender in the background, or (bpy as a module) this Python, running
    :func:`..cli.farm_export.main` from this very copy of the package."""
    from ..core.engine.launchers import module_command

    return module_command("cli.farm_export", args, blender=bpy.app.binary_path or None)


def _run_child(bpy, args: list[str]) -> str:
    proc = subprocess.Popen(_child_command(bpy, args), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=EXPORT_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise ExportError(f"the export took over {EXPORT_TIMEOUT:g} s and was stopped") from None
    lines = [ln for ln in stdout.splitlines() if ln.startswith(RESULT)]
    if proc.returncode != 0 or not lines:
        why = (stderr.strip().splitlines() or ["no message"])[-1]
        raise ExportError(f"the export failed: {why}")
    return lines[-1]
