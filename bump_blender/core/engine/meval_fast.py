"""The fast path of a meval def whose ``$…$`` fields are all whole vertex coordinates (the
report's waves and the bench's grid): its text is parsed once, and each frame only evaluates
the fields together (:mod:`.vector_expr`) and puts them into a copy of the coordinates, instead
of rendering the text, parsing it and resolving the def again.

Which fields are coordinates is found by parsing the text once with a distinct marker number in
each field (tiny doubles no file writes): a def qualifies only if that parse succeeds and each
marker is exactly one coordinate of one of the def's own vertices. Every field is then a whole
number of a ``v`` statement between literal text, so whatever finite value it takes, the text
parses to the same statements with that number there: ``format_number`` prints it, the parser
reads it back (a double as itself, ``-0`` as ``0``, an int as float(int)). A def with mexecute,
or a field anywhere else, takes the ordinary path, as does every error: the fields are
evaluated in order by their closures when any vectorised value would fail, so the first error is
the ordinary one.
"""

from __future__ import annotations

import dataclasses
import gc
import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from ..errors import UfoError
from ..ufo.template import Rendered, render_mapped
from .scope import Scope
from .vector_expr import FieldSet

FAST_MEVAL = True  # (the tests compare the fast path with the ordinary one)


class _Marker:
    """A field's stand-in: the same value at every time."""

    __slots__ = ("value",)
    uses_time = False

    def __init__(self, value: float) -> None:
        self.value = value

    def __call__(self, T: float) -> float:
        return self.value


class LiveScopes(Protocol):
    """What the fast path needs of its CompiledScene (which imports this module)."""

    def live_scope(self, sc: Scope, texts: list[tuple[str, Callable[[int], int] | None, str]],
                   T: float) -> Scope: ...


def marker(k: int) -> float:
    return math.ldexp(1.0 + k * 2.0**-40, -900)


class CoordinateFields:
    """A meval def's fields as coordinates of a scope parsed once."""

    def __init__(self, base: Scope, rows: np.ndarray, axes: np.ndarray, fields: FieldSet):
        self.base, self.rows, self.axes, self.fields = base, rows, axes, fields
        self.last: tuple[np.ndarray, Scope] | None = None

    def scope_at(self, T: float) -> Scope:
        values = self.fields.values(T) + 0.0  # (-0.0 prints 0)
        if self.last is not None and np.array_equal(values, self.last[0]):
            return self.last[1]
        coords = self.base.coords.copy()
        coords[self.rows, self.axes] = values
        live = dataclasses.replace(self.base, coords=coords)
        for name in ("faces", "wires"):
            geo = getattr(self.base, name)
            if geo is not None:
                setattr(live, name, dataclasses.replace(geo, coords=coords))
        self.last = (values, live)
        return live


def coordinate_fields(anim: LiveScopes, sc: Scope) -> CoordinateFields | None:
    """The fast path for the dynamic scope ``sc`` of ``anim`` (a CompiledScene), or None."""
    was_enabled = gc.isenabled()
    gc.disable()  # (many small objects that all stay: as in parse_text)
    try:
        return _coordinate_fields(anim, sc)
    finally:
        if was_enabled:
            gc.enable()


def _coordinate_fields(anim: LiveScopes, sc: Scope) -> CoordinateFields | None:
    if not FAST_MEVAL or any(t.kind != "meval" for t in sc.templates):
        return None
    fields = [p for t in sc.templates for p in t.parts if not isinstance(p, str)]
    if not fields:
        return None
    texts: list[tuple[str, Callable[[int], int] | None, str]] = []
    k = 0
    for tpl in sc.templates:
        parts: list[Rendered] = []
        for p in tpl.parts:
            if isinstance(p, str):
                parts.append(p)
            else:
                parts.append(_Marker(marker(k)))
                k += 1
        text, back = render_mapped(parts, tpl.spans, 0.0)
        texts.append((text, back, ""))
    try:
        base = anim.live_scope(sc, texts, 0.0)
    except UfoError:
        return None
    own = base.coords[: len(base.vertex_names)]
    markers = np.array([marker(j) for j in range(len(fields))])
    hit = np.isin(own, markers)
    rows, axes = np.nonzero(hit)
    if len(rows) != len(fields):
        return None
    at = np.searchsorted(markers, own[rows, axes])
    order = np.empty(len(fields), dtype=np.int64)
    order[at] = np.arange(len(fields))
    if not (markers[at] == own[rows, axes]).all() or len(np.unique(at)) != len(fields):
        return None
    return CoordinateFields(base, rows[order], axes[order], FieldSet(fields))
