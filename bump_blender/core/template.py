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


def compile_template(kind: str, text: str, source: Source, text_offset: int) -> list[Part]:
    """Split ``text`` (which starts at ``text_offset`` in ``source``) at its ``$`` signs.

    In meval text an unpaired ``$`` is an error. In mexecute text it is left to the shell
    (the report's own example writes ``raster.$TS``).
    """
    parts: list[Part] = []
    pos = 0
    while True:
        i = text.find("$", pos)
        j = text.find("$", i + 1) if i >= 0 else -1
        if i < 0 or j < 0:
            if i >= 0 and kind == "meval":
                raise source.error("'$' field is never closed", text_offset + i)
            parts.append(text[pos:])
            break
        parts.append(text[pos:i])
        body = text[i + 1 : j].replace("\\\n", " \n")  # a line continued inside a field
        if not body.strip():
            raise source.error("empty '$…$' field", text_offset + i)
        filename, line, column = source.where(text_offset + i + 1)
        parts.append(compile_expr(body, filename=filename, line=line, column=column))
        pos = j + 1
    return [p for p in parts if not (isinstance(p, str) and p == "")]


def render(parts: list[Part], T: float) -> str:
    """The text of a template at global time ``T``."""
    if len(parts) == 1 and isinstance(parts[0], str):
        return parts[0]
    return "".join(p if isinstance(p, str) else format_number(p(T)) for p in parts)


def uses_time(parts: list[Part]) -> bool:
    return any(not isinstance(p, str) and p.uses_time for p in parts)


__all__ = ["Part", "UfoError", "compile_template", "render", "uses_time"]
