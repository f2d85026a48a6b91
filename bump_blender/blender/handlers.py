"""The extension's application handlers, in one table: added once by the package's
``register()`` and removed by its ``unregister()`` (and, in the bpy module, at exit: bpy 4.5
does not exit while a Python handler stays registered).

A handler left by an earlier copy of a module (a reload, another install of the package) has
the same name and the same module path below the package, and is replaced, never doubled.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import bpy

Handler = Callable[..., None]


def table() -> list[tuple[str, Handler]]:
    """(``bpy.app.handlers`` list, function) for every handler of the extension."""
    from . import live, record_panel

    return [
        ("frame_change_pre", live.on_frame_change),
        ("render_init", live.on_render_init),
        ("load_post", live.on_load),
        ("render_init", record_panel.on_render_init),
        ("render_write", record_panel.on_render_write),
        ("render_complete", record_panel.on_render_complete),
        ("render_cancel", record_panel.on_render_cancel),
    ]


def _same(h: Any, fn: Handler) -> bool:
    """``h`` is ``fn`` or a copy of it from another load of its module."""
    below = "." + ".".join(fn.__module__.split(".")[-2:])  # e.g. ".blender.live"
    return (getattr(h, "__name__", None) == fn.__name__
            and str(getattr(h, "__module__", "")).endswith(below))


def add() -> None:
    """Add every handler once (a stale copy of one is replaced)."""
    remove()
    for name, fn in table():
        getattr(bpy.app.handlers, name).append(fn)


def remove() -> None:
    """Remove every handler of the table, and stale copies of them (safe to call again)."""
    for name, fn in table():
        handlers = getattr(bpy.app.handlers, name)
        for h in [h for h in handlers if _same(h, fn)]:
            handlers.remove(h)
