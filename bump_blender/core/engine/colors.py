"""UNIGRAFIX colours as RGBA (semantics §5).

``c name intensity [hue [saturation [translucency]]]`` is HSV: V = intensity, hue in degrees
with 0 = red and 120 = green, saturation 0…1; a missing hue and saturation give a grey of that
intensity, a hue with no saturation is fully saturated; alpha = 1 − translucency.
``c_rgb name r g b`` is RGB in 0…1, opaque.
"""

from __future__ import annotations

from ..ufo.model import Color

DEFAULT_RGBA = (0.8, 0.8, 0.8, 1.0)  # faces no colour reaches: a neutral light grey


def hsv_to_rgb(h: float, s: float, v: float) -> tuple[float, float, float]:
    """Hue in degrees (any value, taken mod 360), saturation and value clamped to 0…1."""
    s = min(max(s, 0.0), 1.0)
    v = min(max(v, 0.0), 1.0)
    hp = (h % 360.0) / 60.0
    c = v * s
    x = c * (1.0 - abs(hp % 2.0 - 1.0))
    sector = int(hp) % 6
    r, g, b = ((c, x, 0.0), (x, c, 0.0), (0.0, c, x), (0.0, x, c), (x, 0.0, c), (c, 0.0, x))[sector]
    m = v - c
    return (r + m, g + m, b + m)


def rgba(c: Color | None) -> tuple[float, float, float, float]:
    """The RGBA of a colour statement (the neutral default for None)."""
    if c is None:
        return DEFAULT_RGBA
    vals = c.values
    if c.rgb:
        r, g, b = (min(max(x, 0.0), 1.0) for x in vals[:3])
        return (r, g, b, 1.0)
    v = vals[0]
    if len(vals) == 1:
        r = g = b = min(max(v, 0.0), 1.0)
    else:
        s = vals[2] if len(vals) > 2 else 1.0
        r, g, b = hsv_to_rgb(vals[1], s, v)
    alpha = 1.0 - min(max(vals[3], 0.0), 1.0) if len(vals) > 3 else 1.0
    return (r, g, b, alpha)
