"""Whether the shell commands stored in a .blend may run (semantics §21).

A .blend is a document, not a program: the ``mexecute`` commands kept in its scene text run
only if the import allowed them *and* either

* this is the session that imported the file (the user has just ticked Allow mexecute: the
  root carries a random token this process approved; any file load ends the approval), or
* Blender trusts the file it loaded.

Blender keeps its trust in a flag that bpy does not expose (``bpy.app`` has only
``autoexec_fail`` and ``autoexec_fail_message``, set when it *blocked* something). What it does
expose is the effect: at every file load it runs the file's registered text blocks only if the
flag is set — Auto Run Python Scripts on and the file not in Preferences ▸ Save & Load ▸
Excluded Paths, ``open_mainfile(use_scripts=True)``, ``-y``, or the user's "Allow Execution" /
"Reload Trusted" (``revert_mainfile(use_scripts=True)``). So an import that allows mexecute
adds a registered text, :data:`TEXT_NAME`, that sets :data:`MARKER` on ``sys``; the
extension's ``load_post`` handler (which runs after the texts) takes the marker away and keeps
whether it was there: exactly when Blender trusted this load, and an untrusted file cannot set
it (none of its Python runs). Opened untrusted, Blender reports the text it skipped in its own
warning, whose Allow Execution reloads the file trusted. (Not ``bpy.app.driver_namespace``,
which Blender clears at each load: touching it keeps bpy 4.5 as a module from ever exiting.)

After the load, Blender's flag changes only when the user flips Auto Run Python Scripts
(its update sets the flag to the new value at once): :func:`blender_trusts_file` follows that.
If the extension was enabled after the file was loaded, the load's trust is unknown: enabling
it (:func:`reset`) drops any marker left by loads it did not see, and the file is not trusted
until it is loaded again (or the preference is flipped).
"""

from __future__ import annotations

import secrets
import sys

import bpy

__all__ = ["MARKER", "REFUSED", "TEXT_NAME", "TOKEN_PROP", "approve", "blender_trusts_file",
           "ensure_text", "exec_allowed", "on_load", "reset"]

TEXT_NAME = "bump_trust.py"  # a registered text: Blender runs it only in a file it trusts
MARKER = "bump_blender_trusted_load"  # the attribute of sys it sets
TOKEN_PROP = "bump_exec_session"  # on an imported root: the importing session's token
TEXT_BODY = f'''# bump_blender (the UNIGRAFIX importer) put this registered text here. Blender
# runs it only when it trusts this file (Auto Run Python Scripts, not an excluded path, or
# Allow Execution / Reload Trusted); it then tells the extension that the mexecute shell
# commands kept in this file may run. Untrusted, they do not run: their geometry stays.
import sys

sys.{MARKER} = True
'''
REFUSED = ("mexecute not run: Blender does not trust this .blend file (Auto Run Python "
           "Scripts is off, its folder is excluded, or it was opened without Trusted Source); "
           "Blender's Allow Execution / Reload Trusted runs it")

_approved: set[str] = set()  # tokens of the roots imported in this session since the last load
# whether the registered text ran at the last load; Auto Run Python Scripts then, and since
_load: dict = {"trusted": False, "pref": None, "pref_changed": False}


def _auto_run() -> bool:
    return bool(bpy.context.preferences.filepaths.use_scripts_auto_execute)


def approve(root: bpy.types.Object) -> None:
    """Let the mexecute of a root imported in this session run until the next file load."""
    token = secrets.token_hex(16)
    root[TOKEN_PROP] = token
    _approved.add(token)


def ensure_text() -> bpy.types.Text:
    """The registered text that tells a later load whether Blender trusts the file."""
    txt = bpy.data.texts.get(TEXT_NAME)
    if txt is None:
        txt = bpy.data.texts.new(TEXT_NAME)
    if txt.as_string() != TEXT_BODY:
        txt.from_string(TEXT_BODY)
    txt.use_module = True
    return txt


def blender_trusts_file() -> bool:
    """Whether Blender runs this file's scripts now: its registered texts ran at load, unless
    Auto Run Python Scripts was flipped since (then the preference is the flag)."""
    pref = _auto_run()
    if _load["pref"] is None:  # the extension was enabled after the load
        _load["pref"] = pref
    elif pref != _load["pref"]:
        _load["pref_changed"] = True
    if _load["pref_changed"]:
        return pref
    return _load["trusted"]


def exec_allowed(root: bpy.types.Object) -> bool:
    """Whether the mexecute of ``root`` (imported with Allow mexecute) may run."""
    return root.get(TOKEN_PROP) in _approved or blender_trusts_file()


def on_load() -> None:
    """A file was loaded (load_post, after its registered texts): approvals end; whether the
    text ran, and the preference, are noted."""
    _approved.clear()
    _load["trusted"] = getattr(sys, MARKER, False) is True
    if hasattr(sys, MARKER):
        delattr(sys, MARKER)
    _load["pref"] = _auto_run()
    _load["pref_changed"] = False


def reset() -> None:
    """The extension is being enabled: forget approvals, and a marker set by a load whose
    ``load_post`` it did not see (it would vouch for the next load)."""
    _approved.clear()
    if hasattr(sys, MARKER):
        delattr(sys, MARKER)
    _load.update(trusted=False, pref=None, pref_changed=False)
