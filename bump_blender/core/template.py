"""meval and mexecute text: ``$…$`` fields compiled once, rendered per frame.

The report's bump rewrote the whole def through a yacc desk calculator every frame; here the
text is split once into literal pieces and compiled expressions (:mod:`.expr`), so a frame only
evaluates the expressions and joins strings.
"""

from __future__ import annotations

from .errors import UfoError
from .expr import Expr, compile_expr, format_number
from .model import Source

Part = str | Expr


def compile_template(
    kind: str, text: str, source: Source, text_offset: int
) -> tuple[list[Part], list[int]]:
    """Split ``text`` (which starts at ``text_offset`` in ``source``) at its ``$`` signs.

    Returns the parts and, for each, how many characters of ``text`` it stands for (a field
    counts its two ``$``), so positions in the rendered text can be traced back.
    In meval text an unpaired ``$`` is an error. In mexecute text it is left to the shell
    (the report's own example writes ``raster.$TS``).
    """
    parts: list[Part] = []
    spans: list[int] = []
    pos = 0
    while True:
        i = text.find("$", pos)
        j = text.find("$", i + 1) if i >= 0 else -1
        if i < 0 or j < 0:
            if i >= 0 and kind == "meval":
                raise source.error("'$' field is never closed", text_offset + i)
            parts.append(text[pos:])
            spans.append(len(text) - pos)
            break
        parts.append(text[pos:i])
        spans.append(i - pos)
        body = text[i + 1 : j].replace("\\\n", " \n")  # a line continued inside a field
        if not body.strip():
            raise source.error("empty '$…$' field", text_offset + i)
        filename, line, column = source.where(text_offset + i + 1)
        parts.append(compile_expr(body, filename=filename, line=line, column=column))
        spans.append(j + 1 - i)
        pos = j + 1
    keep = [k for k, p in enumerate(parts) if not (isinstance(p, str) and p == "")]
    return [parts[k] for k in keep], [spans[k] for k in keep]


def render(parts: list[Part], T: float) -> str:
    """The text of a template at global time ``T``."""
    if len(parts) == 1 and isinstance(parts[0], str):
        return parts[0]
    return "".join(p if isinstance(p, str) else format_number(p(T)) for p in parts)


def render_mapped(parts: list[Part], spans: list[int], T: float):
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


__all__ = ["Part", "UfoError", "compile_template", "render", "uses_time"]
