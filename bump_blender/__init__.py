"""bump (UNIGRAFIX) importer: the Blender extension entry point.

Nothing here imports ``bpy`` at module level, so ``bump_blender.core`` (the bpy-free parser
and motion engine) can be imported by tests and the standalone tool without Blender.  The
Blender-side modules are imported lazily in register()/unregister().  Inside Blender this
package is ``bl_ext.<repo>.bump_blender``: only relative imports are used.
"""


def register() -> None:
    """Called by Blender when the extension is enabled."""
    from . import mexecute, operators, record_panel, trust

    trust.reset()  # a trust marker left by loads made while it was off must not count
    operators.register()
    mexecute.register_handlers()
    record_panel.register()


def unregister() -> None:
    """Called by Blender when the extension is disabled."""
    from . import mexecute, operators, record_panel

    record_panel.unregister()
    mexecute.unregister_handlers()
    operators.unregister()
