"""bump (UNIGRAFIX) importer: the Blender extension entry point.

Nothing here imports ``bpy`` at module level, so ``core`` (the bpy-free parser and motion
engine), the ``bump`` command and the filters import without Blender. The Blender-side modules
are imported in register()/unregister(). Inside Blender this package is
``bl_ext.<repo>.bump_blender``: every import of it from inside is relative
(``tools/check_imports.py`` checks).

Registration is one table of steps (:data:`_STEPS`): :func:`register` runs them in order once
per process (a second call is a no-op) and, if one fails, undoes those already done before the
error propagates, so nothing is left half-registered. bpy as a Python module (not the Blender
binary) does not exit while a Python operator, menu entry or handler is still registered
(seen with bpy 4.5), so there :func:`register` also arms an ``atexit`` hook that unregisters
everything: a script that enables the extension and ends without unregistering exits by itself.
"""

from __future__ import annotations

import atexit
from collections.abc import Callable

_registered = False
_exit_hook_armed = False


def _steps() -> list[tuple[Callable[[], None], Callable[[], None]]]:
    """(register, unregister) of each Blender-side part, in registration order."""
    from .blender import export_operator, handlers, operators, record_panel

    return [
        (operators.register, operators.unregister),
        (export_operator.register, export_operator.unregister),
        (record_panel.register, record_panel.unregister),
        (handlers.add, handlers.remove),
    ]


def register() -> None:
    """Called by Blender when the extension is enabled (a second call does nothing)."""
    global _registered
    if _registered:
        return
    from .blender import trust

    trust.reset()  # a trust marker left by loads made while it was off must not count
    done: list[Callable[[], None]] = []
    try:
        for reg, unreg in _steps():
            reg()
            done.append(unreg)
    except BaseException:
        for unreg in reversed(done):
            unreg()
        raise
    _registered = True
    _arm_exit_hook()


def unregister() -> None:
    """Called by Blender when the extension is disabled (safe when nothing is registered)."""
    global _registered
    if not _registered:
        return
    for _reg, unreg in reversed(_steps()):
        unreg()
    _registered = False


def _arm_exit_hook() -> None:
    """In the bpy module only (the Blender binary unregisters add-ons itself when it quits)."""
    global _exit_hook_armed
    import bpy

    if _exit_hook_armed or bpy.app.binary_path:
        return
    atexit.register(unregister)
    _exit_hook_armed = True
