"""The lexical patterns of the UNIGRAFIX text the lexer and the model share: names, numbers and
the bulk runs of plain ``v``/``f``/``w`` statements (and where each statement of a run starts,
found again only when an error needs it)."""

from __future__ import annotations

import re

NAME = r"[A-Za-z_:#][A-Za-z0-9_:#.\-]*"
NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"

# --- the bulk path ------------------------------------------------------------------------------
# A run ends at the first ';' after which a statement starts that is not a plain v or f.
RUN_END_RE = re.compile(r";\s*+(?!v\s|[fw][\s(])(?=\S)")
# Each pattern starts at the ';' before its statement and stops before the ';' after it, so with
# a ';' prefixed to the run, every statement is matched exactly once if and only if the number of
# matches equals the number of statements: that count is the whole validation.
# Numbers are captured loosely and checked by the float conversion (which fails on "1.2.3").
# A contour must be one or more names: '()' is no contour, and a word led by a digit, '.', '+'
# or '-' is a number or a flag. The pattern refuses those as the first word; the others are
# found by _names_only (one numpy pass: a pattern that tells words apart is much slower).
# Anything else leaves the run to the ordinary path, which reports it where it stands.
# Possessive quantifiers (*+) spare the regex engine backtracking it can never need here.
_NUM = r"[-+.0-9][-+.0-9eE]*+"
_PNAME = NAME + "+"
# (one group for the name and the three numbers: one string per statement, no tuple; one split
# of them all parts the words)
BULK_V_RE = re.compile(rf";\s*+v\s++({_PNAME}\s++{_NUM}\s++{_NUM}\s++{_NUM})(?=\s*;)")
_FACE = (r"(?:\s++({_PNAME}))?\s*+\(\s*+(?![-+.0-9)])([A-Za-z0-9_:#.\-\s]*+)\)"
         r"(?:\s*+({_PNAME}))?(?=\s*;)").replace("{_PNAME}", _PNAME)
BULK_F_RE = re.compile(r";\s*+f" + _FACE)
BULK_W_RE = re.compile(r";\s*+w" + _FACE)  # wires: the same form


def bulk_statement_offsets(text: str, span: tuple[int, int], kind: str) -> list[int]:
    """Offsets of the ``kind`` statements of a bulk run (only called to report an error)."""
    run = ";" + text[span[0] : span[1]]
    pattern = {"v": BULK_V_RE, "f": BULK_F_RE, "w": BULK_W_RE}[kind]
    out = []
    for m in pattern.finditer(run):
        k = m.start() + 1
        while run[k].isspace():
            k += 1
        out.append(span[0] + k - 1)
    return out
