"""Blender operators of the extension.

Temporary scaffolding: the File ▸ Import operator (ImportHelper + menu entry + FileHandler)
is added by issue 3.  Until then register()/unregister() register nothing.
"""


def register() -> None:
    """Register the extension's classes and menu entries (none yet)."""


def unregister() -> None:
    """Unregister what register() registered (nothing yet)."""
