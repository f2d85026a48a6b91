"""meval and mexecute text: ``$…$`` fields compiled once, rendered per frame.

The report's bump rewrote the whole def through a yacc desk calculator every frame; here the
text is split once into literal pieces and compiled expressions (:mod:`.expr`), so a frame only
evaluates the expressions and joins strings.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeAlias

from ..errors import UfoError
from .expr import Expr, compile_expr, format_number
from .model import Source

Part = str | Expr
# what render_mapped renders: parts, or stand-ins called the same way (engine/meval_fast's markers)
Rendered: TypeAlias = str | Callable[[float], float | int]


def compile_template(
    kind: str, text: str, source: Source, text_offset: int
) -> tuple[tuple[Part, ...], tuple[int, ...]]:
    """Split ``text`` (which starts at ``text_offset`` in ``source``) at its ``$`` signs.

    Read left to right (semantics §19): ``$$`` outside a field is one literal ``$``; any other
    ``$`` opens a field that the next ``$`` closes; a ``$`` that no field closes stays as it is
    (the report's ``raster.$TS``), in meval and mexecute text alike.

    Returns the parts and, for each, how many characters of ``text`` it stands for (a field
    counts its two ``$``, a literal ``$`` its ``$$``), so positions in the rendered text can be
    traced back.
    """
    parts: list[Part] = []
    spans: list[int] = []
    pos = 0

    def literal(piece: str, span: int) -> None:
        if piece:
            parts.append(piece)
            spans.append(span)

    while True:
        i = text.find("$", pos)
        j = text.find("$", i + 1) if i >= 0 else -1
        if i < 0 or j < 0:  # no '$' left, or one that no field closes
            literal(text[pos:], len(text) - pos)
            break
        literal(text[pos:i], i - pos)
        if j == i + 1:  # '$$': a literal '$', a part of its own so offsets map back
            literal("$", 2)
        else:
            parts.append(_field(text, i, j, source, text_offset))
            spans.append(j + 1 - i)
        pos = j + 1
    return tuple(parts), tuple(spans)  # (a tuple holds what a grown list holds, in less)


def _field(text: str, i: int, j: int, source: Source, text_offset: int) -> Expr:
    """The expression of the field ``text[i:j+1]`` (``$`` at i and j)."""
    body = text[i + 1 : j].replace("\\\n", " \n")  # a line continued inside a field
    if not body.strip():
        raise source.error("empty '$…$' field", text_offset + i)
    filename, line, column = source.where(text_offset + i + 1)
    return compile_expr(body, filename=filename, line=line, column=column)


def render(parts: Sequence[Part], T: float) -> str:
    """The text of a template at global time ``T``."""
    if len(parts) == 1 and isinstance(parts[0], str):
        return parts[0]
    return "".join(p if isinstance(p, str) else format_number(p(T)) for p in parts)


def render_mapped(parts: Sequence[Rendered], spans: Sequence[int], T: float
                  ) -> tuple[str, Callable[[int], int]]:
    """The text at T and a function taking an offset in it back to one in the template (an
    offset inside a field's value goes to the field's ``$``)."""
    pieces: list[str] = []
    marks: list[tuple[int, int, bool]] = []  # (rendered start, template start, literal)
    r = t = 0
    for p, span in zip(parts, spans, strict=True):
        piece = p if isinstance(p, str) else format_number(p(T))
        marks.append((r, t, isinstance(p, str)))
        pieces.append(piece)
        r += len(piece)
        t += span
    starts = [mk[0] for mk in marks]

    def back(offset: int) -> int:
        import bisect

        k = bisect.bisect_right(starts, offset) - 1
        if k < 0:
            return offset
        rs, ts, literal = marks[k]
        return ts + (offset - rs) if literal else ts

    return "".join(pieces), back


def uses_time(parts: list[Part]) -> bool:
    return any(not isinstance(p, str) and p.uses_time for p in parts)


__all__ = ["Part", "Rendered", "UfoError", "compile_template", "render", "uses_time"]
