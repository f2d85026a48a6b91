"""Escapes that look like misspelled bump statements (semantics §25).

An escape ``( … )`` is another program's statement and is skipped, as the report says; but one
whose first word is within two edits of a bump statement's (``(maply x (spin 0 1))``) is most
likely a typo that would otherwise vanish without a word. :func:`typo_warnings` lists each as
``file:line:col: warning: …`` for ``bump``, ``bump-render`` and the import to show; it never
makes the file an error.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

from . import model as m

BUMP_WORDS = ("move", "mdef", "mapply", "meval", "mexecute")
MAX_EDITS = 2  # a first word this close to one of BUMP_WORDS is reported
_FIRST_WORD = re.compile(r"\(\s*(?:\{[^{}]*\}\s*)*([A-Za-z_][A-Za-z0-9_]*)")


def edits(a: str, b: str) -> int:
    """The edits (insertions, deletions, substitutions, swaps of neighbours) that make ``a``
    into ``b``: the optimal string alignment distance."""
    before: list[int] = []
    row = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        above, row = row, [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            row[j] = min(above[j] + 1, row[j - 1] + 1, above[j - 1] + (ca != cb))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                row[j] = min(row[j], before[j - 2] + 1)
        before = above
    return row[-1]


def meant(word: str) -> str | None:
    """The bump statement ``word`` most likely misspells (the nearest within MAX_EDITS,
    case aside), or None. A bump word itself is not a misspelling (the lexer reads it)."""
    if word in BUMP_WORDS:
        return None
    distance, nearest = min((edits(word.lower(), w), w) for w in BUMP_WORDS)
    return nearest if distance <= MAX_EDITS else None


@dataclass(frozen=True, slots=True)
class TypoEscape:
    """An escape whose first word looks like the bump statement ``meant``."""

    where: str  # file:line:col
    word: str
    meant: str

    def __str__(self) -> str:
        return (f"{self.where}: warning: ({self.word} …) is not a bump statement and is skipped "
                f"as another program's; did you mean ({self.meant} …)?")


def typo_escapes(scene: m.Scene) -> list[TypoEscape]:
    """Every escape of the scene (its includes and defs too) that looks like a misspelled
    bump statement, in file order."""
    out = []
    for esc in _escapes(scene.block):
        match = _FIRST_WORD.match(esc.text)
        target = meant(match.group(1)) if match else None
        if match and target:
            filename, line, col = esc.source.where(esc.offset)
            out.append(TypoEscape(f"{filename}:{line}:{col}", match.group(1), target))
    return out


def typo_warnings(scene: m.Scene) -> list[str]:
    """:func:`typo_escapes` as the lines the commands print."""
    return [str(t) for t in typo_escapes(scene)]


def _escapes(block: m.Block) -> Iterator[m.Escape]:
    for st in block.statements:
        if isinstance(st, m.Escape):
            yield st
        elif isinstance(st, m.Definition):
            yield from _escapes(st.block)
